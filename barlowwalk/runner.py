"""``BarlowRunner``: rsl-rl's ``OnPolicyRunner`` with what the workflow needs, and nothing copied from it.

- Checkpoints are written atomically and carry the run config and the learning rate (:mod:`barlowwalk.checkpoint`).
- ``load`` continues counting after the checkpoint's iteration: ``model_1.pt`` resumes at iteration 2, so a resumed
  run's checkpoints continue the numbering. rsl-rl's ``PPO.load`` restores the optimizer, and with it the
  (adaptive) learning rate in ``alg.learning_rate`` and the optimizer's parameter groups.
- A resumed run's reward and episode-length curves continue the checkpoint's (its window of the last finished
  episodes travels in the checkpoint), and the first episodes of a run with ``init_at_random_ep_len`` are not counted.
- The console shows one line per iteration, and episode statistics stay on the device (:class:`~barlowwalk.logger.RunLogger`).
- The code state rsl-rl stores in ``<run>/git/`` is this repository's.
- The log directory can be given after construction (:meth:`set_log_dir`), so nothing is written before the env,
  the models and the checkpoint have all loaded.
- Under ``torchrun`` (rsl-rl's multi-GPU training, see :mod:`barlowwalk.distributed`) each rank's envs get the seed
  ``env.seed + RANK``, and on the CPU the process group uses gloo instead of rsl-rl's NCCL.
- With a ``deadline`` (``train.py --time_limit``), ``learn`` raises :class:`TimeLimitReached` after the first
  iteration that ends past it, so the caller can save that iteration and stop (under torchrun, rank 0's clock decides
  for every rank, so that all stop after the same iteration).
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import torch
from rsl_rl.runners import OnPolicyRunner
from tron1_env.utils.config import ConfigError

from barlowwalk import distributed
from barlowwalk.checkpoint import atomic_save
from barlowwalk.logger import RunLogger

REPO_ROOT = Path(__file__).resolve().parents[1]


class TimeLimitReached(Exception):
    """``BarlowRunner.learn`` passed its ``deadline``; ``current_learning_iteration`` is the last completed one."""


class BarlowRunner(OnPolicyRunner):
    """``OnPolicyRunner(env, train_cfg, log_dir, device)`` plus ``run_config``, the run's config tree (stored in
    every checkpoint)."""

    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu", run_config: dict | None = None):
        super().__init__(env, train_cfg, log_dir, device)
        self.run_config = run_config
        self.logger.__class__ = RunLogger
        self.logger.git_status_repos = [str(REPO_ROOT)]
        self.alg.update = self._finite_update(self.alg.update)
        self.deadline: float | None = None  # time.monotonic() after which learn stops
        self.logger.log = self._stop_at_deadline(self.logger.log)

    def _finite_update(self, update):
        """``alg.update`` that raises once its losses (host floats already) are NaN or inf: rsl-rl's sampler
        would fail on a NaN std later with an unclear message, ours would not fail at all."""

        def checked() -> dict[str, float]:
            losses = update()
            bad = sorted(name for name, value in losses.items() if not math.isfinite(value))
            if bad:
                raise FloatingPointError(
                    f"Non-finite losses in iteration {self.current_learning_iteration} ({', '.join(bad)}): NaN or inf "
                    "reached the learner (train.check_for_nan=true finds the env step that produced it).")
            return losses

        return checked

    def _stop_at_deadline(self, log):
        """``logger.log``, which rsl-rl calls once per iteration after its update, then raises
        :class:`TimeLimitReached` once the ``deadline`` has passed."""

        def logged(**kwargs) -> None:
            log(**kwargs)
            if self.deadline is not None and distributed.share_from_main(time.monotonic() >= self.deadline):
                raise TimeLimitReached(f"iteration {self.current_learning_iteration} ended past the time limit")

        return logged

    @classmethod
    def build(cls, run, device: str) -> "BarlowRunner":
        """The env of a :class:`~barlowwalk.run_config.RunConfig` on ``device`` and a runner for it (``.env``)."""
        import tron1_env

        from barlowwalk.train_config import train_dict

        if run.train.algorithm.get("update_mode") == "graph" and torch.device(device).type != "cuda":
            raise ConfigError(f"'train.algorithm.update_mode' = 'graph' needs a CUDA device, got {device}: use"
                              " 'rollout' (the same update, eager) or 'trajectories'.")
        env_cfg = dataclasses.replace(run.env, seed=distributed.rank_seed(run.env.seed))
        env = tron1_env.make(run.task, cfg=env_cfg, device=device)
        return cls(env, train_dict(run.train), None, device, run.to_dict())

    def _configure_multi_gpu(self) -> None:
        """rsl-rl's, except that a CPU run under torchrun starts its process group on gloo (rsl-rl's demands
        ``cuda:LOCAL_RANK`` and starts NCCL); the process group ends at exit."""
        w = distributed.world()
        if w.is_distributed and torch.device(self.device).type == "cpu":
            distributed.init_cpu_process_group()
            self.is_distributed = True
            self.gpu_world_size, self.gpu_global_rank, self.gpu_local_rank = w.world_size, w.rank, w.local_rank
            self.cfg["multi_gpu"] = {"global_rank": w.rank, "local_rank": w.local_rank, "world_size": w.world_size}
        else:
            super()._configure_multi_gpu()
        if self.is_distributed:
            distributed.destroy_process_group_at_exit()

    def set_log_dir(self, log_dir: str | Path) -> None:
        """Where ``learn`` writes TensorBoard events and checkpoints."""
        self.logger.log_dir = str(log_dir)

    def learn(self, num_learning_iterations: int, init_at_random_ep_len: bool = False) -> None:
        """rsl-rl's ``learn``; with ``init_at_random_ep_len``, the first episodes do not enter the curves."""
        self.logger.start_episodes(partial=init_at_random_ep_len)
        super().learn(num_learning_iterations, init_at_random_ep_len)

    def save(self, path: str, infos: dict | None = None) -> None:
        """rsl-rl's checkpoint dict, written atomically, with ``infos = {"config", "learning_rate",
        "episode_window", "curriculum", **infos}`` (the logger's last finished episodes and the env's curricula, so
        that a resumed run's curves and curricula continue)."""
        saved = self.alg.save()
        saved["iter"] = self.current_learning_iteration
        saved["infos"] = {"config": self.run_config, "learning_rate": self.alg.learning_rate,
                          "episode_window": self.logger.episode_window(),
                          "curriculum": self.env.curriculum_state(), **(infos or {})}
        atomic_save(saved, path)
        self.logger.save_model(path, self.current_learning_iteration)

    def load(self, path: str, load_cfg: dict | None = None, strict: bool = True, map_location: str | None = None):
        """rsl-rl's ``load``; then the next ``learn`` starts at the iteration after the checkpoint's, and (when the
        whole checkpoint is loaded) the curves continue from its window of finished episodes and the env's curricula
        from their saved state. Weights that do not fit the models are a one-line :class:`ConfigError` naming the
        file and the first mismatch, instead of torch's page of size mismatches."""
        try:
            infos = super().load(path, load_cfg, strict, map_location)
        except RuntimeError as err:
            if "state_dict" not in str(err):
                raise
            lines = [line.strip() for line in str(err).splitlines() if line.strip()]
            detail = next((line for line in lines[1:] if "size mismatch" in line), lines[-1])
            raise ConfigError(f"{path} does not fit the configured models ({lines[0]} {detail}): load it with the "
                              "config it was trained with (its run's config.yaml).") from None
        if load_cfg is None or load_cfg.get("iteration"):
            self.current_learning_iteration += 1
        if load_cfg is None and infos and "episode_window" in infos:
            self.logger.load_episode_window(infos["episode_window"])
        if load_cfg is None and infos and "curriculum" in infos:
            self.env.load_curriculum_state(infos["curriculum"])
        return infos
