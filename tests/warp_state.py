"""Every array of MuJoCo Warp's ``Data`` as torch views: to snapshot, restore and compare a simulation's state."""

from __future__ import annotations

import torch
import warp as wp


def warp_arrays(data, prefix: str = "data") -> dict[str, torch.Tensor]:
    """Torch views of every Warp array of MuJoCo Warp's ``Data`` (contacts and constraints included)."""
    found = {}
    for name, value in vars(data).items():
        if isinstance(value, wp.array):
            if value.size > 0:
                found[f"{prefix}.{name}"] = wp.to_torch(value)
        elif hasattr(value, "__dict__"):
            found.update(warp_arrays(value, f"{prefix}.{name}"))
    return found


def snapshot(arrays: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Copies of the views of :func:`warp_arrays`, for :func:`restore`."""
    return {name: array.clone() for name, array in arrays.items()}


def restore(arrays: dict[str, torch.Tensor], saved: dict[str, torch.Tensor]) -> None:
    """Write a :func:`snapshot` back into the simulation's arrays."""
    for name, array in arrays.items():
        array.copy_(saved[name])
