"""Checkpoint files: written atomically, and self-describing (each holds its run's config).

A checkpoint is rsl-rl's dict (``actor_state_dict``, ``critic_state_dict``, ``optimizer_state_dict``, ``iter``,
``infos``); :class:`~barlowwalk.runner.BarlowRunner` puts ``{"config": <run config tree>, "learning_rate": ...}``
in ``infos``, so a checkpoint copied out of its run directory (``play.py --policy file.pt``) can still be played.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch


def atomic_save(obj, path: str | Path) -> None:
    """``torch.save(obj, path)`` through a temporary file in the same directory and ``os.replace``: a reader never
    sees a half-written checkpoint, even if training is killed mid-write."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            torch.save(obj, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def read_checkpoint(path: str | Path, map_location: str = "cpu") -> dict:
    """The checkpoint dict at ``path``."""
    return torch.load(path, map_location=map_location, weights_only=False)


def saved_run_config(checkpoint: dict) -> dict | None:
    """The run config tree stored in a checkpoint by :class:`~barlowwalk.runner.BarlowRunner` (None if absent)."""
    infos = checkpoint.get("infos") or {}
    return infos.get("config") if isinstance(infos, dict) else None
