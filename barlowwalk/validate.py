"""Checks of a resolved run config and of the places a run writes to, made before anything is built or written.

The typed configs already refuse unknown keys and wrong types; this refuses values of the right type that cannot
work (``train.save_interval=0``, ``env.sim.dt=0``, a NaN learning rate, ...), each with a one-line
:class:`ConfigError` that names the key, the value and a valid setting.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any, Callable

from tron1_env.utils.config import ConfigError


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _positive(v) -> bool:
    return _finite(v) and v > 0


def _at_least_one(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 1


def _unit(v) -> bool:
    return _finite(v) and 0 <= v <= 1


POSITIVE, AT_LEAST_ONE, FINITE, UNIT = "a finite number > 0", "an integer >= 1", "a finite number", "within [0, 1]"
TESTS: dict[str, Callable[[Any], bool]] = {POSITIVE: _positive, AT_LEAST_ONE: _at_least_one, FINITE: _finite,
                                           UNIT: _unit}

RULES: tuple[tuple[str, str, str], ...] = (
    # (dotted key, requirement, how to set a valid value)
    ("env.num_envs", AT_LEAST_ONE, "--num_envs 64"),
    ("env.sim.dt", POSITIVE, "--set env.sim.dt=0.005 (the physics step, s)"),
    ("env.sim.decimation", AT_LEAST_ONE, "--set env.sim.decimation=4 (physics steps per policy step)"),
    ("env.sim.iterations", AT_LEAST_ONE, "--set env.sim.iterations=10"),
    ("env.sim.ls_iterations", AT_LEAST_ONE, "--set env.sim.ls_iterations=20"),
    ("env.episode_length_s", POSITIVE, "--set env.episode_length_s=20.0"),
    ("env.commands.resampling_time", POSITIVE, "--set env.commands.resampling_time=5.0"),
    ("env.observations.clip", POSITIVE, "--set env.observations.clip=100.0"),
    ("env.observations.history_length", AT_LEAST_ONE, "--set env.observations.history_length=5"),
    ("train.num_steps_per_env", AT_LEAST_ONE, "--set train.num_steps_per_env=24"),
    ("train.save_interval", AT_LEAST_ONE, "--set train.save_interval=50"),
    ("train.max_iterations", AT_LEAST_ONE, "--max_iterations 100"),
    ("train.algorithm.learning_rate", POSITIVE, "--set train.algorithm.learning_rate=1e-3"),
    ("train.algorithm.num_learning_epochs", AT_LEAST_ONE, "--set train.algorithm.num_learning_epochs=5"),
    ("train.algorithm.num_mini_batches", AT_LEAST_ONE, "--set train.algorithm.num_mini_batches=4"),
    ("train.algorithm.gamma", UNIT, "--set train.algorithm.gamma=0.99"),
    ("train.algorithm.lam", UNIT, "--set train.algorithm.lam=0.95"),
    ("train.algorithm.clip_param", POSITIVE, "--set train.algorithm.clip_param=0.2"),
    ("train.algorithm.max_grad_norm", POSITIVE, "--set train.algorithm.max_grad_norm=1.0"),
    ("train.algorithm.desired_kl", POSITIVE, "--set train.algorithm.desired_kl=0.01"),
    ("train.algorithm.entropy_coef", FINITE, "--set train.algorithm.entropy_coef=0.01"),
    ("train.algorithm.value_loss_coef", FINITE, "--set train.algorithm.value_loss_coef=1.0"),
)
"""Keys that are checked where the config has them (``None`` means off, e.g. ``desired_kl`` without the adaptive
schedule)."""

_MISSING = object()


def _lookup(tree: dict, key: str):
    node = tree
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return _MISSING
        node = node[part]
    return node


def check_run_config(tree: dict) -> None:
    """Refuse a run config tree (``RunConfig.to_dict()``) with a value that cannot work; see the module docstring."""
    for key, requirement, fix in RULES:
        value = _lookup(tree, key)
        if value is _MISSING or value is None:
            continue
        if not TESTS[requirement](value):
            raise ConfigError(f"'{key}' = {value!r} must be {requirement}: e.g. {fix}.")
    _check_no_nan(tree, "")
    _check_terrain_curriculum(tree.get("env", {}))


def _check_no_nan(node, path: str) -> None:
    if isinstance(node, dict):
        for key, value in node.items():
            _check_no_nan(value, f"{path}.{key}" if path else str(key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            _check_no_nan(value, f"{path}[{i}]")
    elif isinstance(node, float) and math.isnan(node):
        raise ConfigError(f"'{path}' is NaN: give it a number.")


def _check_terrain_curriculum(env: dict) -> None:
    """``curriculum.terrain.max_init_level`` must name a level of the terrain (it was silently clamped)."""
    level = _lookup(env, "curriculum.terrain.max_init_level")
    num_levels = _lookup(env, "terrain.num_levels")
    if (level is _MISSING or num_levels is _MISSING or _lookup(env, "terrain.type") == "plane"
            or _lookup(env, "curriculum.terrain.enabled") is False):
        return
    if not 0 <= level <= num_levels - 1:
        raise ConfigError(
            f"'env.curriculum.terrain.max_init_level' = {level} is not a level of the terrain: it must be within "
            f"[0, {num_levels - 1}] (env.terrain.num_levels = {num_levels}), e.g. "
            f"--set env.curriculum.terrain.max_init_level={min(max(level, 0), num_levels - 1)}.")


def check_training(tree: dict) -> None:
    """For ``train.py`` (playing needs no mini-batches): every mini-batch must hold data. The mini-batches of a
    recurrent model (an actor or critic with ``rnn_type``) split the envs, so fewer envs than mini-batches would
    leave them all empty, and the update would change nothing."""
    num_envs, steps = _lookup(tree, "env.num_envs"), _lookup(tree, "train.num_steps_per_env")
    batches = _lookup(tree, "train.algorithm.num_mini_batches")
    if _MISSING in (num_envs, steps, batches):
        return
    recurrent = any("rnn_type" in (_lookup(tree, f"train.{model}") or {}) for model in ("actor", "critic"))
    samples, what = (num_envs, "envs (a recurrent model's mini-batches split the envs)") if recurrent else (
        num_envs * steps, "env steps per iteration (env.num_envs x train.num_steps_per_env)")
    if samples < batches:
        raise ConfigError(
            f"'train.algorithm.num_mini_batches' = {batches} is more than the {samples} {what}: every mini-batch "
            f"would be empty and the update would change nothing; use --num_envs {batches} or more, or "
            f"--set train.algorithm.num_mini_batches={max(samples, 1)}.")


def check_writable_dir(path: str | Path, flag: str) -> None:
    """Refuse a directory that cannot be created or written (a file on the way, read-only, no permission), before
    any work: ``path`` need not exist, its first existing ancestor must be a directory that takes a new entry
    (tried for real, with a temporary directory that is removed at once)."""
    path = Path(path)
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(f"{flag} {path}: {existing} is a file, not a directory; choose another {flag}.")
    try:
        Path(tempfile.mkdtemp(prefix=".write-test-", dir=existing)).rmdir()
    except OSError as err:
        raise ConfigError(f"{flag} {path}: cannot write in {existing} ({err.strerror}); "
                          f"choose another {flag} or make it writable.") from None
