"""Ground-target motion models (pure numpy, no PyBullet).

The paper's simulation (Section 6.1) has two movement patterns for targets: stationary
and straight-line motion. Both are closed-form in time, so positions are computed from the
start position and the elapsed time rather than by accumulating steps; this keeps a run
bit-for-bit reproducible whatever the tick rate and free of round-off drift.

A target that leaves the map ``[0, width) x [0, height)`` is removed from the simulation
for good (a straight line cannot re-enter a rectangle it has left).

Frames: ENU world frame, metres, seconds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

#: Default target box: a passenger-car-sized vehicle, (length, width, height) [m].
DEFAULT_TARGET_SIZE_M: tuple[float, float, float] = (4.5, 1.8, 1.5)


@dataclass(frozen=True)
class TargetSpec:
    """One ground target as given by a scenario."""

    #: Ground position at ``t = 0`` [m], ENU; must lie inside the map.
    start_xy: tuple[float, float]
    #: Constant ground velocity [m/s], ENU. ``(0, 0)`` for a stationary target.
    velocity_xy: tuple[float, float] = (0.0, 0.0)
    #: Box size (length along the heading, width, height) [m].
    size_m: tuple[float, float, float] = DEFAULT_TARGET_SIZE_M

    @property
    def is_moving(self) -> bool:
        """True when the target has a non-zero velocity."""
        return self.velocity_xy[0] != 0.0 or self.velocity_xy[1] != 0.0

    @property
    def heading_rad(self) -> float:
        """Yaw of the box [rad] (ENU, from +x): along the velocity, 0 when stationary."""
        if not self.is_moving:
            return 0.0
        return math.atan2(self.velocity_xy[1], self.velocity_xy[0])


class MotionModel(Protocol):
    """Anything that gives a ground position and velocity at a time."""

    def position(self, t_s: float) -> NDArray[np.float64]:
        """Ground position ``(2,)`` [m] at time ``t_s`` [s]."""
        ...

    def velocity(self, t_s: float) -> NDArray[np.float64]:
        """Ground velocity ``(2,)`` [m/s] at time ``t_s`` [s]."""
        ...


@dataclass(frozen=True)
class Stationary:
    """A target that does not move."""

    #: Ground position [m].
    xy: tuple[float, float]

    def position(self, t_s: float) -> NDArray[np.float64]:
        """Ground position ``(2,)`` [m]; independent of ``t_s``."""
        return np.array(self.xy, dtype=np.float64)

    def velocity(self, t_s: float) -> NDArray[np.float64]:
        """Zero velocity ``(2,)`` [m/s]."""
        return np.zeros(2, dtype=np.float64)


@dataclass(frozen=True)
class StraightLine:
    """A target moving on a straight line at constant velocity."""

    #: Ground position at ``t = 0`` [m].
    start_xy: tuple[float, float]
    #: Constant ground velocity [m/s].
    velocity_xy: tuple[float, float]

    def position(self, t_s: float) -> NDArray[np.float64]:
        """Ground position ``start + v t`` ``(2,)`` [m] at time ``t_s`` [s]."""
        return np.array(self.start_xy, dtype=np.float64) + t_s * np.array(
            self.velocity_xy, dtype=np.float64
        )

    def velocity(self, t_s: float) -> NDArray[np.float64]:
        """Constant velocity ``(2,)`` [m/s]."""
        return np.array(self.velocity_xy, dtype=np.float64)


def motion_model(spec: TargetSpec) -> MotionModel:
    """Return the motion model a target spec describes.

    Parameters
    ----------
    spec : TargetSpec
        The target.

    Returns
    -------
    MotionModel
        ``Stationary`` for a zero velocity, otherwise ``StraightLine``.
    """
    if spec.is_moving:
        return StraightLine(spec.start_xy, spec.velocity_xy)
    return Stationary(spec.start_xy)


def positions_at(specs: Sequence[TargetSpec], t_s: float) -> NDArray[np.float64]:
    """Ground positions of all targets at one time, ignoring removal.

    Parameters
    ----------
    specs : sequence of TargetSpec
        ``n`` targets.
    t_s : float
        Time since the start [s].

    Returns
    -------
    ndarray, shape (n, 2)
        Positions [m]; ``(0, 2)`` when there are no targets.
    """
    if len(specs) == 0:
        return np.zeros((0, 2), dtype=np.float64)
    start = np.array([s.start_xy for s in specs], dtype=np.float64)
    vel = np.array([s.velocity_xy for s in specs], dtype=np.float64)
    return start + t_s * vel


def inside_map(xy: NDArray[np.float64], width_m: float, height_m: float) -> NDArray[np.bool_]:
    """Whether points lie inside the half-open map ``[0, width) x [0, height)``.

    Parameters
    ----------
    xy : ndarray, shape (n, 2) or (2,)
        Ground points [m].
    width_m, height_m : float
        Map size [m].

    Returns
    -------
    ndarray of bool, shape (n,) or ()
        True for points inside the map.
    """
    pts = np.asarray(xy, dtype=np.float64)
    x = pts[..., 0]
    y = pts[..., 1]
    return (x >= 0.0) & (x < width_m) & (y >= 0.0) & (y < height_m)


@dataclass(frozen=True)
class TargetStepResult:
    """What one :meth:`TargetField.step` changed."""

    #: Time after the step [s].
    t_s: float
    #: Indices of targets that left the map during this step (now removed).
    removed: tuple[int, ...]


@dataclass
class TargetField:
    """The mutable state of every target in a run: time, positions, which are alive.

    Parameters
    ----------
    specs : sequence of TargetSpec
        The ``n`` targets, in scenario order (their index is their identity).
    width_m, height_m : float
        Map size [m]; a target outside ``[0, width) x [0, height)`` is removed.
    """

    specs: tuple[TargetSpec, ...]
    width_m: float
    height_m: float
    #: Current time [s].
    t_s: float = 0.0
    #: Current ground positions [m]; a removed target keeps its last in-map position (its exit
    #: point as far as the tick rate resolves it), which is where the paper's Fig. 7 draws the
    #: final '+'; an array, shape ``(n, 2)``.
    positions: NDArray[np.float64] = field(init=False)
    #: False once a target has left the map; an array of bool, shape ``(n,)``.
    alive: NDArray[np.bool_] = field(init=False)

    def __post_init__(self) -> None:
        self.specs = tuple(self.specs)
        self.positions = positions_at(self.specs, self.t_s)
        self.alive = np.asarray(
            inside_map(self.positions, self.width_m, self.height_m), dtype=bool
        ).reshape(len(self.specs))

    @property
    def n(self) -> int:
        """Number of targets, alive or not."""
        return len(self.specs)

    def step(self, dt_s: float) -> TargetStepResult:
        """Advance every live target by ``dt_s`` seconds and remove those that left.

        Parameters
        ----------
        dt_s : float
            Time step [s], ``>= 0``.

        Returns
        -------
        TargetStepResult
            The new time and the indices removed in this step.
        """
        if dt_s < 0.0:
            raise ValueError(f"dt_s: must be >= 0, got {dt_s!r}")
        return self.advance_to(self.t_s + dt_s)

    def advance_to(self, t_s: float) -> TargetStepResult:
        """Move the targets to their positions at absolute time ``t_s`` [s].

        Parameters
        ----------
        t_s : float
            New time [s], not before the current one.

        Returns
        -------
        TargetStepResult
            The new time and the indices removed on the way.
        """
        if t_s < self.t_s:
            raise ValueError(f"t_s: must not go back in time ({t_s!r} < {self.t_s!r})")
        new_pos = positions_at(self.specs, t_s)
        inside = np.asarray(inside_map(new_pos, self.width_m, self.height_m), dtype=bool)
        inside = inside.reshape(self.n)
        removed = np.flatnonzero(self.alive & ~inside)
        still = self.alive & inside
        self.positions[still] = new_pos[still]
        self.alive = still
        self.t_s = t_s
        return TargetStepResult(t_s=t_s, removed=tuple(int(k) for k in removed))

    def live_indices(self) -> NDArray[np.intp]:
        """Indices ``(k,)`` of the targets still on the map."""
        return np.flatnonzero(self.alive)
