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
