"""Sweeps: spec parsing, a real Dask LocalCluster through --scheduler, resumability."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import re
from pathlib import Path

import pytest

from uavsim.cli import main
from uavsim.errors import ConfigError, ScenarioError
from uavsim.experiments.sweep import load_sweep_spec, parse_range, run_sweep, sweep_spec_from_dict

TINY = """
name = "tiny"
[sweep]
scenario = "quick"
planner = ["aif", "random"]
seed = [1]
[set]
"timing.duration_s" = 1.0
"""


def write_spec(tmp_path: Path, text: str = TINY) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


def read_results(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open() as fh:
        return list(csv.DictReader(fh))


def test_parse_range_inclusive() -> None:
    assert parse_range("50:400:50") == [50, 100, 150, 200, 250, 300, 350, 400]
    assert parse_range("1:3") == [1, 2, 3]
    with pytest.raises(ConfigError, match="step"):
        parse_range("1:3:0")
    with pytest.raises(ConfigError, match="start:stop"):
        parse_range("a:b")


def test_spec_product_and_run_ids() -> None:
    spec = sweep_spec_from_dict(
        {
            "sweep": {"scenario": ["quick"], "seed": "1:2", "planner": ["aif", "greedy"]},
            "set": {"timing.duration_s": 1.0},
        }
    )
    jobs = spec.jobs()
    assert [j.run_id for j in jobs] == [
        "quick_seed-1_planner-aif",
        "quick_seed-1_planner-greedy",
        "quick_seed-2_planner-aif",
        "quick_seed-2_planner-greedy",
    ]
    assert dict(jobs[1].settings) == {
        "timing.duration_s": 1.0,
        "seed": 1,
        "planner.name": "greedy",
    }
    with pytest.raises(ConfigError, match=r"sweep\.scenario: required"):
        sweep_spec_from_dict({"sweep": {"seed": [1]}})
    with pytest.raises(ConfigError, match=r"sweep\.seed: must not be empty"):
        sweep_spec_from_dict({"sweep": {"scenario": "quick", "seed": []}})


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        # an axis would replace the [set] value in every run, unsaid
        (
            '[sweep]\nscenario = "quick"\nplanner = ["aif"]\n[set]\n"planner.name" = "greedy"\n',
            r"set\.planner\.name: also swept \(sweep\.planner\)",
        ),
        ('[sweep]\nscenario = "quick"\nseed = "1:2"\n[set]\nseed = 3\n', r"set\.seed: also swept"),
        # a short name and its key path are one key
        (
            '[sweep]\nscenario = "quick"\nplanner = ["aif"]\n"planner.name" = ["greedy"]\n',
            r"sweep\.planner\.name: the same key as sweep\.planner",
        ),
        (
            '[sweep]\nscenario = "quick"\n[set]\nduration = 2.0\n"timing.duration_s" = 3.0\n',
            r"set\.timing\.duration_s: the same key as set\.duration",
        ),
    ],
)
def test_a_key_given_twice_is_refused_naming_both(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, needle: str
) -> None:
    path = write_spec(tmp_path, text)
    with pytest.raises(ConfigError, match=needle + r".*\(in .*spec\.toml\)$"):
        load_sweep_spec(path)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and not out.exists()


def test_set_keys_are_kept_as_written_and_resolved_for_the_runs() -> None:
    spec = sweep_spec_from_dict(
        {"sweep": {"scenario": "quick", "seed": [1]}, "set": {"duration": 2.0}}
    )
    assert spec.fixed == (("duration", 2.0),)
    assert dict(spec.jobs()[0].settings) == {"timing.duration_s": 2.0, "seed": 1}


def test_bad_swept_value_names_the_key(tmp_path: Path) -> None:
    spec = load_sweep_spec(
        write_spec(tmp_path, '[sweep]\nscenario = "quick"\n"agents.altitude_m" = [-5.0]\n')
    )
    with pytest.raises(ScenarioError, match=r"agents\[0\]\.altitude_m: must be > 0") as err:
        run_sweep(spec, tmp_path / "out", workers=1)
    # the message also says which run of the sweep set the value
    assert str(err.value).endswith("(sweep run quick_altitude_m--5)")
    assert main(["sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) == 2


def test_a_bad_swept_value_of_a_family_names_the_spec_and_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The family's drawn scenario is where the value is checked; the one-line error names
    the key, the sweep spec that set it and the run, exits 2 and writes nothing."""
    spec = tmp_path / "knob.toml"
    spec.write_text(
        '[sweep]\nfamily = ["urban"]\nseed = "1:1"\nplanner = ["efe"]\n'
        '"planner.options.priority" = [1.5]\n'
    )
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("uavsim: error: planner.options.priority: must be in [0, 1], got 1.5")
    assert err.endswith(f"(sweep run urban_seed-1_planner-efe_priority-1.5) (sweep spec {spec})")
    assert len(err.splitlines()) == 1
    assert not out.exists()


def test_sweep_on_a_dask_local_cluster_whose_workers_work_elsewhere(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Workers in another working folder, a relative --out: every file lands in the
    client's --out (workers send the files back), nothing in the workers' folder."""
    distributed = pytest.importorskip("distributed")
    spec = write_spec(tmp_path)
    client_dir, worker_dir = tmp_path / "client", tmp_path / "worker"
    client_dir.mkdir()
    worker_dir.mkdir()
    monkeypatch.chdir(client_dir)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        client.run(os.chdir, str(worker_dir))
        assert set(client.run(os.getcwd).values()) == {str(worker_dir)}
        code = main(
            ["sweep", str(spec), "--out", "sweep", "--scheduler", cluster.scheduler_address]
        )
    assert code == 0
    assert list(worker_dir.iterdir()) == []
    out = client_dir / "sweep"
    rows = read_results(out)
    assert sorted((r["planner"], r["seed"]) for r in rows) == [("aif", "1"), ("random", "1")]
    for row in rows:
        assert float(row["sim_time_s"]) == pytest.approx(1.0)
        assert 0.0 < float(row["coverage_fraction"]) <= 1.0
        folder = out / "runs" / row["run_id"]
        assert {p.name for p in folder.iterdir()} >= {
            "scenario.toml",
            "ticks.csv",
            "metrics.json",
            "run.json",
        }
        assert json.loads((folder / "run.json").read_text())["key"] == row["run_key"]
    summary = (out / "summary.md").read_text()
    assert summary.count("| quick | aif |") == 1 and summary.count("| quick | random |") == 1
    assert "| quick | target_hold_fraction | aif - random | 1 |" in summary
    assert (out / "figures" / "quick_mean_idleness_s.png").read_bytes()[:4] == b"\x89PNG"

    # resumable: nothing finished is redone ...
    metrics = sorted((out / "runs").glob("*/metrics.json"))
    stamps = [p.stat().st_mtime_ns for p in metrics]
    again = run_sweep(load_sweep_spec(spec), out, workers=1, figures=False)
    assert again.ran == [] and len(again.reused) == 2 and again.kept_aside == []
    assert [p.stat().st_mtime_ns for p in metrics] == stamps
    # ... and a run killed in flight (no metrics.json yet) is flown again, alone, and
    # what it had left is kept aside
    metrics[0].unlink()
    redo = run_sweep(load_sweep_spec(spec), out, workers=1, figures=False)
    assert redo.ran == [metrics[0].parent.name] == redo.reflown
    assert len(redo.kept_aside) == 1 and redo.kept_aside[0].startswith("aside/")
    assert metrics[0].is_file() and len(read_results(out)) == 2


def test_changing_one_key_reflies_everything_and_reports_nothing_old(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    first = run_sweep(load_sweep_spec(write_spec(tmp_path)), out, workers=1, figures=False)
    assert len(first.ran) == 2
    old_keys = {r["run_key"] for r in read_results(out)}
    longer = write_spec(tmp_path, TINY.replace('duration_s" = 1.0', 'duration_s" = 2.0'))
    second = run_sweep(load_sweep_spec(longer), out, workers=1, figures=False)
    assert second.reused == [] and sorted(second.ran) == sorted(second.reflown)
    assert len(second.ran) == 2 and len(second.kept_aside) == 2
    assert "2 flown (2 of them re-flown" in second.report()
    rows = read_results(out)
    assert {r["run_key"] for r in rows}.isdisjoint(old_keys)
    assert [float(r["sim_time_s"]) for r in rows] == [2.0, 2.0]
    for row in rows:
        folder = out / "runs" / row["run_id"]
        assert json.loads((folder / "metrics.json").read_text())["sim_time_s"] == 2.0
        assert "duration_s = 2.0" in (folder / "scenario.toml").read_text()
    assert "2.0" in (out / "sweep.toml").read_text()
    # the old runs were moved aside, not deleted; asking for them again reuses them
    aside = sorted((out / "aside").glob("*/*/metrics.json"))
    assert len(aside) == 2
    assert all(json.loads(p.read_text())["sim_time_s"] == 1.0 for p in aside)
    back = run_sweep(load_sweep_spec(write_spec(tmp_path)), out, workers=1, figures=False)
    assert back.ran == [] and len(back.reused) == 2
    assert {r["run_key"] for r in read_results(out)} == old_keys
    # a run the spec no longer names is kept aside, not reported
    fewer = write_spec(tmp_path, TINY.replace('["aif", "random"]', '["aif"]'))
    last = run_sweep(load_sweep_spec(fewer), out, workers=1, figures=False)
    assert len(last.reused) == 1 and len(last.kept_aside) == 1
    assert [r["planner"] for r in read_results(out)] == ["aif"]


def test_a_worker_with_other_code_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from uavsim.experiments.sweep import execute

    real = execute.run_job

    def other_code(job: execute.SweepJob) -> execute.JobOutput:
        output = real(job)
        return dataclasses.replace(output, key="0" * 16, code_version="feedfacefeedface")

    monkeypatch.setattr(execute, "run_job", other_code)
    result = run_sweep(load_sweep_spec(write_spec(tmp_path)), tmp_path / "o", workers=1)
    assert result.ran == [] and len(result.failed) == 2
    assert all("other code" in e for e in result.failed.values())
    assert not list((tmp_path / "o" / "runs").glob("*/metrics.json"))


def test_out_that_cannot_be_written_is_an_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    spec = load_sweep_spec(write_spec(tmp_path))
    with pytest.raises(ConfigError, match="--out: cannot write"):
        run_sweep(spec, blocker / "sub", workers=1)


def test_family_sweep_draws_a_mission_per_seed_and_writes_parquet(tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    from uavsim.scenario import load_scenario

    spec = sweep_spec_from_dict(
        {
            "sweep": {"family": ["urban"], "seed": [1, 2], "planner": ["random", "cyclic"]},
            "set": {
                "timing.duration_s": 0.6,
                "map.width_m": 200.0,
                "map.height_m": 120.0,
                "generate.agents.altitude_m": [50.0, 60.0],
            },
        }
    )
    out = tmp_path / "fam"
    result = run_sweep(spec, out, workers=1, figures=False)
    assert not result.failed and len(result.ran) == 4
    rows = read_results(out)
    assert {r["scenario"] for r in rows} == {"urban"}
    assert {r["mission"] for r in rows} == {"urban_seed-1", "urban_seed-2"}
    scenarios = {}
    for row in rows:
        folder = out / "runs" / row["run_id"]
        scenario = load_scenario(folder / "scenario.toml")
        assert scenario.seed == int(row["seed"]) and scenario.map.width_m == 200.0
        assert 50.0 <= scenario.agents[0].altitude_m <= 60.0
        scenarios.setdefault(row["seed"], set()).add(
            (scenario.targets, scenario.occluders, scenario.agents[0].start_xy)
        )
    # the same mission for both planners of a seed, another mission for another seed
    assert all(len(v) == 1 for v in scenarios.values())
    assert scenarios["1"] != scenarios["2"]
    table = pq.read_table(out / "results.parquet").to_pylist()
    assert [r["run_id"] for r in table] == [r["run_id"] for r in rows]
    assert [r["seed"] for r in table] == [1, 1, 2, 2]
    assert table[0]["coverage_fraction"] == pytest.approx(float(rows[0]["coverage_fraction"]))
    paired = list(csv.DictReader((out / "paired.csv").open()))
    assert {(p["a"], p["b"], p["n"]) for p in paired} == {("random", "cyclic", "2")}


def test_local_process_pool(tmp_path: Path) -> None:
    spec = load_sweep_spec(write_spec(tmp_path))
    result = run_sweep(spec, tmp_path / "pool", workers=2, figures=False)
    assert len(result.ran) == 2 and not result.failed
    assert len(read_results(tmp_path / "pool")) == 2


def test_spread_is_the_median_and_quartiles_of_the_finite_values() -> None:
    from uavsim.experiments.stats import spread

    s = spread([4.0, None, 1.0, "", 3.0, float("nan"), 2.0, "x"])
    assert (s.median, s.q25, s.q75, s.n) == (2.5, 1.75, 3.25, 4)
    empty = spread([None, ""])
    assert empty.n == 0 and empty.median != empty.median  # NaN


def test_sweep_command_prints_runs_per_minute_of_the_runs_it_flew(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The rate is the runs flown by this command (reused ones do not count) per minute
    of its wall time: worked out here from the printed wall time, within the rounding of
    the two printed figures (0.05 s and 0.05 runs per minute)."""

    def first_line(spec: Path) -> str:
        argv = ["--out", str(tmp_path / "o"), "--workers", "1", "--no-figures"]
        assert main(["sweep", str(spec), *argv]) == 0
        return capsys.readouterr().out.splitlines()[0]

    def check_rate(line: str, flown: int) -> None:
        match = re.search(r"; (\d+\.\d) s, (\d+\.\d) runs per minute$", line)
        assert match, line
        wall, rate = float(match.group(1)), float(match.group(2))
        # the rate of a wall time anywhere in [wall - 0.05, wall + 0.05]
        lo = 60.0 * flown / (wall + 0.05) - 0.05
        # a wall time printed as 0.0 s may be any time below 0.05 s: no upper bound then
        hi = 60.0 * flown / (wall - 0.05) + 0.05 if wall > 0.05 else float("inf")
        assert lo <= rate <= hi, (wall, rate)

    line = first_line(write_spec(tmp_path, TINY.replace('["aif", "random"]', '["aif"]')))
    assert "0 run(s) reused, 1 flown" in line
    check_rate(line, 1)
    # the second planner: one run reused, one flown; the rate counts the one flown
    line = first_line(write_spec(tmp_path))
    assert "1 run(s) reused, 1 flown" in line
    check_rate(line, 1)
    line = first_line(write_spec(tmp_path))  # resumed: nothing flown, no rate
    assert "2 run(s) reused, 0 flown" in line and "runs per minute" not in line


def test_run_key_is_the_resolved_scenario_and_the_code_version() -> None:
    from uavsim.experiments import identity
    from uavsim.scenario import load_scenario

    version = identity.code_version()
    assert len(version) == 16 and int(version, 16) >= 0
    quick = load_scenario("quick")
    assert identity.run_key(quick) == identity.run_key(load_scenario("quick"))
    assert identity.run_key(quick) != identity.run_key(quick.with_settings({"seed": 8}))
    # a default written out or left implicit is the same run
    explicit = quick.with_settings({"planner.min_separation_m": 10.0})
    assert identity.run_key(explicit) == identity.run_key(quick)
    assert identity._planner_source("aif") == ""  # built-in: in the code version


def test_summary_never_pools_two_settings_of_one_planner(tmp_path: Path) -> None:
    """A sweep over altitudes (or planner options) besides planners: every setting is an
    arm of its own in summary.md, and planners are paired only at the same setting."""
    spec = sweep_spec_from_dict(
        {
            "sweep": {"scenario": ["quick"], "planner": ["aif", "random"],
                      "altitude": [40.0, 60.0], "seed": [1, 2]},
            "set": {"timing.duration_s": 0.6},
        }
    )  # fmt: skip
    out = tmp_path / "arms"
    result = run_sweep(spec, out, workers=1, figures=False)
    assert not result.failed and len(result.ran) == 8
    rows = read_results(out)
    assert {r["arm"] for r in rows} == {
        "aif, altitude=40.0", "aif, altitude=60.0",
        "random, altitude=40.0", "random, altitude=60.0",
    }  # fmt: skip
    summary = (out / "summary.md").read_text()
    for arm in ("aif, altitude=40.0", "random, altitude=60.0"):
        assert f"| quick | {arm} | 2 |" in summary
    paired = list(csv.DictReader((out / "paired.csv").open()))
    assert {(p["a"], p["b"], p["n"]) for p in paired} == {
        ("aif, altitude=40.0", "random, altitude=40.0", "2"),
        ("aif, altitude=60.0", "random, altitude=60.0", "2"),
    }


def test_an_unswept_planner_still_names_the_rows(tmp_path: Path) -> None:
    spec = sweep_spec_from_dict(
        {"sweep": {"scenario": ["quick"], "altitude": [40.0, 60.0]},
         "set": {"timing.duration_s": 0.6}}
    )  # fmt: skip
    out = tmp_path / "one"
    run_sweep(spec, out, workers=1, figures=False)
    rows = read_results(out)
    assert [r["planner"] for r in rows] == ["aif", "aif"]
    assert [r["arm"] for r in rows] == ["aif, altitude=40.0", "aif, altitude=60.0"]
    # the team's totals of the per-agent tables of metrics.json
    for row in rows:
        metrics = json.loads((out / "runs" / row["run_id"] / "metrics.json").read_text())
        assert float(row["energy_wh"]) == pytest.approx(metrics["energy_wh"]["total"])
        assert float(row["energy_wh"]) > 0
        assert float(row["path_length_m"]) == pytest.approx(metrics["path_length_m"]["total"])


def _tree(folder: Path) -> dict[str, bytes | None]:
    """Every path below a folder: a file's bytes, None for a folder."""
    return {
        p.relative_to(folder).as_posix(): p.read_bytes() if p.is_file() else None
        for p in sorted(folder.rglob("*"))
    }


def test_a_sweep_refused_at_the_start_leaves_its_folder_as_it_was(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.replace('"random"', '"no-such-planner"'))
    fresh = tmp_path / "new" / "sweep"
    assert main(["sweep", str(bad), "--out", str(fresh), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("uavsim: error: planner.name: must be one of") and "\n" not in err
    assert not (tmp_path / "new").exists()  # nothing created, parents included
    # the folder of an earlier sweep: not a file moved aside, rewritten or added
    old = tmp_path / "old"
    good = write_spec(tmp_path)
    assert main(["sweep", str(good), "--out", str(old), "--workers", "1", "--quiet"]) == 0
    before = _tree(old)
    assert main(["sweep", str(bad), "--out", str(old), "--workers", "1"]) == 2
    assert _tree(old) == before
