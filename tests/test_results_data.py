"""The per-mission results stored with the docs (docs/data/evaluation.csv, seeds 1-30, and
docs/data/tuning.csv, the tuning seeds 1001-1010): complete, and the source of the goal
tables that docs/results.md and docs/explanation/efe.md print between their ``uavsim goal``
markers (the command's own output, so the tables cannot drift from the data), and of the
medians table typed into docs/results.md (each of its cells checked against the data).

After the data change, the tables are rewritten with::

    UAVSIM_UPDATE_README=1 .venv/bin/python -m pytest tests/test_results_data.py
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
from collections import Counter
from pathlib import Path

import pytest

from uavsim.cli import main
from uavsim.experiments.goal import read_results
from uavsim.planner.registry import PLANNERS

ROOT = Path(__file__).resolve().parent.parent
#: each stored file and the sweep spec that flies it
SPECS = {
    ROOT / "docs" / "data" / "evaluation.csv": ROOT / "uavsim/experiments/specs/evaluation.toml",
    ROOT / "docs" / "data" / "tuning.csv": ROOT / "uavsim/experiments/specs/tuning.toml",
}
#: each stored file and the seeds it holds
DATA = {
    ROOT / "docs" / "data" / "evaluation.csv": range(1, 31),
    ROOT / "docs" / "data" / "tuning.csv": range(1001, 1011),
}
#: the pages that print goal tables of them
PAGES = [ROOT / "docs" / "results.md", ROOT / "docs" / "explanation" / "efe.md"]
#: ``<!-- BEGIN uavsim goal ARGS -->`` ... ``<!-- END uavsim goal -->``, ARGS the command's
BLOCK = re.compile(
    r"(<!-- BEGIN uavsim goal (?P<args>[^\n]*?) -->\n)(?P<body>.*?)(<!-- END uavsim goal -->)",
    flags=re.S,
)


def _table(args: str) -> str:
    """What ``uavsim goal ARGS`` prints in the repository's root, without its closing count."""
    out = io.StringIO()
    cwd = Path.cwd()
    try:
        os.chdir(ROOT)
        with contextlib.redirect_stdout(out):
            main(["goal", *shlex.split(args)])
    finally:
        os.chdir(cwd)
    table, _count = out.getvalue().split("\nmet on ")
    return table


@pytest.mark.parametrize("path", list(DATA), ids=lambda p: p.name)
def test_every_family_and_planner_has_each_seed_once(path: Path) -> None:
    rows = read_results([path])
    count = Counter((r["scenario"], r.get("arm") or r["planner"], r["seed"]) for r in rows)
    assert max(count.values()) == 1
    arms = Counter((scenario, arm) for scenario, arm, _ in count)
    assert set(arms.values()) == {len(DATA[path])}  # every seed of every family and arm
    seeds = {int(seed) for _, _, seed in count}
    assert seeds == set(DATA[path])
    # every family flown by every built-in planner (plug-ins installed beside are not)
    builtin = {name for name in PLANNERS if PLANNERS.entry(name).source == "built-in"}
    by_family: dict[str, set[str]] = {}
    for scenario, arm in arms:
        by_family.setdefault(scenario, set()).add(arm)
    assert len(by_family) == 7
    assert all(planners == builtin for planners in by_family.values())


@pytest.mark.parametrize("path", list(SPECS), ids=lambda p: p.name)
def test_the_shipped_spec_is_the_stored_datas_product(path: Path) -> None:
    """``uavsim sweep`` of the shipped spec flies exactly the (family, seed, planner) rows
    the stored file holds: the docs' command reproduces the data, no more and no less."""
    from uavsim.experiments.sweep.spec import load_sweep_spec

    spec = load_sweep_spec(SPECS[path])
    planned = set()
    for job in spec.jobs():
        values = dict(job.values)
        planned.add((Path(str(values["family"])).stem, int(values["seed"]), values["planner"]))
    stored = {(r["scenario"], int(r["seed"]), r["planner"]) for r in read_results([path])}
    assert planned == stored


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_the_goal_tables_of_the_docs_are_the_commands_output(page: Path) -> None:
    text = page.read_text(encoding="utf-8")
    blocks = list(BLOCK.finditer(text))
    assert blocks, f"{page.name} has no goal table markers"
    if os.environ.get("UAVSIM_UPDATE_README") == "1":
        new = BLOCK.sub(lambda m: m.group(1) + _table(m.group("args")) + m.group(4), text)
        page.write_text(new, encoding="utf-8")
        pytest.skip(f"{page.name}'s goal tables rewritten")
    for m in blocks:
        assert m.group("body") == _table(m.group("args")), (
            f"the goal table of `uavsim goal {m.group('args')}` in {page.name} is stale: "
            "regenerate it with UAVSIM_UPDATE_README=1 python -m pytest tests/test_results_data.py"
        )


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def test_the_medians_table_of_the_default_is_the_datas() -> None:
    """results.md's medians of this default (and the others' lowest idleness and longest
    hold) are typed from docs/data/evaluation.csv: each cell is what the data gives."""
    from uavsim.experiments.stats import arms_by_scenario, fmt, median_interval

    text = (ROOT / "docs" / "results.md").read_text(encoding="utf-8").splitlines()
    head = next(i for i, line in enumerate(text) if line.startswith("| family | this default |"))
    columns = _cells(text[head])
    groups = arms_by_scenario(read_results([ROOT / "docs" / "data" / "evaluation.csv"]))

    def median(rows: list, metric: str) -> float:
        return median_interval(r[metric] for r in rows).value

    checked = 0
    for line in text[head + 2 :]:
        if not line.startswith("|"):
            break
        cells = dict(zip(columns, _cells(line), strict=True))
        arms = groups[cells["family"].strip("`")]

        hold = median_interval(r["target_hold_fraction"] for r in arms["efe"])
        idle = median_interval(r["mean_idleness_s"] for r in arms["efe"])
        assert cells["this default"] == (
            f"{fmt(hold.value)} [{fmt(hold.lo)}, {fmt(hold.hi)}] / "
            f"{fmt(idle.value)} [{fmt(idle.lo)}, {fmt(idle.hi)}]"
        ), cells["family"]
        others = [a for a in arms if a != "efe"]
        idle_of = {a: median(arms[a], "mean_idleness_s") for a in others}
        hold_of = {a: median(arms[a], "target_hold_fraction") for a in others}
        lowest = min(idle_of, key=idle_of.__getitem__)
        longest = max(hold_of, key=hold_of.__getitem__)
        assert cells["the lowest idleness of the others"] == f"`{lowest}` {fmt(idle_of[lowest])}"
        assert cells["the longest hold of the others"] == f"`{longest}` {fmt(hold_of[longest])}"
        checked += 1
    assert checked == len(groups) == 7
