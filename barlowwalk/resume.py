"""The command line that continues an interrupted ``train.py`` run (printed on Ctrl-C)."""

from __future__ import annotations

import os
import shlex
from pathlib import Path

from barlowwalk.run_config import DEFAULT_TASK


def resume_command(script: str, args, task: str, run_dir: Path, iterations_left: int) -> str:
    """A ``train.py`` command line to paste that resumes ``run_dir`` for ``iterations_left`` iterations: the flags
    that find the run (``--task`` unless the default, ``--log_root`` unless ``logs``) and ``--device`` if given;
    the rest is in the run's ``config.yaml``."""
    relative = os.path.relpath(script)
    words = ["python", os.path.abspath(script) if relative.startswith("..") else relative, "--resume"]
    if task != DEFAULT_TASK:
        words += ["--task", task]
    if args.log_root != "logs":
        words += ["--log_root", args.log_root]
    words += ["--load_run", run_dir.name, "--max_iterations", str(max(iterations_left, 1))]
    if args.device is not None:
        words += ["--device", args.device]
    return shlex.join(words)
