"""LQR tracking controller on the 12-state hover linearisation (``control.lqr``).

Design: the linear model ``(A, B)`` of :func:`uavsim.models.quadrotor.linearize_hover` has rotor
speeds as inputs; the inputs are changed to the body wrench ``[T, tau_x, tau_y, tau_z]``
through the hover mixer Jacobian (``B_w = B J^-1``), so that ``R`` weights thrust and
torques in physical units. With ``integral=True`` the position-error integrals are
appended (15 states). ``K = control.lqr(A, B_w, Q, R)`` with diagonal ``Q`` and ``R``.

About hover at zero yaw the model splits into four independent blocks (x-pitch, y-roll,
z-thrust, yaw), so with diagonal weights ``K`` has that block pattern exactly; the
controller checks it at construction and uses only the non-zero gains, in plain floats.
A :class:`~uavsim.sim.fleet.PyBulletFleet` flies the compiled copy of :meth:`LQRController.update`
(:mod:`uavsim.sim._fleet_kernels`, which takes the constants and the integrator from
:meth:`LQRController.compiled_form`), tested bit for bit against it: a change here is a
change there.

Tracking: the reference state is the setpoint position and velocity, with roll/pitch
references from the setpoint's acceleration feedforward (plus drag) through the exact
thrust-vector geometry, and the hover wrench plus that feedforward as the reference
input: ``u = u_ref - K (x - x_ref)``. The reference is saturated (position error to
``max_pos_error``, velocity error to ``max_vel_error``, attitude reference to the tilt
limit) so that the linear model stays valid; the thrust is divided by
``cos(roll) cos(pitch)`` so altitude holds while tilted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import control
import numpy as np
from numpy.typing import NDArray

from uavsim.control.base import CompiledForm, Setpoint
from uavsim.control.mixer import drag_per_mass, mix, rigid_body_constants
from uavsim.errors import ConfigError
from uavsim.models.quadrotor import (
    GRAVITY,
    QuadrotorParams,
    VehicleState,
    body_frame,
    hover_wrench_jacobian,
    linearize_hover,
)

sqrt, atan2, asin, cos, sin = math.sqrt, math.atan2, math.asin, math.cos, math.sin
_PI = math.pi
_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi


@dataclass(frozen=True)
class LQRWeights:
    """Diagonal LQR weights (Bryson-style: ``1 / acceptable deviation^2``).

    Attributes
    ----------
    pos_xy, pos_z : float
        Position error weights [1/m^2].
    vel_xy, vel_z : float
        Velocity error weights [1/(m/s)^2].
    int_xy, int_z : float
        Position-error integral weights [1/(m s)^2] (used with integral action).
    """

    pos_xy: float = 1.0
    pos_z: float = 4.0
    vel_xy: float = 8.0
    vel_z: float = 1.0
    #: Roll/pitch weight [1/rad^2].
    att: float = 1.0
    #: Yaw weight [1/rad^2].
    yaw: float = 1.0
    #: Roll/pitch rate weight [1/(rad/s)^2].
    rate: float = 0.25
    #: Yaw-rate weight [1/(rad/s)^2].
    yaw_rate: float = 0.1
    int_xy: float = 0.2
    int_z: float = 1.0
    #: Thrust deviation weight, per unit weight^2 [1/(N/W)^2] (scaled by ``1/(m g)^2``).
    thrust: float = 20.0
    #: Roll/pitch torque weight, per unit of ``J`` [1/(rad/s^2)^2] (scaled by ``1/I^2``).
    torque: float = 0.002
    #: Yaw torque weight, per unit of ``Izz`` [1/(rad/s^2)^2].
    yaw_torque: float = 0.02


#: Default weights by vehicle preset name (``uavsim tune --optimize`` on recon, rounded,
#: with the rate weight doubled to keep the tilt within 31 deg; they also suit cf2x:
#: 1 m step overshoot 6 cm, settled to 0.1 m in 1.1 s).
DEFAULT_LQR_WEIGHTS: dict[str, LQRWeights] = {
    "recon": LQRWeights(),
    "cf2x": LQRWeights(),
}

# (input row, state column) of every gain allowed by the block structure, by name.
_BLOCKS = {
    0: ("z", "vz", "iz"),
    1: ("y", "vy", "roll", "p", "iy"),
    2: ("x", "vx", "pitch", "q", "ix"),
    3: ("yaw", "r"),
}
_COLUMN = {
    "x": 0,
    "y": 1,
    "z": 2,
    "vx": 3,
    "vy": 4,
    "vz": 5,
    "roll": 6,
    "pitch": 7,
    "yaw": 8,
    "p": 9,
    "q": 10,
    "r": 11,
    "ix": 12,
    "iy": 13,
    "iz": 14,
}


def lqr_gain(
    params: QuadrotorParams, weights: LQRWeights, integral: bool = True
) -> NDArray[np.float64]:
    """LQR gain on wrench inputs.

    Returns
    -------
    numpy.ndarray, shape (4, 15) or (4, 12)
        ``K`` with ``[dT, tau_x, tau_y, tau_z] = -K dx``, ``dx`` the 12-state deviation
        (then the 3 position-error integrals when ``integral``).
    """
    A, B = linearize_hover(params)
    Bw = B @ np.linalg.inv(hover_wrench_jacobian(params))
    w = weights
    q = [w.pos_xy, w.pos_xy, w.pos_z, w.vel_xy, w.vel_xy, w.vel_z]
    q += [w.att, w.att, w.yaw, w.rate, w.rate, w.yaw_rate]
    if integral:
        A = np.block([[A, np.zeros((12, 3))], [np.eye(3), np.zeros((3, 12))]])
        Bw = np.vstack([Bw, np.zeros((3, 4))])
        q += [w.int_xy, w.int_xy, w.int_z]
    r = [
        w.thrust / params.weight**2,
        w.torque / params.ixx**2,
        w.torque / params.iyy**2,
        w.yaw_torque / params.izz**2,
    ]
    if min(q) < 0 or min(r) <= 0:
        raise ConfigError("LQR weights must be >= 0 (state) and > 0 (input)")
    K, _, _ = control.lqr(A, Bw, np.diag(q), np.diag(r))
    return np.asarray(K, dtype=float)


class LQRController:
    """LQR position controller for one vehicle (see the module docstring).

    Parameters
    ----------
    params : QuadrotorParams
        Vehicle parameters.
    weights : LQRWeights, optional
        Weights; default ``DEFAULT_LQR_WEIGHTS[params.name]`` or ``LQRWeights()``.
    integral : bool
        Add position-error integral states (rejects steady wind).
    max_pos_error : float, optional
        Saturation of each position-error component [m]; default
        ``max_speed * k_v / k_p`` from the gains (see the code comment).
    max_vel_error : float, optional
        Saturation of each velocity-error component [m/s]; default ``params.max_speed``.
    max_integral : float
        Clamp of each position-error integral [m s].
    max_climb : float
        Vertical speed asked for by a saturated altitude error [m/s].
    integral_zone : float
        An axis integrates its position error only while that error is below this [m]
        (anti-windup).
    max_tilt : float, optional
        Tilt limit of the attitude reference [rad]; default ``params.max_tilt``.

    Attributes
    ----------
    K : numpy.ndarray, shape (4, 15) or (4, 12)
        The LQR gain (wrench inputs).
    """

    def __init__(
        self,
        params: QuadrotorParams,
        weights: LQRWeights | None = None,
        integral: bool = True,
        max_pos_error: float | None = None,
        max_vel_error: float | None = None,
        max_integral: float = 5.0,
        max_tilt: float | None = None,
        integral_zone: float = 1.0,
        max_climb: float = 3.0,
    ) -> None:
        self.params = params
        self.weights = weights or DEFAULT_LQR_WEIGHTS.get(params.name, LQRWeights())
        self.integral = integral
        self.K = lqr_gain(params, self.weights, integral)
        self._check_structure()
        K = self.K

        def gains(row: int) -> tuple[float, ...]:
            return tuple(
                float(K[row, _COLUMN[n]]) if _COLUMN[n] < K.shape[1] else 0.0 for n in _BLOCKS[row]
            )

        self._gz, self._groll, self._gpitch, self._gyaw = (gains(i) for i in range(4))
        # Default saturations: a saturated position error alone asks for at most the
        # vehicle's speed limit (u = 0 when kx e_max = kv v_max), so an unshaped jump
        # flies at cruise speed instead of demanding an attitude the model cannot hold.
        kx, kvx = self._gpitch[0], self._gpitch[1]
        v_max = params.max_speed
        self.max_pos_error = v_max * kvx / kx if max_pos_error is None else float(max_pos_error)
        self.max_vel_error = v_max if max_vel_error is None else float(max_vel_error)
        # Same rule vertically, with the climb-rate limit.
        self.max_alt_error = max_climb * self._gz[1] / self._gz[0]
        self.max_integral = float(max_integral)
        self.integral_zone = float(integral_zone)
        self.max_tilt = params.max_tilt if max_tilt is None else float(max_tilt)
        self._g = (
            *self._gz,
            *self._groll,
            *self._gpitch,
            *self._gyaw,
            self.max_pos_error,
            self.max_vel_error,
            self.max_integral,
            self.max_tilt,
            self.integral,
            self.integral_zone,
            self.max_alt_error,
        )
        self._c = (*rigid_body_constants(params), *drag_per_mass(params))
        self.reset()

    def _check_structure(self) -> None:
        allowed = np.zeros_like(self.K, dtype=bool)
        for row, names in _BLOCKS.items():
            for n in names:
                if _COLUMN[n] < self.K.shape[1]:
                    allowed[row, _COLUMN[n]] = True
        scale = np.abs(self.K).max()
        if np.abs(self.K[~allowed]).max(initial=0.0) > 1e-6 * scale:
            raise ConfigError("LQR gain is not block-decoupled; use diagonal weights")

    def reset(self) -> None:
        """Zero the position-error integrals."""
        self._xi = [0.0, 0.0, 0.0]

    def compiled_form(self) -> CompiledForm | None:
        """Constants (``_c``, ``_g``) and state (the position integrator) for the compiled
        step loop; ``None`` for a subclass that changes :meth:`update`."""
        if type(self).update is not LQRController.update:
            return None
        return CompiledForm("lqr", (*self._c, *self._g), tuple(self._xi))

    def load_compiled_state(self, state: Sequence[float]) -> None:
        """Take back the state of :meth:`compiled_form` after the compiled loop flew."""
        self._xi[:] = state[0:3]

    def update(self, state: VehicleState, setpoint: Setpoint, dt: float) -> list[float]:
        """Rotor-speed commands [rad/s] for one control period ``dt`` [s].

        ``state`` may be any 4-sequence in :class:`VehicleState` field order and
        ``setpoint`` a :class:`Setpoint` or a position ``(x, y, z)``.
        """
        m, ixx, iyy, izz, i4kf, i4kfa, i4km, w2max, c1xy, c1z, c2m = self._c
        (
            kz,
            kvz,
            kiz,
            ky,
            kvy,
            kroll,
            kp,
            kiy,
            kx,
            kvx,
            kpitch,
            kq,
            kix,
            kyaw,
            kr,
            ep_max,
            ev_max,
            imax,
            tilt_max,
            integral,
            zone,
            ez_max,
        ) = self._g
        if type(setpoint) is not Setpoint:
            # a position (x, y, z), the docstring's other form (the annotation is the base
            # class's); the unpacking below checks its length
            setpoint = Setpoint(cast("tuple[float, float, float]", tuple(setpoint)))
        (px, py, pz), (vx, vy, vz), (qx, qy, qz, qw), (ox, oy, oz) = state
        (rx, ry, rz), (fvx, fvy, fvz), (fax, fay, faz), yaw_sp = setpoint

        r00, _, _, r10, _, _, r20, r21, r22, wp, wq, wr = body_frame(qx, qy, qz, qw, ox, oy, oz)
        roll = atan2(r21, r22)
        pitch = asin(-r20) if -1.0 < r20 < 1.0 else (-_HALF_PI if r20 > 0 else _HALF_PI)

        # Tracking errors. The gains were designed about zero yaw, where the x-pitch and
        # y-roll blocks are decoupled; for another heading, express the horizontal errors
        # and the feedforward in the heading frame (x forward, y left), where the same
        # gains apply.
        ex = px - rx
        ey = py - ry
        ez = pz - rz
        evx = vx - fvx
        evy = vy - fvy
        evz = vz - fvz
        quad = c2m * sqrt(fvx * fvx + fvy * fvy + fvz * fvz)
        fx = fax + (c1xy + quad) * fvx
        fy = fay + (c1xy + quad) * fvy
        fz = faz + (c1z + quad) * fvz + GRAVITY
        if yaw_sp:
            cy, sy = cos(yaw_sp), sin(yaw_sp)
            ex, ey = cy * ex + sy * ey, cy * ey - sy * ex
            evx, evy = cy * evx + sy * evy, cy * evy - sy * evx
            fx, fy = cy * fx + sy * fy, cy * fy - sy * fx
            eyaw = atan2(r10, r00) - yaw_sp
            if eyaw > _PI or eyaw < -_PI:
                eyaw = (eyaw + _PI) % _TWO_PI - _PI
        else:
            eyaw = atan2(r10, r00)
        # Saturated errors keep the linear model valid.
        ex = ep_max if ex > ep_max else (-ep_max if ex < -ep_max else ex)
        ey = ep_max if ey > ep_max else (-ep_max if ey < -ep_max else ey)
        ez = ez_max if ez > ez_max else (-ez_max if ez < -ez_max else ez)
        evx = ev_max if evx > ev_max else (-ev_max if evx < -ev_max else evx)
        evy = ev_max if evy > ev_max else (-ev_max if evy < -ev_max else evy)
        evz = ev_max if evz > ev_max else (-ev_max if evz < -ev_max else evz)
        xi = self._xi
        if integral:
            # Anti-windup: integrate an axis only inside the integration zone (large
            # errors are transients the proportional part handles), then clamp.
            if -zone < ex < zone:
                i0 = xi[0] + ex * dt
                xi[0] = imax if i0 > imax else (-imax if i0 < -imax else i0)
            if -zone < ey < zone:
                i1 = xi[1] + ey * dt
                xi[1] = imax if i1 > imax else (-imax if i1 < -imax else i1)
            if -zone < ez < zone:
                i2 = xi[2] + ez * dt
                xi[2] = imax if i2 > imax else (-imax if i2 < -imax else i2)

        # Reference attitude from the feedforward thrust vector (with drag).
        pitch_ref = atan2(fx, fz)
        roll_ref = atan2(-fy, sqrt(fx * fx + fz * fz))

        # The translational part of u = -K dx, written as an attitude command (exactly
        # equivalent), so that it can be clamped to the tilt limit.
        roll_cmd = roll_ref - (ky * ey + kvy * evy + kiy * xi[1]) / kroll
        pitch_cmd = pitch_ref - (kx * ex + kvx * evx + kix * xi[0]) / kpitch
        roll_cmd = (
            tilt_max if roll_cmd > tilt_max else (-tilt_max if roll_cmd < -tilt_max else roll_cmd)
        )
        pitch_cmd = (
            tilt_max
            if pitch_cmd > tilt_max
            else (-tilt_max if pitch_cmd < -tilt_max else pitch_cmd)
        )
        # Gyroscopic term and tilt compensation: exact where the linear model is not.
        tx = (izz - iyy) * wq * wr - kroll * (roll - roll_cmd) - kp * wp
        ty = (ixx - izz) * wp * wr - kpitch * (pitch - pitch_cmd) - kq * wq
        tz = -(kyaw * eyaw + kr * wr)
        thrust = (m * fz - (kz * ez + kvz * evz + kiz * xi[2])) / (r22 if r22 > 0.5 else 0.5)

        return mix(thrust, tx, ty, tz, i4kf, i4kfa, i4km, w2max)
