"""The trade-off between target hold and mean idleness: each arm's point (median and
bootstrap 95 % interval of each, over the same missions), which points of ``efe``'s knob
dominate another planner's, and the figure of hold against idleness.

Shared by ``uavsim pareto`` (:mod:`uavsim.experiments.pareto`: the knob's curve beside
every other planner) and the sweep's summary (:mod:`uavsim.experiments.sweep.summarise`:
one point per planner and family, ``figures/FAMILY_hold_vs_idleness.png``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavsim.experiments.stats import Interval, median_interval
from uavsim.output.atomic import atomic_save_figure

__all__ = ["HOLD", "IDLE", "KNOB", "ParetoPoint", "pareto_points", "plot_pareto"]

#: The planner whose knob is swept, and its option.
KNOB = ("efe", "priority")
#: The two metrics of the trade-off (``metrics.json`` keys).
HOLD, IDLE = "target_hold_fraction", "mean_idleness_s"


@dataclass(frozen=True)
class ParetoPoint:
    """One arm's point of the trade-off."""

    #: ``"efe, priority=0.5"`` or a planner's name.
    arm: str
    #: The knob's value (``None`` for another planner).
    priority: float | None
    #: Median target hold [-] with its bootstrap 95 % interval.
    hold: Interval
    #: Median mean idleness [s] with its interval.
    idleness: Interval
    #: For another planner: the knob's arm that dominates it, if one does.
    dominated_by: str | None = None


def dominates(a: ParetoPoint, b: ParetoPoint) -> bool:
    """``a`` holds at least as long at no more idleness, and is better in one of them."""
    ha, hb, ia, ib = a.hold.value, b.hold.value, a.idleness.value, b.idleness.value
    if not all(math.isfinite(x) for x in (ha, hb, ia, ib)):
        return False
    return ha >= hb and ia <= ib and (ha > hb or ia < ib)


def pareto_points(
    knob_rows: Sequence[Mapping[str, Any]], planner_rows: Sequence[Mapping[str, Any]]
) -> list[ParetoPoint]:
    """The knob's points (sorted by priority) and the other planners' (in order).

    Parameters
    ----------
    knob_rows : sequence of mapping
        Results rows of the knob's sweep (``priority`` and the metrics).
    planner_rows : sequence of mapping
        Results rows of the other planners' sweep (``planner`` and the metrics).
    """
    by_priority: dict[float, list[Mapping[str, Any]]] = {}
    for row in knob_rows:
        by_priority.setdefault(float(row["priority"]), []).append(row)
    knob = [
        ParetoPoint(
            f"{KNOB[0]}, {KNOB[1]}={rho:g}",
            rho,
            median_interval(r.get(HOLD) for r in group),
            median_interval(r.get(IDLE) for r in group),
        )
        for rho, group in sorted(by_priority.items())
    ]
    by_planner: dict[str, list[Mapping[str, Any]]] = {}
    for row in planner_rows:
        by_planner.setdefault(str(row["planner"]), []).append(row)
    others = []
    for name, group in by_planner.items():
        point = ParetoPoint(
            name,
            None,
            median_interval(r.get(HOLD) for r in group),
            median_interval(r.get(IDLE) for r in group),
        )
        winner = next((k.arm for k in knob if dominates(k, point)), None)
        others.append(ParetoPoint(point.arm, None, point.hold, point.idleness, winner))
    return [*knob, *others]


def plot_pareto(points: Sequence[ParetoPoint], path: Path, title: str) -> Path:
    """Hold against idleness: the knob's curve and every other planner's point."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.6, 3.8))  # room on the right for the legend
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)

    def bars(p: ParetoPoint) -> tuple[list[list[float]], list[list[float]]]:
        x, y = p.idleness, p.hold
        return [[x.value - x.lo], [x.hi - x.value]], [[y.value - y.lo], [y.hi - y.value]]

    knob = [p for p in points if p.priority is not None]
    if knob:
        ax.plot(
            [p.idleness.value for p in knob], [p.hold.value for p in knob], "-", color="k",
            lw=1.2, label=f"{KNOB[0]}, {KNOB[1]} 0..1", zorder=3,
        )  # fmt: skip
        for k, p in enumerate(knob):
            xerr, yerr = bars(p)
            ax.errorbar(
                [p.idleness.value], [p.hold.value], xerr=xerr, yerr=yerr, fmt="o",
                color="k", ms=4, capsize=2, lw=0.8, zorder=4,
            )  # fmt: skip
            # neighbours of the curve often sit close together: their labels go to
            # alternate sides (above right, below left), so they do not overprint
            ax.annotate(
                f"{p.priority:g}", (p.idleness.value, p.hold.value), textcoords="offset points",
                xytext=(4, 4) if k % 2 == 0 else (-4, -9), ha="left" if k % 2 == 0 else "right",
                fontsize=7,
            )  # fmt: skip
    # a colour and a marker of its own for each of up to 20 planners: tab20's dark shades
    # for the first ten, then its light ones (a ListedColormap called with an integer
    # gives that colour of its list)
    markers = "sD^v<>pPX*h"
    tab20 = matplotlib.colormaps["tab20"]
    for k, p in enumerate(q for q in points if q.priority is None):
        xerr, yerr = bars(p)
        ax.errorbar(
            [p.idleness.value], [p.hold.value], xerr=xerr, yerr=yerr,
            fmt=markers[k % len(markers)], color=tab20((2 * k) % 20 + (k // 10) % 2),
            ms=4, capsize=2, lw=0.8, label=p.arm,
        )  # fmt: skip
    ax.set_xlabel("mean idleness [s] (median, 95 % interval)")
    ax.set_ylabel("target hold [-] (median, 95 % interval)")
    ax.set_title(title, fontsize=9)
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    return atomic_save_figure(fig, path, dpi=200)
