"""A trained policy and an env to evaluate it on, from a checkpoint file or a run directory.

The evaluation tools (:mod:`barlowwalk.terrain_eval`, :mod:`barlowwalk.tracking`, :mod:`barlowwalk.latent`) build
their env from the run config the checkpoint carries (or its run's ``config.yaml``), optionally on another task's
env config (a tron1_flat policy on tron1_rough's terrain), with their own overrides on top::

    loaded = load_policy("logs/tron1_rough/<run>", device="cpu", num_envs=16, task="tron1_rough",
                         overrides=lambda env_cfg: {"curriculum.terrain.enabled": False})
    actions = loaded.policy(loaded.env.get_observations())
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tron1_env.utils.config import ConfigError

Overrides = Callable[[Any], dict[str, Any]]
"""``overrides(env_cfg) -> {dotted env key: value}``: env-config changes that may depend on the config itself."""


@dataclass
class LoadedPolicy:
    env: Any
    """The env (a ``LeggedRobot``), built from the checkpoint's run config with the overrides."""
    policy: Any
    """The deterministic actor: ``policy(obs) -> actions``, ``policy.reset(dones)``."""
    run: Any
    """The :class:`~barlowwalk.run_config.RunConfig` the env and the policy were built from."""
    checkpoint: Path
    iteration: int | None

    def load_actor(self, path: str | Path) -> None:
        """Put the actor of another checkpoint of the same models into :attr:`policy`, in place (the env stays)."""
        from barlowwalk.checkpoint import check_models_match, read_checkpoint

        checkpoint = read_checkpoint(path)
        check_models_match(checkpoint, self.run.to_dict()["train"], path)
        self.policy.load_state_dict(checkpoint["actor_state_dict"])
        self.checkpoint, self.iteration = Path(path), checkpoint.get("iter")


def checkpoint_file(source: str | Path) -> Path:
    """``source`` if it is a checkpoint file, the latest ``model_<it>.pt`` if it is a run directory."""
    from barlowwalk.run_dir import find_checkpoint

    path = Path(source)
    if path.is_file():
        return path
    if path.is_dir():
        return find_checkpoint(path)
    raise ConfigError(f"{source}: no such checkpoint file or run directory.")


def saved_config(path: Path, checkpoint: dict) -> dict:
    """The run config tree that trained ``checkpoint`` (read from ``path``): the one it holds, else its run's
    ``config.yaml``."""
    from tron1_env.utils.config import load_yaml

    from barlowwalk.checkpoint import saved_run_config
    from barlowwalk.run_dir import CONFIG_FILE

    saved = saved_run_config(checkpoint)
    if saved is None and (path.parent / CONFIG_FILE).is_file():
        saved = load_yaml(path.parent / CONFIG_FILE)
    if saved is None:
        raise ConfigError(f"{path} holds no run config and has no {CONFIG_FILE} beside it.")
    return saved


def load_policy(
    source: str | Path,
    device: str,
    num_envs: int,
    task: str | None = None,
    overrides: Overrides | None = None,
    sets: list[str] | None = None,
    seed: int | None = None,
) -> LoadedPolicy:
    """The actor of checkpoint ``source`` (a file or a run directory) and an env of ``num_envs`` envs for it.

    Args:
        source: A ``model_<it>.pt`` file or a run directory (its latest checkpoint).
        device: Torch/warp device of the env and the policy.
        num_envs: Envs of the env.
        task: Build the env from this task's config (its YAML and the algo's ``env_overrides``) instead of the
            checkpoint's, when it names another task.
        overrides: Env-config changes applied last (they win over ``sets``).
        sets: ``--set`` assignments (``env.*``; ``train.*`` keys are accepted but change nothing here).
        seed: ``env.seed`` (default: the checkpoint's).
    """
    from barlowwalk import run_config
    from barlowwalk.checkpoint import check_models_match, read_checkpoint
    from barlowwalk.runner import BarlowRunner

    path = checkpoint_file(source)
    checkpoint = read_checkpoint(path)
    saved = saved_config(path, checkpoint)
    other_task = task is not None and run_config.task_of(saved) != task
    run = run_config.resolve(
        config=saved, sets=sets, flags={"env.num_envs": num_envs, "env.seed": seed},
        env_from_task=task if other_task else None, env_overrides=overrides,
    )
    check_models_match(checkpoint, run.to_dict()["train"], path)  # before the env is built
    runner = BarlowRunner.build(run, device)
    runner.load(str(path), load_cfg={"actor": True}, map_location=device)
    return LoadedPolicy(runner.env, runner.get_inference_policy(device), run, path, checkpoint.get("iter"))


def parse_methods(specs: list[str]) -> dict[str, Path]:
    """``["barlow=logs/a/model_9.pt", "logs/b"]`` -> ``{"barlow": ..., "b": ...}``: ``LABEL=CHECKPOINT_OR_RUN``, or
    a bare path labelled by its name (a run directory's, or the file's without ``.pt``)."""
    methods: dict[str, Path] = {}
    for spec in specs:
        label, sep, path = spec.partition("=")
        if not sep:
            label, path = Path(spec).stem, spec
        if not label or not path:
            raise ConfigError(f"'{spec}': give LABEL=CHECKPOINT_OR_RUN, e.g. barlow=logs/tron1_flat/<run>.")
        if label in methods:
            raise ConfigError(f"'{spec}': the label '{label}' is given twice.")
        methods[label] = Path(path)
    return methods
