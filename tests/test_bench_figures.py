"""`uavsim bench figures`: the shape of its report (never its speed)."""

from __future__ import annotations

import json

import pytest

from uavsim.cli import main
from uavsim.output.figures import FIGURE_STEMS


def test_bench_figures_reports_both_runs_and_the_figures_alone(
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ["bench", "figures", "--repeats", "1", "--duration", "1"]
    assert main([*argv, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["scenario"] == "quick" and report["duration_s"] == 1.0
    assert report["repeats"] == 1 and report["limit_s"] == 2.0
    timings = ("run", "no_figures", "import", "write_all_figures", "write_all_figures_one_process")
    for key in timings:
        timing = report[key]
        assert set(timing) == {"wall_s", "cpu_s", "runs_s"}
        assert len(timing["runs_s"]) == 1 and timing["wall_s"] == timing["runs_s"][0] > 0
        assert timing["cpu_s"] > 0
    for kind in ("wall", "cpu"):
        run, none = report["run"][f"{kind}_s"], report["no_figures"][f"{kind}_s"]
        assert report["difference_s"][kind] == pytest.approx(run - none)
        inside = report["import"][f"{kind}_s"] + report["write_all_figures"][f"{kind}_s"]
        assert report["figures_s"][kind] == pytest.approx(inside)
    assert report["files"] == len(FIGURE_STEMS)  # one PNG per figure
    alone, forked = (
        report[k]["wall_s"] for k in ("write_all_figures_one_process", "write_all_figures")
    )
    assert report["round_speedups"] == [pytest.approx(alone / forked)]
    assert report["speedup"] == pytest.approx(alone / forked)
    assert len(report["load"]) == 2


def test_bench_figures_text_gives_every_median_and_the_verdict(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from uavsim.experiments import bench_figures

    def timing(wall: float, cpu: float) -> bench_figures.Timing:
        return bench_figures.Timing.of([wall, wall + 1.0, wall - 0.5], [cpu, cpu, cpu])

    result = bench_figures.FiguresBenchResult(
        scenario="quick",
        duration_s=None,
        repeats=3,
        run=timing(3.25, 2.5),
        no_figures=timing(1.75, 1.25),
        imported=timing(0.25, 0.2),
        written=timing(1.5, 1.0),
        written_alone=timing(2.5, 2.0),
        round_speedups=(1.5, 2.0, 1.25),
        files=8,
        load=(0.5, 0.75),
    )
    assert result.difference_s == (1.5, 1.25) and result.figures_s == (1.75, 1.2)
    monkeypatch.setattr(bench_figures, "run_figures_bench", lambda **_: result)
    assert main(["bench", "figures"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("figures of `uavsim run quick`: medians of 3")
    assert "(1-minute load 0.5 -> 0.75)" in lines[0]
    expected = "run with figures 3.25 / 2.50 [3.25, 4.25, 2.75]"
    assert lines[1].split() == expected.split()
    alone = "in one process 2.50 / 2.00 [2.50, 3.50, 2.00]"
    assert lines[5].split() == alone.split()
    assert lines[6].split()[:4] == ["difference", "1.50", "/", "1.25"]
    speedup = "write_all_figures 1.50x as fast as in one process [1.50, 2.00, 1.25]"
    assert lines[7].split() == speedup.split()
    assert lines[8].endswith("1.75 s wall-clock, 1.20 s CPU: within the 2 s limit")


@pytest.mark.parametrize("bad", [["--repeats", "0"], ["--duration", "0"]])
def test_bench_figures_bad_arguments_exit_2(bad: list[str], capsys) -> None:
    assert main(["bench", "figures", *bad]) == 2
    assert bad[0] in capsys.readouterr().err
