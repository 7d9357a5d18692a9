"""A run's whole config: one tree, saved as ``<run>/config.yaml``, that reproduces the run.

The tree::

    task: tron1_flat          # registered task (tron1_env.TASKS)
    algo: barlow              # algo YAML it started from (configs/algos/<algo>.yaml)
    imports: []               # modules imported first, for tasks registered outside tron1_env (--import)
    env: {...}                # the task's full env config (tron1_env.config.EnvCfg or the task's subclass)
    train: {...}              # the full train config (barlowwalk.train_config.TrainCfg)

``--set key.path=value`` addresses this tree: keys start with ``env.`` or ``train.``, e.g.
``env.rewards.weights.torques=0``, ``train.algorithm.learning_rate=1.0e-3``, ``train.actor.hidden_dims=[64,32]``.
Values are read as YAML. Every key is checked against the typed configs, so a misspelt key is an error that names it.

Building a tree (:func:`resolve`): the base is either a saved ``config.yaml`` or the task's YAML plus the algo's YAML
(whose ``env_overrides`` are applied to the env config); then ``--set`` overrides; then the explicit flags
(``--num_envs``, ``--seed``, ...), which win. The result is checked for values that cannot work
(:mod:`barlowwalk.validate`), so ``train.save_interval=0`` fails here, before any env is built.
"""

from __future__ import annotations

from collections.abc import Callable

import copy
import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tron1_env.utils.config import (
    ConfigError,
    dotted_to_nested,
    from_dict,
    load_yaml,
    merge,
    parse_assignment,
    save_yaml,
    suggest,
    to_dict,
)

from barlowwalk.train_config import TrainCfg, load_algo, parse_train_cfg
from barlowwalk.validate import check_run_config

DEFAULT_TASK = "tron1_flat"
DEFAULT_ALGO = "barlow"
SECTIONS = ("env", "train")
TOP_KEYS = ("task", "algo", "imports", "env", "train")


@dataclass
class RunConfig:
    task: str
    algo: str
    env: Any
    """The task's typed env config."""
    train: TrainCfg
    imports: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        """The plain tree (the content of ``config.yaml``)."""
        return {
            "task": self.task,
            "algo": self.algo,
            "imports": list(self.imports),
            "env": to_dict(self.env),
            "train": to_dict(self.train),
        }

    def save(self, path: str | Path) -> None:
        save_yaml(self.to_dict(), path)


def import_modules(names: list[str]) -> None:
    """Import ``names`` (modules that register tasks or terrain types); a missing one is a :class:`ConfigError`."""
    for name in names:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as err:
            raise ConfigError(f"--import {name}: {err}") from None


def parse_set(assignments: list[str]) -> dict[str, dict[str, Any]]:
    """``["env.a.b=1", "train.c=2"]`` -> ``{"env": {"a.b": 1}, "train": {"c": 2}}``; other prefixes fail."""
    out: dict[str, dict[str, Any]] = {s: {} for s in SECTIONS}
    for text in assignments:
        key, value = parse_assignment(text)
        section, _, rest = key.partition(".")
        if section not in SECTIONS or not rest:
            raise ConfigError(
                f"--set key '{key}' must start with 'env.' or 'train.' (e.g. env.rewards.weights.torques=0)."
                f"{suggest(section, SECTIONS)}"
            )
        out[section][rest] = value
    return out


def deep_update(base: dict, updates: dict) -> dict:
    """``base`` with nested ``updates`` merged in, mapping by mapping (a new dict; lists are replaced)."""
    out = copy.deepcopy(base)
    for key, value in updates.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_update(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _saved_tree(source: str | Path | dict) -> dict:
    if isinstance(source, dict):
        return dict(source)
    if not Path(source).exists():
        raise ConfigError(f"--config {source}: no such file; give a run's config.yaml (logs/<task>/<run>/config.yaml).")
    return load_yaml(source)


def _describe(source: str | Path | dict) -> str:
    return "the checkpoint's config" if isinstance(source, dict) else str(source)


def task_of(source: str | Path | dict) -> str | None:
    """The task of a saved run config (a ``config.yaml`` path or its tree)."""
    return _saved_tree(source).get("task")


def load_saved(source: str | Path | dict) -> RunConfig:
    """A saved run config (a ``config.yaml`` path, or the tree a checkpoint holds), every key checked."""
    from tron1_env.registry import task_spec  # importing tron1_env registers its tasks

    data = _saved_tree(source)
    where = _describe(source)
    for key in data:
        if key not in TOP_KEYS:
            raise ConfigError(f"{where}: unknown key '{key}'.{suggest(key, TOP_KEYS)}")
    missing = [k for k in ("task", "algo", "env", "train") if k not in data]
    if missing:
        raise ConfigError(f"{where} is not a run config: it lacks {', '.join(missing)}.")
    if not isinstance(data["train"], dict):
        raise ConfigError(f"{where}: 'train' must be a mapping, got {data['train']!r}.")
    classes = [s for s in ("algorithm", "actor", "critic") if s not in data["train"]]
    if classes:  # without them it would silently train rsl-rl's default PPO + MLP, labelled as data["algo"]
        raise ConfigError(
            f"{where} has no train.{', train.'.join(classes)} (algo '{data['algo']}'): copy the section(s) from "
            f"configs/algos/{data['algo']}.yaml, or start from --algo {data['algo']} and --set.")
    imports = list(data.get("imports") or [])
    import_modules(imports)
    spec = task_spec(data["task"])
    env = from_dict(spec.cfg_class, data["env"], "env")
    return RunConfig(data["task"], data["algo"], env, parse_train_cfg(data["train"], "train"), imports)


def from_yamls(task: str, algo: str, imports: list[str] | None = None) -> RunConfig:
    """The config of ``task`` (its YAML) trained with ``algo`` (its YAML, ``env_overrides`` applied)."""
    import tron1_env

    import_modules(imports or [])
    train, env_overrides = load_algo(algo)
    env = tron1_env.load_cfg(task)
    if env_overrides:
        env = merge(env, dotted_to_nested(env_overrides), "env")
    return RunConfig(task, algo, env, train, list(imports or []))


def resolve(
    task: str | None = None,
    algo: str | None = None,
    config: str | Path | dict | None = None,
    sets: list[str] | None = None,
    flags: dict[str, Any] | None = None,
    imports: list[str] | None = None,
    env_from_task: str | None = None,
    env_overrides: Callable[[Any], dict[str, Any]] | None = None,
) -> RunConfig:
    """The run config from a saved ``config`` (or ``task`` + ``algo``), ``--set`` ``sets`` and explicit ``flags``.

    ``flags`` are ``--set``-style keys (``{"env.num_envs": 8}``) given by the command's own options; ``None``
    values are ignored. ``task``/``algo`` that contradict a saved ``config`` are an error. ``env_from_task``
    replaces the saved config's task and env config by that task's (with the algo's ``env_overrides``): to play
    a policy on another task than the one it was trained on. ``env_overrides(env_cfg)`` returns dotted env keys
    applied last (e.g. an evaluation's), before the values are checked.
    """
    overrides = parse_set(sets or [])  # parse first: a bad --set fails before anything is loaded
    for key, value in (flags or {}).items():
        if value is not None:
            section, _, rest = key.partition(".")
            overrides[section][rest] = value
    if config is not None:
        run = load_saved(config)
        for name, given in (("task", task), ("algo", algo)):
            if given is not None and given != getattr(run, name):
                raise ConfigError(f"--{name} {given} contradicts {_describe(config)}, which is a "
                                  f"'{getattr(run, name)}' run: drop --{name}.")
        if imports:
            import_modules(imports)
            run.imports = sorted(set(run.imports) | set(imports))
        if env_from_task is not None:
            other = from_yamls(env_from_task, run.algo, run.imports)
            run.task, run.env = other.task, other.env
    else:
        run = from_yamls(task or DEFAULT_TASK, algo or DEFAULT_ALGO, imports)
    if overrides["env"]:
        run.env = merge(run.env, dotted_to_nested(overrides["env"]), "env")
    if overrides["train"]:
        merged = deep_update(to_dict(run.train), dotted_to_nested(overrides["train"]))
        run.train = parse_train_cfg(merged, "train")
    if env_overrides is not None:
        run.env = merge(run.env, dotted_to_nested(env_overrides(run.env)), "env")
    check_run_config(run.to_dict())
    return run
