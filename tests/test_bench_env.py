"""``uavsim bench env``: the library function and the command, on a few steps."""

from __future__ import annotations

import json

import pytest

from uavsim.cli import main
from uavsim.errors import ConfigError
from uavsim.experiments.bench_env import (
    CASES,
    TRAINING,
    EnvBenchResult,
    make_case,
    profile_case,
    run_env_bench,
    speedups,
)
from uavsim.experiments.env_cases import INDEPENDENT, SPEEDUPS


def test_the_cases_are_the_full_stack_and_the_training_configuration() -> None:
    # both environments on the full PyBullet stack, the single-agent one on point masses
    # too, and every training configuration (lanes x workers) on point masses
    lanes = ("TrainingLanes", "IndependentLanes")
    assert {row for row in CASES.values() if row[0] not in lanes} == {
        ("ReconEnv", "paper", "pybullet"),
        ("ReconEnv", "paper", "kinematic"),
        ("ReconParallelEnv", "paper-swarm", "pybullet"),
    }
    training = {name for name, row in CASES.items() if row[0] == "TrainingLanes"}
    assert training == set(TRAINING)
    assert all(CASES[name][2] == "kinematic" and "@" in CASES[name][1] for name in training)
    # no two training cases alike (scenario, lanes, workers)
    assert len({(CASES[name][1], TRAINING[name]) for name in training}) == len(training)
    # the references fly the 2-worker case's mission, one worker's share of its lanes
    references = {name for name, row in CASES.items() if row[0] == "IndependentLanes"}
    assert references == set(INDEPENDENT)
    lanes_2w, workers_2w = TRAINING["train-kinematic-2workers"]
    for name in references:
        assert CASES[name][1:] == CASES["train-kinematic-2workers"][1:]
        assert INDEPENDENT[name][0] == lanes_2w // workers_2w
    assert sorted(p for _, p in INDEPENDENT.values()) == [1, 2]
    assert all(fast in CASES and slow in CASES for fast, slow in SPEEDUPS.values())
    env = make_case("recon-kinematic")
    assert env.scenario.name == "paper" and env.core.mission.dynamics == "kinematic"
    env.close()


def test_a_short_benchmark_reports_rates_and_a_breakdown_that_adds_up() -> None:
    (result,) = run_env_bench(["recon-kinematic"], steps=4, repeats=2)
    assert result.case == "recon-kinematic" and result.steps == 4
    assert len(result.runs) == 2 and all(r > 0 for r in result.runs)
    assert min(result.runs) <= result.steps_per_s <= max(result.runs)
    assert result.ms_per_step == pytest.approx(1e3 / result.steps_per_s, rel=1e-2)
    parts = result.breakdown_ms
    for key in ("map_update", "sensor", "physics_control", "observation", "reward", "other"):
        assert key in parts
    # the timed parts never overlap (a timer nested in another would count twice and
    # leave a negative remainder), and each is a share of the step
    assert parts["other"] >= -0.01, parts
    assert all(0 < parts[k] <= parts["total"] for k in ("map_update", "observation")), parts
    # the profiled step and the benchmark's timed step are the same step and unit: the
    # same order of magnitude (a factor 20 leaves room for the timers' overhead and the
    # load spikes of a shared machine over a few steps; a unit or per-lane slip is 1000x)
    assert result.ms_per_step / 20 <= parts["total"] <= 20 * result.ms_per_step, parts
    assert len(result.load) == 2


def test_the_swarm_case_profiles_ten_agents() -> None:
    parts = profile_case("swarm-pybullet", steps=2)
    assert parts["planner"] < parts["map_update"]  # every agent learns: no planner runs
    assert parts["physics_control"] > 0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"cases": ["warp"]}, "--cases: unknown 'warp'"),
        ({"steps": 0}, "--steps"),
        ({"repeats": 0}, "--repeats"),
    ],
)
def test_bad_options_are_named(kwargs, message) -> None:
    with pytest.raises(ConfigError, match=message):
        run_env_bench(**kwargs)


def test_the_command_prints_json(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        ["bench", "env", "--cases", "recon-kinematic", "--steps", "3", "--repeats", "1",
         "--no-profile", "--json"]
    )  # fmt: skip
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert [c["case"] for c in out["cases"]] == ["recon-kinematic"]
    assert out["cases"][0]["breakdown_ms"] == {} and "cores" in out["machine"]


def test_the_command_names_an_unknown_case(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "env", "--cases", "warp"]) == 2
    assert "uavsim: error: --cases: unknown 'warp'" in capsys.readouterr().err


def test_the_training_cases_count_lane_ticks_and_profile_in_process() -> None:
    (single,) = run_env_bench(["train-kinematic"], steps=20, repeats=1)
    assert single.steps == 20 and single.steps_per_s > 0
    parts = single.breakdown_ms
    assert {"move", "look", "observation", "other", "total"} <= set(parts)
    assert parts["observation"] > 0
    (workers,) = run_env_bench(["train-kinematic-2workers"], steps=5, repeats=1)
    assert workers.steps == 5 * 64 and workers.breakdown_ms == {}  # 64 lanes a step


def test_the_independent_reference_counts_every_process_lane_ticks() -> None:
    one, two = run_env_bench(
        ["train-kinematic-1independent", "train-kinematic-2independent"], steps=4, repeats=1
    )
    assert one.steps == 4 * 32 and two.steps == 4 * 64  # 32 lanes in each process
    assert one.steps_per_s > 0 and two.steps_per_s > 0
    assert one.breakdown_ms == {} and two.breakdown_ms == {}  # timed in other processes


def _result(case: str, rate: float) -> EnvBenchResult:
    return EnvBenchResult(case, 1, rate, (rate,), rate, 1e3 / rate)


def test_speedups_divide_the_faster_case_by_the_slower_when_both_ran() -> None:
    results = [
        _result("train-kinematic-1worker", 4000.0),
        _result("train-kinematic-2workers", 6000.0),
        _result("train-kinematic-1independent", 5000.0),
    ]
    # 6000 / 4000; the ceiling's second case did not run, so it is not reported
    assert speedups(results) == {"2 workers over 1": 1.5}
    results.append(_result("train-kinematic-2independent", 9000.0))
    assert speedups(results)["the machine's 2 processes over 1 (the ceiling)"] == 1.8


def test_a_speedup_is_the_median_of_the_ratios_of_runs_of_one_round() -> None:
    fast = EnvBenchResult("train-kinematic-2workers", 1, 30.0, (10.0, 40.0, 30.0), 30.0, 1.0)
    slow = EnvBenchResult("train-kinematic-1worker", 1, 10.0, (5.0, 10.0, 30.0), 10.0, 1.0)
    # rounds: 10/5, 40/10, 30/30 -> 2, 4, 1: median 2 (the medians' ratio would be 3)
    assert speedups([fast, slow]) == {"2 workers over 1": 2.0}
