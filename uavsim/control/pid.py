"""Cascaded PID position controller, structured like PX4's multicopter stack.

position P -> velocity PID (anti-windup) -> thrust vector with tilt limit -> reduced
attitude P (tilt first, then yaw) -> body-rate PID -> mixer.

* Position P gives a velocity command (plus the setpoint's velocity feedforward); its
  horizontal norm is limited to ``max_speed`` and its vertical part to ``max_climb``.
* Velocity PID gives an acceleration command (plus acceleration feedforward and a drag
  feedforward on the measured ground velocity: the frame's quadratic drag and the
  rotors' linear drag at hover speed, :attr:`QuadrotorParams.hover_linear_drag`). The D
  term acts on the measured velocity (no derivative kick on setpoint changes).
  Anti-windup: the integrator is frozen on an axis while the thrust vector is saturated
  (tilt or thrust limit) and clamped to ``vel_i_max``.
* Thrust vector ``f = a_cmd + g e_z``: its horizontal part is limited so that the tilt
  stays below ``max_tilt``. The collective thrust keeps the vertical component exact,
  ``T = m f_z / cos(tilt)``, so altitude holds while the vehicle tilts.
* Attitude: the error between the current and desired body z axes, expressed in the body
  frame (``e_z x R^T z_des``, the reduced attitude of PX4), gives roll/pitch rate
  commands; the yaw error gives a yaw-rate command.
* Body-rate PID on angular acceleration, times the inertia, plus the gyroscopic term
  ``omega x J omega``, gives the torques; the inverse mixer
  (:func:`uavsim.control.mixer.mix`) gives the rotor speeds.

Everything is plain-float Python (no numpy), the readable statement of the controller.
A :class:`~uavsim.sim.fleet.PyBulletFleet` flies its compiled copy
(:mod:`uavsim.sim._fleet_kernels`, one call per physics step for the whole fleet), which
takes the constants and integrators from :meth:`PIDController.compiled_form` and is tested
bit for bit against :meth:`PIDController.update` (``tests/test_fleet_kernels.py``): a change here
is a change there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

from uavsim.control.base import CompiledForm, Setpoint
from uavsim.control.mixer import drag_per_mass, mix, rigid_body_constants
from uavsim.models.quadrotor import GRAVITY, QuadrotorParams, VehicleState, body_frame

__all__ = ["DEFAULT_PID_GAINS", "PIDController", "PIDGains", "mix"]

sqrt = math.sqrt
atan2 = math.atan2
_PI = math.pi
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class PIDGains:
    """Gains of the cascade (accelerations are per unit mass/inertia: vehicle-agnostic).

    Attributes
    ----------
    pos_p_xy, pos_p_z : float
        Position P gains [1/s].
    vel_p_xy, vel_p_z : float
        Velocity P gains [1/s].
    vel_i_xy, vel_i_z : float
        Velocity I gains [1/s^2].
    vel_d_xy, vel_d_z : float
        Velocity D gains [-] (on measured velocity).
    """

    pos_p_xy: float = 1.2
    pos_p_z: float = 1.5
    vel_p_xy: float = 4.0
    vel_p_z: float = 4.0
    vel_i_xy: float = 0.9
    vel_i_z: float = 2.0
    vel_d_xy: float = 0.0
    vel_d_z: float = 0.0
    #: Integrator clamp [m/s^2].
    vel_i_max: float = 3.0
    #: Tilt P gain [1/s].
    att_p: float = 10.0
    #: Yaw P gain [1/s].
    yaw_p: float = 2.5
    #: Roll/pitch rate P gain [1/s].
    rate_p: float = 28.0
    #: Roll/pitch rate I gain [1/s^2].
    rate_i: float = 4.0
    #: Roll/pitch rate D gain [-].
    rate_d: float = 0.0
    #: Rate integrator clamp [rad/s^2].
    rate_i_max: float = 3.0
    #: Yaw-rate P gain [1/s].
    yaw_rate_p: float = 8.0
    #: Roll/pitch rate command limit [rad/s].
    max_rate: float = 4.0
    #: Yaw-rate command limit [rad/s].
    max_yaw_rate: float = 1.5
    #: Vertical speed limit [m/s].
    max_climb: float = 3.0


#: Default gains by vehicle preset name. The recon gains are a rounded, more
#: conservative version of ``uavsim tune --optimize`` (which pushed the rate gain to ~46,
#: too close to the 40 ms motor lag for comfort: 28 keeps ~40 deg phase margin).
DEFAULT_PID_GAINS: dict[str, PIDGains] = {
    "recon": PIDGains(),
    "cf2x": PIDGains(
        pos_p_xy=1.5, vel_p_xy=3.0, att_p=10.0, rate_p=30.0, yaw_rate_p=10.0, max_climb=1.0
    ),
}


class PIDController:
    """Cascaded PID controller for one vehicle (see the module docstring).

    Parameters
    ----------
    params : QuadrotorParams
        Vehicle parameters (mass, inertia, mixer, limits).
    gains : PIDGains, optional
        Gains; default ``DEFAULT_PID_GAINS[params.name]`` or ``PIDGains()``.
    max_speed : float, optional
        Horizontal speed limit [m/s]; default ``params.max_speed``.
    max_tilt : float, optional
        Tilt limit [rad]; default ``params.max_tilt``.
    """

    def __init__(
        self,
        params: QuadrotorParams,
        gains: PIDGains | None = None,
        max_speed: float | None = None,
        max_tilt: float | None = None,
    ) -> None:
        self.params = params
        self.gains = gains or DEFAULT_PID_GAINS.get(params.name, PIDGains())
        self.max_speed = params.max_speed if max_speed is None else float(max_speed)
        self.max_tilt = params.max_tilt if max_tilt is None else float(max_tilt)
        p, g = params, self.gains
        # Everything update() needs, as one tuple of floats (one unpack per call).
        self._c = (
            *rigid_body_constants(p),
            math.tan(self.max_tilt),
            *drag_per_mass(p),
            p.max_thrust / p.mass,
            self.max_speed,
        )
        self._use_d = bool(g.vel_d_xy or g.vel_d_z or g.rate_d)
        self._g = (
            g.pos_p_xy,
            g.pos_p_z,
            g.vel_p_xy,
            g.vel_p_z,
            g.vel_i_xy,
            g.vel_i_z,
            g.vel_d_xy,
            g.vel_d_z,
            g.vel_i_max,
            g.att_p,
            g.yaw_p,
            g.rate_p,
            g.rate_i,
            g.rate_d,
            g.rate_i_max,
            g.yaw_rate_p,
            g.max_rate,
            g.max_yaw_rate,
            g.max_climb,
        )
        self.reset()

    def reset(self) -> None:
        """Zero the integrators and forget the previous measurement."""
        self._iv = [0.0, 0.0, 0.0]
        self._ir = [0.0, 0.0]
        self._last: tuple[float, ...] | None = None

    def compiled_form(self) -> CompiledForm | None:
        """Constants (``_c``, ``_g``, the derivative switch) and state (velocity and rate
        integrators, the last measurement and whether there is one) for the compiled step
        loop; ``None`` for a subclass that changes :meth:`update`."""
        if type(self).update is not PIDController.update:
            return None
        last = self._last
        return CompiledForm(
            "pid",
            (*self._c, *self._g, 1.0 if self._use_d else 0.0),
            (*self._iv, *self._ir, *(last or (0.0,) * 5), 0.0 if last is None else 1.0),
        )

    def load_compiled_state(self, state: Sequence[float]) -> None:
        """Take back the state of :meth:`compiled_form` after the compiled loop flew."""
        self._iv[:] = state[0:3]
        self._ir[:] = state[3:5]
        if state[10]:
            self._last = tuple(state[5:10])

    def update(self, state: VehicleState, setpoint: Setpoint, dt: float) -> list[float]:
        """Rotor-speed commands [rad/s] for one control period ``dt`` [s].

        ``state`` may be any 4-sequence in :class:`VehicleState` field order and
        ``setpoint`` a :class:`Setpoint` or a position ``(x, y, z)``.
        """
        m, ixx, iyy, izz, i4kf, i4kfa, i4km, w2max, tan_tilt, c1xy, c1z, c2m, amax, vmax = self._c
        (
            kp_xy,
            kp_z,
            kv_xy,
            kv_z,
            ki_xy,
            ki_z,
            kd_xy,
            kd_z,
            imax,
            katt,
            kyaw,
            krate,
            kirate,
            kdrate,
            rimax,
            kyrate,
            mr,
            myr,
            vzmax,
        ) = self._g
        if type(setpoint) is not Setpoint:
            # a position (x, y, z), the docstring's other form (the annotation is the base
            # class's); the unpacking below checks its length
            setpoint = Setpoint(cast("tuple[float, float, float]", tuple(setpoint)))
        (px, py, pz), (vx, vy, vz), (qx, qy, qz, qw), (ox, oy, oz) = state
        (rx, ry, rz), (fvx, fvy, fvz), (fax, fay, faz), yaw_sp = setpoint

        # Rotation matrix body->world from the quaternion; body rates = R^T omega_world.
        r00, r01, _, r10, r11, _, r20, r21, r22, wp, wq, wr = body_frame(
            qx, qy, qz, qw, ox, oy, oz
        )

        # Position P -> velocity command, with speed limits.
        cvx = fvx + kp_xy * (rx - px)
        cvy = fvy + kp_xy * (ry - py)
        cvz = fvz + kp_z * (rz - pz)
        h2 = cvx * cvx + cvy * cvy
        if h2 > vmax * vmax:
            k = vmax / sqrt(h2)
            cvx *= k
            cvy *= k
        cvz = vzmax if cvz > vzmax else (-vzmax if cvz < -vzmax else cvz)

        # Velocity PID -> acceleration command (D on measurement, drag feedforward).
        evx, evy, evz = cvx - vx, cvy - vy, cvz - vz
        iv = self._iv
        quad = c2m * sqrt(vx * vx + vy * vy + vz * vz)
        fx = fax + kv_xy * evx + iv[0] + (c1xy + quad) * vx
        fy = fay + kv_xy * evy + iv[1] + (c1xy + quad) * vy
        fz = faz + kv_z * evz + iv[2] + (c1z + quad) * vz + GRAVITY
        dp = dq = 0.0
        if self._use_d:
            # D on measurement needs the previous sample (skipped when all D gains are 0).
            last = self._last
            self._last = (vx, vy, vz, wp, wq)
            if last is not None:
                inv_dt = 1.0 / dt
                fx -= kd_xy * (vx - last[0]) * inv_dt
                fy -= kd_xy * (vy - last[1]) * inv_dt
                fz -= kd_z * (vz - last[2]) * inv_dt
                dp = (wp - last[3]) * inv_dt
                dq = (wq - last[4]) * inv_dt

        # Thrust vector limits: vertical in (0.1 g, a_max], horizontal within the tilt.
        sat_z = False
        if fz < 0.1 * GRAVITY:
            fz, sat_z = 0.1 * GRAVITY, True
        elif fz > amax:
            fz, sat_z = amax, True
        h2 = fx * fx + fy * fy
        hmax = fz * tan_tilt
        sat_xy = h2 > hmax * hmax
        if sat_xy:
            k = hmax / sqrt(h2)
            fx *= k
            fy *= k
        else:
            # Anti-windup: conditional integration (frozen while saturated) + clamping.
            i0 = iv[0] + ki_xy * evx * dt
            i1 = iv[1] + ki_xy * evy * dt
            iv[0] = imax if i0 > imax else (-imax if i0 < -imax else i0)
            iv[1] = imax if i1 > imax else (-imax if i1 < -imax else i1)
        if not sat_z:
            i2 = iv[2] + ki_z * evz * dt
            iv[2] = imax if i2 > imax else (-imax if i2 < -imax else i2)

        # Collective thrust keeps the vertical acceleration exact while tilted.
        thrust = m * fz / (r22 if r22 > 0.5 else 0.5)

        # Reduced attitude: desired z axis in the body frame -> roll/pitch rate commands.
        fn = katt / sqrt(fx * fx + fy * fy + fz * fz)
        cq = (r00 * fx + r10 * fy + r20 * fz) * fn
        cp = -(r01 * fx + r11 * fy + r21 * fz) * fn
        cp = mr if cp > mr else (-mr if cp < -mr else cp)
        cq = mr if cq > mr else (-mr if cq < -mr else cq)
        eyaw = yaw_sp - atan2(r10, r00)
        if eyaw > _PI or eyaw < -_PI:
            eyaw = (eyaw + _PI) % _TWO_PI - _PI
        cr = kyaw * eyaw
        cr = myr if cr > myr else (-myr if cr < -myr else cr)

        # Body-rate PID -> angular acceleration -> torque (+ gyroscopic term).
        ir = self._ir
        ep, eq = cp - wp, cq - wq
        i0 = ir[0] + kirate * ep * dt
        i1 = ir[1] + kirate * eq * dt
        i0 = rimax if i0 > rimax else (-rimax if i0 < -rimax else i0)
        i1 = rimax if i1 > rimax else (-rimax if i1 < -rimax else i1)
        ir[0], ir[1] = i0, i1
        tx = ixx * (krate * ep + i0 - kdrate * dp) + (izz - iyy) * wq * wr
        ty = iyy * (krate * eq + i1 - kdrate * dq) + (ixx - izz) * wp * wr
        tz = izz * kyrate * (cr - wr)

        return mix(thrust, tx, ty, tz, i4kf, i4kfa, i4km, w2max)
