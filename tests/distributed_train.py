"""``train.py`` under torchrun that records what each rank did, for ``tests/test_distributed.py``.

``torchrun --nproc_per_node N tests/distributed_train.py OUT_DIR <train.py flags>`` runs ``train.main`` unchanged;
at the end of ``learn`` each rank writes ``OUT_DIR/rank<RANK>.pt``: its algorithm state (``alg.save()``: actor, critic,
optimizer), its env's last ``policy`` observations and seed, the run directory it was given, the checkpoints it
saved, and its process group's backend and size.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import torch  # noqa: E402
import torch.distributed as dist  # noqa: E402

import train  # noqa: E402
from barlowwalk.runner import BarlowRunner  # noqa: E402

OUT_DIR = Path(sys.argv.pop(1))
saved: list[str] = []
learn, save = BarlowRunner.learn, BarlowRunner.save


def save_and_record(self: BarlowRunner, path: str, infos: dict | None = None) -> None:
    saved.append(Path(path).name)
    save(self, path, infos)


def learn_and_record(self: BarlowRunner, *args, **kwargs) -> None:
    learn(self, *args, **kwargs)
    record = {
        "alg": self.alg.save(),
        "policy_obs": self.env.get_observations()["policy"].cpu(),
        "env_seed": self.env.cfg.seed,
        "log_dir": self.logger.log_dir,
        "saved": saved,
        "backend": dist.get_backend(),
        "world_size": dist.get_world_size(),
    }
    torch.save(record, OUT_DIR / f"rank{dist.get_rank()}.pt")


BarlowRunner.save, BarlowRunner.learn = save_and_record, learn_and_record
sys.exit(train.main(sys.argv[1:]))
