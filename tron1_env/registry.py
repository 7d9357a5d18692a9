"""Task registry: a task name maps to its env class, config class and YAML file under ``configs/tasks``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from tron1_env.config import EnvCfg
from tron1_env.utils.config import ConfigError, dotted_to_nested, load_yaml, merge, suggest

CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs" / "tasks"


@dataclass(frozen=True)
class TaskSpec:
    env_class: type
    cfg_class: type = EnvCfg
    config_file: Path | None = None
    """YAML applied on top of the config class's defaults (None: the defaults alone)."""


TASKS: dict[str, TaskSpec] = {}


def register(name: str, env_class: type, cfg_class: type = EnvCfg, config_file: str | Path | None = None) -> None:
    """Register task ``name``; ``config_file`` may be relative to ``configs/tasks``."""
    path = None if config_file is None else Path(config_file)
    if path is not None and not path.is_absolute():
        path = CONFIG_DIR / path
    TASKS[name] = TaskSpec(env_class, cfg_class, path)


def task_spec(name: str) -> TaskSpec:
    if name not in TASKS:
        raise ConfigError(f"Unknown task '{name}'.{suggest(name, TASKS)}")
    return TASKS[name]


def load_cfg(task: str, overrides: dict[str, Any] | None = None) -> EnvCfg:
    """The typed config of ``task``: class defaults, then its YAML, then ``overrides`` (nested or dotted keys)."""
    spec = task_spec(task)
    cfg = spec.cfg_class()
    if spec.config_file is not None:
        cfg = merge(cfg, load_yaml(spec.config_file))
    if overrides:
        cfg = merge(cfg, dotted_to_nested(overrides))
    return cfg


def default_device() -> str:
    return "cuda:0" if torch.cuda.is_available() else "cpu"


def make(task: str, num_envs: int | None = None, device: str | None = None, cfg: EnvCfg | None = None, **overrides):
    """Build registered ``task`` with ``num_envs`` worlds on ``device`` (default: the first GPU, else CPU).

    ``overrides`` are config values by dotted path, e.g. ``make("tron1_flat", **{"rewards.weights.torques": 0})``,
    or by section, e.g. ``make("tron1_flat", commands={"lin_vel_x": [0.5, 0.5]})``. A full ``cfg`` replaces the
    task's YAML.
    """
    spec = task_spec(task)
    cfg = load_cfg(task) if cfg is None else cfg
    if overrides:
        cfg = merge(cfg, dotted_to_nested(overrides))
    if num_envs is not None:
        cfg = merge(cfg, {"num_envs": num_envs})
    return spec.env_class(cfg, device=device or default_device())
