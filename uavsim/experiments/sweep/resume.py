"""Resuming a sweep: which finished runs are reused, and what is moved aside.

Every run has its own folder ``DIR/runs/RUN_ID`` holding ``run.json`` (the run's key,
:func:`uavsim.experiments.identity.run_key`, and code version); a run is finished when
its ``metrics.json`` exists (written last). :func:`arrange` reuses a finished run only
when its key is the one asked for now; a folder holding anything else (another key, an
unfinished run, no ``run.json``) is moved aside, never deleted, into
``DIR/aside/STAMP/RUN_ID``, and the run is flown again. Folders of ``DIR/runs`` that the
sweep no longer names are moved aside too, and a run found aside whose key is asked for
again is moved back and reused. :class:`SweepResult` counts what happened.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavsim.errors import ConfigError
from uavsim.experiments.sweep.execute import JobOutput
from uavsim.experiments.sweep.plan import SweepJob
from uavsim.output.atomic import atomic_write_bytes, atomic_write_text
from uavsim.output.run_folder import METRICS_FILE

__all__ = ["ASIDE_DIR", "RUN_FILE", "RunStore", "SweepResult", "arrange", "open_sweep_folder"]

#: The identity file of a run folder.
RUN_FILE = "run.json"
#: Where folders that no longer match are kept.
ASIDE_DIR = "aside"


@dataclass
class SweepResult:
    """Outcome of :func:`uavsim.experiments.sweep.run_sweep`."""

    #: Results rows of every finished run, in job order.
    rows: list[dict[str, Any]] = field(default_factory=list)
    #: Run ids flown by this call.
    ran: list[str] = field(default_factory=list)
    #: Those of ``ran`` whose folder held a run of another identity (or an unfinished one), moved
    #: aside first.
    reflown: list[str] = field(default_factory=list)
    #: Run ids whose finished run of the same identity was reused.
    reused: list[str] = field(default_factory=list)
    #: Folders moved into ``DIR/aside`` by this call (their paths relative to ``DIR``).
    kept_aside: list[str] = field(default_factory=list)
    #: Run id -> one-line error of the runs that failed.
    failed: dict[str, str] = field(default_factory=dict)

    def report(self) -> str:
        """One line: how many runs were reused, flown, re-flown, kept aside, failed."""
        return (
            f"{len(self.reused)} run(s) reused, {len(self.ran)} flown "
            f"({len(self.reflown)} of them re-flown because the run changed), "
            f"{len(self.kept_aside)} older folder(s) kept aside, {len(self.failed)} failed"
        )


def open_sweep_folder(out: Path) -> Path:
    """The sweep folder, absolute, created and checked writable.

    Raises
    ------
    ConfigError
        It cannot be created or written; the folders this call created are removed.
    """
    out = out.expanduser().resolve()
    created = [p for p in (out, *out.parents) if not p.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        for folder in created:  # innermost first
            try:
                folder.rmdir()
            except OSError:
                break
        raise ConfigError(f"--out: cannot write into {out}: {exc.strerror}") from None
    return out


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _finished_key(folder: Path) -> str | None:
    """The key of a finished run folder (``run.json`` and ``metrics.json``), else None."""
    info = _read_json(folder / RUN_FILE)
    if info is None or not (folder / METRICS_FILE).is_file():
        return None
    key = info.get("key")
    return key if isinstance(key, str) else None


class RunStore:
    """The sweep folder: runs by id, the aside area, and what each run folder holds.

    Parameters
    ----------
    out : Path
        The sweep folder (:func:`open_sweep_folder`); ``runs/`` is created in it.
    """

    def __init__(self, out: Path) -> None:
        self.out = out
        self.runs = out / "runs"
        self.stamp = time.strftime("%Y%m%dT%H%M%S")
        self.runs.mkdir(parents=True, exist_ok=True)

    def aside_folder(self) -> Path:
        """``aside/STAMP``: where this call moves folders."""
        path = self.out / ASIDE_DIR / self.stamp
        k = 1
        base = path
        while path.exists() and not path.is_dir():  # pragma: no cover - a file named so
            path = base.with_name(f"{base.name}-{k}")
            k += 1
        return path

    def move_aside(self, folder: Path) -> str:
        """Move a folder aside; return its new path relative to the sweep folder."""
        target_dir = self.aside_folder()
        target_dir.mkdir(parents=True, exist_ok=True)
        target = target_dir / folder.name
        k = 1
        while target.exists():
            target = target_dir / f"{folder.name}-{k}"
            k += 1
        os.replace(folder, target)
        return target.relative_to(self.out).as_posix()

    def aside_index(self) -> dict[str, Path]:
        """Key -> folder of every finished run kept aside (the newest of equal keys)."""
        index: dict[str, Path] = {}
        aside = self.out / ASIDE_DIR
        if not aside.is_dir():
            return index
        for folder in sorted(aside.glob("*/*")):
            if folder.is_dir():
                key = _finished_key(folder)
                if key is not None:
                    index[key] = folder
        return index

    def write(self, job: SweepJob, output: JobOutput) -> None:
        """Write a run's files into ``runs/RUN_ID`` (a folder renamed into place)."""
        final = self.runs / job.run_id
        incoming = self.runs / f".{job.run_id}.incoming"
        if incoming.exists():
            shutil.rmtree(incoming)
        incoming.mkdir()
        info: dict[str, Any] = {
            "run_id": job.run_id,
            "key": output.key,
            "code_version": output.code_version,
        }
        info["values"] = {k: v for k, v in job.values}
        for name, data in output.files.items():
            if name != METRICS_FILE:
                atomic_write_bytes(incoming / name, data)
        atomic_write_text(incoming / RUN_FILE, json.dumps(info, indent=2, sort_keys=True) + "\n")
        metrics = output.files.get(METRICS_FILE)
        if metrics is None:
            metrics = (json.dumps(output.metrics, sort_keys=True) + "\n").encode()
        atomic_write_bytes(incoming / METRICS_FILE, metrics)
        if final.exists():  # another run appeared meanwhile: keep it, aside
            self.move_aside(final)
        os.replace(incoming, final)

    def write_error(self, job: SweepJob, error: str) -> None:
        """``runs/RUN_ID/error.txt``: why a run failed."""
        folder = self.runs / job.run_id
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_text(folder / "error.txt", error + "\n")


def arrange(
    jobs: Sequence[SweepJob], keys: Mapping[str, str], store: RunStore, result: SweepResult
) -> tuple[dict[str, dict[str, Any]], list[SweepJob]]:
    """Reuse what matches, move aside what does not.

    Returns
    -------
    reused : dict of str to dict
        Run id -> ``metrics.json`` of each finished run reused (also listed in
        ``result.reused``).
    todo : list of SweepJob
        The jobs to fly, in job order.
    """
    wanted = {job.run_id for job in jobs}
    for folder in sorted(store.runs.iterdir()):
        if folder.name.startswith("."):
            if folder.is_dir() and folder.name.endswith(".incoming"):
                shutil.rmtree(folder)  # a write cut short: nothing of it was reported
            continue
        if folder.is_dir() and folder.name not in wanted:
            result.kept_aside.append(store.move_aside(folder))
    aside = store.aside_index()
    reused: dict[str, dict[str, Any]] = {}
    todo: list[SweepJob] = []
    for job in jobs:
        key = keys[job.run_id]
        folder = store.runs / job.run_id
        changed = False
        if folder.exists() and _finished_key(folder) != key:
            result.kept_aside.append(store.move_aside(folder))
            changed = True
        if not folder.exists() and key in aside:
            os.replace(aside.pop(key), folder)
        metrics = _read_json(folder / METRICS_FILE) if folder.exists() else None
        if metrics is not None:
            reused[job.run_id] = metrics
            result.reused.append(job.run_id)
        else:
            todo.append(job)
            if changed:
                result.reflown.append(job.run_id)
    return reused, todo
