"""``uavsim train`` end to end (needs the 'train' extra: CI runs ``pytest -m train`` after
installing it): a short training, its folder, resuming, the exported policy equal to
the torch policy, flown through ``planner.options.policy``."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.train

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from uavsim.cli import main  # noqa: E402
from uavsim.errors import ConfigError  # noqa: E402
from uavsim.experiments.train import TrainOptions, export_policy, lanes_of  # noqa: E402
from uavsim.mission.loop import Mission  # noqa: E402
from uavsim.planner.learned import MlpPolicy, load_policy  # noqa: E402
from uavsim.scenario import load_scenario  # noqa: E402
from uavsim.scenario.generate import generate_family  # noqa: E402

SHORT = ["--lanes", "2", "--n-steps", "128", "--batch-size", "256", "--no-progress"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("train") / "run"
    code = main(["train", "--steps", "4096", "--out", str(out), "--checkpoint-every", "2048",
                 "--families", "paper-random,urban", "--seeds", "1001-1002", *SHORT])  # fmt: skip
    assert code == 0
    return out


def test_a_short_training_fills_its_folder(trained: Path) -> None:
    for name in ("policy.npz", "learning_curve.csv", "learning_curve.png", "train.json"):
        assert (trained / name).is_file(), name
    assert (trained / "checkpoints" / "latest.zip").is_file()
    summary = json.loads((trained / "train.json").read_text())
    assert summary["steps"] >= 4096 and summary["command"].startswith("uavsim train")
    assert summary["scenarios"] == [
        "paper-random seed 1001", "paper-random seed 1002", "urban seed 1001", "urban seed 1002"
    ]  # fmt: skip
    with open(trained / "learning_curve.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(r["steps"]) for r in rows] == sorted(int(r["steps"]) for r in rows)
    assert int(rows[-1]["steps"]) == summary["steps"]


def test_numpy_inference_equals_the_torch_policy(trained: Path) -> None:
    from stable_baselines3 import PPO

    model = PPO.load(trained / "checkpoints" / "latest.zip", device="cpu")
    weights, biases = export_policy(model)
    net = MlpPolicy(weights, biases)
    shipped = load_policy(trained / "policy.npz").network
    obs = np.random.default_rng(0).uniform(-1, 1, size=(16, net.n_inputs)).astype(np.float32)
    with torch.no_grad():
        tensor = torch.as_tensor(obs)
        latent = model.policy.mlp_extractor.forward_actor(model.policy.extract_features(tensor))
        logits = model.policy.action_net(latent).numpy()
        actions, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(net.logits(obs), logits, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(shipped.logits(obs), logits, rtol=1e-4, atol=1e-4)
    assert np.array_equal(net.act(obs), actions)


def test_the_trained_policy_flies_through_planner_options(trained: Path) -> None:
    scenario = load_scenario("quick").with_settings(
        {"planner.name": "learned", "planner.options": {"policy": str(trained / "policy.npz")},
         "timing.duration_s": 6.0}
    )  # fmt: skip
    with Mission(scenario, dynamics="kinematic", snapshots=False) as mission:
        result = mission.run(progress=False)
    assert result.metrics["planner"] == "learned" and result.metrics["ticks"] == 30


def test_resume_continues_to_the_new_step_count(trained: Path) -> None:
    before = json.loads((trained / "train.json").read_text())["steps"]
    code = main(["train", "--steps", "6144", "--out", str(trained), "--resume",
                 "--families", "paper-random,urban", "--seeds", "1001-1002", *SHORT])  # fmt: skip
    assert code == 0
    after = json.loads((trained / "train.json").read_text())["steps"]
    assert before < after and after >= 6144
    assert main(["train", "--steps", "10", "--out", str(trained), *SHORT]) == 2  # no --resume


def test_two_workers_train_the_same_policy_as_one(tmp_path: Path) -> None:
    # the lanes give the same slots in the same order wherever they are stepped (with
    # three lanes, fixed shares of two processes would order them 0, 2, 1)
    policies = []
    for workers in ("1", "2"):
        out = tmp_path / f"workers{workers}"
        code = main(["train", "--steps", "1024", "--out", str(out), "--workers", workers,
                     "--families", "paper-random", "--seeds", "1001-1002", *SHORT,
                     "--lanes", "3", "--batch-size", "128"])  # fmt: skip
        assert code == 0
        with np.load(out / "policy.npz") as arrays:
            policies.append({name: arrays[name] for name in arrays.files})
    assert policies[0].keys() == policies[1].keys()
    for name in set(policies[0]) - {"meta"}:  # the meta records the command and wall time
        assert np.array_equal(policies[0][name], policies[1][name]), name


def test_reported_seeds_are_refused() -> None:
    with pytest.raises(ConfigError, match="--seeds: 7 is a reported seed"):
        TrainOptions(seeds=(1001, 7))


def test_lanes_hold_one_team_size_each() -> None:
    scenarios = [generate_family(f, s) for f in ("paper-random", "patrol-wide") for s in
                 (1001, 1002, 1003)]  # fmt: skip
    lanes = lanes_of(scenarios, 5)
    assert len(lanes) == 5
    for lane in lanes:
        assert len({len(s.agents) for s in lane}) == 1
    sizes = {len(s.agents) for s in scenarios}
    assert {len(lane[0].agents) for lane in lanes} == sizes


def test_the_readme_stable_baselines3_example_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import re

    readme = Path(__file__).resolve().parent.parent / "docs" / "explanation" / "learning.md"
    blocks = re.findall(r"```py\n(.*?)```", readme.read_text(), flags=re.S)
    assert len(blocks) == 1 and "stable_baselines3" in blocks[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], str(readme), "exec"), {"__name__": "readme"})
    assert (tmp_path / "ppo-recon.zip").is_file()
