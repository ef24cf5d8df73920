"""The goal's verdict (uavsim.experiments.goal, ``uavsim goal``) on rows worked by hand."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from uavsim.cli import main
from uavsim.errors import ConfigError
from uavsim.experiments.goal import goal_table, goal_verdicts, read_results


def _row(planner: str, seed: int, hold: float, idle: float, **extra: str) -> dict:
    return {
        "scenario": "strip",
        "seed": str(seed),
        "planner": planner,
        "target_hold_fraction": str(hold),
        "mean_idleness_s": str(idle),
        **extra,
    }


def _rows() -> list[dict]:
    """efe holds 0.1 longer than cyclic on each of three missions (a constant difference:
    its interval is [0.1, 0.1]); against greedy the differences are -0.1 and +0.2 on the
    two missions greedy flew, whose bootstrap means are -0.1, 0.05, 0.05, 0.2 (each
    resample equally likely), so the interval's lower end is -0.1. Medians of the
    idleness: efe 33, cyclic 30, greedy 40."""
    return [
        _row("efe", 1, 0.3, 33.0),
        _row("efe", 2, 0.2, 34.0),
        _row("efe", 3, 0.4, 32.0),
        _row("cyclic", 1, 0.2, 30.0),
        _row("cyclic", 2, 0.1, 29.0),
        _row("cyclic", 3, 0.3, 31.0),
        _row("greedy", 1, 0.4, 40.0),
        _row("greedy", 2, 0.0, 41.0),
    ]


def test_the_verdict_of_rows_worked_by_hand() -> None:
    (v,) = goal_verdicts(_rows())
    assert (v.scenario, v.candidate, v.n) == ("strip", "efe", 3)
    assert [a for a, _ in v.hold_short] == ["greedy"]
    assert v.hold_short[0][1] == pytest.approx(-0.1)
    assert (v.idleness_s, v.lowest_other, v.lowest_idleness_s) == (33.0, "cyclic", 30.0)
    assert v.ratio == pytest.approx(1.1) and v.idleness_met
    assert not v.hold_met and not v.met
    assert goal_table([v]).splitlines()[2] == (
        "| `strip` | no: greedy (lower end -0.100) | 33.0 s against cyclic 30.0 s: 1.10 times "
        "| **not met** |"
    )
    # without greedy both halves hold
    (v,) = goal_verdicts([r for r in _rows() if r["planner"] != "greedy"])
    assert v.met and goal_table([v]).splitlines()[2].startswith("| `strip` | yes | ")


def test_the_bound_is_taken_unrounded() -> None:
    rows = [r for r in _rows() if r["planner"] != "greedy"]
    assert goal_verdicts(rows, max_ratio=1.1)[0].met  # 33 / 30 = 1.1 exactly
    assert not goal_verdicts(rows, max_ratio=1.0999)[0].met
    rows[0]["mean_idleness_s"] = "33.0001"  # efe's median now 33.0001: 1.100003 times
    (v,) = goal_verdicts(rows)
    assert not v.idleness_met and "1.10 times" in goal_table([v])


def test_a_variant_pairs_with_other_files_by_seed_and_never_with_its_own_planner() -> None:
    # a variant flown alone (its sweep swept an option: an arm, its own mission names)
    variant = [
        _row("efe", s, 0.5, 30.0, arm="efe, horizon_density=True", mission=f"strip_seed-{s}_x")
        for s in (1, 2, 3)
    ]
    verdicts = goal_verdicts(_rows() + variant, "efe, horizon_density=True")
    (v,) = verdicts
    # paired with cyclic and greedy by seed (0.5 - hold each time); efe's default is not
    # an other planner
    assert v.hold_met and v.lowest_other == "cyclic" and v.ratio == 1.0


def test_ambiguous_or_missing_input_is_refused_naming_it() -> None:
    with pytest.raises(ConfigError, match="'aif': no such arm in the rows; they have: cyclic"):
        goal_verdicts(_rows(), "aif")
    with pytest.raises(ConfigError, match="'cyclic' on strip: two rows of seed 1"):
        goal_verdicts([*_rows(), _row("cyclic", 1, 0.0, 1.0)])
    with pytest.raises(ConfigError, match="strip: no planner but 'efe' flew it"):
        goal_verdicts(_rows()[:3])
    with pytest.raises(ConfigError, match="max_ratio: must be > 0"):
        goal_verdicts(_rows(), max_ratio=0.0)


def _write(path: Path, rows: list[dict]) -> Path:
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def test_the_command_prints_the_table_and_exits_by_the_verdict(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rows = _rows()
    a = _write(tmp_path / "a.csv", rows[:6])  # efe and cyclic
    b = _write(tmp_path / "b.csv", rows[6:])  # greedy, another sweep
    assert read_results([a, b]) == rows
    assert main(["goal", str(a)]) == 0
    assert capsys.readouterr().out.endswith("| **met** |\n\nmet on 1 of 1\n")
    assert main(["goal", str(a), str(b)]) == 1
    assert "no: greedy (lower end -0.100)" in capsys.readouterr().out
    assert main(["goal", str(a), "--max-ratio", "1.05"]) == 1
    capsys.readouterr()
    bad = tmp_path / "bad.csv"
    bad.write_text("scenario,seed,planner\nstrip,1,efe\n")
    for argv, needle in [
        ([str(tmp_path / "none.csv")], "none.csv: no such results file"),
        ([str(bad)], "bad.csv: not a results file (no column 'target_hold_fraction')"),
        ([str(a), "--max-ratio", "0"], "--max-ratio: must be > 0"),
        ([str(a), "--planner", "aif"], "'aif': no such arm"),
    ]:
        assert main(["goal", *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and needle in err, err
