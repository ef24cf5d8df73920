"""Snapshots of a mission for its replay: a bounded, downsampled record kept in memory.

:class:`SnapshotRecorder` is fed once per planner tick from the mission loop
(:meth:`SnapshotRecorder.add`, pure numpy, a fraction of a millisecond) and writes one
``snapshots.npz`` at the end (:meth:`SnapshotRecorder.save`, atomically);
:func:`load_snapshots` reads it back with validation, for :mod:`uavsim.output.replay`.

What is kept
------------
Frames (at most ``max_frames``, default 600) hold the fused belief ``m_t`` max-pooled to
at most ``max_cells`` (default 320) cells on the long side, each agent's position and
footprint radius, and each target's position (NaN once it has left). A separate, denser
buffer (at most ``max_track_points``, default 6000) holds the agents' positions for the
tracks. When a buffer is full, every other entry is dropped and the recording stride
doubles, so the kept entries stay evenly spaced over the whole mission and memory stays
bounded (about ``max_frames * pooled cells`` bytes for the belief: 33 MB at most for the
paper's 580 x 380 map).

Belief encoding
---------------
The belief is stored as ``uint8`` on a log scale over :data:`BELIEF_DECADES` decades
below 1 (``floor = 10**-BELIEF_DECADES``)::

    code = round(255 * (log10(clip(m, floor, 1)) + D) / D)       D = BELIEF_DECADES
    m    = 10 ** (D * code / 255 - D)                             (code 0: m <= floor)

a relative step of ``10**(D/255) - 1`` (7.5 % for D = 8), below what a colour map shows.

``snapshots.npz`` keys (``f`` frames, ``n`` agents, ``m`` targets, ``k`` track points,
``o`` occluders)::

    format_version   int, 1
    grid_shape       (2,) int      rows, cols of the mission's map
    extent_m         (2,) float    width, height [m]
    belief_decades   float         D of the encoding
    t_s              (f,) float    frame times [s]
    belief_u8        (f, r, c) uint8
    agents_xy        (f, n, 2) float32 [m]
    radii_m          (f, n) float32 footprint radii [m]
    targets_xy       (f, m, 2) float32 [m], NaN once gone
    track_t_s        (k,) float
    track_xy         (k, n, 2) float32 [m]
    occluders        (o, 4) float   center_x, center_y, size_x, size_y [m]
    agent_names      (n,) str
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavsim.errors import UavsimError
from uavsim.output.atomic import atomic_write_bytes

#: File name of the snapshots in a run folder.
SNAPSHOT_FILE = "snapshots.npz"
#: Version of the file layout written by :meth:`SnapshotRecorder.save`.
FORMAT_VERSION = 1
#: Decades below 1 that the uint8 belief encoding spans.
BELIEF_DECADES = 8.0
#: Defaults of :class:`SnapshotRecorder`.
MAX_FRAMES = 600
MAX_CELLS = 320
MAX_TRACK_POINTS = 6000

_KEYS = (
    "format_version",
    "grid_shape",
    "extent_m",
    "belief_decades",
    "t_s",
    "belief_u8",
    "agents_xy",
    "radii_m",
    "targets_xy",
    "track_t_s",
    "track_xy",
    "occluders",
    "agent_names",
)


class SnapshotError(UavsimError, ValueError):
    """A snapshots file is missing or malformed; the message names the file."""


def encode_belief(m: ArrayLike, decades: float = BELIEF_DECADES) -> NDArray[np.uint8]:
    """Belief ``m`` in [0, 1] to ``uint8`` codes on a log scale (module docstring).

    Parameters
    ----------
    m : array_like
        Belief values [-] (NaN counts as 0).
    decades : float
        Decades below 1 mapped to codes 0-255.

    Returns
    -------
    ndarray of uint8, same shape
    """
    floor = np.float32(10.0**-decades)
    x = np.nan_to_num(np.asarray(m, dtype=np.float32), nan=0.0)
    np.clip(x, floor, np.float32(1.0), out=x)
    np.log10(x, out=x)
    x *= np.float32(255.0 / decades)
    x += np.float32(255.0 + 0.5)
    return x.astype(np.uint8)


def decode_belief(codes: ArrayLike, decades: float = BELIEF_DECADES) -> NDArray[np.float32]:
    """``uint8`` codes back to belief values [-] (code 0 gives the floor ``10**-decades``)."""
    c = np.asarray(codes, dtype=np.float32)
    return np.power(np.float32(10.0), c * np.float32(decades / 255.0) - np.float32(decades))


def pool_max(values: NDArray[np.float64], stride: int) -> NDArray[np.float64]:
    """Maximum over ``stride x stride`` blocks (the last blocks may be smaller).

    Parameters
    ----------
    values : ndarray, shape (rows, cols)
    stride : int
        Block side in cells, >= 1.

    Returns
    -------
    ndarray, shape (ceil(rows / stride), ceil(cols / stride))
    """
    if stride == 1:
        return np.array(values, copy=True)
    rows = values[0::stride].copy()
    for k in range(1, stride):
        part = values[k::stride]
        np.maximum(rows[: len(part)], part, out=rows[: len(part)])
    out = rows[:, 0::stride].copy()
    for k in range(1, stride):
        part = rows[:, k::stride]
        np.maximum(out[:, : part.shape[1]], part, out=out[:, : part.shape[1]])
    return out


@dataclass(frozen=True)
class Snapshots:
    """The content of a ``snapshots.npz`` (see the module docstring for shapes)."""

    #: Rows and columns of the mission's map.
    grid_shape: tuple[int, int]
    #: Map width and height [m].
    extent_m: tuple[float, float]
    #: Frame times [s], increasing; an array, shape ``(f,)``.
    t_s: NDArray[np.float64]
    #: Encoded, max-pooled belief (:func:`decode_belief`); an array, shape ``(f, r, c)``.
    belief_u8: NDArray[np.uint8]
    #: Agent positions at each frame [m]; an array, shape ``(f, n, 2)``.
    agents_xy: NDArray[np.float32]
    #: Footprint radii at each frame [m]; an array, shape ``(f, n)``.
    radii_m: NDArray[np.float32]
    #: Target positions at each frame [m]; NaN once a target has left; an array, shape
    #: ``(f, m, 2)``.
    targets_xy: NDArray[np.float32]
    #: Times of the track points [s]; an array, shape ``(k,)``.
    track_t_s: NDArray[np.float64]
    #: Agent positions for the tracks [m]; an array, shape ``(k, n, 2)``.
    track_xy: NDArray[np.float32]
    #: ``center_x, center_y, size_x, size_y`` [m]; an array, shape ``(o, 4)``.
    occluders: NDArray[np.float64]
    #: ``n`` names.
    agent_names: tuple[str, ...]
    #: Decades of the belief encoding.
    belief_decades: float = BELIEF_DECADES

    @property
    def n_frames(self) -> int:
        """Number of frames ``f``."""
        return len(self.t_s)

    def belief(self, frame: int) -> NDArray[np.float32]:
        """Decoded belief of one frame, shape (r, c) [-]."""
        return decode_belief(self.belief_u8[frame], self.belief_decades)


class _Thinning:
    """Bookkeeping of a buffer that keeps every ``stride``-th offered entry and, when
    full, drops every other kept entry and doubles ``stride``."""

    def __init__(self, capacity: int, every: int) -> None:
        self.capacity = capacity
        self.stride = every
        self.count = 0  # entries kept
        self.offered = 0  # calls seen

    def due(self) -> bool:
        return self.offered % self.stride == 0

    def thin(self, arrays: Sequence[NDArray[np.generic]]) -> None:
        n = self.count
        keep = (n + 1) // 2
        for arr in arrays:
            # forward, one entry at a time: entry k takes entry 2k, which is never an
            # entry already overwritten, and no temporary copy of the buffer is made
            for k in range(1, keep):
                arr[k] = arr[2 * k]
        self.count = keep
        self.stride *= 2


class SnapshotRecorder:
    """Keeps a bounded, evenly spaced record of a mission for its replay.

    Parameters
    ----------
    grid_shape : (int, int)
        Rows and columns of the belief map passed to :meth:`add`.
    extent_m : (float, float)
        Map width and height [m].
    every_ticks : int
        Record a frame every this many calls of :meth:`add` (at first; the stride
        doubles whenever ``max_frames`` is reached). >= 1.
    max_frames : int
        Most frames kept, >= 2.
    max_cells : int
        Largest side of the pooled belief [cells], >= 8.
    max_track_points : int
        Most track points kept (one per call at first), >= 2.
    occluders : array_like, shape (o, 4), optional
        ``center_x, center_y, size_x, size_y`` [m], saved with the frames.
    agent_names : sequence of str, optional
        Names for the replay's legend (default ``agent0``, ``agent1``, ...).

    Raises
    ------
    ValueError
        A parameter out of range; the message names it.
    """

    def __init__(
        self,
        grid_shape: tuple[int, int],
        extent_m: tuple[float, float],
        *,
        every_ticks: int = 1,
        max_frames: int = MAX_FRAMES,
        max_cells: int = MAX_CELLS,
        max_track_points: int = MAX_TRACK_POINTS,
        occluders: ArrayLike = (),
        agent_names: Sequence[str] | None = None,
    ) -> None:
        shape = tuple(int(v) for v in grid_shape)
        if len(shape) != 2 or min(shape) < 1:
            raise ValueError(f"grid_shape: expected (rows, cols) >= 1, got {grid_shape!r}")
        ext = tuple(float(v) for v in extent_m)
        if len(ext) != 2 or not all(np.isfinite(ext)) or min(ext) <= 0:
            raise ValueError(f"extent_m: expected (width, height) > 0, got {extent_m!r}")
        for name, value, low in (
            ("every_ticks", every_ticks, 1),
            ("max_frames", max_frames, 2),
            ("max_cells", max_cells, 8),
            ("max_track_points", max_track_points, 2),
        ):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
                raise ValueError(f"{name}: must be an integer >= {low}, got {value!r}")
        occ = np.asarray(occluders, dtype=float)
        occ = np.zeros((0, 4)) if occ.size == 0 else occ
        if occ.ndim != 2 or occ.shape[1] != 4 or not np.all(np.isfinite(occ)):
            raise ValueError(
                f"occluders: expected finite rows (center_x, center_y, size_x, size_y), "
                f"got shape {occ.shape}"
            )
        self.grid_shape: tuple[int, int] = (shape[0], shape[1])
        self.extent_m: tuple[float, float] = (ext[0], ext[1])
        self.occluders = occ.copy()
        self.agent_names = None if agent_names is None else tuple(str(n) for n in agent_names)
        self.stride_cells = max(1, -(-max(shape) // int(max_cells)))
        self.pooled_shape = (
            -(-shape[0] // self.stride_cells),
            -(-shape[1] // self.stride_cells),
        )
        self._frames = _Thinning(int(max_frames), int(every_ticks))
        self._track = _Thinning(int(max_track_points), 1)
        self._n_agents: int | None = None
        self._n_targets: int | None = None
        self._last_t = -np.inf
        self._belief = np.empty((0,), dtype=np.uint8)

    # ------------------------------------------------------------------ state
    @property
    def n_frames(self) -> int:
        """Frames kept so far."""
        return self._frames.count

    @property
    def frame_stride(self) -> int:
        """Calls of :meth:`add` between two recorded frames, now."""
        return self._frames.stride

    @property
    def nbytes(self) -> int:
        """Bytes held by the buffers (allocated at the first :meth:`add`)."""
        if self._n_agents is None:
            return 0
        arrays = (
            self._belief,
            self._t,
            self._agents,
            self._radii,
            self._targets,
            self._track_t,
            self._track_xy,
        )
        return int(sum(a.nbytes for a in arrays))

    def _allocate(self, n: int, m: int) -> None:
        f = self._frames.capacity
        k = self._track.capacity
        r, c = self.pooled_shape
        self._n_agents, self._n_targets = n, m
        self._belief = np.zeros((f, r, c), dtype=np.uint8)
        self._t = np.zeros(f)
        self._agents = np.zeros((f, n, 2), dtype=np.float32)
        self._radii = np.zeros((f, n), dtype=np.float32)
        self._targets = np.zeros((f, m, 2), dtype=np.float32)
        self._track_t = np.zeros(k)
        self._track_xy = np.zeros((k, n, 2), dtype=np.float32)
        if self.agent_names is None:
            self.agent_names = tuple(f"agent{i}" for i in range(n))
        elif len(self.agent_names) != n:
            raise ValueError(
                f"agent_names: {len(self.agent_names)} names for {n} agents in agents_xy"
            )

    # -------------------------------------------------------------------- add
    def add(
        self,
        t_s: float,
        m_t: NDArray[np.float64],
        agents_xy: ArrayLike,
        radii_m: ArrayLike,
        targets_xy: ArrayLike,
        *,
        force: bool = False,
    ) -> bool:
        """Offer the state after one tick; a frame is kept when due (or ``force``).

        Parameters
        ----------
        t_s : float
            Simulated time [s], increasing from call to call.
        m_t : ndarray, shape grid_shape
            Fused belief [-] (read, not kept: a pooled, encoded copy is stored).
        agents_xy : array_like, shape (n, 2)
            Agent positions [m]; ``n`` fixed by the first call.
        radii_m : array_like, shape (n,)
            Footprint radii [m].
        targets_xy : array_like, shape (m, 2)
            Target positions [m], NaN rows for targets that have left; ``m`` fixed.
        force : bool
            Keep this frame even when it is not due (e.g. the mission's last tick).

        Returns
        -------
        bool
            Whether a frame was kept.

        Raises
        ------
        ValueError
            Wrong shapes or a time that does not increase; the message names the
            argument.
        """
        agents = np.asarray(agents_xy, dtype=np.float32)
        targets = np.asarray(targets_xy, dtype=np.float32)
        if targets.size == 0:
            targets = targets.reshape(0, 2)
        if agents.ndim != 2 or agents.shape[1] != 2:
            raise ValueError(f"agents_xy: expected shape (n, 2), got {agents.shape}")
        if targets.ndim != 2 or targets.shape[1] != 2:
            raise ValueError(f"targets_xy: expected shape (m, 2), got {targets.shape}")
        if self._n_agents is None:
            self._allocate(agents.shape[0], targets.shape[0])
        if agents.shape[0] != self._n_agents:
            raise ValueError(
                f"agents_xy: expected {self._n_agents} agents as in the first call, "
                f"got {agents.shape[0]}"
            )
        if targets.shape[0] != self._n_targets:
            raise ValueError(
                f"targets_xy: expected {self._n_targets} targets as in the first call, "
                f"got {targets.shape[0]}"
            )
        radii = np.asarray(radii_m, dtype=np.float32).reshape(-1)
        if radii.shape != (agents.shape[0],):
            raise ValueError(f"radii_m: expected shape ({agents.shape[0]},), got {radii.shape}")
        t = float(t_s)
        if not t > self._last_t:
            raise ValueError(f"t_s: must increase from call to call, got {t} after {self._last_t}")
        # tracks: every call, thinned when full
        track = self._track
        if track.due():
            if track.count == track.capacity:
                track.thin((self._track_t, self._track_xy))
            if track.due():
                self._track_t[track.count] = t
                self._track_xy[track.count] = agents
                track.count += 1
        track.offered += 1
        frames = self._frames
        kept = False
        if frames.due() or force:
            if np.shape(m_t) != self.grid_shape:
                raise ValueError(f"m_t: expected shape {self.grid_shape}, got {np.shape(m_t)}")
            if frames.count == frames.capacity:
                frames.thin((self._belief, self._t, self._agents, self._radii, self._targets))
            if frames.due() or force:
                k = frames.count
                pooled = pool_max(np.asarray(m_t), self.stride_cells)
                self._belief[k] = encode_belief(pooled)
                self._t[k] = t
                self._agents[k] = agents
                self._radii[k] = radii
                self._targets[k] = targets
                frames.count += 1
                kept = True
        frames.offered += 1
        self._last_t = t
        return kept

    # ------------------------------------------------------------------- save
    def snapshots(self) -> Snapshots:
        """The record so far as :class:`Snapshots` (copies)."""
        if self._n_agents is None:
            raise ValueError("snapshots: nothing recorded yet (add() was never called)")
        f, k = self._frames.count, self._track.count
        return Snapshots(
            grid_shape=self.grid_shape,
            extent_m=self.extent_m,
            t_s=self._t[:f].copy(),
            belief_u8=self._belief[:f].copy(),
            agents_xy=self._agents[:f].copy(),
            radii_m=self._radii[:f].copy(),
            targets_xy=self._targets[:f].copy(),
            track_t_s=self._track_t[:k].copy(),
            track_xy=self._track_xy[:k].copy(),
            occluders=self.occluders.copy(),
            agent_names=tuple(self.agent_names or ()),
        )

    def save(self, path: str | Path) -> Path:
        """Write ``snapshots.npz`` (compressed) atomically.

        Parameters
        ----------
        path : str or Path
            The file, or a folder (then ``folder/snapshots.npz``).

        Returns
        -------
        Path
            The file written.
        """
        final = Path(path)
        if final.is_dir():
            final = final / SNAPSHOT_FILE
        snap = self.snapshots()
        buffer = io.BytesIO()
        np.savez_compressed(
            buffer,
            format_version=np.array(FORMAT_VERSION),
            grid_shape=np.array(snap.grid_shape, dtype=np.int64),
            extent_m=np.array(snap.extent_m),
            belief_decades=np.array(snap.belief_decades),
            t_s=snap.t_s,
            belief_u8=snap.belief_u8,
            agents_xy=snap.agents_xy,
            radii_m=snap.radii_m,
            targets_xy=snap.targets_xy,
            track_t_s=snap.track_t_s,
            track_xy=snap.track_xy,
            occluders=snap.occluders,
            agent_names=np.array(snap.agent_names, dtype=str),
        )
        return atomic_write_bytes(final, buffer.getvalue())


def load_snapshots(path: str | Path) -> Snapshots:
    """Read a ``snapshots.npz`` written by :meth:`SnapshotRecorder.save`, with checks.

    Parameters
    ----------
    path : str or Path
        The file, or a run folder holding ``snapshots.npz``.

    Returns
    -------
    Snapshots

    Raises
    ------
    SnapshotError
        The file is missing, not an npz, lacks keys, or has inconsistent shapes; the
        message names the file.
    """
    file = Path(path)
    if file.is_dir():
        file = file / SNAPSHOT_FILE
    if not file.is_file():
        raise SnapshotError(f"{file}: no such file (a run records it with [output] replay = true)")

    def bad(why: str) -> SnapshotError:
        return SnapshotError(f"{file}: not a valid snapshots file ({why})")

    if not zipfile.is_zipfile(file):
        raise bad("not an npz archive")
    try:
        with np.load(file, allow_pickle=False) as npz:
            missing = [k for k in _KEYS if k not in npz.files]
            if missing:
                raise bad(f"missing {', '.join(missing)}")
            data = {k: npz[k] for k in _KEYS}
    except SnapshotError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise bad(str(exc) or type(exc).__name__) from None
    if int(data["format_version"]) != FORMAT_VERSION:
        raise bad(f"format_version {int(data['format_version'])}, expected {FORMAT_VERSION}")
    t = np.asarray(data["t_s"], dtype=float)
    belief = data["belief_u8"]
    agents = data["agents_xy"]
    f = len(t)
    if t.ndim != 1 or f == 0:
        raise bad("t_s: no frames")
    if np.any(np.diff(t) <= 0):
        raise bad("t_s: times must increase")
    if belief.dtype != np.uint8 or belief.ndim != 3 or belief.shape[0] != f:
        raise bad(f"belief_u8: expected uint8 of shape ({f}, r, c), got {belief.shape}")
    if agents.ndim != 3 or agents.shape[0] != f or agents.shape[2] != 2:
        raise bad(f"agents_xy: expected shape ({f}, n, 2), got {agents.shape}")
    n = agents.shape[1]
    checks = {
        "radii_m": (f, n),
        "targets_xy": (f, None, 2),
        "track_xy": (None, n, 2),
        "occluders": (None, 4),
        "agent_names": (n,),
        "grid_shape": (2,),
        "extent_m": (2,),
    }
    for key, shape in checks.items():
        got = data[key].shape
        if len(got) != len(shape) or any(
            s is not None and s != g for s, g in zip(shape, got, strict=True)
        ):
            raise bad(f"{key}: shape {got} does not fit {f} frames of {n} agents")
    if len(data["track_t_s"]) != len(data["track_xy"]):
        raise bad("track_t_s: length differs from track_xy")
    extent = np.asarray(data["extent_m"], dtype=float)
    if not np.all(np.isfinite(extent)) or np.any(extent <= 0):
        raise bad("extent_m: must be finite numbers > 0")
    return Snapshots(
        grid_shape=(int(data["grid_shape"][0]), int(data["grid_shape"][1])),
        extent_m=(float(extent[0]), float(extent[1])),
        t_s=t,
        belief_u8=belief,
        agents_xy=agents.astype(np.float32, copy=False),
        radii_m=data["radii_m"].astype(np.float32, copy=False),
        targets_xy=data["targets_xy"].astype(np.float32, copy=False),
        track_t_s=np.asarray(data["track_t_s"], dtype=float),
        track_xy=data["track_xy"].astype(np.float32, copy=False),
        occluders=np.asarray(data["occluders"], dtype=float),
        agent_names=tuple(str(s) for s in data["agent_names"]),
        belief_decades=float(data["belief_decades"]),
    )
