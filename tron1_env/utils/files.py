"""Atomic file writes: a reader, or the next run, never sees a half-written file."""

from __future__ import annotations

import os
from pathlib import Path
from typing import IO, Callable


def atomic_write(path: str | Path, write: Callable[[IO], None], binary: bool = False) -> None:
    """Call ``write(f)`` on a temporary file beside ``path`` (``.<name>.<pid>.tmp``), flush it to disk and rename
    it to ``path``. If anything fails (disk full, killed mid-write) ``path`` keeps its previous content, and the
    temporary file is removed (or, after a kill, left for :func:`barlowwalk.checkpoint.remove_stale_temp_files`)."""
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
