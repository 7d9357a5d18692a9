"""Atomic file writes: a reader, or the next run, never sees a half-written file."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import IO, Callable

TEMP_FILE = re.compile(r"^\..+\.(\d+)\.tmp$")
"""The name :func:`atomic_write` gives its temporary file, ``.<name>.<pid>.tmp``; group 1 is the writer's pid."""


def atomic_write(path: str | Path, write: Callable[[IO], None], binary: bool = False) -> None:
    """Call ``write(f)`` on a temporary file beside ``path`` (``.<name>.<pid>.tmp``), flush it to disk and rename
    it to ``path``. If anything fails (disk full, killed mid-write) ``path`` keeps its previous content, and the
    temporary file is removed (or, after a kill, left for :func:`remove_stale_temp_files`)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb" if binary else "w") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as err:  # name the file (a failed write() does not)
        err.filename = err.filename or str(path)
        raise
    finally:
        tmp.unlink(missing_ok=True)


def remove_stale_temp_files(root: str | Path) -> list[Path]:
    """Remove the ``.<name>.<pid>.tmp`` files that :func:`atomic_write` left in the run directories under ``root``
    when a run was killed mid-save: those whose writer is gone (its pid is dead, or the process with that pid
    started after the file was last written). Returns the removed paths."""
    removed = []
    for tmp in Path(root).glob("*/.*.tmp"):
        match = TEMP_FILE.match(tmp.name)
        if match is None:
            continue
        started = _process_start_time(int(match.group(1)))
        try:
            if started is None or tmp.stat().st_mtime < started - 2.0:  # 2 s: the start time's resolution
                tmp.unlink()
                removed.append(tmp)
        except FileNotFoundError:  # its writer finished (or another start removed it) meanwhile
            pass
    return removed


def _process_start_time(pid: int) -> float | None:
    """When process ``pid`` started (seconds since the epoch), or None if there is no such process."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
        boot = next(float(line.split()[1]) for line in Path("/proc/stat").read_text().splitlines()
                    if line.startswith("btime"))
        return boot + int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22 of proc(5): starttime in ticks
    except FileNotFoundError:
        return None
    except OSError:  # no /proc (not Linux): alive or not, with no start time to compare
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return None
        except PermissionError:
            pass
        return float("-inf")
