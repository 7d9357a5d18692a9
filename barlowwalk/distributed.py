"""One policy on several processes: ``torchrun --nproc_per_node N train.py ...``, one process per GPU.

rsl-rl 5.5.1 does the distributed training itself, reading torchrun's ``WORLD_SIZE``, ``RANK`` and ``LOCAL_RANK``:
``OnPolicyRunner`` starts the NCCL process group and requires ``device == f"cuda:{LOCAL_RANK}"``; ``PPO`` broadcasts
rank 0's actor and critic when ``learn`` starts, averages the gradients of all of ``actor.parameters()`` and
``critic.parameters()`` over the ranks after every backward pass (the optimizer's parameters: BarlowWalk's encoder
and Barlow projector and SLR's transition model are part of the actor, so the auxiliary losses' gradients are averaged
too), averages the KL divergence and broadcasts rank 0's adaptive learning rate; the empirical normalizers all-reduce
their statistics; its ``Logger`` writes only on rank 0 and counts every rank's steps. So the ranks' parameters stay
identical while each rank steps its own envs.

What the workflow adds (this module, :class:`~barlowwalk.runner.BarlowRunner` and ``train.py``): each rank gets the
device ``cuda:LOCAL_RANK`` (:func:`rank_device`) and seeds ``seed + RANK`` (:func:`rank_seed`) for its envs and torch;
rank 0 alone creates the run directory, writes ``config.yaml``, TensorBoard events and checkpoints, and tells the
other ranks the directory (:func:`share_from_main`); on the CPU the process group uses gloo instead of NCCL (tests).
A checkpoint is an ordinary one-process checkpoint: it loads on one GPU or the CPU.
"""

from __future__ import annotations

import atexit
import os
from dataclasses import dataclass
from typing import TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class World:
    """This process's place among torchrun's processes (``1, 0, 0`` without torchrun)."""

    world_size: int
    rank: int
    """Global rank; rank 0 writes the run directory."""
    local_rank: int
    """Rank on this node: the GPU index."""

    @property
    def is_distributed(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def world() -> World:
    """The torchrun environment variables rsl-rl reads (``WORLD_SIZE``, ``RANK``, ``LOCAL_RANK``)."""
    return World(int(os.getenv("WORLD_SIZE", "1")), int(os.getenv("RANK", "0")), int(os.getenv("LOCAL_RANK", "0")))


def rank_device(requested: str | None, resolved: str) -> str:
    """The device of this rank: ``resolved`` (from ``--device``, else the default) without torchrun, else
    ``cuda:LOCAL_RANK`` for a GPU run (rsl-rl requires it; ``--device cuda`` or none), made the current CUDA device
    before the envs are built (so no rank opens a context on GPU 0), and ``cpu`` for a CPU run."""
    import torch
    from tron1_env.utils.config import ConfigError

    w = world()
    if not w.is_distributed or not resolved.startswith("cuda"):
        return resolved
    own = f"cuda:{w.local_rank}"
    if requested not in (None, "cuda", own):
        raise ConfigError(f"--device {requested}: under torchrun each process uses the GPU of its LOCAL_RANK "
                          f"({own} here); pass --device cuda or leave --device out.")
    torch.cuda.set_device(w.local_rank)
    return own


def rank_seed(seed: int) -> int:
    """``seed + RANK``: every rank's envs and sampling differ (rank 0 keeps the configured seed)."""
    return seed + world().rank


def describe(device: str) -> str:
    """Where training runs, for the console: ``device``, or e.g. ``4 processes (cuda:0 here, gloo)``."""
    w = world()
    if not w.is_distributed:
        return device
    import torch.distributed as dist

    backend = f", {dist.get_backend()}" if dist.is_initialized() else ""
    return f"{w.world_size} processes ({device} here{backend})"


def share_from_main(value: T) -> T:
    """Rank 0's ``value`` on every rank (a broadcast of a picklable object); ``value`` itself without torchrun."""
    import torch.distributed as dist

    if not (dist.is_available() and dist.is_initialized()):
        return value
    box = [value]
    dist.broadcast_object_list(box, src=0)
    return box[0]


def init_cpu_process_group() -> None:
    """Start the default process group on gloo (rsl-rl starts NCCL, which has no CPU tensors)."""
    import torch.distributed as dist

    w = world()
    dist.init_process_group(backend="gloo", rank=w.rank, world_size=w.world_size)


def destroy_process_group_at_exit() -> None:
    """End the default process group when the process exits (rsl-rl leaves it open; torch warns about an NCCL
    group left open)."""
    import torch.distributed as dist

    def destroy() -> None:
        if dist.is_initialized():
            dist.destroy_process_group()

    atexit.register(destroy)
