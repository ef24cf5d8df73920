"""Modules of compiled (numba) kernels: warmed up once per process, and said so when they compile.

Each module of kernels (:mod:`uavsim.planner.fast`, :mod:`uavsim.models._sensor_kernels`,
:mod:`uavsim.sim._fleet_kernels`, ...) has a ``warm_up()`` that calls every kernel once on
the argument types the package uses, which loads them from numba's on-disk cache (about
0.1-0.3 s) or, the first time on a machine or after the source changed, compiles them
(seconds each; about half a minute for all of them). :func:`warmed` runs it once per
process. Before the first compilation of a process it writes one line to stderr (or calls
the function given to :func:`set_compile_notice`), so a first run that pauses says why.

Whether a module will compile is read from numba's cache: its index files
(``__pycache__/STEM.FUNCTION-LINE.pyXY.nbi``) are written at the first compilation, and
numba compiles again when the source file is newer than them.

Pure Python; no numba import here.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sys import UnraisableHookArgs

__all__ = ["COMPILE_NOTICE", "set_compile_notice", "warmed", "will_compile"]

#: The line said before the first compilation of a process.
COMPILE_NOTICE = "uavsim: compiling kernels, once, about 30 s (cached for later runs)"

_LOCK = threading.Lock()
_WARM: set[str] = set()
_NOTICE: list[Callable[[str], None] | None] = []
_SAID: list[bool] = []


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def set_compile_notice(notice: Callable[[str], None] | None) -> None:
    """Where the compile notice goes: a callable taking the line, or ``None`` for nowhere.

    The default writes it to stderr.
    """
    _NOTICE[:] = [notice]


@dataclass(frozen=True)
class _Cache:
    """What numba has cached of a module's kernels, against what they are compiled from."""

    #: The cache's index files (``__pycache__/STEM.FUNCTION-LINE.pyXY.nbi``), one per kernel.
    indexes: list[Path]
    #: The latest modification time of the kernels' sources [s since the epoch].
    newest_source: float

    @classmethod
    def of(cls, module: ModuleType) -> _Cache | None:
        """The cache of ``module``'s kernels (``None`` for a module without a source file).

        The sources are the module's file (for a package, every module of its folder: its
        kernels may live in them) and the files of the compiled helpers it imports from
        elsewhere (numba dispatchers among its attributes, e.g. ``planner/fast/arith.py``'s):
        numba compiles a helper into each kernel that calls it but checks only the kernel's
        own file against its cache, so a changed helper would be served stale.
        """
        source = Path(module.__file__ or "")
        if not source.is_file():
            return None
        if source.name == "__init__.py":
            sources = sorted(source.parent.glob("*.py"))
            indexes = sorted((source.parent / "__pycache__").glob("*.nbi"))
        else:
            sources = [source]
            indexes = sorted((source.parent / "__pycache__").glob(f"{source.stem}.*.nbi"))
        for value in vars(module).values():
            code = getattr(getattr(value, "py_func", None), "__code__", None)
            helper = Path(code.co_filename) if code is not None else None
            if helper is not None and helper.is_file() and helper not in sources:
                sources.append(helper)
        return cls(indexes, max(p.stat().st_mtime for p in sources))

    @property
    def stale(self) -> bool:
        """No index, or none written since the newest source changed: the kernels compile."""
        if not self.indexes:
            return True
        return max(p.stat().st_mtime for p in self.indexes) < self.newest_source

    def drop_stale_indexes(self) -> None:
        """Delete the indexes older than a source, so numba compiles those kernels again
        instead of loading them (it would check only each kernel's own file, not the
        helpers compiled into it)."""
        for index in self.indexes:
            try:
                if index.stat().st_mtime < self.newest_source:
                    index.unlink()
            except OSError:  # gone already (another process), or not ours to delete
                pass


def will_compile(module: ModuleType) -> bool:
    """Whether warming ``module`` up compiles kernels (no fresh numba cache for it).

    For a package, its modules' caches and sources count (its kernels may live in them);
    so do the sources of the compiled helpers the module imports.
    """
    cache = _Cache.of(module)
    return cache is not None and cache.stale


def warmed(module: ModuleType) -> ModuleType:
    """``module`` after its ``warm_up()`` has run once in this process (thread-safe).

    Parameters
    ----------
    module : ModuleType
        A module of kernels with a ``warm_up()`` function.

    Returns
    -------
    ModuleType
        The same module.
    """
    name = module.__name__
    if name in _WARM:
        return module
    with _LOCK:
        if name not in _WARM:
            cache = _Cache.of(module)  # read once: for the notice, then to drop stale indexes
            if cache is not None and not _SAID and cache.stale:
                _SAID.append(True)
                notice = _NOTICE[0] if _NOTICE else _stderr
                if notice is not None:
                    notice(COMPILE_NOTICE)
            if cache is not None:
                cache.drop_stale_indexes()
            with _interrupts_kept():
                module.warm_up()
            _WARM.add(name)
    return module


@contextmanager
def _interrupts_kept() -> Iterator[None]:
    """Raise, at the end, a Ctrl-C that numba's compiler swallowed.

    A ``KeyboardInterrupt`` raised inside one of llvmlite's ctypes callbacks (its object
    cache's) cannot leave the callback: Python reports it as unraisable (a traceback on
    stderr) and the compilation goes on. Here such an interrupt is kept, not printed, and
    raised once the kernels are warm; every other unraisable exception is reported as
    before.
    """
    kept: list[bool] = []
    previous = sys.unraisablehook

    def keep(unraisable: UnraisableHookArgs) -> None:
        if unraisable.exc_type is not None and issubclass(unraisable.exc_type, KeyboardInterrupt):
            kept.append(True)
        else:
            previous(unraisable)

    sys.unraisablehook = keep
    try:
        yield
    finally:
        sys.unraisablehook = previous
    if kept:
        raise KeyboardInterrupt
