"""Run folders that two runs never share, and a run id in every output.

A run takes its folder before it simulates: the folder is created (or checked writable), an
exclusive lock is taken on ``.encircle.lock`` inside it (released by the kernel when the process
ends, however it ends), and a folder that holds another run's outputs is refused unless
``force``, which removes those outputs first. The default folder,
``runs/<scenario>-<YYYYmmdd-HHMMSS>-<run id tail>``, is created exclusively, so runs started in
the same second land in different folders.
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import os
import secrets
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from encircle.errors import EncircleError

LOCK_NAME = ".encircle.lock"
#: what a run writes (and ``force`` removes); anything else in the folder is left alone
OUTPUT_PATTERNS = (
    "metrics.json",
    "scenario.yaml",
    "outline.*",
    "run.mcap",
    "run.mcap.partial",
    "timeseries_*.csv",
    "*.png",
    "mission.gif",
    "mission.mp4",
    "report.html",
    "*.tmp",
)


class RunFolderError(EncircleError):
    """An output folder that cannot be used (in use, a previous run, not writable)."""


def new_run_id() -> str:
    """A unique id: UTC time to the microsecond and 48 random bits."""
    now = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%S%fZ")
    return f"{now}-{secrets.token_hex(6)}"


@dataclass
class RunFolder:
    """A folder held by one run: ``path`` and ``run_id``; :meth:`release` drops the lock."""

    path: Path
    run_id: str
    _lock: IO[str] | None = field(default=None, repr=False)

    def release(self) -> None:
        if self._lock is not None:
            self._lock.close()  # closing the descriptor releases the flock
            self._lock = None


def previous_outputs(path: Path) -> list[Path]:
    """Files of an earlier run in ``path``."""
    found: set[Path] = set()
    for pattern in OUTPUT_PATTERNS:
        found.update(p for p in path.glob(pattern) if p.is_file())
    return sorted(found)


def _lock(path: Path, run_id: str, where: str) -> IO[str]:
    try:
        handle = open(path / LOCK_NAME, "a+")
    except OSError as exc:
        raise RunFolderError(f"{where}: cannot write in the folder ({exc.strerror})") from None
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        holder = handle.read().strip() or "another run"
        handle.close()
        raise RunFolderError(f"{where}: another run is writing there ({holder})") from None
    handle.seek(0)
    handle.truncate()
    handle.write(f"run {run_id}, pid {os.getpid()}\n")
    handle.flush()
    return handle


def _probe_writable(path: Path, where: str) -> None:
    probe = path / f".write-probe-{secrets.token_hex(4)}"
    try:
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise RunFolderError(f"{where}: the folder is not writable ({exc.strerror})") from None


def claim(out: Path | None, scenario_name: str, force: bool = False) -> RunFolder:
    """Take an output folder for a new run (see the module's docstring)."""
    run_id = new_run_id()
    if out is None:
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        out = Path("runs") / f"{scenario_name}-{stamp}-{run_id[-6:]}"
        try:
            out.mkdir(parents=True, exist_ok=False)
        except OSError as exc:
            raise RunFolderError(f"{out}: cannot create the run folder ({exc.strerror})") from None
    where = f"--out {out}"
    if out.exists() and not out.is_dir():
        raise RunFolderError(f"{where}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunFolderError(f"{where}: cannot create the folder ({exc.strerror})") from None
    lock = _lock(out, run_id, where)
    try:
        old = previous_outputs(out)
        if old and not force:
            raise RunFolderError(
                f"{where}: holds a previous run ({', '.join(p.name for p in old[:3])}"
                f"{', ...' if len(old) > 3 else ''}); choose another folder or pass --force to "
                "replace it"
            )
        for p in old:
            p.unlink(missing_ok=True)
        _probe_writable(out, where)
    except BaseException:
        lock.close()
        raise
    return RunFolder(out, run_id, lock)
