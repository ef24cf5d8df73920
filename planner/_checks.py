"""Input validation shared by the public planner functions.

Every check raises ``ValueError`` whose message starts with the argument's name.
"""

from __future__ import annotations

import numpy as np

#: Slack allowed on ``m_t + m_f <= 1`` for rounding.
MASS_SUM_TOL = 1e-9

TOPOLOGIES = ("square", "hex")


def as_float_array(name: str, value: object, ndim: int | None = None) -> np.ndarray:
    """Return ``value`` as a float64 array (no copy when already one), checked finite."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected an array of numbers ({exc})") from None
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name}: expected a {ndim}-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return arr


def check_unit_interval(name: str, arr: np.ndarray) -> None:
    """Raise unless every element lies in ``[0, 1]``."""
    if arr.size and (arr.min() < 0.0 or arr.max() > 1.0):
        raise ValueError(
            f"{name}: values must lie in [0, 1], got range [{arr.min():g}, {arr.max():g}]"
        )


def check_same_shape(names: tuple[str, ...], arrays: tuple[np.ndarray, ...]) -> None:
    """Raise unless all arrays have the shape of the first."""
    first = arrays[0].shape
    for name, arr in zip(names[1:], arrays[1:], strict=True):
        if arr.shape != first:
            raise ValueError(f"{name}: shape {arr.shape} differs from {names[0]} shape {first}")


def check_masses(
    m_t: object, m_f: object, ndim: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Validate a pair of basic belief arrays; return them as float64 arrays."""
    mt = as_float_array("m_t", m_t, ndim)
    mf = as_float_array("m_f", m_f, ndim)
    check_same_shape(("m_t", "m_f"), (mt, mf))
    check_unit_interval("m_t", mt)
    check_unit_interval("m_f", mf)
    if mt.size:
        excess = float(np.max(mt + mf))
        if excess > 1.0 + MASS_SUM_TOL:
            raise ValueError(f"m_t + m_f: must be <= 1 in every cell, got up to {excess:.12g}")
    return mt, mf


def check_score(name: str, score: object, shape: tuple[int, ...]) -> np.ndarray:
    """Validate a sensor score array of the given shape with values in ``[0, 1)``."""
    arr = as_float_array(name, score)
    if arr.shape != shape:
        raise ValueError(f"{name}: shape {arr.shape} differs from m_t shape {shape}")
    check_unit_interval(name, arr)
    if arr.size and arr.max() >= 1.0:
        raise ValueError(f"{name}: scores must be < 1 (a score of 1 is total certainty)")
    return arr


def check_topology(topology: object) -> str:
    """Return the topology name or raise naming the argument."""
    if topology not in TOPOLOGIES:
        raise ValueError(f"topology: must be one of {TOPOLOGIES}, got {topology!r}")
    return str(topology)
