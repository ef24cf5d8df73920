"""Modules of compiled kernels warm up once per process and say so before compiling."""

from __future__ import annotations

import os
import sys
import types
from pathlib import Path

import pytest

from uavsim.models import compiled


def _kernel_module(folder: Path, name: str) -> types.ModuleType:
    """A module with a warm_up() that counts its calls, backed by a file in ``folder``."""
    source = folder / f"{name}.py"
    source.write_text("CALLS = []\ndef warm_up():\n    CALLS.append(1)\n")
    module = types.ModuleType(name)
    module.__file__ = str(source)
    exec(source.read_text(), module.__dict__)
    return module


def test_will_compile_reads_the_cache_indexes_against_the_source(tmp_path: Path) -> None:
    module = _kernel_module(tmp_path, "kern_a")
    assert compiled.will_compile(module)  # no cache yet
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    index = cache / "kern_a.f-3.py311.nbi"
    index.write_text("")
    source = Path(module.__file__)
    os.utime(source, (1_000_000.0, 1_000_000.0))
    os.utime(index, (2_000_000.0, 2_000_000.0))
    assert not compiled.will_compile(module)  # cached after the source's last change
    os.utime(source, (3_000_000.0, 3_000_000.0))
    assert compiled.will_compile(module)  # the source changed since
    (cache / "other.g-1.py311.nbi").write_text("")  # another module's cache counts not
    assert compiled.will_compile(module)


def test_warm_up_runs_once_and_the_notice_is_said_once(tmp_path: Path, monkeypatch) -> None:
    said: list[str] = []
    monkeypatch.setattr(compiled, "_SAID", [])
    monkeypatch.setattr(compiled, "_WARM", set())
    compiled.set_compile_notice(said.append)
    try:
        first = _kernel_module(tmp_path, "kern_b")
        second = _kernel_module(tmp_path, "kern_c")
        assert compiled.warmed(first) is first
        compiled.warmed(first)
        compiled.warmed(second)
        assert first.CALLS == [1] and second.CALLS == [1]
        assert said == [compiled.COMPILE_NOTICE]  # once per process, not per module
    finally:
        compiled.set_compile_notice(compiled._stderr)


def test_a_cached_module_warms_up_without_a_notice(tmp_path: Path, monkeypatch) -> None:
    said: list[str] = []
    monkeypatch.setattr(compiled, "_SAID", [])
    monkeypatch.setattr(compiled, "_WARM", set())
    module = _kernel_module(tmp_path, "kern_d")
    (tmp_path / "__pycache__").mkdir()
    index = tmp_path / "__pycache__" / "kern_d.f-1.py311.nbi"
    index.write_text("")
    os.utime(Path(module.__file__), (1_000_000.0, 1_000_000.0))
    compiled.set_compile_notice(said.append)
    try:
        compiled.warmed(module)
    finally:
        compiled.set_compile_notice(compiled._stderr)
    assert module.CALLS == [1] and said == []


def test_a_helper_changed_in_another_file_makes_the_kernels_stale(
    tmp_path: Path, monkeypatch
) -> None:
    """numba checks only a kernel's own file: a compiled helper it imports from another
    file (as planner/fast/arith.py's) counts as its source, and an index older than the
    helper is dropped before the warm-up, so numba compiles the kernel again."""
    helpers = tmp_path / "helpers"
    helpers.mkdir()
    helper_source = helpers / "arith_like.py"
    helper_source.write_text("def add(a, b):\n    return a + b\n")
    helper_ns: dict = {}
    exec(compile(helper_source.read_text(), str(helper_source), "exec"), helper_ns)

    class Dispatcher:  # what numba's njit returns: the Python function as py_func
        py_func = staticmethod(helper_ns["add"])

    module = _kernel_module(tmp_path, "kern_g")
    module.add = Dispatcher()  # "from helpers.arith_like import add"
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    index = cache / "kern_g.f-1.py311.nbi"
    index.write_text("")
    os.utime(Path(module.__file__), (1_000_000.0, 1_000_000.0))
    os.utime(helper_source, (1_000_000.0, 1_000_000.0))
    os.utime(index, (2_000_000.0, 2_000_000.0))
    assert not compiled.will_compile(module)
    monkeypatch.setattr(compiled, "_WARM", set())
    compiled.warmed(module)
    assert index.exists()  # fresh: kept
    os.utime(helper_source, (3_000_000.0, 3_000_000.0))  # the helper changed since
    assert compiled.will_compile(module)
    monkeypatch.setattr(compiled, "_WARM", set())
    monkeypatch.setattr(compiled, "_SAID", [True])  # no notice in the test's output
    compiled.warmed(module)
    assert not index.exists() and module.CALLS == [1, 1]


class _RaisesWhenCollected:
    """An object whose ``__del__`` raises: Python reports that as unraisable, as it does a
    Ctrl-C that lands in one of llvmlite's ctypes callbacks during a compilation."""

    def __init__(self, error: type[BaseException]) -> None:
        self.error = error

    def __del__(self) -> None:
        raise self.error


def _unraisable_module(name: str, error: type[BaseException]) -> types.ModuleType:
    module = types.ModuleType(name)
    module.__file__ = ""  # no source: not "will compile", no notice

    def warm_up() -> None:
        _RaisesWhenCollected(error)  # collected at once: the unraisable exception
        module.DONE = True  # the warm-up went on, as a compilation does

    module.warm_up = warm_up
    return module


def test_a_ctrl_c_swallowed_while_compiling_is_raised_after_it(monkeypatch) -> None:
    monkeypatch.setattr(compiled, "_WARM", set())
    reported: list[object] = []
    monkeypatch.setattr(sys, "unraisablehook", reported.append)
    module = _unraisable_module("kern_e", KeyboardInterrupt)
    with pytest.raises(KeyboardInterrupt):
        compiled.warmed(module)
    assert module.DONE and reported == []  # kept, not printed
    assert sys.unraisablehook == reported.append  # the hook given back
    # any other unraisable error still goes to the hook, and the warm-up ends normally
    other = _unraisable_module("kern_f", ValueError)
    assert compiled.warmed(other) is other
    assert other.DONE and [r.exc_type for r in reported] == [ValueError]


def test_the_package_kernels_are_cached_after_the_session_warm_up() -> None:
    """conftest warms the evidence map's kernels: a later process loads them silently."""
    from uavsim.planner import fast

    assert not compiled.will_compile(fast)
    assert "uavsim.planner.fast" in sys.modules
