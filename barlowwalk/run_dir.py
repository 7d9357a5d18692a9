"""Run directories: ``<log_root>/<task>/<YYYY-mm-dd_HH-MM-SS>[.<n>][_<run_name>]/`` (``.<n>`` for the second and later
runs started in the same second), and the runs and checkpoints in them.

A run directory holds ``config.yaml`` (the resolved run config), TensorBoard event files, ``model_<it>.pt``
checkpoints, ``git/`` (the code state rsl-rl records) and, after ``play.py``, ``exported/``.

    python -m barlowwalk.run_dir LOG_ROOT TASK    # prints the latest checkpoint of the task's newest run (for scripts)
"""

from __future__ import annotations

import itertools
import re
import sys
from datetime import datetime
from pathlib import Path

from tron1_env.utils.config import ConfigError, suggest

TIME_FORMAT = "%Y-%m-%d_%H-%M-%S"
CHECKPOINT = re.compile(r"^model_(\d+)\.pt$")
CONFIG_FILE = "config.yaml"


def new_run_dir(log_root: str | Path, task: str, run_name: str = "") -> Path:
    """Create and return a fresh run directory, ``<time>[_<run_name>]``; runs started in the same second (any number
    of them, at once) get ``<time>.2[_<run_name>]``, ``<time>.3...``: each ``mkdir`` either creates a new directory
    or fails because another start took that name, and then the next number is tried."""
    parent = Path(log_root) / task
    parent.mkdir(parents=True, exist_ok=True)
    stamp = datetime.now().strftime(TIME_FORMAT)
    suffix = f"_{run_name}" if run_name else ""
    for n in itertools.count(1):
        run_dir = parent / (stamp + (f".{n}" if n > 1 else "") + suffix)
        try:
            run_dir.mkdir()
            return run_dir
        except FileExistsError:
            continue


def checkpoints(run_dir: Path) -> dict[int, Path]:
    """``{iteration: path}`` of the ``model_<it>.pt`` files in ``run_dir``."""
    found = {}
    for path in Path(run_dir).iterdir():
        match = CHECKPOINT.match(path.name)
        if match:
            found[int(match.group(1))] = path
    return dict(sorted(found.items()))


def list_runs(log_root: str | Path, task: str) -> list[Path]:
    """Runs of ``task`` that hold a checkpoint, oldest first (names start with their start time)."""
    parent = Path(log_root) / task
    if not parent.is_dir():
        return []
    runs = [p for p in parent.iterdir() if p.is_dir() and checkpoints(p)]
    return sorted(runs, key=lambda p: (p.name[: len("YYYY-mm-dd_HH-MM-SS")], p.stat().st_mtime))


def find_run(log_root: str | Path, task: str, load_run: str | None = None) -> Path:
    """The run ``load_run`` of ``task``: ``None`` or ``-1`` for the newest, else a run directory's name, a path to
    one, or a run name (the newest run whose directory ends in ``_<load_run>``)."""
    runs = list_runs(log_root, task)
    where = Path(log_root) / task
    if load_run in (None, "-1"):
        if not runs:
            raise ConfigError(
                f"No run with a checkpoint in {where}/: train one first (python train.py --task {task})."
            )
        return runs[-1]
    if Path(load_run).is_dir() and checkpoints(Path(load_run)):
        return Path(load_run)
    by_name = [r for r in runs if r.name == load_run] or [r for r in runs if r.name.endswith(f"_{load_run}")]
    if by_name:
        return by_name[-1]
    names = [r.name for r in runs]
    hint = suggest(load_run, names) if names else " There are no runs with checkpoints there."
    raise ConfigError(f"No run '{load_run}' in {where}/.{hint}")


def find_checkpoint(run_dir: Path, checkpoint: int | None = None) -> Path:
    """``model_<checkpoint>.pt`` of ``run_dir``; ``None`` or ``-1``: the latest."""
    found = checkpoints(run_dir)
    if not found:
        raise ConfigError(f"{run_dir} holds no checkpoint (model_<iteration>.pt).")
    if checkpoint in (None, -1):
        return found[max(found)]
    if checkpoint not in found:
        raise ConfigError(f"{run_dir} has no model_{checkpoint}.pt. Checkpoints: {', '.join(map(str, found))}.")
    return found[checkpoint]


def main(argv: list[str] | None = None) -> None:
    """Print the absolute path of the latest checkpoint of the newest run of TASK under LOG_ROOT."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        sys.exit("usage: python -m barlowwalk.run_dir LOG_ROOT TASK")
    try:
        print(find_checkpoint(find_run(argv[0], argv[1])).resolve())
    except ConfigError as error:
        sys.exit(str(error))


if __name__ == "__main__":
    main()
