"""Quadrotor parameter sets and the rigid-body model (pure math, no PyBullet).

Frames and conventions (used everywhere in ``uavsim``):

* World frame ENU: x east, y north, z up [m]. Gravity is ``-g`` along z.
* Body frame FLU: x forward, y left, z up (thrust direction).
* Attitude: ZYX Euler angles ``(phi, theta, psi)`` = roll, pitch, yaw [rad], i.e.
  ``R = Rz(psi) Ry(theta) Rx(phi)`` maps body to world. Quaternions are ``(x, y, z, w)``
  (PyBullet order), also body-to-world.
* Rotors in "X" configuration. Rotor ``i`` sits at angle ``45 deg + 90 deg * i`` from body
  x: 0 front-left, 1 rear-left, 2 rear-right, 3 front-right. Rotors 0 and 2 spin
  counter-clockwise seen from above, so their drag torque on the body is ``-km w^2`` about
  body z; rotors 1 and 3 spin clockwise (``+km w^2``).

The 12-state vector is ``x = [px, py, pz, vx, vy, vz, phi, theta, psi, p, q, r]``:
position and velocity in the world frame [m, m/s], ZYX Euler angles [rad] and body rates
``(p, q, r)`` in the body frame [rad/s]. The input ``u`` is the four rotor speeds [rad/s].
Motor lag is not part of this 12-state model: the linear model is what the LQR is
designed on, and the motor time constant is far faster than the loop.
:func:`lagged_dynamics` appends the four rotor speeds as states (16 states, input the
commanded speeds), which is what the simulator integrates.

Rotor aerodynamics (the per-rotor model of RotorPy, Folk et al. 2023, with the rotor drag
of Martin & Salaun 2010 and Mahony, Kumar & Corke 2012). Rotor ``i`` sits at hub
``r_i = (a x_i, a y_i, 0)``, ``a = arm / sqrt(2)``, in the plane of the centre of mass.
Its hub moves through the air at ``v_i = R^T (v - wind) + omega x r_i`` (body frame), and
it produces, in the body frame,

* ``F_i = (-k_d w_i v_i,x, -k_d w_i v_i,y, k_f w_i^2 - k_z w_i v_i,z)``: thrust, rotor
  drag (the H-force, in the rotor plane) and the thrust change with axial inflow (a
  climbing rotor sees a smaller blade angle of attack and loses thrust: the linearised
  induced-velocity effect);
* ``tau_i = r_i x F_i + (0, 0, s_i k_m w_i^2)``.

Through ``omega x r_i`` a yaw rate gives in-plane hub speeds (damped by ``k_d`` through
the arm) and a roll or pitch rate gives axial hub speeds (damped by ``k_z`` through the
arm): rates decay, ``p(t) = p0 exp(-t / tau_p)`` with
``tau_p = I_xx / (2 k_z arm^2 w_h)`` and ``tau_r = I_zz / (4 k_d arm^2 w_h)`` at hover.
For a pure translation the rotor drag is ``-k_d (sum w_i) v`` in the rotor plane, the form
identified on the Crazyflie by Forster (2015).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import NamedTuple, SupportsFloat, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavsim.models.registry import Registry

#: Standard gravity [m/s^2].
GRAVITY = 9.80665

#: Conversion factor: revolutions per minute per radian per second.
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)

#: Yaw-torque sign of each rotor (see the module docstring).
ROTOR_SPIN = (-1.0, 1.0, -1.0, 1.0)
#: Unit-square rotor positions (x, y) in the body frame, scaled by ``arm / sqrt(2)``.
ROTOR_XY = ((1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0))


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters of a quadrotor (SI units throughout).

    Attributes
    ----------
    ixx, iyy, izz : float
        Principal moments of inertia about body x, y, z [kg m^2].
    """

    #: Preset name.
    name: str
    #: Total mass [kg].
    mass: float
    #: Distance from the centre of mass to each rotor axis [m].
    arm: float
    ixx: float
    iyy: float
    izz: float
    #: Thrust coefficient: rotor thrust ``kf w^2`` [N / (rad/s)^2].
    kf: float
    #: Drag-torque coefficient: rotor yaw torque ``km w^2`` [N m / (rad/s)^2].
    km: float
    #: Total maximum thrust over weight [-]; sets the maximum rotor speed.
    thrust_to_weight: float
    #: First-order motor time constant [s].
    motor_tau: float
    #: Linear body drag ``-c1 v_rel`` at the centre of mass, isotropic [N / (m/s)]. The presets
    #: model the rotors' drag with ``rotor_drag``/``rotor_inflow`` instead and set this to 0 (it
    #: was the lumped rotor drag before those existed).
    drag_linear: float
    #: Quadratic body drag ``-c2 |v_rel| v_rel`` [N / (m/s)^2] (``0.5 rho Cd A`` of the frame).
    drag_quadratic: float
    #: Speed limit used by the controllers and the reference shaper [m/s].
    max_speed: float
    #: Acceleration limit of the reference shaper [m/s^2].
    max_accel: float
    #: Tilt limit of the controllers [rad].
    max_tilt: float
    #: Half-width of the collision box [m] (the body is a flat box ``size x size x size/4``).
    size: float
    #: ``k_d``: rotor drag (H-force) per rotor per rotor speed per in-plane hub airspeed,
    #: ``-k_d w_i v_i`` [N / ((rad/s) (m/s))] = [kg/rad]. 0 turns it off.
    rotor_drag: float = 0.0
    #: ``k_z``: thrust lost per rotor per rotor speed per axial hub airspeed (climb through the
    #: rotor disc), ``-k_z w_i v_i,z`` [N / ((rad/s) (m/s))]. 0 turns it off.
    rotor_inflow: float = 0.0
    #: Electrical-to-shaft efficiency of motor and speed controller together [-]: the electrical
    #: power is ``sum_i k_m w_i^3 / motor_efficiency`` (torque times speed). 1 gives the rotors'
    #: mechanical power.
    motor_efficiency: float = 1.0

    def __post_init__(self) -> None:
        for field in (
            "mass",
            "arm",
            "ixx",
            "iyy",
            "izz",
            "kf",
            "km",
            "motor_tau",
            "max_speed",
            "max_accel",
            "max_tilt",
            "size",
        ):
            if not getattr(self, field) > 0.0:
                raise ValueError(f"QuadrotorParams.{field} must be > 0")
        if self.thrust_to_weight <= 1.0:
            raise ValueError("QuadrotorParams.thrust_to_weight must be > 1")
        if min(self.drag_linear, self.drag_quadratic, self.rotor_drag, self.rotor_inflow) < 0:
            raise ValueError("QuadrotorParams drag coefficients must be >= 0")
        if not 0.0 < self.motor_efficiency <= 1.0:
            raise ValueError("QuadrotorParams.motor_efficiency must be in (0, 1]")

    @property
    def weight(self) -> float:
        """Weight ``m g`` [N]."""
        return self.mass * GRAVITY

    @property
    def inertia(self) -> NDArray[np.float64]:
        """Diagonal inertia ``(ixx, iyy, izz)`` [kg m^2], shape (3,)."""
        return np.array([self.ixx, self.iyy, self.izz])

    @property
    def max_thrust(self) -> float:
        """Total maximum thrust [N]."""
        return self.thrust_to_weight * self.weight

    @property
    def max_rotor_speed(self) -> float:
        """Maximum rotor speed [rad/s] (each rotor gives ``max_thrust / 4``)."""
        return math.sqrt(self.max_thrust / (4.0 * self.kf))

    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed at which the four rotors carry the weight [rad/s]."""
        return math.sqrt(self.weight / (4.0 * self.kf))

    @property
    def mixer(self) -> NDArray[np.float64]:
        """Mixer ``M`` with ``[T, tau_x, tau_y, tau_z] = M @ w**2``, shape (4, 4).

        Units: rows 0 [N / (rad/s)^2], rows 1-3 [N m / (rad/s)^2].
        """
        a = self.arm / math.sqrt(2.0)
        m = np.empty((4, 4))
        for i, ((x, y), s) in enumerate(zip(ROTOR_XY, ROTOR_SPIN, strict=True)):
            m[:, i] = (self.kf, self.kf * a * y, -self.kf * a * x, self.km * s)
        return m

    @property
    def mixer_inverse(self) -> NDArray[np.float64]:
        """Inverse mixer: ``w**2 = M^-1 @ [T, tau_x, tau_y, tau_z]``, shape (4, 4)."""
        # numpy's stub types inv's result as floating[Any] whatever the input's precision
        return cast(NDArray[np.float64], np.linalg.inv(self.mixer))

    @property
    def hover_linear_drag(self) -> tuple[float, float]:
        """Linear drag of the whole vehicle at hover speed, ``(horizontal, vertical)``.

        ``drag_linear + 4 k w_h`` with ``k = rotor_drag`` in the rotor plane and
        ``k = rotor_inflow`` along the rotor axis [N / (m/s)]: the slope of the drag force
        at zero airspeed (what the controllers feed forward and the LQR is designed on).
        """
        w4 = 4.0 * self.hover_rotor_speed
        return (
            self.drag_linear + self.rotor_drag * w4,
            self.drag_linear + self.rotor_inflow * w4,
        )

    @property
    def hover_rate_damping(self) -> tuple[float, float, float]:
        """Aerodynamic damping of the body rates at hover, ``(roll, pitch, yaw)``.

        ``tau = -D omega`` with ``D = (2 k_z arm^2 w_h, 2 k_z arm^2 w_h, 4 k_d arm^2 w_h)``
        [N m / (rad/s)] (see the module docstring); the rate time constants are
        ``I / D`` [s].
        """
        l2w = self.arm * self.arm * self.hover_rotor_speed
        roll = 2.0 * self.rotor_inflow * l2w
        return (roll, roll, 4.0 * self.rotor_drag * l2w)


# Reconnaissance quadrotor. Mass and wheelbase are of the class of the DJI Matrice 100
# (published: 650 mm wheelbase, 2.4 kg take-off weight with battery, 3.6 kg max); the rest
# is a design estimate, stated here so that it can be checked:
# * inertia: four 0.12 kg motor/prop/ESC point masses at (+-0.23, +-0.23) m plus a
#   2.0 kg central box 0.25 x 0.25 x 0.15 m -> ixx = iyy ~ 0.040, izz ~ 0.072 kg m^2;
# * kf: thrust-to-weight 2 with 13-inch props at ~700 rad/s (6700 rpm) ->
#   kf = 2 * 2.5 * g / 4 / 700^2 ~ 2.5e-5 N/(rad/s)^2; km / kf ~ 0.016 m, typical of
#   propeller torque/thrust coefficient ratios (e.g. APC static data, C_Q/C_T * D / 2pi);
# * motor time constant 40 ms (large outrunner with 13-inch prop);
# * frame drag: CdA ~ 0.025 m^2 (0.5 rho CdA = 0.015);
# * rotor drag and inflow: scaled from the Crazyflie identification below with the rotor
#   drag proportional to thrust times advance ratio (H = c T mu, mu = v / (w R): Mahony,
#   Kumar & Corke, IEEE RAM 2012), i.e. k = c k_f / R. Forster's (2015) Crazyflie figures
#   give c_d = k_d R / k_f = 0.737 and c_z = k_z R / k_f = 0.828 (R = 23.1 mm, the
#   cf2x.urdf prop radius), so with R = 0.165 m (13 inch) k_d = 1.1e-4 and
#   k_z = 1.25e-4 kg/rad: 0.22 N/(m/s) of drag at hover speed (0.088 /s per unit mass),
#   rate time constants 3.0 s (roll, pitch) and 3.1 s (yaw);
# * motor + ESC efficiency 0.7: typical of hobby brushless drives at part load, and what
#   this model's k_m gives against the DJI Matrice 100's published 22 min hover on a
#   99.9 Wh TB47D at 2.355 kg (177 W shaft power, 245-272 W electric for 90-100 % of the
#   pack: 0.65-0.72).
RECON = QuadrotorParams(
    name="recon",
    mass=2.5,
    arm=0.325,
    ixx=0.040,
    iyy=0.040,
    izz=0.072,
    kf=2.5e-5,
    km=4.0e-7,
    thrust_to_weight=2.0,
    motor_tau=0.04,
    drag_linear=0.0,
    drag_quadratic=0.015,
    max_speed=13.0,
    max_accel=4.5,
    max_tilt=math.radians(30.0),
    size=0.2,
    rotor_drag=1.1e-4,
    rotor_inflow=1.25e-4,
    motor_efficiency=0.7,
)

# Crazyflie 2.x: the public figures, as in gym-pybullet-drones' cf2x.urdf (Bitcraze data,
# Julian Forster's ETH thesis "System identification of the Crazyflie 2.0"). There kf and
# km are per rpm^2; converted here to per (rad/s)^2. thrust-to-weight 2.25 as in cf2x.urdf.
# Rotor drag and inflow: Forster (2015) identified the Crazyflie's aerodynamic drag as
# F = K (sum_i w_i) v_body with K = diag(9.1785e-7, 9.1785e-7, 10.311e-7) kg/rad (w in
# rad/s; the drag_coeff_xy / drag_coeff_z of cf2x.urdf); applied per rotor at its hub
# here, which gives the same force in translation and adds the rate damping. Motor + ESC
# efficiency 0.5: an assumption for the brushed 7 x 16 mm coreless motors (no measured
# figure found). Note: with Forster's k_m the hover shaft power is 10 W, above the ~8 W
# electric that Bitcraze's "7 minutes" on the 250 mAh (0.925 Wh) pack implies, so cf2x
# energies are pessimistic.
# The same fields as RECON, other values: a second vehicle, nothing to share.
CF2X = QuadrotorParams(
    name="cf2x",
    mass=0.027,
    arm=0.0397,
    ixx=1.4e-5,
    iyy=1.4e-5,
    izz=2.17e-5,
    kf=3.16e-10 * RPM_PER_RAD_S**2,
    km=7.94e-12 * RPM_PER_RAD_S**2,
    thrust_to_weight=2.25,
    motor_tau=0.02,
    drag_linear=0.0,
    drag_quadratic=0.0,
    max_speed=1.5,
    max_accel=2.0,
    max_tilt=math.radians(25.0),
    size=0.05,
    rotor_drag=9.1785e-7,
    rotor_inflow=10.311e-7,
    motor_efficiency=0.5,
)

#: Vehicle presets by name (``agents.vehicle``, ``--vehicle``).
VEHICLES: Registry[QuadrotorParams] = Registry("vehicle")
VEHICLES.register(
    "recon", RECON, summary="2.5 kg reconnaissance quadrotor (M100 class)", source="built-in"
)
VEHICLES.register("cf2x", CF2X, summary="Crazyflie 2.x, 27 g (public figures)", source="built-in")


class VehicleState(NamedTuple):
    """Rigid-body state as the simulator reads it from PyBullet."""

    #: Centre-of-mass position, world ENU [m].
    pos: tuple[float, float, float]
    #: Linear velocity, world frame [m/s].
    vel: tuple[float, float, float]
    #: Body-to-world attitude quaternion ``(x, y, z, w)``.
    quat: tuple[float, float, float, float]
    #: Angular velocity in the WORLD frame [rad/s] (what ``getBaseVelocity`` returns); use
    #: :func:`body_rates` for ``(p, q, r)``.
    omega: tuple[float, float, float]


def quat_to_matrix(quat: Iterable[SupportsFloat]) -> NDArray[np.float64]:
    """Rotation matrix (body to world) of a unit quaternion ``(x, y, z, w)``, shape (3, 3)."""
    x, y, z, w = (float(v) for v in quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def body_frame(
    qx: float, qy: float, qz: float, qw: float, ox: float, oy: float, oz: float
) -> tuple[float, ...]:
    """:func:`quat_to_matrix` as nine floats, row by row, then the body rates
    ``R^T omega`` [rad/s]: the controllers' per-step form (no array, same bits).

    Parameters
    ----------
    qx, qy, qz, qw : float
        Unit quaternion ``(x, y, z, w)``, body to world.
    ox, oy, oz : float
        Angular velocity, world frame [rad/s].

    Returns
    -------
    tuple of 12 float
        ``r00, r01, r02, r10, r11, r12, r20, r21, r22, p, q, r``.
    """
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    r00, r01, r02 = 1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)
    r10, r11, r12 = 2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)
    r20, r21, r22 = 2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)
    return (
        r00, r01, r02, r10, r11, r12, r20, r21, r22,
        r00 * ox + r10 * oy + r20 * oz,
        r01 * ox + r11 * oy + r21 * oz,
        r02 * ox + r12 * oy + r22 * oz,
    )  # fmt: skip


def quat_to_euler(quat: Iterable[SupportsFloat]) -> tuple[float, float, float]:
    """ZYX Euler angles ``(roll, pitch, yaw)`` [rad] of a quaternion ``(x, y, z, w)``."""
    x, y, z, w = (float(v) for v in quat)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def euler_to_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Quaternion ``(x, y, z, w)`` of ZYX Euler angles [rad]."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def body_rates(state: VehicleState) -> tuple[float, float, float]:
    """Body rates ``(p, q, r)`` [rad/s]: the world angular velocity rotated into the body."""
    r = quat_to_matrix(state.quat)
    p, q, rr = r.T @ np.asarray(state.omega, dtype=float)
    return float(p), float(q), float(rr)


def state_to_vector(state: VehicleState) -> NDArray[np.float64]:
    """12-state vector (see the module docstring) of a :class:`VehicleState`, shape (12,)."""
    roll, pitch, yaw = quat_to_euler(state.quat)
    return np.array([*state.pos, *state.vel, roll, pitch, yaw, *body_rates(state)], dtype=float)


def hover_state(pos: ArrayLike = (0.0, 0.0, 0.0), yaw: float = 0.0) -> NDArray[np.float64]:
    """12-state hover equilibrium at ``pos`` [m] with heading ``yaw`` [rad], shape (12,)."""
    x = np.zeros(12)
    x[0:3] = np.asarray(pos, dtype=float)
    x[8] = yaw
    return x


def hover_input(params: QuadrotorParams) -> NDArray[np.float64]:
    """Hover rotor speeds [rad/s], shape (4,)."""
    return np.full(4, params.hover_rotor_speed)


def drag_force(params: QuadrotorParams, v_rel: ArrayLike) -> NDArray[np.float64]:
    """Body (frame) drag [N], shape (3,), for air-relative velocity ``v_rel`` [m/s], shape (3,).

    Isotropic, so it is the same in any frame; the rotors' drag is :func:`rotor_wrench`.
    """
    v = np.asarray(v_rel, dtype=float)
    return -(params.drag_linear + params.drag_quadratic * np.linalg.norm(v)) * v


#: Hub positions ``r_i / a`` in the body frame (``a = arm / sqrt(2)``), shape (4, 3).
_HUBS = np.array([(x, y, 0.0) for x, y in ROTOR_XY])


def rotor_wrench(
    params: QuadrotorParams, w: ArrayLike, v_body: ArrayLike, omega_body: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Net force and torque of the four rotors about the centre of mass, body frame.

    Thrust ``k_f w^2``, yaw drag torque ``s_i k_m w^2``, rotor drag ``-k_d w v_i`` in the
    rotor plane and thrust loss ``-k_z w v_i,z`` with axial inflow, at each hub (see the
    module docstring). This is the per-rotor reference; the simulator evaluates the same
    sums in closed form (``uavsim.sim.vehicle``).

    Parameters
    ----------
    params : QuadrotorParams
        Vehicle parameters.
    w : array_like, shape (4,)
        Rotor speeds [rad/s] (non-negative).
    v_body : array_like, shape (3,)
        Air-relative velocity of the centre of mass, body frame [m/s].
    omega_body : array_like, shape (3,)
        Body rates ``(p, q, r)`` [rad/s].

    Returns
    -------
    force : numpy.ndarray, shape (3,)
        [N], body frame.
    torque : numpy.ndarray, shape (3,)
        [N m], body frame.
    """
    w = np.asarray(w, dtype=float)
    hubs = _HUBS * (params.arm / math.sqrt(2.0))
    v_hub = np.asarray(v_body, dtype=float) + np.cross(np.asarray(omega_body, float), hubs)
    f = np.empty((4, 3))
    f[:, 0] = -params.rotor_drag * w * v_hub[:, 0]
    f[:, 1] = -params.rotor_drag * w * v_hub[:, 1]
    f[:, 2] = params.kf * w * w - params.rotor_inflow * w * v_hub[:, 2]
    torque = np.cross(hubs, f).sum(axis=0)
    torque[2] += params.km * float(np.dot(ROTOR_SPIN, w * w))
    return f.sum(axis=0), torque


def euler_to_matrix(roll: float, pitch: float, yaw: float) -> NDArray[np.float64]:
    """Rotation matrix (body to world) ``Rz(yaw) Ry(pitch) Rx(roll)``, shape (3, 3)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def quadrotor_dynamics(
    x: ArrayLike,
    u: ArrayLike,
    params: QuadrotorParams,
    wind: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Nonlinear rigid-body dynamics of the quadrotor, ``xdot = f(x, u)``.

    Parameters
    ----------
    x : array_like, shape (12,)
        State ``[pos (m), vel (m/s, world), roll/pitch/yaw (rad), p/q/r (rad/s, body)]``.
    u : array_like, shape (4,)
        Rotor speeds [rad/s], non-negative (rotors do not reverse).
    params : QuadrotorParams
        Vehicle parameters (rotor aerodynamics included when its coefficients are > 0).
    wind : array_like, shape (3,), optional
        Wind velocity, world frame [m/s]; every drag acts on the air-relative velocity.

    Returns
    -------
    numpy.ndarray, shape (12,)
        Time derivative of ``x`` (units of ``x`` per second). The rigid-body gyroscopic
        term ``omega x J omega`` is included; the rotors' own angular momentum is not.
    """
    x = np.asarray(x, dtype=float)
    vel = x[3:6]
    roll, pitch, yaw = x[6:9]
    om = x[9:12]
    rot = euler_to_matrix(roll, pitch, yaw)
    v_rel = vel if wind is None else vel - np.asarray(wind, dtype=float)
    force_b, torque_b = rotor_wrench(params, u, rot.T @ v_rel, om)
    acc = (rot @ force_b + drag_force(params, v_rel)) / params.mass
    acc[2] -= GRAVITY
    p, q, r = om
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    euler_dot = np.array(
        [
            p + (sr * q + cr * r) * sp / cp,
            cr * q - sr * r,
            (sr * q + cr * r) / cp,
        ]
    )
    inertia = params.inertia
    om_dot = (torque_b - np.cross(om, inertia * om)) / inertia
    return np.concatenate([vel, acc, euler_dot, om_dot])


#: The historical short name of :func:`quadrotor_dynamics`.
f = quadrotor_dynamics


def lagged_dynamics(
    x: ArrayLike,
    w_cmd: ArrayLike,
    params: QuadrotorParams,
    wind: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Dynamics with the first-order motor lag, 16 states: what the simulator integrates.

    Parameters
    ----------
    x : array_like, shape (16,)
        The 12 states of :func:`quadrotor_dynamics`, then the four rotor speeds [rad/s].
    w_cmd : array_like, shape (4,)
        Commanded rotor speeds [rad/s]; ``w_dot = (w_cmd - w) / motor_tau``.
    params : QuadrotorParams
        Vehicle parameters.
    wind : array_like, shape (3,), optional
        Wind velocity, world frame [m/s].

    Returns
    -------
    numpy.ndarray, shape (16,)
        Time derivative of ``x``.
    """
    x = np.asarray(x, dtype=float)
    w = x[12:16]
    w_dot = (np.asarray(w_cmd, dtype=float) - w) / params.motor_tau
    return np.concatenate([quadrotor_dynamics(x[:12], w, params, wind), w_dot])


def lag_coefficients(dt: float, tau: float) -> tuple[float, float, float, float]:
    """Exact first-order-lag coefficients over one step of ``dt`` [s], time constant ``tau``.

    Over a step with a constant command ``c`` the rotor speed is
    ``w(t) = c + (w0 - c) e^(-t / tau)``, so with ``d = w0 - c`` and ``h = dt / tau``:

    * end of the step: ``w(dt) = c + d alpha``, ``alpha = e^-h``;
    * step means of the powers of ``w``, from ``mean(e^(-k t / tau)) = beta_k``,
      ``beta_k = (1 - e^(-k h)) / (k h)``:
      ``mean(w) = c + d beta_1``, ``mean(w^2) = c^2 + 2 c d beta_1 + d^2 beta_2``,
      ``mean(w^3) = c^3 + 3 c^2 d beta_1 + 3 c d^2 beta_2 + d^3 beta_3``.

    Returns
    -------
    tuple of 4 floats
        ``(alpha, beta_1, beta_2, beta_3)`` [-].
    """
    if not (dt > 0.0 and tau > 0.0):
        raise ValueError("dt and tau must be > 0")
    h = dt / tau
    return (
        math.exp(-h),
        -math.expm1(-h) / h,
        -math.expm1(-2.0 * h) / (2.0 * h),
        -math.expm1(-3.0 * h) / (3.0 * h),
    )


def motor_lag_step(
    w0: ArrayLike, w_cmd: ArrayLike, dt: float, tau: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """One exact step of the motor lag (see :func:`lag_coefficients`).

    Parameters
    ----------
    w0 : array_like, shape (k,)
        Rotor speeds at the start of the step [rad/s].
    w_cmd : array_like, shape (k,)
        Commands held over the step [rad/s].
    dt, tau : float
        Step and motor time constant [s].

    Returns
    -------
    w_end, mean_w, mean_w2, mean_w3 : numpy.ndarray, shape (k,)
        Speed at the end of the step [rad/s] and the step means of ``w``, ``w^2``,
        ``w^3`` [rad/s, (rad/s)^2, (rad/s)^3].
    """
    alpha, b1, b2, b3 = lag_coefficients(dt, tau)
    c = np.asarray(w_cmd, dtype=float)
    d = np.asarray(w0, dtype=float) - c
    return (
        c + d * alpha,
        c + d * b1,
        c * c + 2.0 * c * d * b1 + d * d * b2,
        c**3 + 3.0 * c * c * d * b1 + 3.0 * c * d * d * b2 + d**3 * b3,
    )


def rotor_power(params: QuadrotorParams, w: ArrayLike) -> float:
    """Electrical power of the four rotors [W]: ``sum_i k_m w_i^3 / motor_efficiency``.

    ``k_m w^2`` is the rotor's aerodynamic torque and ``w`` its speed (shaft power); the
    motor's own losses are ``motor_efficiency``. The power to accelerate the rotors'
    inertia is not modelled (their inertia is not a parameter).

    Parameters
    ----------
    params : QuadrotorParams
        Vehicle parameters.
    w : array_like, shape (4,)
        Rotor speeds [rad/s].
    """
    w = np.asarray(w, dtype=float)
    return float(params.km * np.sum(w**3) / params.motor_efficiency)


def linearize_hover(
    params: QuadrotorParams, yaw: float = 0.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Analytic linearisation of :func:`quadrotor_dynamics` about hover, ``xdot ~ A dx + B du``.

    Parameters
    ----------
    params : QuadrotorParams
        Vehicle parameters.
    yaw : float
        Hover heading [rad] (position does not enter the linear model).

    Returns
    -------
    A : numpy.ndarray, shape (12, 12)
        State matrix [1/s and m/s^2 per rad ...; units of xdot over units of x].
    B : numpy.ndarray, shape (12, 4)
        Input matrix: derivative of ``xdot`` with respect to rotor speeds [per rad/s].

    Notes
    -----
    At hover the thrust equals the weight, so tilting by ``(dphi, dtheta)`` accelerates
    the vehicle by ``g (cos(psi) dtheta + sin(psi) dphi, sin(psi) dtheta - cos(psi) dphi)``;
    the quadratic drag has zero slope at zero speed, leaving ``-drag_linear / m`` plus the
    rotor drag ``-4 k_d w_h / m`` horizontally and ``-4 k_z w_h / m`` vertically (the
    rotor drag matrix ``diag(k_d, k_d, k_z)`` is unchanged by a rotation about z); the
    rates are damped by :attr:`QuadrotorParams.hover_rate_damping`; the Euler-rate map is
    the identity and ``omega x J omega`` vanishes to first order. The aerodynamic forces
    are proportional to airspeed, zero at hover, so ``B`` is the thrust and torque
    Jacobian alone.
    """
    g = GRAVITY
    cy, sy = math.cos(yaw), math.sin(yaw)
    A = np.zeros((12, 12))
    A[0:3, 3:6] = np.eye(3)
    c_xy, c_z = params.hover_linear_drag
    A[3:6, 3:6] = -np.diag([c_xy, c_xy, c_z]) / params.mass
    A[3, 6], A[3, 7] = g * sy, g * cy
    A[4, 6], A[4, 7] = -g * cy, g * sy
    A[6:9, 9:12] = np.eye(3)
    A[9:12, 9:12] = -np.diag(np.asarray(params.hover_rate_damping) / params.inertia)
    # d(M w^2)/dw = M * 2 w_hover (all rotors at the same hover speed).
    jac = hover_wrench_jacobian(params)
    B = np.zeros((12, 4))
    B[5, :] = jac[0] / params.mass
    B[9:12, :] = jac[1:4] / params.inertia[:, None]
    return A, B


def hover_wrench_jacobian(params: QuadrotorParams) -> NDArray[np.float64]:
    """Jacobian of ``[T, tau_x, tau_y, tau_z]`` with respect to rotor speeds at hover.

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        ``2 w_hover M`` [N / (rad/s), N m / (rad/s)].
    """
    return 2.0 * params.hover_rotor_speed * params.mixer
