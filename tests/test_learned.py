"""The learned planner: policy files (good, corrupt, mismatched), numpy inference, flying
the shipped policy on any map and team, with torch unimportable."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.scenarios import trio
from uavsim.mission.loop import Mission
from uavsim.planner.learned import (
    SHIPPED,
    LearnedPlanner,
    MlpPolicy,
    load_policy,
    policy_path,
    save_policy,
)
from uavsim.planner.policy_obs import PolicyObservation, PolicyObsParams
from uavsim.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]


def test_the_shipped_policy_is_small_and_fits_its_observation() -> None:
    path = policy_path(SHIPPED)
    assert path.is_file() and path.suffix == ".npz"
    assert path.stat().st_size <= 5 * 1024 * 1024
    loaded = load_policy(SHIPPED)
    assert loaded.network.n_inputs == PolicyObservation.size_for(loaded.obs)
    assert loaded.network.n_actions == loaded.n_headings
    training = loaded.meta["training"]
    assert training["command"].startswith("uavsim train")
    assert all(int(s.rsplit(" ", 1)[1]) > 30 for s in training["scenarios"])  # tuning seeds


def test_the_mlp_by_hand() -> None:
    # one tanh layer of two units, then two logits
    w0, b0 = np.array([[1.0, -1.0], [0.5, 2.0]]), np.array([0.0, 0.1])
    w1, b1 = np.array([[1.0, 0.0], [0.0, -1.0]]), np.array([0.2, 0.0])
    net = MlpPolicy([w0, w1], [b0, b1])
    x = np.array([0.3, -0.2])
    hidden = np.tanh(np.array([0.3 - 0.1, -0.3 - 0.4 + 0.1]))
    assert net.logits(x) == pytest.approx([hidden[0] + 0.2, -hidden[1]])
    assert net.act(x) == 1  # tanh(-0.6) < 0: the second logit is the larger


def _write(tmp_path: Path, name: str, inputs: int, actions: int = 8) -> Path:
    rng = np.random.default_rng(0)
    weights = [rng.normal(size=(inputs, 4)), rng.normal(size=(4, actions))]
    biases = [np.zeros(4), np.zeros(actions)]
    return save_policy(tmp_path / name, weights, biases, PolicyObsParams(), 8)


def test_bad_policy_files_are_one_line_naming_the_file(tmp_path: Path) -> None:
    size = PolicyObservation.size_for(PolicyObsParams())
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"PK\x03\x04 not really a zip file")
    text_file = tmp_path / "text.npz"
    text_file.write_text('{"w0": [1, 2]}\n')  # np.load alone would speak of pickles
    plain = tmp_path / "plain.npz"
    np.savez(plain, w0=np.zeros((2, 2)))
    cases = {
        tmp_path / "missing.npz": "no such policy file",
        corrupt: "not a policy file",
        text_file: "not a policy file (.npz): not a zip archive",
        plain: "not a uavsim policy: missing 'meta'",
        _write(tmp_path, "narrow.npz", size - 1): "layer 0 has weights",
        _write(tmp_path, "actions.npz", size, actions=5): "5 action logits for 8 headings",
    }
    for path, message in cases.items():
        with pytest.raises(ValueError) as caught:
            LearnedPlanner(policy=str(path))
        text = str(caught.value)
        assert text.startswith(str(path)) and message in text and "\n" not in text


def _cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "uavsim", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO,
        timeout=600,
    )


def _scenario_with_policy(tmp_path: Path, policy: str) -> Path:
    text = load_scenario("quick").with_settings(
        {"planner.name": "learned", "planner.options": {"policy": policy}}
    )
    path = tmp_path / "learned.toml"
    path.write_text(text.to_toml(), encoding="utf-8")
    return path


def test_a_corrupt_policy_exits_2_with_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"garbage")
    scenario = _scenario_with_policy(tmp_path, str(bad))
    done = _cli("run", str(scenario), "--out", str(tmp_path / "run"), "--quiet")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and "Traceback" not in done.stderr


def test_quick_flies_the_shipped_policy_with_torch_unimportable(tmp_path: Path) -> None:
    # a sitecustomize on the path makes "import torch" fail in the child process
    shim = tmp_path / "shim"
    shim.mkdir()
    (shim / "sitecustomize.py").write_text("import sys\nsys.modules['torch'] = None\n")
    env = {**os.environ, "PYTHONPATH": str(shim)}
    check = subprocess.run(
        [sys.executable, "-c", "import torch"], env=env, capture_output=True, text=True
    )
    assert check.returncode != 0 and "torch" in check.stderr
    out = tmp_path / "run"
    done = _cli(
        "run", "quick", "--planner", "learned", "--out", str(out), "--no-figures", "--quiet",
        env=env,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["planner"] == "learned" and metrics["coverage_fraction"] > 0.3


@pytest.mark.parametrize("scenario", ["trio", "paper-random"])
def test_the_policy_flies_any_map_and_team_the_same_every_time(scenario: str) -> None:
    from uavsim.scenario.generate import generate_family

    if scenario == "trio":
        spec = trio(6.0, **{"planner.name": "learned", "planner.options": {}})
    else:
        spec = generate_family("paper-random", 1001).with_settings(
            {"planner.name": "learned", "timing.duration_s": 10.0}
        )
    results = []
    for _ in range(2):
        with Mission(spec, dynamics="kinematic", snapshots=False) as mission:
            results.append(mission.run(progress=False))
    first, second = results
    assert np.array_equal(first.ticks.waypoints, second.ticks.waypoints)
    steps = np.hypot(*np.diff(first.ticks.positions[:, :, :2], axis=0).T)
    assert np.nanmax(steps) > 0.5  # the agents move
    assert first.metrics["planner"] == "learned"
