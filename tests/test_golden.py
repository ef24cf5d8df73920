"""Golden results: the ``ticks.csv`` and ``metrics.json`` (but for wall time) of the
``quick`` scenario, and of six seconds of ``paper-swarm`` flown by ``efe`` (ten agents:
the team horizon, the team-mates' plans, the compiled kernels), are stored, so any change
of results fails loudly.

A change that is meant to change results regenerates them with one command::

    UAVSIM_UPDATE_GOLDEN=1 .venv/bin/python -m pytest tests/test_golden.py

and says so in its commit message.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import pytest

from uavsim.mission.loop import run_mission
from uavsim.scenario import Scenario, load_scenario
from uavsim.scenario.overrides import with_overrides

GOLDEN = Path(__file__).parent / "golden" / "quick.json"
GOLDEN_EFE = Path(__file__).parent / "golden" / "paper-swarm-efe.json"
#: metrics that depend on the machine, not on the results
VOLATILE = ("wall_time_s", "rtf")


def _fly(scenario: Scenario, tmp_path: Path) -> dict:
    run_mission(scenario, tmp_path / "run", figures=False)
    ticks = (tmp_path / "run" / "ticks.csv").read_bytes()
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    for key in VOLATILE:
        metrics.pop(key)
    return {"ticks_csv_sha256": hashlib.sha256(ticks).hexdigest(), "metrics": metrics}


def _check(now: dict, golden: Path, what: str) -> None:
    if os.environ.get("UAVSIM_UPDATE_GOLDEN") == "1":
        golden.write_text(json.dumps(now, indent=2, sort_keys=True) + "\n")
        pytest.skip(f"golden results rewritten: {golden}")
    stored = json.loads(golden.read_text())
    assert now["metrics"] == stored["metrics"]
    assert now["ticks_csv_sha256"] == stored["ticks_csv_sha256"], (
        f"ticks.csv of {what} changed; if intended, regenerate with "
        "UAVSIM_UPDATE_GOLDEN=1 python -m pytest tests/test_golden.py"
    )


def test_quick_scenario_results_are_unchanged(tmp_path: Path) -> None:
    _check(_fly(load_scenario("quick"), tmp_path), GOLDEN, "`quick`")


def test_efe_team_results_are_unchanged(tmp_path: Path) -> None:
    scenario = with_overrides(load_scenario("paper-swarm"), planner="efe", duration_s=6.0)
    _check(_fly(scenario, tmp_path), GOLDEN_EFE, "`paper-swarm` flown by `efe`")
