"""``uavsim pareto``: the efe knob's curve beside the other planners, on the same missions."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from uavsim.cli import main
from uavsim.errors import ConfigError
from uavsim.experiments.pareto import pareto_points, run_pareto


def _rows(hold_idle: dict[str, list[tuple[float, float]]], key: str) -> list[dict]:
    out = []
    for arm, values in hold_idle.items():
        for seed, (hold, idle) in enumerate(values, start=1):
            row = {"seed": seed, "target_hold_fraction": hold, "mean_idleness_s": idle}
            row[key] = float(arm) if key == "priority" else arm
            out.append(row)
    return out


def test_points_are_medians_and_domination_is_worked_out_by_hand() -> None:
    knob = _rows(
        {"0": [(0.1, 30.0), (0.2, 32.0), (0.3, 34.0)], "1": [(0.5, 50.0)] * 3}, "priority"
    )
    others = _rows(
        {
            "cyclic": [(0.15, 31.0), (0.2, 33.0), (0.1, 35.0)],  # (0.15, 33): knob 0 (0.2, 32)
            "random": [(0.6, 60.0)] * 3,  # holds longer than any knob point: not dominated
            "lawnmower": [(0.5, 50.0)] * 3,  # equal to knob 1 in both: not dominated
        },
        "planner",
    )
    points = pareto_points(knob, others)
    assert [p.arm for p in points] == [
        "efe, priority=0",
        "efe, priority=1",
        "cyclic",
        "random",
        "lawnmower",
    ]
    assert points[0].hold.value == pytest.approx(0.2) and points[0].idleness.value == 32.0
    assert points[2].hold.value == pytest.approx(0.15) and points[2].idleness.value == 33.0
    assert points[2].dominated_by == "efe, priority=0"
    assert points[3].dominated_by is None and points[4].dominated_by is None


def test_a_short_curve_is_flown_and_written(tmp_path: Path) -> None:
    out = tmp_path / "pareto"
    result = run_pareto(
        "scenario", "quick", [1, 2], out, priorities=[0.0, 1.0], planners=["cyclic"],
        settings={"timing.duration_s": 6.0, "agents.waypoints": []}, workers=1,
    )  # fmt: skip
    assert result.failed == 0
    assert [p.arm for p in result.points] == ["efe, priority=0", "efe, priority=1", "cyclic"]
    assert all(p.hold.n == 2 for p in result.points)
    with (out / "pareto.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["arm"] for r in rows] == [p.arm for p in result.points]
    assert (out / "pareto.png").stat().st_size > 0
    assert (out / "knob" / "results.csv").is_file() and (
        out / "planners" / "results.csv"
    ).is_file()
    again = run_pareto(
        "scenario", "quick", [1, 2], out, priorities=[0.0, 1.0], planners=["cyclic"],
        settings={"timing.duration_s": 6.0, "agents.waypoints": []}, workers=1,
    )  # fmt: skip
    assert again.points == result.points  # resumed: every run reused, same numbers


def test_knob_settings_reach_the_knobs_runs_alone(tmp_path: Path) -> None:
    """An option only efe knows goes to the knob's runs (recorded in each run's scenario)
    and not to the other planners', which would refuse it; changing it re-flies the knob's
    runs and reuses the others'."""
    import tomllib

    out = tmp_path / "pareto"
    common = dict(
        priorities=[0.5], planners=["cyclic"], workers=1,
        settings={"timing.duration_s": 4.0, "agents.waypoints": []},
    )  # fmt: skip
    run_pareto(
        "scenario", "quick", [1], out, knob_settings={"planner.options.horizon_density": True},
        **common,
    )  # fmt: skip

    def recorded(folder: str) -> dict:
        (run,) = (out / folder / "runs").iterdir()
        return tomllib.loads((run / "scenario.toml").read_text())["planner"]

    assert recorded("knob")["options"]["horizon_density"] is True
    assert "horizon_density" not in recorded("planners").get("options", {})
    (planner_run,) = (out / "planners" / "runs").iterdir()
    stamp = (planner_run / "metrics.json").stat().st_mtime_ns
    run_pareto(
        "scenario", "quick", [1], out, knob_settings={"planner.options.horizon_density": False},
        **common,
    )  # fmt: skip
    assert recorded("knob")["options"]["horizon_density"] is False  # re-flown
    assert (planner_run / "metrics.json").stat().st_mtime_ns == stamp  # reused


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--knob-set", "planner.options.priority=0.5"], "--knob-set planner.options.priority:"),
        (["--knob-set", "planner=aif"], "--knob-set planner: swept by the knob's runs"),
        (
            ["--set", "timing.duration_s=5", "--knob-set", "timing.duration_s=6"],
            "--knob-set timing.duration_s: also given to --set",
        ),
        (["--knob-set", "horizon_density"], "--knob-set: expected KEY=VALUE"),
        # the keys the trade-off sweeps are its own flags'
        (["--set", "planner=cyclic"], "--set planner: swept by the trade-off's runs"),
        (["--set", "seed=4"], "--set seed: swept by the trade-off's runs (give it with --seeds)"),
        (["--set", "planner.options.priority=0.2"], "(give it with --priorities)"),
        (["--knob-set", "planner.options.horizon_density=2"], "must be true or false"),
        (["--priorities", "0,1.5"], "--priorities: each must be in [0, 1]"),
        (["--planners", "bogus"], "--planners: unknown planner 'bogus'"),
        (["--seeds", "1.5"], "--seeds: expected whole numbers"),
        # an option of efe alone, set in every run: the other planners' sweep refuses it,
        # and it must before the knob's runs fly (they used to, and were written)
        (
            [
                "--seeds",
                "1:1",
                "--planners",
                "cyclic",
                "--set",
                "planner.options.horizon_density=true",
            ],
            "planner.options.horizon_density: unknown option of planner 'cyclic'",
        ),
    ],
)
def test_bad_options_exit_2_with_one_line_and_write_nothing(
    tmp_path, capsys, argv, needle
) -> None:
    out = tmp_path / "p"
    assert main(["pareto", "quick", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not out.exists()


def test_priorities_outside_the_knob_are_refused() -> None:
    with pytest.raises(ConfigError, match="--priorities"):
        run_pareto("scenario", "quick", [1], "unused", priorities=[-0.1])


def test_a_sweep_draws_hold_against_idleness_per_scenario_with_a_point_per_arm(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two families, two planners: a figure per family, each from its own rows, with each
    planner's median point (worked out here) and none for a family whose runs failed."""
    import uavsim.experiments.sweep.summarise as summarise
    from uavsim.experiments.sweep import write_trade_off_plots

    rows = []
    for scenario, values in {
        "strip": {"efe": [(0.3, 40.0), (0.1, 44.0), (0.2, 42.0)], "cyclic": [(0.1, 30.0)] * 3},
        "town": {"efe": [(0.5, 20.0)] * 2, "cyclic": [(0.4, 21.0), (0.6, 25.0)]},
        "failed": {"efe": [(float("nan"), float("nan"))]},
    }.items():
        for planner, pairs in values.items():
            for hold, idle in pairs:
                rows.append(
                    {"scenario": scenario, "planner": planner, "target_hold_fraction": hold,
                     "mean_idleness_s": idle}
                )  # fmt: skip
    drawn: dict[str, list] = {}

    def plot(points: list, path: Path, title: str) -> Path:
        drawn[path.name] = [(p.arm, p.hold.value, p.idleness.value, p.hold.n) for p in points]
        return path

    monkeypatch.setattr(summarise, "plot_pareto", plot)
    written = write_trade_off_plots(rows, tmp_path / "figures")
    assert [p.name for p in written] == ["strip_hold_vs_idleness.png", "town_hold_vs_idleness.png"]
    assert drawn["strip_hold_vs_idleness.png"] == [("efe", 0.2, 42.0, 3), ("cyclic", 0.1, 30.0, 3)]
    assert drawn["town_hold_vs_idleness.png"] == [("efe", 0.5, 20.0, 2), ("cyclic", 0.5, 23.0, 2)]
    # and the real figure is a PNG
    monkeypatch.undo()
    (path,) = write_trade_off_plots([r for r in rows if r["scenario"] == "town"], tmp_path)
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_failed_runs_are_said_on_stderr_even_when_quiet(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """With ``--quiet`` nothing goes to stdout, but failed runs (left out of the table)
    are one line on stderr and the exit status is 1."""
    import uavsim.experiments.pareto as pareto_module

    def failing(*args: object, **kwargs: object) -> pareto_module.ParetoResult:
        return pareto_module.ParetoResult(tmp_path, (), "", 3)

    monkeypatch.setattr(pareto_module, "run_pareto", failing)
    assert main(["pareto", "quick", "--seeds", "1:2", "--out", str(tmp_path), "--quiet"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.strip().splitlines() == [
        f"uavsim: 3 run(s) failed, left out of the table (see {tmp_path}/*/runs/*/error.txt)"
    ]


#: The columns of a results file that the trade-off reads.
_COLUMNS = ("scenario", "seed", "planner", "target_hold_fraction", "mean_idleness_s")


def _stored_csv(path: Path, rows: list[tuple[str, int, str, float, float]]) -> Path:
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(_COLUMNS)
        writer.writerows(rows)
    return path


def test_the_others_can_come_from_runs_already_flown(tmp_path: Path) -> None:
    """``--others FILE``: the other planners' points are the medians of their stored rows of
    this mission and these seeds (other missions, seeds and planners in the file left out);
    only the knob flies."""
    rows = [
        dict(zip(_COLUMNS, values, strict=True))
        for values in [
            ("quick", "1", "cyclic", "0.2", "30.0"),
            ("missions/quick.toml", "2", "cyclic", "0.4", "34.0"),  # a file's stem: one
            ("quick", "3", "cyclic", "0.9", "90.0"),  # another seed
            ("strip", "1", "cyclic", "0.9", "90.0"),  # another mission
            ("quick", "1", "random", "0.9", "90.0"),  # a planner not asked for
        ]
    ]
    out = tmp_path / "pareto"
    result = run_pareto(
        "scenario", "quick", [1, 2], out, priorities=[0.5], planners=["cyclic"],
        knob_settings={"timing.duration_s": 4.0}, workers=1, stored=rows, stored_name="x.csv",
    )  # fmt: skip
    knob, cyclic = result.points
    assert knob.arm == "efe, priority=0.5" and knob.hold.n == 2
    assert cyclic.arm == "cyclic" and cyclic.hold.n == 2
    assert cyclic.hold.value == pytest.approx(0.3) and cyclic.idleness.value == 32.0
    assert (out / "knob" / "results.csv").is_file() and not (out / "planners").exists()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--seeds", "1:3"], "no run of cyclic on quick, seed 3"),
        (["--planners", "cyclic,random"], "no run of random on quick, seed 1"),
        (["--set", "timing.duration_s=5"], "--set timing.duration_s cannot reach runs"),
    ],
)
def test_stored_others_that_do_not_cover_the_curve_are_refused(
    tmp_path, capsys, argv, needle
) -> None:
    stored = _stored_csv(tmp_path / "s.csv", [("quick", s, "cyclic", 0.1, 30.0) for s in (1, 2)])
    out = tmp_path / "p"
    base = ["pareto", "quick", "--out", str(out), "--others", str(stored)]
    code = main([*base, "--seeds", "1:2", "--planners", "cyclic", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and needle in err[0] and str(stored) in err[0]
    assert not out.exists()
    assert main([*base[:-1], str(tmp_path / "none.csv")]) == 2
    assert "no such results file" in capsys.readouterr().err
