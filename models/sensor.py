"""Altitude-dependent Gaussian ground sensor (paper Section 6.2; README, "The planner": sensor).

A nadir camera with field of view ``fov`` at altitude ``h`` above the ground sees a disc
of radius ``r(h) = h tan(fov/2)``, optionally capped by ``max_radius_m``. It yields soft
scores per cell of the evidence map:

- negative score of a visible cell at ground distance ``d`` from the nadir point,
  ``s_f = mF_max(h) exp(-d^2 / (2 sigma^2))`` with ``sigma = r(h)``;
- positive score of the cells within ``3 sigma_pos(h)`` of a target's position estimate,
  ``s_t = mT_max(h) exp(-d_e^2 / (2 sigma^2)) exp(-|cell - estimate|^2 / (2 sigma_pos^2))``
  (``d_e``: ground distance of the estimate from nadir), with ``s_f = 0`` there.

``mT_max = mt_factor q(h)`` and ``mF_max = mf_factor q(h)`` where ``q(h)`` is the
Johnson-criteria target transfer probability function (TTPF) of the number of pixels
across a target, ``n(h) = target_size / GSD(h)``:
``q = (n/n50)^E / (1 + (n/n50)^E)``, ``E = 2.7 + 0.7 n/n50``. The TTPF form and the
exponent are those of the US Army NVESD models (Vollmerhausen and Driggers, "Analysis of
Sampled Imaging Systems", SPIE 2000); the default ``n50 = 8`` pixels is Johnson's
recognition criterion of 4 line pairs. With the defaults (1920 pixels across a 90 deg
field of view, 2.5 m targets) ``q(100 m) = 0.995``, ``q(200 m) = 0.82``,
``q(300 m) = 0.5``, ``q(400 m) = 0.28``.

Pure numpy; no PyBullet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavsim.models.compiled import warmed
from uavsim.models.grid import Grid, Window, bounding_window
from uavsim.models.options import check_bounds, check_choice

#: How a visible target in the footprint is detected (see :class:`SensorParams`).
DETECTION_MODELS = ("certain", "ttpf")


@dataclass(frozen=True)
class SensorParams:
    """Parameters of the nadir camera and its score model."""

    #: Full field of view [deg], in (0, 180).
    fov_deg: float = 90.0
    #: Cap on the footprint's ground radius [m]; ``None`` for no cap.
    max_radius_m: float | None = None
    #: Pixels across the field of view [-].
    pixels: int = 1920
    #: Critical dimension of a target [m].
    target_size_m: float = 2.5
    #: Pixels across a target for a 50 % task probability [-].
    n50_pixels: float = 8.0
    #: Maximum positive score at perfect image quality [-] (paper: 0.7).
    mt_factor: float = 0.7
    #: Maximum negative score at perfect image quality [-] (paper: 0.3).
    mf_factor: float = 0.3
    #: Standard deviation of the position estimate at the reference altitude [m].
    sigma_pos_ref_m: float = 1.0
    #: Reference altitude of ``sigma_pos_ref_m`` [m]; the deviation grows linearly with altitude
    #: (it scales with the ground sample distance).
    sigma_pos_ref_altitude_m: float = 100.0
    #: Expected false detections per observation [1/tick]; 0 means none.
    false_detection_rate: float = 0.0
    #: ``"certain"`` (the paper: every visible target in the footprint is detected) or ``"ttpf"``:
    #: a visible target is detected with probability ``q(h)``, the Johnson-criteria task
    #: probability, so a higher, wider view also misses more.
    detection: str = "certain"

    def __post_init__(self) -> None:
        if not 0.0 < self.fov_deg < 180.0:
            raise ValueError(f"fov_deg: must be in (0, 180), got {self.fov_deg!r}")
        if self.max_radius_m is not None and not self.max_radius_m > 0:
            raise ValueError(f"max_radius_m: must be > 0 or None, got {self.max_radius_m!r}")
        check_bounds(self, pixels=">= 1")
        for name in ("target_size_m", "n50_pixels", "sigma_pos_ref_m", "sigma_pos_ref_altitude_m"):
            value = getattr(self, name)
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"{name}: must be a positive finite number, got {value!r}")
        for name in ("mt_factor", "mf_factor"):
            value = getattr(self, name)
            if not 0.0 <= value < 1.0:
                raise ValueError(f"{name}: must be in [0, 1), got {value!r}")
        check_choice(self, "detection", DETECTION_MODELS)
        check_bounds(self, false_detection_rate=">= 0")

    @property
    def half_fov_rad(self) -> float:
        """Half the field of view [rad]."""
        return math.radians(self.fov_deg) / 2.0


def _check_altitude(altitude_m: float) -> float:
    h = float(altitude_m)
    if not (h > 0 and math.isfinite(h)):
        raise ValueError(f"altitude_m: must be a positive finite number, got {altitude_m!r}")
    return h


def footprint_radius(altitude_m: float, params: SensorParams) -> float:
    """Ground radius of the footprint ``r(h) = h tan(fov/2)``, capped [m]."""
    h = _check_altitude(altitude_m)
    # Rounded to a nanometre so that tan(45 deg) = 0.9999999999999999 does not shave
    # the cells at exactly the nominal radius off the footprint.
    radius = round(h * math.tan(params.half_fov_rad), 9)
    if params.max_radius_m is not None:
        radius = min(radius, params.max_radius_m)
    return radius


def ground_sample_distance(altitude_m: float, params: SensorParams) -> float:
    """Ground sample distance ``GSD(h) = 2 h tan(fov/2) / pixels`` [m/pixel]."""
    h = _check_altitude(altitude_m)
    return 2.0 * h * math.tan(params.half_fov_rad) / params.pixels


def image_quality(altitude_m: float, params: SensorParams) -> float:
    """Johnson TTPF image-quality factor ``q(h)`` in [0, 1] (falls with altitude)."""
    n = params.target_size_m / ground_sample_distance(altitude_m, params)
    ratio = n / params.n50_pixels
    exponent = 2.7 + 0.7 * ratio
    # ratio**E overflows for very low altitudes; q is 1 to double precision there.
    log_term = exponent * math.log(ratio)
    if log_term > 700.0:
        return 1.0
    power = math.exp(log_term)
    return power / (1.0 + power)


def max_scores(altitude_m: float, params: SensorParams) -> tuple[float, float]:
    """``(mT_max(h), mF_max(h))``: the peak positive and negative scores [-]."""
    q = image_quality(altitude_m, params)
    return params.mt_factor * q, params.mf_factor * q


def detection_probability(altitude_m: float, params: SensorParams) -> float:
    """Probability that a visible target in the footprint is detected [-]."""
    if params.detection == "ttpf":
        return image_quality(altitude_m, params)
    return 1.0


def position_sigma(altitude_m: float, params: SensorParams) -> float:
    """Standard deviation of a target position estimate ``sigma_pos(h)`` [m]."""
    h = _check_altitude(altitude_m)
    return params.sigma_pos_ref_m * h / params.sigma_pos_ref_altitude_m


#: The "all visible" mask of the score kernel (an empty mask).
_ALL_VISIBLE = np.zeros((0, 0), dtype=bool)


def _kernels() -> Any:
    """:mod:`uavsim.models._sensor_kernels`, imported (numba) and warmed up on first use."""
    from uavsim.models import _sensor_kernels

    return warmed(_sensor_kernels)


@dataclass(frozen=True)
class ScoreWindow:
    """The soft observation of one sensor at one tick, on a block of the grid."""

    #: Block of the grid the arrays cover.
    window: Window
    #: Positive scores in [0, 1); an array, shape ``window.shape``.
    s_t: np.ndarray
    #: Negative scores in [0, 1); zero wherever ``s_t > 0``; an array, shape ``window.shape``.
    s_f: np.ndarray
    #: Cells the sensor observed this tick (inside the footprint and visible, or given a positive
    #: score). The generative process updates only these cells; an array of bool, shape
    #: ``window.shape``.
    observed: np.ndarray
    #: Cells whose centre lies inside the footprint disc, visible or not; an array of bool, shape
    #: ``window.shape``.
    footprint: np.ndarray
    #: Nadir point [m]; an array, shape ``(2,)``.
    nadir_xy: np.ndarray
    #: Footprint radius [m].
    radius_m: float
    #: Grid blocks holding the positive patches (one per detection), for callers that treat the few
    #: positive cells separately.
    positive_windows: tuple[Window, ...] = ()


def observation_scores(
    grid: Grid,
    params: SensorParams,
    nadir_xy: np.ndarray | tuple[float, float],
    altitude_m: float,
    estimates_xy: np.ndarray | None = None,
    visible: np.ndarray | None = None,
) -> ScoreWindow:
    """Score arrays of one observation from nadir point ``nadir_xy`` at ``altitude_m``.

    Parameters
    ----------
    grid : Grid
        The map grid.
    params : SensorParams
        Sensor parameters.
    nadir_xy : array_like, shape (2,)
        Ground point below the camera [m].
    altitude_m : float
        Camera height above the ground [m], ``> 0``.
    estimates_xy : ndarray, shape (k, 2), optional
        Position estimates of the detected targets [m].
    visible : ndarray of bool, shape grid.window(nadir_xy, r).shape, optional
        Cells of the footprint window that the camera sees (not hidden by occluders);
        ``None`` means all visible.

    Returns
    -------
    ScoreWindow
        Covers the footprint window, grown to hold every positive patch. Cells of the
        footprint within ``max(3 sigma_pos, half a cell diagonal)`` of an estimate get a
        positive score (the second bound makes sure the estimate's own cell always
        does); the spread used in the score is ``max(sigma_pos(h), cell / 2)``.

    Raises
    ------
    ValueError
        On a bad altitude or arrays of the wrong shape (the message names the argument).
    """
    nadir = np.asarray(nadir_xy, dtype=float).reshape(-1)
    if nadir.shape != (2,) or not np.all(np.isfinite(nadir)):
        raise ValueError(f"nadir_xy: expected 2 finite numbers, got {nadir_xy!r}")
    radius = footprint_radius(altitude_m, params)
    mt_max, mf_max = max_scores(altitude_m, params)
    sigma = radius
    # A spread narrower than half a cell would score an estimate that falls between
    # cell centres far below mT_max, so the score's spread never goes below that.
    sigma_pos = max(position_sigma(altitude_m, params), 0.5 * grid.cell_m)
    foot_win = grid.window(nadir, radius)

    if estimates_xy is None:
        estimates = np.zeros((0, 2))
    else:
        estimates = np.asarray(estimates_xy, dtype=float)
        if estimates.ndim != 2 or estimates.shape[1] != 2:
            raise ValueError(f"estimates_xy: expected shape (k, 2), got {estimates.shape}")
    if visible is not None:
        visible = np.asarray(visible, dtype=bool)
        if visible.shape != foot_win.shape:
            raise ValueError(
                f"visible: expected shape {foot_win.shape} (the footprint window), "
                f"got {visible.shape}"
            )

    patch_radius = max(3.0 * sigma_pos, grid.cell_m * math.sqrt(0.5))
    patches = [grid.window(est, patch_radius) for est in estimates]
    win = bounding_window([foot_win, *patches])

    dx, dy = grid.window_offsets(nadir, win)
    inv_two_sigma2 = 1.0 / (2.0 * sigma * sigma)
    gx = np.exp(-(dx * dx) * inv_two_sigma2)
    gy = np.exp(-(dy * dy) * inv_two_sigma2)
    # exp(-d^2 / 2 sigma^2) is separable: an outer product of two 1-D Gaussians. The
    # footprint (dy^2 + dx^2 <= r^2), the cells seen and s_f = mF_max gy gx on them come
    # from one compiled pass over the window (models._sensor_kernels).
    if visible is not None and not foot_win.is_empty:
        mask = np.require(visible, dtype=bool, requirements=["C", "W"])
        oi, oj = foot_win.i0 - win.i0, foot_win.j0 - win.j0
    else:
        mask, oi, oj = _ALL_VISIBLE, 0, 0
    footprint, seen, s_f = _kernels().footprint_scores(
        dy * dy, dx * dx, radius * radius, mf_max * gy, gx, mask, oi, oj
    )
    s_t = np.zeros(win.shape)

    inv_two_sp2 = 1.0 / (2.0 * sigma_pos * sigma_pos)
    for est, patch in zip(estimates, patches, strict=True):
        if patch.is_empty:
            continue
        d_e2 = float(np.sum((est - nadir) ** 2))
        peak = mt_max * math.exp(-d_e2 * inv_two_sigma2)
        px, py = grid.window_offsets(est, patch)
        near = (py[:, None] ** 2 + px[None, :] ** 2) <= patch_radius * patch_radius
        values = np.where(
            near,
            peak
            * np.exp(-(py[:, None] ** 2) * inv_two_sp2)
            * np.exp(-(px[None, :] ** 2) * inv_two_sp2),
            0.0,
        )
        rows = slice(patch.i0 - win.i0, patch.i1 - win.i0)
        cols = slice(patch.j0 - win.j0, patch.j1 - win.j0)
        # Two overlapping detections: keep the stronger score (one target per cell).
        np.maximum(s_t[rows, cols], values, out=s_t[rows, cols])
    live_patches = tuple(p for p in patches if not p.is_empty)
    if live_patches:
        # Positive evidence only inside the footprint: outside it the sensor observes
        # nothing, and the posterior must keep the prior there (step 5 of a tick). Only the
        # patches can hold positive scores (each step below is idempotent, so
        # overlapping patches are fine).
        observed = seen.copy()
        for patch in live_patches:
            block = (slice(patch.i0 - win.i0, patch.i1 - win.i0),
                     slice(patch.j0 - win.j0, patch.j1 - win.j0))  # fmt: skip
            s_t[block] *= footprint[block]
            positive = s_t[block] > 0.0
            s_f[block][positive] = 0.0
            observed[block] |= positive
    else:
        observed = seen
    footprint.setflags(write=False)
    observed.setflags(write=False)
    return ScoreWindow(
        window=win,
        s_t=s_t,
        s_f=s_f,
        observed=observed,
        footprint=footprint,
        nadir_xy=nadir,
        radius_m=radius,
        positive_windows=live_patches,
    )
