"""Summary statistics of repeated measurements.

Benchmarks and studies summarise a sample by its median and quartiles (:func:`spread`:
linear interpolation between order statistics, numpy's default). Sweep summaries give
the median over missions with a percentile-bootstrap 95 % interval
(:func:`median_interval`) and, for every two planners, their paired differences on the
same missions: the mean difference with its bootstrap interval and the two-sided
Wilcoxon signed-rank p (:func:`paired_rows`). Missing values (``None``, empty text,
NaN) are always left out; the bootstrap's generator is seeded, so a summary of the same
rows is the same.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "PAIRED_METRICS",
    "Interval",
    "Spread",
    "arms_by_scenario",
    "bootstrap_interval",
    "group_table",
    "median_interval",
    "mission_of",
    "numbers",
    "paired_differences",
    "paired_rows",
    "paired_table",
    "spread",
    "wilcoxon_p",
]


@dataclass(frozen=True)
class Spread:
    """Median and quartiles of a sample.

    Attributes
    ----------
    median, q25, q75 : float
        NaN for an empty sample.
    """

    median: float
    q25: float
    q75: float
    #: Values in the sample (missing ones left out).
    n: int


def numbers(values: Iterable[Any]) -> np.ndarray:
    """The finite numbers among ``values`` (``None``, ``""``, text and NaN left out)."""
    out = []
    for v in values:
        if v is None or v == "" or isinstance(v, bool):
            continue
        try:
            x = float(v)
        except (TypeError, ValueError):
            continue
        if math.isfinite(x):
            out.append(x)
    return np.array(out, dtype=float)


def spread(values: Iterable[Any]) -> Spread:
    """Median, 25th and 75th percentiles of the finite numbers among ``values``."""
    x = numbers(values)
    if x.size == 0:
        return Spread(math.nan, math.nan, math.nan, 0)
    q25, med, q75 = np.percentile(x, [25, 50, 75])
    return Spread(float(med), float(q25), float(q75), int(x.size))


# ---------------------------------------------------------------------------------------
# Intervals and paired comparisons (sweep summaries)
# ---------------------------------------------------------------------------------------

#: Bootstrap resamples of every interval.
N_BOOTSTRAP = 2000
#: Seed of the bootstrap's generator: summaries of the same rows are identical.
BOOTSTRAP_SEED = 20240601
#: Metrics compared pairwise between planners in sweep summaries, with their headers.
PAIRED_METRICS: dict[str, str] = {
    "target_hold_fraction": "target hold [-]",
    "mean_idleness_s": "mean idle [s]",
    "coverage_fraction": "coverage [-]",
    "detection_latency_s": "det. latency [s]",
}


@dataclass(frozen=True)
class Interval:
    """A statistic with its bootstrap 95 % interval.

    Attributes
    ----------
    lo, hi : float
        2.5th and 97.5th percentiles of the statistic over bootstrap resamples (equal to
        ``value`` for a single value).
    """

    #: The statistic on the sample (NaN for an empty sample).
    value: float
    lo: float
    hi: float
    #: Values in the sample.
    n: int


def bootstrap_interval(
    values: Iterable[Any],
    statistic: str = "median",
    *,
    n_boot: int = N_BOOTSTRAP,
    seed: int = BOOTSTRAP_SEED,
) -> Interval:
    """Percentile bootstrap 95 % interval of the median or the mean of a sample.

    Parameters
    ----------
    values : iterable
        The sample; missing values are left out (:func:`numbers`).
    statistic : {"median", "mean"}
    n_boot : int
        Resamples (with replacement, of the sample's size).
    seed : int
        Seed of the resampling generator (so the interval is reproducible).
    """
    x = numbers(values)
    statistics: dict[str, Callable[..., Any]] = {"median": np.median, "mean": np.mean}
    fn = statistics.get(statistic)
    if fn is None:
        raise ValueError(f"statistic: must be 'median' or 'mean', got {statistic!r}")
    if x.size == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    value = float(fn(x))
    if x.size == 1:
        return Interval(value, value, value, 1)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, size=(n_boot, x.size))
    boot = fn(x[idx], axis=1)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return Interval(value, float(lo), float(hi), int(x.size))


def median_interval(values: Iterable[Any]) -> Interval:
    """The median with its bootstrap 95 % interval (:func:`bootstrap_interval`)."""
    return bootstrap_interval(values, "median")


def wilcoxon_p(differences: np.ndarray) -> float | None:
    """Two-sided Wilcoxon signed-rank p of paired differences (``scipy.stats.wilcoxon``,
    zero differences dropped); ``None`` when every difference is 0 or none is given."""
    from scipy.stats import wilcoxon

    d = np.asarray(differences, dtype=float)
    d = d[np.isfinite(d)]
    if d.size == 0 or not np.any(d != 0):
        return None
    return float(wilcoxon(d, zero_method="wilcox", alternative="two-sided").pvalue)


def fmt(x: float) -> str:
    """A number in three significant figures or so (``-`` for NaN)."""
    if not math.isfinite(x):
        return "-"
    magnitude = abs(x)
    if magnitude >= 100:
        return f"{x:.0f}"
    if magnitude >= 10:
        return f"{x:.1f}"
    if magnitude >= 1:
        return f"{x:.2f}"
    return f"{x:.3f}"


def arms_by_scenario(
    rows: Sequence[Mapping[str, Any]],
) -> dict[str, dict[str, list[Mapping[str, Any]]]]:
    """scenario -> arm -> rows, in order of appearance.

    The arm is the row's ``arm`` (the planner and the other swept settings, e.g.
    ``planner=efe, altitude=60``) when a sweep wrote one, else its ``planner``.
    """
    out: dict[str, dict[str, list[Mapping[str, Any]]]] = {}
    for row in rows:
        scenario = str(row.get("scenario", ""))
        arm = str(row.get("arm") or row.get("planner", ""))
        out.setdefault(scenario, {}).setdefault(arm, []).append(row)
    return out


def mission_of(row: Mapping[str, Any]) -> str:
    """What a sweep's runs are paired on: the row's ``mission`` (every swept value but the
    planner), else its ``seed``."""
    return str(row.get("mission", row.get("seed", "")))


def paired_differences(
    a: Sequence[Mapping[str, Any]],
    b: Sequence[Mapping[str, Any]],
    metric: str,
    key: Callable[[Mapping[str, Any]], str] = mission_of,
) -> np.ndarray:
    """``a - b`` of a metric on every mission both flew with the metric defined in both,
    in ``a``'s order; missions are told apart by ``key`` (one row per mission each)."""
    by_mission = {key(r): r for r in b}
    diffs = []
    for row in a:
        other = by_mission.get(key(row))
        if other is None:
            continue
        va, vb = numbers([row.get(metric)]), numbers([other.get(metric)])
        if va.size and vb.size:
            diffs.append(float(va[0] - vb[0]))
    return np.array(diffs, dtype=float)


def group_table(rows: Sequence[Mapping[str, Any]], metrics: Mapping[str, str]) -> str:
    """Markdown: per scenario and planner, ``median [lo, hi]`` of each metric.

    ``[lo, hi]`` is the bootstrap 95 % interval of the median; ``(k/n)`` follows a
    metric defined in only ``k`` of the ``n`` runs.
    """
    header = ["scenario", "planner", "n", *metrics.values()]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for scenario, planners in arms_by_scenario(rows).items():
        for planner, group in planners.items():
            cells = [scenario, planner, str(len(group))]
            for key in metrics:
                s = median_interval(row.get(key) for row in group)
                if s.n == 0:
                    cells.append("-")
                    continue
                text = f"{fmt(s.value)} [{fmt(s.lo)}, {fmt(s.hi)}]"
                if s.n < len(group):
                    text += f" ({s.n}/{len(group)})"
                cells.append(text)
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def paired_rows(
    rows: Sequence[Mapping[str, Any]], metrics: Mapping[str, str] | Sequence[str]
) -> list[dict[str, Any]]:
    """Paired differences between every two planners of every scenario.

    Two runs are a pair when they have the same ``scenario`` and ``mission`` (every
    swept value but the planner: the same drawn mission and seed) and a metric defined
    in both.

    Returns
    -------
    list of dict
        One per scenario, metric and pair ``(a, b)`` (``a`` before ``b`` in order of
        appearance): ``n`` pairs, ``mean_diff`` of ``a - b`` with its bootstrap 95 %
        interval ``lo``, ``hi``, ``median_diff``, ``a_greater`` (share of pairs where
        ``a > b``), ``a_less`` and ``wilcoxon_p`` (``None`` when every difference is 0).
    """
    out: list[dict[str, Any]] = []
    for scenario, planners in arms_by_scenario(rows).items():
        names = list(planners)
        # one row per mission (the last, as before)
        unique = {p: list({mission_of(r): r for r in g}.values()) for p, g in planners.items()}
        for metric in metrics:
            for ia, a in enumerate(names):
                for b in names[ia + 1 :]:
                    d = paired_differences(unique[a], unique[b], metric)
                    if not d.size:
                        continue
                    mean = bootstrap_interval(d, "mean")
                    p = wilcoxon_p(d)
                    out.append(
                        {
                            "scenario": scenario,
                            "metric": metric,
                            "a": a,
                            "b": b,
                            "n": int(d.size),
                            "mean_diff": mean.value,
                            "lo": mean.lo,
                            "hi": mean.hi,
                            "median_diff": float(np.median(d)),
                            "a_greater": float(np.mean(d > 0)),
                            "a_less": float(np.mean(d < 0)),
                            "wilcoxon_p": p,
                        }
                    )
    return out


def paired_table(pairs: Sequence[Mapping[str, Any]]) -> str:
    """Markdown of :func:`paired_rows`: one line per scenario, metric and pair."""
    header = ["scenario", "metric", "A - B", "n", "mean [95 % CI]", "A > B", "A < B", "p"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in pairs:
        p = r["wilcoxon_p"]
        lines.append(
            "| "
            + " | ".join(
                [
                    str(r["scenario"]),
                    str(r["metric"]),
                    f"{r['a']} - {r['b']}",
                    str(r["n"]),
                    f"{fmt(r['mean_diff'])} [{fmt(r['lo'])}, {fmt(r['hi'])}]",
                    f"{r['a_greater']:.2f}",
                    f"{r['a_less']:.2f}",
                    "-" if p is None else f"{p:.2g}",
                ]
            )
            + " |"
        )
    return "\n".join(lines) + "\n"
