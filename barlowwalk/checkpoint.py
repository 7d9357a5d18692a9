"""Checkpoint files: written atomically, and self-describing (each holds its run's config).

A checkpoint is rsl-rl's dict (``actor_state_dict``, ``critic_state_dict``, ``optimizer_state_dict``, ``iter``,
``infos``); :class:`~barlowwalk.runner.BarlowRunner` puts ``{"config": <run config tree>, "learning_rate": ...}``
in ``infos``, so a checkpoint copied out of its run directory (``play.py --policy file.pt``) can still be played.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import torch
from tron1_env.utils.config import ConfigError
from tron1_env.utils.files import atomic_write

from barlowwalk.run_dir import CHECKPOINT, checkpoints

def atomic_save(obj, path: str | Path) -> None:
    """``torch.save(obj, path)`` through a temporary file in the same directory and ``os.replace``: a reader never
    sees a half-written checkpoint, even if training is killed mid-write. Serialised in memory first, so that a full
    disk is an ``OSError`` naming the file (torch's writer turns it into an opaque ``RuntimeError``)."""
    buffer = io.BytesIO()
    torch.save(obj, buffer)
    atomic_write(path, lambda f: f.write(buffer.getbuffer()), binary=True)


def read_checkpoint(path: str | Path, map_location: str = "cpu") -> dict:
    """The checkpoint dict at ``path``. A file that is not one (truncated, garbage, an exported policy) is a
    :class:`ConfigError` naming it and the newest checkpoint beside it that does load."""
    problem = _load_or_reason(path, map_location)
    if isinstance(problem, dict):
        return problem
    hint = ""
    other = newest_readable(Path(path).parent, but=Path(path))
    if other is not None:
        iteration = CHECKPOINT.match(other.name).group(1)
        hint = f" The newest checkpoint there that loads: {other} (--checkpoint {iteration})."
    raise ConfigError(f"{path} is not a readable checkpoint ({problem}).{hint}")


def _load_or_reason(path: str | Path, map_location: str = "cpu") -> dict | str:
    """The checkpoint dict at ``path``, or why it cannot be one (a one-line reason)."""
    try:
        data = torch.load(path, map_location=map_location, weights_only=False)
    except Exception as err:  # torch.load raises many types for a cut-off or foreign file (zip, pickle, EOF, ...)
        lines = str(err).strip().splitlines()
        return f"{type(err).__name__}: {lines[0] if lines else 'empty'}"
    if not isinstance(data, dict) or "actor_state_dict" not in data:
        return "no actor_state_dict: not a training checkpoint"
    return data


def newest_readable(directory: Path, but: Path | None = None, accept=None) -> Path | None:
    """The ``model_N.pt`` of ``directory`` with the largest ``N`` that loads (other than ``but``, and whose dict
    ``accept(checkpoint)`` approves, if given)."""
    for path in reversed(checkpoints(directory).values()):
        if but is not None and path.resolve() == but.resolve():
            continue
        loaded = _load_or_reason(path)
        if isinstance(loaded, dict) and (accept is None or accept(loaded)):
            return path
    return None


def check_models_match(checkpoint: dict, train_cfg: dict, path: str | Path) -> None:
    """Refuse a checkpoint whose algorithm, actor or critic class differs from the ones ``train_cfg`` builds (the
    run config's ``train`` tree): its weights cannot load, and the error says which classes clash."""
    saved = (saved_run_config(checkpoint) or {}).get("train") or {}
    for section in ("algorithm", "actor", "critic"):
        theirs = (saved.get(section) or {}).get("class_name")
        ours = train_cfg[section]["class_name"]
        if theirs is not None and theirs != ours:
            raise ConfigError(
                f"{path} holds a {_short(theirs)} {section}, but the config builds a {_short(ours)}: drop --config "
                f"and --algo to use the checkpoint's own config, or load a checkpoint trained with {_short(ours)}.")


def _short(class_name: str) -> str:
    return class_name.rpartition(":")[2]


def saved_run_config(checkpoint: dict) -> dict | None:
    """The run config tree stored in a checkpoint by :class:`~barlowwalk.runner.BarlowRunner` (None if absent)."""
    infos = checkpoint.get("infos") or {}
    return infos.get("config") if isinstance(infos, dict) else None
