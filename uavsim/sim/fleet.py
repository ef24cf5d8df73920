"""The flight stack: vehicles, their controllers and reference shapers, stepped together.

Typical use from a mission loop::

    with World(width=600, height=400) as world:
        fleet = PyBulletFleet(world, [VehicleSpec(RECON, (50, 50, 100), "pid")], control_hz=240)
        for tick in range(n_ticks):
            fleet.set_setpoints(waypoints)          # (n, 3) array, metres, world ENU
            fleet.step(world.physics_hz // 4)       # 0.25 s of physics
            xyz = fleet.positions()                 # (n, 3) array

Each physics step the fleet reads every vehicle's state from PyBullet, runs each
vehicle's controller when its control period has elapsed (controller rates must divide
the physics rate), advances the motors, applies rotor, drag and wind forces, and calls
``stepSimulation`` once.

Two loops, one result. With the built-in controllers (PID, LQR) everything between
reading the states and applying the forces runs as one compiled call per physics step
for the whole fleet (:mod:`uavsim.sim._fleet_kernels`: shaper, controller, mixer, rotor
model and energy, the statements of the Python classes operation for operation), and
Python does only the PyBullet calls: two reads, one force and one torque per vehicle,
one ``stepSimulation``. The vehicles' state then lives in one array between steps, and
the agents' Python objects (:attr:`vehicles`, :attr:`controllers`) are brought up to
date when they are handed out; from then on they hold the state between steps (copied
into the array at each :meth:`step` and back at its end), so changes made through them
(``controller.reset()``) act as before. A fleet with any other controller (a plugin)
flies the plain-Python loop, calling ``Controller.update`` and
:meth:`Vehicle.apply_forces`. Both loops give the same bits
(``tests/test_fleet_kernels.py``).

Setpoints are positions; with ``shaped=True`` (default) each vehicle's reference moves
towards its setpoint with the vehicle's speed/acceleration limits
(:class:`~uavsim.control.shaper.ReferenceShaper`), so large waypoint jumps never flip a
vehicle; with ``shaped=False`` the controller gets the raw position (its own velocity
and tilt limits still apply).

Energy and batteries. Every vehicle integrates its electrical energy exactly over each
physics step (:attr:`Vehicle.energy_j`; :meth:`PyBulletFleet.energies_j`,
:meth:`PyBulletFleet.powers_w`). With ``batteries=``, an agent whose usable energy
(:class:`uavsim.models.battery.BatteryParams`) is spent ends its flight, checked at every
control update:

* ``on_depleted="land"``: the reference is slowed to ``landing_speed`` and sent to the
  ground below the point where the vehicle can stop; at the first contact with the ground
  (or anything else) the rotors are commanded off and the agent is ``"landed"``. Should
  the whole capacity be spent before touchdown, the rotors are cut (``"lost"``);
* ``on_depleted="lost"``: the rotors are cut at once and the vehicle falls (``"lost"``).

Rotors "off" or "cut" means a zero speed command: the rotors spin down with the motor
lag. An agent that is not ``"flying"`` ignores new setpoints; :meth:`PyBulletFleet.phases` and
:meth:`PyBulletFleet.depleted` report each agent's state.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from types import ModuleType
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavsim.control.base import Controller, Setpoint
from uavsim.control.registry import make_controller
from uavsim.control.shaper import ReferenceShaper
from uavsim.errors import ConfigError
from uavsim.models.battery import BatteryParams
from uavsim.models.compiled import warmed
from uavsim.models.quadrotor import QuadrotorParams, VehicleState
from uavsim.models.wind import WindField, WindModel
from uavsim.sim._pybullet import pb
from uavsim.sim.protocols import checked_setpoints
from uavsim.sim.vehicle import Vehicle
from uavsim.sim.world import World

if TYPE_CHECKING:
    from typing_extensions import Buffer


@dataclass(frozen=True)
class VehicleSpec:
    """One vehicle of a fleet."""

    #: Vehicle parameters.
    params: QuadrotorParams
    #: Start position, world ENU [m]; the vehicle starts hovering there.
    start: tuple[float, float, float]
    #: Controller name (a key of :data:`uavsim.control.registry.CONTROLLERS`).
    controller: str = "pid"
    #: Controller rate [Hz]; ``None`` uses the fleet's ``control_hz``.
    control_hz: int | None = None
    #: Keyword options for the controller constructor (gains, weights...).
    options: dict[str, Any] = field(default_factory=dict)
    #: Heading [rad], held throughout.
    yaw: float = 0.0


def check_rate(physics_hz: int, control_hz: int, name: str = "control_hz") -> int:
    """Physics steps per control period; raises ConfigError unless the rate divides.

    Parameters
    ----------
    physics_hz : int
        Physics rate [Hz].
    control_hz : int
        Controller rate [Hz].
    name : str
        Argument name quoted in the error message.
    """
    if int(control_hz) != control_hz or control_hz <= 0:
        raise ConfigError(f"{name} must be a positive integer, got {control_hz}")
    if physics_hz % int(control_hz):
        raise ConfigError(
            f"{name}={control_hz} Hz must divide the physics rate {physics_hz} Hz "
            f"(e.g. {', '.join(str(d) for d in _divisors(physics_hz)[-5:])})"
        )
    return physics_hz // int(control_hz)


#: Flight phases of an agent (:meth:`PyBulletFleet.phases`).
FLYING, LANDING, LANDED, LOST = "flying", "landing", "landed", "lost"
#: What an agent does when its usable battery energy is spent.
ON_DEPLETED = ("land", "lost")
#: Height of the landing goal below the ground top (z = 0) [m]: the reference aims under
#: the ground so that the vehicle descends until it touches, whatever it lands on.
_LANDING_GOAL_Z = -1.0
_ROTORS_OFF = (0.0, 0.0, 0.0, 0.0)
#: Physics steps of wind drawn at once.
_WIND_BLOCK = 2400
#: Application point of the net rotor force: the centre of mass (body frame).
_ORIGIN = (0.0, 0.0, 0.0)
#: The wind block passed to the compiled step when there is no wind.
_NO_WIND = np.zeros((1, 1, 3))


def _rotors_off(_state: Any, _setpoint: Any, _dt: float) -> list[float]:
    """The "controller" of a landed or lost agent: every rotor commanded to 0 rad/s."""
    return list(_ROTORS_OFF)


def _load_kernels() -> ModuleType:
    """:mod:`uavsim.sim._fleet_kernels`, imported and warmed up on first use
    (:func:`uavsim.models.compiled.warmed`: numba takes ~0.3 s to import, loading the cached
    kernels ~0.1 s, compiling them the first time on a machine ~4 s)."""
    from uavsim.sim import _fleet_kernels

    return warmed(_fleet_kernels)


def _divisors(n: int) -> list[int]:
    """Divisors of ``n`` in increasing order (trial division up to sqrt(n))."""
    small = [d for d in range(1, int(n**0.5) + 1) if n % d == 0]
    return sorted({*small, *(n // d for d in small)})


class _Agent:
    """Per-vehicle bookkeeping of the fleet (vehicle, controller, shaper, counters)."""

    __slots__ = (
        "apply",
        "battery",
        "body",
        "controller",
        "countdown",
        "divider",
        "dt_ctrl",
        "limit_j",
        "phase",
        "setpoint",
        "shape",
        "shaper",
        "update",
        "vehicle",
        "w_cmd",
        "watch",
        "yaw",
    )

    def __init__(
        self, vehicle: Vehicle, controller: Controller, divider: int, dt_ctrl: float
    ) -> None:
        self.vehicle = vehicle
        self.controller = controller
        self.divider = divider
        self.countdown = 0
        self.dt_ctrl = dt_ctrl
        self.w_cmd = list(vehicle.rotor_speeds)
        self.shaper: ReferenceShaper | None = None
        self.setpoint: Setpoint | None = None
        self.yaw = 0.0
        # Bound methods and ids cached for the step loop (saves attribute look-ups).
        self.body = vehicle.body_id
        self.update: Any = controller.update
        self.apply = vehicle.apply_forces
        self.shape: Any = None
        self.battery: BatteryParams | None = None
        # Energy at which the flight-end logic must run [J] (usable energy while flying,
        # the whole capacity while landing, inf when nothing more can happen).
        self.limit_j = math.inf
        self.phase = FLYING
        # True while landing: the step loop then checks for touchdown every update.
        self.watch = False


class PyBulletFleet:
    """Vehicles flown together in one :class:`~uavsim.sim.world.World`.

    Parameters
    ----------
    world : World
        The world (physics rate ``world.physics_hz``).
    specs : sequence of VehicleSpec or (params, start, controller) tuples
        The vehicles.
    control_hz : int
        Default controller rate [Hz]; must divide ``world.physics_hz``.
    shaped : bool
        Feed the controllers through a reference shaper (see the module docstring).
    wind : WindModel, optional
        Wind applied to every vehicle (independent gusts per vehicle).
    rng : numpy.random.Generator, optional
        Randomness for the gusts; required when ``wind`` has gusts.
    vehicle_collisions : bool
        Let vehicles collide with each other. Off by default: mid-air collisions are
        not part of what this simulator models (the planner keeps waypoints apart, but
        paths can still cross), and a collision would tumble both vehicles. The
        closest approach is observable through :meth:`positions`.
    batteries : BatteryParams or sequence of (BatteryParams or None), optional
        One battery for every vehicle, or one per vehicle in spec order (``None``: no
        limit). Default: no vehicle has a battery limit (energy is still counted).
    on_depleted : {"land", "lost"}
        What an agent does when its usable energy is spent (module docstring).
    landing_speed : float
        Speed limit of the reference while landing [m/s].

    Raises
    ------
    ConfigError
        An unknown controller name, a controller rate that does not divide the physics
        rate, a battery list of the wrong length, an unknown ``on_depleted`` or a
        non-positive ``landing_speed``.
    """

    def __init__(
        self,
        world: World,
        specs: Sequence[VehicleSpec | tuple[Any, ...]],
        control_hz: int = 240,
        shaped: bool = True,
        wind: WindModel | None = None,
        rng: np.random.Generator | None = None,
        vehicle_collisions: bool = False,
        batteries: BatteryParams | Sequence[BatteryParams | None] | None = None,
        on_depleted: str = "land",
        landing_speed: float = 1.0,
    ) -> None:
        if not specs:
            raise ConfigError("a fleet needs at least one vehicle")
        if on_depleted not in ON_DEPLETED:
            raise ConfigError(
                f"on_depleted must be one of {', '.join(ON_DEPLETED)}, got {on_depleted!r}"
            )
        if not (math.isfinite(landing_speed) and landing_speed > 0):
            raise ConfigError(
                f"landing_speed must be a finite number > 0 m/s, got {landing_speed}"
            )
        self.on_depleted = on_depleted
        self.landing_speed = float(landing_speed)
        self.world = world
        self.shaped = shaped
        self._cid = world.client
        check_rate(world.physics_hz, control_hz, "control_hz")
        self.specs: list[VehicleSpec] = [
            s if isinstance(s, VehicleSpec) else VehicleSpec(*s) for s in specs
        ]
        self._agents: list[_Agent] = []
        for spec in self.specs:
            hz = control_hz if spec.control_hz is None else spec.control_hz
            divider = check_rate(world.physics_hz, hz, "control_hz")
            vehicle = Vehicle(world, spec.params, spec.start, yaw=spec.yaw)
            ctrl = make_controller(spec.controller, spec.params, **spec.options)
            agent = _Agent(vehicle, ctrl, divider, divider * world.dt)
            agent.yaw = spec.yaw
            if shaped:
                # Plan the reference at ~48 Hz whatever the control rate (see shaper).
                agent.shaper = ReferenceShaper(
                    spec.start,
                    spec.params.max_speed,
                    spec.params.max_accel,
                    plan_every=max(1, round(world.physics_hz / divider / 48)),
                )
                agent.shape = agent.shaper.update
            x, y, z = spec.start
            agent.setpoint = Setpoint((float(x), float(y), float(z)), yaw=spec.yaw)
            self._agents.append(agent)
        if batteries is None or isinstance(batteries, BatteryParams):
            per_agent: list[BatteryParams | None] = [batteries] * len(self._agents)
        else:
            per_agent = list(batteries)
            if len(per_agent) != len(self._agents):
                raise ConfigError(
                    f"batteries must be one BatteryParams or {len(self._agents)} entries, "
                    f"got {len(per_agent)}"
                )
        for agent, battery in zip(self._agents, per_agent, strict=True):
            if battery is not None and not isinstance(battery, BatteryParams):
                raise ConfigError(f"batteries: expected BatteryParams or None, got {battery!r}")
            agent.battery = battery
            agent.limit_j = math.inf if battery is None else battery.usable_j
        if not vehicle_collisions:
            bodies = [a.body for a in self._agents]
            for k, first in enumerate(bodies):
                for second in bodies[k + 1 :]:
                    pb.setCollisionFilterPair(first, second, -1, -1, 0, physicsClientId=self._cid)
        self._wind: WindField | None = None
        self._wind_block: NDArray[np.float64] = np.zeros((0, len(self._agents), 3))
        self._wind_rows: list[list[list[float]]] | None = None  # the block as lists
        self._wind_index = 0
        if wind is not None and not wind.is_calm:
            if rng is None and any(wind.sigma):
                raise ConfigError("wind with gusts needs an rng (numpy.random.Generator)")
            self._wind = WindField(
                wind, len(self._agents), world.dt, rng or np.random.default_rng(0)
            )
        self._states: list[VehicleState] = [a.vehicle.read_state() for a in self._agents]
        self._kernels: ModuleType | None = None
        self._shared = False
        # The compiled step loop flies PID and LQR controllers; another controller (a
        # plugin) makes the whole fleet fly the plain-Python loop.
        kernels = _load_kernels()
        if any(kernels.controller_mode(a.controller) is None for a in self._agents):
            self._use_python_loop()
        else:
            self._kernels = kernels
            n = len(self._agents)
            self._rows = np.zeros((n, kernels.WIDTH))
            for agent, row in zip(self._agents, self._rows, strict=True):
                kernels.load_agent(row, agent)
            self._pending = kernels.pending_flags(self._rows)
            self._io = np.zeros((kernels.STATE_SIZE + kernels.OUT_SIZE) * n)
            self._pack_states = struct.Struct(f"{kernels.STATE_SIZE * n}d").pack_into
            self._unpack_wrenches = struct.Struct(f"{kernels.OUT_SIZE * n}d").unpack_from
            self._out_offset = 8 * kernels.STATE_SIZE * n

    def _use_python_loop(self) -> None:
        """Fly the plain-Python step loop from now on (the agents' objects hold the
        state; also how the tests compare the two loops)."""
        if self._kernels is not None and not self._shared:
            self._store_rows()
        self._kernels = None
        self._shared = True

    def _store_rows(self) -> None:
        """Copy every compiled row back into its agent's objects."""
        assert self._kernels is not None
        for agent, row in zip(self._agents, self._rows, strict=True):
            self._kernels.store_agent(row, agent)

    def _share_objects(self) -> None:
        """The agents' objects are handed out (and may be changed): from now on they
        hold the state between two steps, the compiled rows only during a step."""
        if self._kernels is not None and not self._shared:
            self._store_rows()
        self._shared = True

    @property
    def _in_rows(self) -> bool:
        """Whether the compiled rows, not the agents' objects, hold the state now."""
        return self._kernels is not None and not self._shared

    # ----------------------------------------------------------------- inputs
    @property
    def n(self) -> int:
        """Number of vehicles."""
        return len(self._agents)

    @property
    def controllers(self) -> list[Controller]:
        """The controller of each vehicle (e.g. to inspect or reset)."""
        self._share_objects()
        return [a.controller for a in self._agents]

    @property
    def vehicles(self) -> list[Vehicle]:
        """The :class:`~uavsim.sim.vehicle.Vehicle` objects (body ids, rotor speeds)."""
        self._share_objects()
        return [a.vehicle for a in self._agents]

    def set_setpoints(self, positions: ArrayLike) -> None:
        """Set every vehicle's target position.

        Parameters
        ----------
        positions : array_like, shape (n, 3)
            Targets, world ENU [m], one row per vehicle in spec order.
        """
        pos = checked_setpoints(positions, self.n)
        if self._in_rows:
            assert self._kernels is not None
            flying = np.array([a.phase is FLYING for a in self._agents])
            self._kernels.set_goals(self._rows, np.ascontiguousarray(pos), flying)
            return
        for agent, row in zip(self._agents, pos.tolist(), strict=True):
            if agent.phase is not FLYING:
                continue
            if agent.shaper is not None:
                agent.shaper.set_goal(row)
            else:
                agent.setpoint = Setpoint((row[0], row[1], row[2]), yaw=agent.yaw)

    def set_setpoint(self, index: int, position: Sequence[float]) -> None:
        """Set one vehicle's target position [m] (see :meth:`set_setpoints`)."""
        agent = self._agents[index]
        row = [float(c) for c in position]
        if agent.phase is not FLYING:
            return
        if self._in_rows:
            assert self._kernels is not None
            self._kernels.set_goals(
                self._rows[index : index + 1], np.array([row]), np.ones(1, dtype=bool)
            )
            return
        if agent.shaper is not None:
            agent.shaper.set_goal(row)
        else:
            agent.setpoint = Setpoint((row[0], row[1], row[2]), yaw=agent.yaw)

    def compiled_step(self) -> Callable[[], None]:
        """One call of the compiled step on the fleet's state rows, wind off, as a callable
        that makes no PyBullet call (what :mod:`uavsim.experiments.bench_physics` times).

        Raises
        ------
        RuntimeError
            When the fleet flies the plain-Python loop.
        """
        if self._kernels is None:
            raise RuntimeError("compiled_step: this fleet flies the Python loop")
        kernels, io, rows = self._kernels, self._io, self._rows

        def step() -> None:
            kernels.fleet_step(io, rows, _NO_WIND, -1)

        return step

    # ------------------------------------------------------------------ step
    def step(self, n_steps: int = 1) -> None:
        """Advance the physics by ``n_steps`` steps, running controllers at their rates."""
        if n_steps < 0:
            raise ValueError("n_steps must be >= 0")
        if self._kernels is not None:
            self._step_compiled(n_steps)
        else:
            self._step_python(n_steps)
        self.world.advance_clock(n_steps)
        if n_steps:
            self._states = [a.vehicle.read_state() for a in self._agents]

    def _next_winds(self) -> int:
        """Row of the current wind block for the next physics step (refilled as needed)."""
        assert self._wind is not None
        if self._wind_index >= len(self._wind_block):
            self._wind_block = self._wind.next_block(_WIND_BLOCK)
            self._wind_rows = None
            self._wind_index = 0
        index = self._wind_index
        self._wind_index += 1
        return index

    def _step_python(self, n_steps: int) -> None:
        """The plain-Python step loop (any controller; the statement the compiled loop
        reproduces bit for bit)."""
        cid = self._cid
        agents = self._agents
        get_pose = pb.getBasePositionAndOrientation
        get_vel = pb.getBaseVelocity
        step_sim = pb.stepSimulation
        wind_field = self._wind
        winds: list[list[float]] | None = None
        for _ in range(n_steps):
            if wind_field is not None:
                index = self._next_winds()
                if self._wind_rows is None:
                    self._wind_rows = self._wind_block.tolist()
                winds = self._wind_rows[index]
            for i, agent in enumerate(agents):
                body = agent.body
                pos, quat = get_pose(body, cid)
                vel, omega = get_vel(body, cid)
                if agent.countdown == 0:
                    if agent.watch or agent.vehicle.energy_j >= agent.limit_j:
                        phase = self._flight_end(agent, agent.vehicle.energy_j)
                        if phase is not None:
                            self._end_flight(agent, pos, phase)
                    # A plain tuple in VehicleState field order: controllers unpack it
                    # positionally, and building the NamedTuple every step costs ~0.8 us.
                    if agent.shape is not None:
                        agent.setpoint = agent.shape(agent.dt_ctrl, agent.yaw)
                    agent.w_cmd = agent.update(
                        (pos, vel, quat, omega), agent.setpoint, agent.dt_ctrl
                    )
                    agent.countdown = agent.divider
                agent.countdown -= 1
                agent.apply(quat, vel, omega, agent.w_cmd, None if winds is None else winds[i])
            step_sim(cid)

    # The PyBullet reads of _step_python on purpose: that loop is this one's oracle.
    def _step_compiled(self, n_steps: int) -> None:
        """The step loop with the flight stack in one compiled call per physics step
        (:mod:`uavsim.sim._fleet_kernels`); only the PyBullet calls run in Python."""
        kern = self._kernels
        assert kern is not None
        agents = self._agents
        # the struct calls take io as a buffer: numpy's stubs declare ndarray's buffer
        # protocol (__buffer__) only for Python >= 3.12
        S, io = self._rows, cast("Buffer", self._io)
        if self._shared:
            for agent, row in zip(agents, S, strict=True):
                kern.load_agent(row, agent)
            self._pending = kern.pending_flags(S)
        pending = self._pending
        cid = self._cid
        bodies = [a.body for a in agents]
        get_pose = pb.getBasePositionAndOrientation
        get_vel = pb.getBaseVelocity
        apply_force = pb.applyExternalForce
        apply_torque = pb.applyExternalTorque
        step_sim = pb.stepSimulation
        fleet_step = kern.fleet_step
        pack = self._pack_states
        unpack = self._unpack_wrenches
        out_at = self._out_offset
        frame = pb.LINK_FRAME
        origin = _ORIGIN
        wind_field = self._wind
        block = self._wind_block if wind_field is not None else _NO_WIND
        widx = -1
        if len(bodies) == 1:
            (body,) = bodies
            for _ in range(n_steps):
                if wind_field is not None:
                    widx = self._next_winds()
                    block = self._wind_block
                pos, quat = get_pose(body, cid)
                vel, omega = get_vel(body, cid)
                pack(io, 0, *pos, *quat, *vel, *omega)
                if pending:
                    self._flight_end_compiled(pos, 0)
                pending = fleet_step(io, S, block, widx)
                f0, f1, f2, t0, t1, t2 = unpack(io, out_at)
                apply_force(body, -1, (f0, f1, f2), origin, frame, cid)
                apply_torque(body, -1, (t0, t1, t2), frame, cid)
                step_sim(cid)
        else:
            size, n_out = kern.STATE_SIZE, kern.OUT_SIZE * len(bodies)
            for _ in range(n_steps):
                if wind_field is not None:
                    widx = self._next_winds()
                    block = self._wind_block
                flat: list[float] = []
                for body in bodies:
                    pos, quat = get_pose(body, cid)
                    vel, omega = get_vel(body, cid)
                    flat += pos
                    flat += quat
                    flat += vel
                    flat += omega
                pack(io, 0, *flat)
                if pending:
                    for i in np.flatnonzero(S[:, kern.FLAG]).tolist():
                        self._flight_end_compiled(flat[size * i : size * i + 3], i)
                pending = fleet_step(io, S, block, widx)
                f = unpack(io, out_at)
                for j, body in zip(range(0, n_out, 6), bodies, strict=True):
                    apply_force(body, -1, f[j : j + 3], origin, frame, cid)
                    apply_torque(body, -1, f[j + 3 : j + 6], frame, cid)
                step_sim(cid)
        self._pending = pending
        if self._shared:
            self._store_rows()

    def _flight_end_compiled(self, pos: Sequence[float], index: int) -> None:
        """The flight-end logic of agent ``index`` between two compiled steps (its
        objects brought up to date only when its phase changes)."""
        kern = self._kernels
        assert kern is not None
        agent, row = self._agents[index], self._rows[index]
        phase = self._flight_end(agent, float(row[kern.ENERGY]))
        if phase is not None:
            kern.store_agent(row, agent)
            self._end_flight(agent, pos, phase)
            kern.load_agent(row, agent)

    def _flight_end(self, agent: _Agent, energy: float) -> str | None:
        """The phase the battery logic moves an agent to at this control update, or
        ``None`` for no change (see the module docstring).

        Parameters
        ----------
        agent : _Agent
            An agent whose energy reached its limit, or that is landing.
        energy : float
            Its electrical energy so far [J].
        """
        battery = agent.battery
        if battery is None:
            return None
        if agent.phase is LANDING:
            if energy >= battery.capacity_j:
                return LOST
            if pb.getContactPoints(bodyA=agent.body, physicsClientId=self._cid):
                return LANDED
            return None
        if self.on_depleted == "lost" or energy >= battery.capacity_j:
            return LOST
        return LANDING

    def _end_flight(self, agent: _Agent, pos: Sequence[float], phase: str) -> None:
        """Move an agent to ``phase`` (from :meth:`_flight_end`); ``pos`` [m] is its
        position now."""
        if phase is not LANDING:
            self._cut_rotors(agent, phase)
            return
        # Land: slow the reference down and send it under the ground below the point
        # where it can stop (straight ahead of the current reference motion).
        battery = agent.battery
        assert battery is not None
        params = agent.vehicle.params
        if agent.shaper is None:
            agent.shaper = ReferenceShaper(
                pos,
                params.max_speed,
                params.max_accel,
                plan_every=max(1, round(self.world.physics_hz / agent.divider / 48)),
            )
            agent.shape = agent.shaper.update
        shaper = agent.shaper
        shaper.max_speed = min(shaper.max_speed, self.landing_speed)
        (px, py, _pz), (vx, vy, _vz) = shaper.pos, shaper.vel
        ahead = math.hypot(vx, vy) / (2.0 * 0.9 * shaper.max_accel)
        shaper.set_goal((px + vx * ahead, py + vy * ahead, _LANDING_GOAL_Z))
        agent.phase = LANDING
        agent.watch = True
        agent.limit_j = battery.capacity_j

    @staticmethod
    def _cut_rotors(agent: _Agent, phase: str) -> None:
        """End an agent's flight: rotors commanded to zero from now on, controller idle."""
        agent.phase = phase
        agent.watch = False
        agent.limit_j = math.inf
        agent.shape = None
        agent.update = _rotors_off
        agent.w_cmd = list(_ROTORS_OFF)

    # ---------------------------------------------------------------- outputs
    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self.world.time

    def states(self) -> list[VehicleState]:
        """Each vehicle's state after the last step (see :class:`VehicleState`)."""
        return list(self._states)

    def positions(self) -> NDArray[np.float64]:
        """Positions, world ENU [m], shape (n, 3)."""
        return np.array([s.pos for s in self._states])

    def velocities(self) -> NDArray[np.float64]:
        """Velocities, world [m/s], shape (n, 3)."""
        return np.array([s.vel for s in self._states])

    def quaternions(self) -> NDArray[np.float64]:
        """Attitudes ``(x, y, z, w)``, shape (n, 4)."""
        return np.array([s.quat for s in self._states])

    def tilts(self) -> NDArray[np.float64]:
        """Tilt of each body z axis from the vertical [rad], shape (n,)."""
        q = self.quaternions()
        zz = 1.0 - 2.0 * (q[:, 0] ** 2 + q[:, 1] ** 2)
        return np.arccos(np.clip(zz, -1.0, 1.0))

    def _from_rows(self, column: str, width: int = 0) -> NDArray[np.float64] | None:
        """A copy of the compiled state rows' column ``column`` (the kernels' name of its
        index; ``width`` columns from there, 0: that one alone), or ``None`` while the
        agents hold the state."""
        if not self._in_rows:
            return None
        assert self._kernels is not None
        c = getattr(self._kernels, column)
        return self._rows[:, c : c + width].copy() if width else self._rows[:, c].copy()

    def references(self) -> NDArray[np.float64]:
        """Current (shaped) reference positions [m], shape (n, 3)."""
        rows = self._from_rows("SP", 3)
        if rows is not None:
            return rows
        refs = []
        for a in self._agents:
            assert a.setpoint is not None  # every agent has one from the fleet's start
            refs.append(a.setpoint.pos)
        return np.array(refs)

    def rotor_speeds(self) -> NDArray[np.float64]:
        """Current rotor speeds [rad/s], shape (n, 4)."""
        rows = self._from_rows("W", 4)
        return np.array([a.vehicle.rotor_speeds for a in self._agents]) if rows is None else rows

    def energies_j(self) -> NDArray[np.float64]:
        """Electrical energy each vehicle has drawn since the fleet was built [J], shape (n,)."""
        rows = self._from_rows("ENERGY")
        return np.array([a.vehicle.energy_j for a in self._agents]) if rows is None else rows

    def powers_w(self) -> NDArray[np.float64]:
        """Each vehicle's mean electrical power over the last physics step [W], shape (n,)."""
        rows = self._from_rows("POWER")
        return np.array([a.vehicle.power_w for a in self._agents]) if rows is None else rows

    @property
    def batteries(self) -> list[BatteryParams | None]:
        """Each agent's battery (``None``: no limit)."""
        return [a.battery for a in self._agents]

    def state_of_charge(self) -> NDArray[np.float64]:
        """Remaining share of each battery's capacity, in [0, 1], shape (n,).

        ``1 - energy / capacity``, clipped at 0; NaN for an agent without a battery.
        """
        soc = []
        for a, energy in zip(self._agents, self.energies_j().tolist(), strict=True):
            b = a.battery
            soc.append(np.nan if b is None else max(0.0, 1.0 - energy / b.capacity_j))
        return np.array(soc)

    def depleted(self) -> NDArray[np.bool_]:
        """Whether each agent's usable battery energy is spent (its flight ended), shape (n,)."""
        return np.array([a.phase is not FLYING for a in self._agents], dtype=bool)

    def phases(self) -> list[str]:
        """Each agent's flight phase: ``"flying"``, ``"landing"``, ``"landed"`` or ``"lost"``."""
        return [a.phase for a in self._agents]
