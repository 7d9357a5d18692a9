"""Checkpoints for the evaluation tests: the shipped tron1_flat BarlowWalk policy, and an untrained one.

Also a small terrain (4 m tiles, 3 levels, two columns per type) as ``--set`` assignments, so that the envs of the
evaluation tests build in a second or two on the CPU.
"""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TRAINED_FLAT = REPO / "resources" / "policies" / "tron1_flat_barlow.pt"
"""BarlowWalk on tron1_flat, 801 iterations on an H100 (walks at 0.5 m/s on flat ground without falling)."""

SMALL_TERRAIN = {
    "terrain.tile_size": 4.0,
    "terrain.num_levels": 3,
    "terrain.num_cols": 12,
    "terrain.border": 2.0,
    "terrain.platform_size": 2.0,
}
"""Env-config overrides (``tron1_env.make``) of the small terrain."""
SMALL_TERRAIN_SETS = [f"env.{key}={value}" for key, value in SMALL_TERRAIN.items()]
"""The same as ``--set`` assignments."""


def save_untrained_checkpoint(path: Path, algo: str = "barlow") -> Path:
    """A freshly initialised ``algo`` policy for tron1_flat, saved like a training checkpoint (with its config)."""
    from barlowwalk import run_config
    from barlowwalk.runner import BarlowRunner

    run = run_config.resolve(task="tron1_flat", algo=algo, flags={"env.num_envs": 1})
    runner = BarlowRunner.build(run, "cpu")
    runner.save(str(path))
    return path
