"""The ``uavsim`` command as a user meets it: fast help, ``--version``, ``list``, Ctrl-C,
run folder names, ``--gui`` without a display, negative numbers in options."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uavsim.cli import COMMANDS, build_parser, main
from uavsim.cli._subcommands import glue_negative_values
from uavsim.models.compiled import COMPILE_NOTICE

HEAVY = ("numpy", "pybullet", "matplotlib", "scipy", "control", "dask", "distributed", "tqdm")
UAVSIM = [sys.executable, "-m", "uavsim"]


def _help_lines() -> list[list[str]]:
    from uavsim.cli.bench import startup_arguments

    return startup_arguments()


# ---------------------------------------------------------------------------------------
# start-up
# ---------------------------------------------------------------------------------------


def test_help_of_every_command_imports_no_heavy_module() -> None:
    code = (
        "import sys\n"
        "from uavsim.cli import main\n"
        f"for args in {_help_lines()!r}:\n"
        "    try:\n"
        "        main(args)\n"
        "    except SystemExit as exc:\n"
        "        assert exc.code == 0, args\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    assert proc.stdout.strip().splitlines()[-1] == "[]"


def test_every_help_answers_in_under_half_a_second() -> None:
    from uavsim.experiments.bench_startup import STARTUP_LIMIT_S, run_startup_bench

    result = run_startup_bench(_help_lines(), repeats=3)
    assert set(result.median_s) == {"uavsim " + " ".join(a) for a in _help_lines()}
    assert "uavsim bench startup --help" in result.median_s
    slow = {k: v for k, v in result.median_s.items() if v >= STARTUP_LIMIT_S}
    assert not slow, f"over {STARTUP_LIMIT_S} s: {slow}"


def test_bench_startup_prints_medians(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "startup", "--repeats", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["repeats"] == 1 and report["limit_s"] == 0.5
    assert {"uavsim --help", "uavsim run --help", "uavsim list --help"} <= set(report["median_s"])
    assert report["slowest_s"] == max(report["median_s"].values())
    assert main(["bench", "startup", "--repeats", "0"]) == 2


def test_version() -> None:
    import uavsim

    proc = subprocess.run([*UAVSIM, "--version"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"uavsim {uavsim.__version__}"
    from importlib.metadata import version

    assert uavsim.__version__ == version("uavsim")  # the package's, as installed


# ---------------------------------------------------------------------------------------
# list
# ---------------------------------------------------------------------------------------


def test_list_shows_every_registered_name_with_its_summary(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from uavsim.control.registry import CONTROLLERS
    from uavsim.models.quadrotor import VEHICLES
    from uavsim.planner.registry import PLANNERS, planner_summary, register_planner
    from uavsim.scenario import SCENARIOS
    from uavsim.scenario.generate import FAMILIES

    class Still:
        """Hold position."""

        def reset(self, grid, n_agents, rng):  # pragma: no cover - never flown
            pass

    register_planner("still-test", Still)
    try:
        assert main(["list"]) == 0
        text = capsys.readouterr().out
        assert main(["list", "--json"]) == 0
        table = json.loads(capsys.readouterr().out)
    finally:
        PLANNERS.unregister("still-test")
    assert list(table) == ["scenarios", "families", "planners", "controllers", "vehicles"]
    for kind, registry in (
        ("scenarios", SCENARIOS),
        ("families", FAMILIES),
        ("controllers", CONTROLLERS),
        ("vehicles", VEHICLES),
    ):
        assert [e["name"] for e in table[kind]] == list(registry.names())
        for name in registry.names():
            summary = registry.entry(name).summary
            assert summary and f"{name}  " in text and summary in text
    planners = {e["name"]: e for e in table["planners"]}
    assert set(planners) == set(PLANNERS.names()) | {"still-test"}
    assert planners["efe"]["summary"] == planner_summary("efe")
    # a planner registered without a summary shows its docstring's first line and source
    assert planners["still-test"]["summary"] == "Hold position."
    assert "still-test" in text and "Hold position. (code)" in text
    assert main(["list", "vehicles"]) == 0
    only = capsys.readouterr().out
    assert only.startswith("vehicles:") and "planners" not in only


# ---------------------------------------------------------------------------------------
# negative numbers
# ---------------------------------------------------------------------------------------


def test_negative_values_are_glued_to_their_option() -> None:
    parser = build_parser()
    assert glue_negative_values(parser, ["sensor-study", "--altitudes", "-50,100"]) == [
        "sensor-study",
        "--altitudes=-50,100",
    ]
    assert glue_negative_values(parser, ["sensor-study", "--altitudes", "-50:100:25"])[1] == (
        "--altitudes=-50:100:25"
    )
    assert glue_negative_values(parser, ["run", "quick", "--seed", "-3"])[-1] == "--seed=-3"
    # a flag takes no value, a non-number is not a value: left alone
    assert glue_negative_values(parser, ["run", "--quiet", "-5"]) == ["run", "--quiet", "-5"]
    assert glue_negative_values(parser, ["run", "--out", "-x"]) == ["run", "--out", "-x"]


@pytest.mark.parametrize("argv", [["--altitudes", "-50,100"], ["--altitudes=-50,100"]])
def test_a_negative_altitude_reaches_its_check(
    argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "study"
    assert main(["sensor-study", *argv, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    wanted = "altitudes must be finite numbers > 0 m, got -50 in '-50,100'"
    assert err == f"uavsim: error: --altitudes: {wanted}"
    assert not out.exists()


def test_a_negative_seed_reaches_its_check(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "quick", "--seed", "-3"]) == 2
    assert capsys.readouterr().err.strip() == "uavsim: error: --seed: must be >= 0, got -3"


# ---------------------------------------------------------------------------------------
# run folders
# ---------------------------------------------------------------------------------------


def test_default_run_folder_names_what_was_overridden() -> None:
    from uavsim.cli.run import default_run_folder
    from uavsim.scenario import load_scenario, with_overrides

    paper = load_scenario("paper")

    def folder(**overrides: object) -> str:
        return str(default_run_folder(paper, with_overrides(paper, **overrides)))

    assert folder() == "runs/paper-seed1"
    assert folder(planner="efe") == "runs/paper-efe-seed1"
    assert folder(duration_s=100.0) == "runs/paper-100s-seed1"
    assert folder(duration_s=2.5, controller="lqr", seed=4) == "runs/paper-2.5s-lqr-seed4"
    assert folder(planner="efe", duration_s=100.0) == "runs/paper-efe-100s-seed1"
    # the scenario's own values change nothing: it is the same mission
    assert folder(planner="aif", duration_s=500.0, controller="pid", seed=1) == folder()
    # options that do not change the results do not change the name
    assert folder(figures=False, snapshot_every_s=10.0) == folder()


def test_runs_that_differ_do_not_collide_and_a_taken_folder_names_overwrite(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    base = ["run", "quick", "--duration", "1", "--no-figures", "--quiet"]
    assert main(base) == 0
    assert main([*base, "--planner", "lawnmower"]) == 0
    runs = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert runs == ["quick-1s-seed7", "quick-lawnmower-1s-seed7"]
    metrics = json.loads((tmp_path / "runs" / runs[1] / "metrics.json").read_text())
    assert metrics["planner"] == "lawnmower"
    capsys.readouterr()
    assert main(base) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "runs/quick-1s-seed7" in err[0] and "--overwrite" in err[0]
    assert main([*base, "--overwrite"]) == 0


def test_unknown_names_are_one_line_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "quick", "--planner", "zigzag"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("uavsim: error: --planner: unknown planner 'zigzag'; known: aif")
    assert main(["run", "quick", "--controller", "mpc"]) == 2
    assert "--controller: unknown controller 'mpc'; known: pid, lqr" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------
# --gui without a display
# ---------------------------------------------------------------------------------------


@pytest.mark.skipif(sys.platform in ("darwin", "win32"), reason="X11 only")
@pytest.mark.parametrize("display", [None, ":987"])
def test_gui_without_a_display_is_one_line(tmp_path: Path, display: str | None) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    if display is not None:
        env["DISPLAY"] = display
    out = tmp_path / "gui"
    proc = subprocess.run(
        [*UAVSIM, "run", "quick", "--gui", "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("uavsim: error: --gui: ")
    assert ("DISPLAY is not set" if display is None else f"cannot open display '{display}'") in (
        lines[0]
    )
    assert not out.exists()


# ---------------------------------------------------------------------------------------
# Ctrl-C
# ---------------------------------------------------------------------------------------

RUN_FILES = ("scenario.toml", "ticks.csv", "ticks.csv.partial", "metrics.json")


def _interrupt(args: list[str], trigger: object, *, importtime: bool = False) -> tuple:
    """Start ``uavsim ARGS``, send SIGINT when ``trigger`` says so, return (rc, stderr)."""
    cmd = [sys.executable, *(["-X", "importtime"] if importtime else []), "-m", "uavsim", *args]
    # Ctrl-C as from a terminal: a test run from a background job (where SIGINT is
    # ignored, and a child inherits that) must not turn the interrupt into nothing
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    head: list[str] = []
    try:
        if callable(trigger):
            deadline = time.monotonic() + 120
            while not trigger() and proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.002)
        else:  # a module name: its import has just finished (python -X importtime)
            assert proc.stderr is not None
            for line in proc.stderr:
                head.append(line)
                if line.startswith("import time:") and line.split("|")[-1].strip() == trigger:
                    break
            else:
                raise AssertionError(f"{trigger} was never imported")
        assert proc.poll() is None, "the command ended before the interrupt"
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, "".join(head) + rest


def _assert_interrupted(rc: int, stderr: str) -> None:
    assert "Traceback" not in stderr, stderr
    assert rc == 130, stderr
    # (the compile notice, when the kernels' cache is stale, comes before it)
    lines = [ln for ln in stderr.splitlines() if not ln.startswith("import time:")]
    assert lines in (["uavsim: interrupted"], [COMPILE_NOTICE, "uavsim: interrupted"]), stderr


@pytest.mark.parametrize(
    "module",
    [
        "argparse",  # while uavsim.cli is being imported
        "uavsim.cli",  # as main starts: the parser, then PyBullet and numpy
        "uavsim.sim._pybullet",  # the mission modules and matplotlib being imported
        "uavsim.mission.loop",  # the scenario being read, the world built
    ],
)
def test_ctrl_c_during_start_up(tmp_path: Path, module: str) -> None:
    out = tmp_path / "run"
    rc, stderr = _interrupt(["run", "quick", "--out", str(out)], module, importtime=True)
    _assert_interrupted(rc, stderr)
    assert not out.exists()


def test_ctrl_c_during_a_run(tmp_path: Path) -> None:
    out = tmp_path / "run"
    started = 0.0

    def flying() -> bool:
        nonlocal started
        if not out.is_dir():
            return False
        started = started or time.monotonic()
        return time.monotonic() - started > 0.5

    rc, stderr = _interrupt(["run", "paper", "--no-figures", "--out", str(out)], flying)
    _assert_interrupted(rc, stderr)
    assert not out.exists()  # the folder the command created is gone again
    # into a folder that existed: it stays, empty
    out.mkdir()
    started = 0.0
    rc, stderr = _interrupt(["run", "paper", "--no-figures", "--out", str(out)], flying)
    _assert_interrupted(rc, stderr)
    assert out.is_dir() and list(out.iterdir()) == []
    # into a folder whose parent did not exist either (the default runs/NAME): both go
    out = tmp_path / "runs" / "paper-seed1"
    started = 0.0
    rc, stderr = _interrupt(["run", "paper", "--no-figures", "--out", str(out)], flying)
    _assert_interrupted(rc, stderr)
    assert list(tmp_path.iterdir()) == [tmp_path / "run"]


def test_ctrl_c_while_the_run_folder_is_written(tmp_path: Path) -> None:
    """Stopped while the run folder is written: one line, exit 130, and the folder holds
    either nothing of the run or its complete data (scenario, table and metrics) with the
    figures drawn so far, each whole; never a table without its metrics."""
    out = tmp_path / "run"
    rc, stderr = _interrupt(
        ["run", "quick", "--out", str(out)], lambda: (out / "scenario.toml").exists()
    )
    _assert_interrupted(rc, stderr)
    left = sorted(p.name for p in out.iterdir()) if out.exists() else []
    data = ["metrics.json", "scenario.toml", "snapshots.npz", "ticks.csv"]
    assert left == [] or [name for name in left if not name.startswith("fig")] == data, left
    assert not [name for name in left if name.startswith(".") or "partial" in name], left
    # the folder is free for the next run
    assert (
        main(["run", "quick", "--out", str(out), "--duration", "1", "--quiet", "--overwrite"]) == 0
    )
    assert (out / "metrics.json").is_file()


def test_ctrl_c_while_the_figures_are_drawn_stops_both_drawing_processes(tmp_path: Path) -> None:
    """Ctrl-C once the first figure is written (the figures drawn in two processes where
    the machine allows): one line, exit 130, every figure left is a whole PNG, and
    nothing is written after the command has ended (the drawing child stopped too)."""
    out = tmp_path / "run"
    rc, stderr = _interrupt(["run", "quick", "--out", str(out)], lambda: any(out.glob("fig*.png")))
    _assert_interrupted(rc, stderr)
    left = sorted(p.name for p in out.iterdir())
    time.sleep(1.0)
    assert sorted(p.name for p in out.iterdir()) == left
    assert not [name for name in left if name.startswith(".") or "partial" in name], left
    for name in left:
        if name.endswith(".png"):
            data = (out / name).read_bytes()
            assert data.startswith(b"\x89PNG") and data.endswith(b"IEND\xaeB`\x82"), name


def _flown_quick() -> object:
    from uavsim.mission.loop import run_mission
    from uavsim.scenario import load_scenario, with_overrides

    return run_mission(with_overrides(load_scenario("quick"), duration_s=1.0))


def test_write_run_data_are_all_or_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An interrupt in the middle of the data's writes removes what was written."""
    import uavsim.output.run_folder as run_folder

    result = _flown_quick()

    def interrupted(path: object, result: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(run_folder, "write_ticks", interrupted)
    folder = run_folder.RunFolder(tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        run_folder.write_run(folder, result, figures=True)  # type: ignore[arg-type]
    (tmp_path / "run" / "notes.txt").write_text("mine")
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["notes.txt"]


@pytest.mark.parametrize("forked", [False, True])
def test_an_interrupt_while_the_figures_are_drawn_keeps_the_data_and_drawn_figures(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, forked: bool
) -> None:
    """The run flew and its data are written: stopped after the first figure, the folder
    keeps the data, that figure, and nothing half-written. Drawn in two processes, each
    stops after its first figure (this process's ``fig2_mt_2d``, the child's
    ``fig2_mt_3d``)."""
    import uavsim.output.figures.parallel as parallel
    import uavsim.output.figures.save as save
    import uavsim.output.run_folder as run_folder

    if forked and not hasattr(os, "fork"):
        pytest.skip("no os.fork here")
    monkeypatch.setattr(parallel, "can_fork", lambda: forked)

    result = _flown_quick()
    real_write, saved = save.atomic_write_bytes, []

    def write_once_then_interrupt(path: Path, data: bytes) -> Path:
        if saved:
            raise KeyboardInterrupt
        saved.append(real_write(path, data))
        return saved[0]

    monkeypatch.setattr(save, "atomic_write_bytes", write_once_then_interrupt)
    folder = run_folder.RunFolder(tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        run_folder.write_run(folder, result, figures=True)  # type: ignore[arg-type]
    left = sorted(p.name for p in (tmp_path / "run").iterdir())
    data = ["metrics.json", "scenario.toml", "snapshots.npz", "ticks.csv"]  # quick keeps a replay
    figures = [saved[0].name, *(["fig2_mt_3d.png"] if forked else [])]
    assert left == sorted([*data, *figures]), left
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["ticks"] == result.metrics["ticks"]  # type: ignore[attr-defined]


def test_broken_pipe_is_quiet() -> None:
    """``uavsim reference scenario | head -1``: no traceback when the reader is gone."""
    read_fd, write_fd = os.pipe()
    os.close(read_fd)  # the reader is gone before the first line is written
    proc = subprocess.Popen(
        [*UAVSIM, "reference", "scenario"], stdout=write_fd, stderr=subprocess.PIPE, text=True
    )
    os.close(write_fd)
    _, stderr = proc.communicate(timeout=60)
    assert stderr == ""
    assert proc.returncode == 1


def test_commands_table_lists_every_module() -> None:
    names = [name for name, _, _ in COMMANDS]
    assert {"run", "list", "reference", "bench", "tune", "sweep", "sensor-study"} <= set(names)
    parser = build_parser()
    for name in names:
        with pytest.raises(SystemExit) as exc:
            parser.parse_args([name, "--help"])
        assert exc.value.code == 0
