"""What ``train.py`` keeps when training stops on an exception: the last weights, if they are still finite."""

from __future__ import annotations

import sys
from pathlib import Path

import torch

from barlowwalk.checkpoint import newest_readable
from barlowwalk.run_dir import CHECKPOINT


def all_finite(state) -> bool:
    """Whether every floating-point tensor in a (nested) state dict is finite (one device sync per tensor: only
    for the rare save after a failure)."""
    if isinstance(state, torch.Tensor):
        return not state.is_floating_point() or bool(torch.isfinite(state).all())
    if isinstance(state, dict):
        return all(all_finite(v) for v in state.values())
    if isinstance(state, (list, tuple)):
        return all(all_finite(v) for v in state)
    return True


def weights_finite(checkpoint: dict) -> bool:
    """Whether the model and optimizer states (``*_state_dict``) of a checkpoint dict are finite."""
    return all_finite({k: v for k, v in checkpoint.items() if k.endswith("state_dict")})


def save_after_failure(runner, run_dir: Path, err: Exception) -> bool:
    """After ``err`` stopped ``runner.learn``: save ``model_<it>.pt`` (the weights of the last iteration) unless
    they hold NaN/inf, and print what was kept and the ``--resume`` command. Returns True when ``err`` is an
    ``OSError`` (disk full, a read-only directory, ...), which these lines explain without a traceback."""
    reason = f"{type(err).__name__}: {(str(err).strip().splitlines() or [''])[0]}"
    print(f"\nTraining stopped at iteration {runner.current_learning_iteration} by {reason}", file=sys.stderr)
    checkpoint = None
    if not weights_finite(runner.alg.save()):
        print("The weights hold NaN/inf: not saved.", file=sys.stderr)
    else:
        checkpoint = run_dir / f"model_{runner.current_learning_iteration}.pt"
        try:
            runner.save(str(checkpoint))
            print(f"Saved {checkpoint}.", file=sys.stderr)
        except OSError as save_err:
            print(f"Could not save {checkpoint} ({save_err.strerror}).", file=sys.stderr)
            checkpoint = None
    checkpoint = checkpoint or newest_readable(run_dir, accept=weights_finite)
    if checkpoint is None:
        print(f"{run_dir} holds no checkpoint with finite weights: nothing to resume.", file=sys.stderr)
    else:
        iteration = CHECKPOINT.match(checkpoint.name).group(1)
        print(f"Continue with: python train.py --resume --load_run {run_dir} --checkpoint {iteration}",
              file=sys.stderr)
    return isinstance(err, OSError)
