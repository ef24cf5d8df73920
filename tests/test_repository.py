"""The repository's promises: README quick start and CI run the same test command."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TEST_COMMAND = (
    "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && .venv/bin/python -m pytest"
)


def test_readme_and_ci_share_the_test_command() -> None:
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    assert TEST_COMMAND in readme
    ci_lines = [line.strip() for line in ci.splitlines()]
    assert TEST_COMMAND in ci_lines


def test_top_level_layout() -> None:
    for name in ("pyproject.toml", "uavsim", "planner", "models", "tests", "README.md"):
        assert (ROOT / name).exists(), name


def test_models_and_planner_do_not_import_pybullet() -> None:
    for package in ("models", "planner"):
        for path in (ROOT / package).glob("*.py"):
            text = path.read_text()
            assert "import pybullet" not in text, path
            assert "from uavsim" not in text, path


def _blas_threads_after_import(env_value: str | None) -> str:
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if env_value is not None:
        env["OPENBLAS_NUM_THREADS"] = env_value
    code = "import os, uavsim; print(os.environ['OPENBLAS_NUM_THREADS'])"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    return out.stdout.strip()


def test_uavsim_defaults_blas_to_one_thread_but_respects_the_user() -> None:
    assert _blas_threads_after_import(None) == "1"
    assert _blas_threads_after_import("3") == "3"
