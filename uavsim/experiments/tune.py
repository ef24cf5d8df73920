"""``uavsim tune``: fly standard manoeuvres in PyBullet and report controller figures.

Four flights, each from a hover at ``--altitude`` with the controller at ``--control-hz``
and the reference shaper on (the flight stack's default):

1. horizontal step of ``--step`` metres along x (calm air): rise time 10-90 %, overshoot,
   settling time to within 1 m and 0.1 m (last time the error exceeds the band), maximum
   tilt and maximum altitude deviation;
2. altitude step of ``step / 10`` metres (calm air): rise time and overshoot;
3. hover in wind (``--wind``, default a 4 m/s mean with light Dryden turbulence):
   RMS of the 3-D position error after a warm-up that lets the integrators settle;
4. a square of side ``--step`` (calm air): RMS cross-track error, i.e. the horizontal
   distance from the vehicle to the square's perimeter.

Two energy figures come with them (electrical, from the rotors' shaft power and the
vehicle's ``motor_efficiency``): the mean power of the hover in wind after the warm-up
(``hover_power_w``) and the energy of the square flight (``square_energy_wh``).

``--optimize`` tunes the gains (PID) or weights (LQR) with Nelder-Mead
(``scipy.optimize.minimize``) on the logarithms of the parameters against the cost::

    J = settle_01m_s + 10 overshoot_m + 0.5 max(0, max_tilt_deg - 30)
        + 20 max_alt_dev_m + 10 hover_rms_wind_m + 10 crosstrack_rms_m

(seconds and metres, each figure at its value from the flights above, unsettled steps
counting as the flight duration) and prints the best parameters as a TOML table.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uavsim.control.registry import CONTROLLERS
from uavsim.errors import ConfigError
from uavsim.models.battery import J_PER_WH
from uavsim.models.quadrotor import VEHICLES, QuadrotorParams
from uavsim.models.wind import WindModel
from uavsim.output.atomic import atomic_save_figure
from uavsim.sim.fleet import PyBulletFleet, VehicleSpec
from uavsim.sim.world import World

#: Wind at 20 ft per MIL-F-8785C turbulence level [m/s] (15, 30, 45 kt).
TURBULENCE_W20 = {"none": 0.0, "light": 7.7, "moderate": 15.4, "severe": 23.1}

#: JSON keys of the figures, in report order.
FIGURE_KEYS = (
    "rise_time_s",
    "overshoot_m",
    "settle_1m_s",
    "settle_01m_s",
    "max_tilt_deg",
    "max_alt_dev_m",
    "hover_rms_wind_m",
    "crosstrack_rms_m",
    "hover_power_w",
    "square_energy_wh",
)

#: Parameters tuned by --optimize, by controller (fields of PIDGains / LQRWeights).
OPTIMIZED_FIELDS = {
    "pid": ("pos_p_xy", "vel_p_xy", "vel_i_xy", "att_p", "rate_p"),
    "lqr": ("pos_xy", "vel_xy", "att", "rate", "int_xy"),
}


@dataclass(frozen=True)
class TuneConfig:
    """What ``uavsim tune`` flies.

    Attributes
    ----------
    physics_hz, control_hz : int
        Rates [Hz].
    """

    #: Controller name.
    controller: str = "pid"
    #: Vehicle.
    params: QuadrotorParams = VEHICLES["recon"]
    #: Hover altitude [m].
    altitude: float = 100.0
    #: Horizontal step and square side [m].
    step: float = 50.0
    #: Wind for the hover flight.
    wind: WindModel | None = None
    #: Seed of the gusts.
    seed: int = 0
    physics_hz: int = 240
    control_hz: int = 240
    #: Multiplies every flight duration (``--quick`` uses 0.25).
    time_scale: float = 1.0
    #: Controller constructor options (e.g. ``gains=`` or ``weights=``).
    options: dict[str, Any] = field(default_factory=dict)


@dataclass
class Trace:
    """A recorded flight, one row per physics step.

    Attributes
    ----------
    pos, ref : numpy.ndarray, shape (k, 3)
        Position and (shaped) reference [m].
    """

    #: Time [s]; an array, shape ``(k,)``.
    t: NDArray[np.float64]
    pos: NDArray[np.float64]
    ref: NDArray[np.float64]
    #: Tilt [rad]; an array, shape ``(k,)``.
    tilt: NDArray[np.float64]
    #: Electrical energy drawn since the start of the flight [J]; an array, shape ``(k,)``.
    energy: NDArray[np.float64]


def _fly(
    cfg: TuneConfig,
    seconds: float,
    schedule: Callable[[PyBulletFleet, NDArray[np.float64]], None],
    wind: WindModel | None = None,
) -> Trace:
    """Fly one vehicle from hover at (0, 0, altitude) for ``seconds``, recording each step.

    ``schedule(fleet, reference)`` is called before every physics step to move the goal.
    """
    start = (0.0, 0.0, cfg.altitude)
    n = max(1, round(seconds * cfg.physics_hz))
    t = np.empty(n)
    pos = np.empty((n, 3))
    ref = np.empty((n, 3))
    tilt = np.empty(n)
    energy = np.empty(n)
    with World(physics_hz=cfg.physics_hz) as world:
        fleet = PyBulletFleet(
            world,
            [VehicleSpec(cfg.params, start, cfg.controller, options=dict(cfg.options))],
            control_hz=cfg.control_hz,
            wind=wind,
            rng=np.random.default_rng(cfg.seed),
        )
        for k in range(n):
            schedule(fleet, fleet.references()[0])
            fleet.step(1)
            t[k] = fleet.time
            pos[k] = fleet.positions()[0]
            ref[k] = fleet.references()[0]
            tilt[k] = fleet.tilts()[0]
            energy[k] = fleet.energies_j()[0]
    return Trace(t, pos, ref, tilt, energy)


def _goal(
    target: tuple[float, float, float],
) -> Callable[[PyBulletFleet, NDArray[np.float64]], None]:
    def schedule(fleet: PyBulletFleet, _ref: NDArray[np.float64]) -> None:
        fleet.set_setpoints([target])

    return schedule


def _settle_time(t: NDArray[np.float64], err: NDArray[np.float64], band: float) -> float | None:
    """Last time the error exceeds ``band`` (0 if never); None if still outside at the end."""
    outside = np.nonzero(err > band)[0]
    if outside.size == 0:
        return 0.0
    if outside[-1] == err.size - 1:
        return None
    return float(t[outside[-1] + 1])


def _rise_time(t: NDArray[np.float64], x: NDArray[np.float64], final: float) -> float | None:
    """10-90 % rise time of ``x`` towards ``final`` (from 0) [s]; None if not reached."""
    s = x / final
    lo = np.nonzero(s >= 0.1)[0]
    hi = np.nonzero(s >= 0.9)[0]
    if lo.size == 0 or hi.size == 0:
        return None
    return float(t[hi[0]] - t[lo[0]])


def _crosstrack(xy: NDArray[np.float64], corners: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance [m] from each point (k, 2) to the closed polygon through ``corners``."""
    best = np.full(len(xy), np.inf)
    for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        ab = b - a
        s = np.clip(((xy - a) @ ab) / (ab @ ab), 0.0, 1.0)
        d = np.linalg.norm(xy - (a + s[:, None] * ab), axis=1)
        best = np.minimum(best, d)
    return best


def _profile_time(cfg: TuneConfig, distance: float) -> float:
    """Duration [s] of the shaper's rest-to-rest move over ``distance`` [m]."""
    v, a = cfg.params.max_speed, 0.9 * cfg.params.max_accel
    if distance * a < v * v:
        return 2.0 * math.sqrt(distance / a)
    return distance / v + v / a


def fly_all(cfg: TuneConfig) -> tuple[dict[str, float | None], dict[str, Trace]]:
    """Fly the four manoeuvres; return the figures (see module docstring) and the traces."""
    h, step, ts = cfg.altitude, cfg.step, cfg.time_scale
    traces: dict[str, Trace] = {}
    fig: dict[str, float | None] = {}

    step_seconds = _profile_time(cfg, step) + max(2.0, 6.0 * ts)
    tr = _fly(cfg, step_seconds, _goal((step, 0.0, h)))
    traces["step"] = tr
    x = tr.pos[:, 0]
    fig["rise_time_s"] = _rise_time(tr.t, x, step)
    fig["overshoot_m"] = max(0.0, float(x.max() - step))
    err = np.linalg.norm(tr.pos - np.array([step, 0.0, h]), axis=1)
    fig["settle_1m_s"] = _settle_time(tr.t, err, 1.0)
    fig["settle_01m_s"] = _settle_time(tr.t, err, 0.1)
    fig["max_tilt_deg"] = math.degrees(float(tr.tilt.max()))
    fig["max_alt_dev_m"] = float(np.abs(tr.pos[:, 2] - h).max())

    dz = step / 10.0
    tr = _fly(cfg, _profile_time(cfg, dz) + max(2.0, 6.0 * ts), _goal((0.0, 0.0, h + dz)))
    traces["altitude"] = tr
    fig["alt_rise_time_s"] = _rise_time(tr.t, tr.pos[:, 2] - h, dz)
    fig["alt_overshoot_m"] = max(0.0, float(tr.pos[:, 2].max() - h - dz))

    warm, span = 10.0 * ts, 30.0 * ts
    tr = _fly(cfg, warm + span, _goal((0.0, 0.0, h)), wind=cfg.wind)
    traces["hover"] = tr
    keep = tr.t > warm
    hover_err = np.linalg.norm(tr.pos[keep] - np.array([0.0, 0.0, h]), axis=1)
    fig["hover_rms_wind_m"] = float(np.sqrt(np.mean(hover_err**2)))
    first = int(np.argmax(keep))
    fig["hover_power_w"] = float((tr.energy[-1] - tr.energy[first]) / (tr.t[-1] - tr.t[first]))

    corners = np.array([[step, 0.0], [step, step], [0.0, step], [0.0, 0.0]])
    state = {"leg": 0}

    def square(fleet: PyBulletFleet, ref: NDArray[np.float64]) -> None:
        goal = corners[state["leg"] % 4]
        if np.hypot(*(ref[:2] - goal)) < 1e-3 and state["leg"] < 4:
            state["leg"] += 1
            goal = corners[min(state["leg"], 3)]
        fleet.set_setpoints([[goal[0], goal[1], h]])

    tr = _fly(cfg, 4.0 * _profile_time(cfg, step) + 3.0, square)
    traces["square"] = tr
    fig["crosstrack_rms_m"] = float(np.sqrt(np.mean(_crosstrack(tr.pos[:, :2], corners) ** 2)))
    fig["square_energy_wh"] = float(tr.energy[-1] / J_PER_WH)
    return fig, traces


def cost(fig: dict[str, float | None], cfg: TuneConfig) -> float:
    """The --optimize cost (module docstring); unsettled counts as the step duration."""
    settle = fig["settle_01m_s"]
    settle = _profile_time(cfg, cfg.step) + 6.0 if settle is None else settle
    tilt = fig["max_tilt_deg"] or 0.0
    return (
        settle
        + 10.0 * (fig["overshoot_m"] or 0.0)
        + 0.5 * max(0.0, tilt - 30.0)
        + 20.0 * (fig["max_alt_dev_m"] or 0.0)
        + 10.0 * (fig["hover_rms_wind_m"] or 0.0)
        + 10.0 * (fig["crosstrack_rms_m"] or 0.0)
    )


def _default_parameters(cfg: TuneConfig) -> Any:
    """The starting gains/weights: those given with ``--config``, else the defaults."""
    entry = CONTROLLERS.get(cfg.controller)
    kind, cls, defaults = entry.table, entry.tuning, entry.defaults
    if kind in cfg.options:
        return cfg.options[kind]
    return defaults.get(cfg.params.name, cls())


def optimize(cfg: TuneConfig, maxiter: int = 40) -> tuple[Any, float, float]:
    """Tune the gains/weights in ``OPTIMIZED_FIELDS`` by Nelder-Mead on their logs.

    Returns
    -------
    best : PIDGains or LQRWeights
        The best parameter set found.
    cost_before, cost_after : float
        Cost of the defaults and of ``best``.
    """
    from scipy.optimize import minimize

    base = _default_parameters(cfg)
    names = OPTIMIZED_FIELDS[cfg.controller]
    key = "gains" if cfg.controller == "pid" else "weights"
    x0 = np.log([getattr(base, n) for n in names])

    def with_x(x: NDArray[np.float64]) -> Any:
        return dataclasses.replace(base, **dict(zip(names, np.exp(x).tolist(), strict=True)))

    def objective(x: NDArray[np.float64]) -> float:
        trial = dataclasses.replace(cfg, options={**cfg.options, key: with_x(x)})
        try:
            fig, _ = fly_all(trial)
        except ConfigError:
            return 1e3
        value = cost(fig, trial)
        return value if math.isfinite(value) else 1e3

    before = objective(x0)
    res = minimize(
        objective,
        x0,
        method="Nelder-Mead",
        options={"maxfev": maxiter, "xatol": 1e-2, "fatol": 1e-3},
    )
    best = with_x(res.x)
    return best, before, float(res.fun)


def write_plots(traces: dict[str, Trace], cfg: TuneConfig, out: Path) -> list[Path]:
    """Step-response and trajectory PNGs in ``out``; returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written = []
    h = cfg.altitude
    label = f"{cfg.controller} on {cfg.params.name}"

    tr = traces["step"]
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    axes[0].plot(tr.t, tr.pos[:, 0], label="x")
    axes[0].plot(tr.t, tr.ref[:, 0], "--", label="shaped reference")
    axes[0].axhline(cfg.step, color="k", lw=0.5)
    axes[0].set_ylabel("x [m]")
    axes[0].legend()
    axes[0].set_title(f"Horizontal step {cfg.step:g} m, {label}")
    axes[1].plot(tr.t, tr.pos[:, 2] - h)
    axes[1].set_ylabel("altitude error [m]")
    axes[2].plot(tr.t, np.degrees(tr.tilt))
    axes[2].set_ylabel("tilt [deg]")
    axes[2].set_xlabel("time [s]")
    written.append(_save(fig, out / "step_response.png"))

    tr = traces["altitude"]
    curves = [(tr.pos[:, 2] - h, "-", "altitude - start")]
    curves.append((tr.ref[:, 2] - h, "--", "shaped reference"))
    title = f"Altitude step, {label}"
    written.append(_time_plot(tr, curves, "[m]", title, out / "altitude_step.png"))

    tr = traces["hover"]
    curves = [(tr.pos[:, i] - (h if n == "z" else 0.0), "-", n) for i, n in enumerate("xyz")]
    title = f"Hover in wind, {label}"
    written.append(_time_plot(tr, curves, "position error [m]", title, out / "hover_wind.png"))

    tr = traces["square"]
    fig, ax = plt.subplots(figsize=(6, 6))
    s = cfg.step
    ax.plot([0, s, s, 0, 0], [0, 0, s, s, 0], "k--", lw=0.8, label="square")
    ax.plot(tr.pos[:, 0], tr.pos[:, 1], label="flown")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Square {s:g} m, {label}")
    ax.legend()
    written.append(_save(fig, out / "square_trajectory.png"))
    return written


def _time_plot(
    trace: Trace,
    curves: list[tuple[NDArray[np.float64], str, str]],
    ylabel: str,
    title: str,
    path: Path,
) -> Path:
    """One panel of ``(values, line style, label)`` curves against the trace's time."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for values, style, name in curves:
        ax.plot(trace.t, values, style, label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend()
    return _save(fig, path)


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    atomic_save_figure(fig, path)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------- CLI
