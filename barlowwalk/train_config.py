"""The typed train config of a run: rsl-rl's train-config dict, checked when it is loaded.

An algo YAML (``configs/algos/<algo>.yaml``, format described at its top) is rsl-rl-lib 5.5.1's train config plus
run-level keys, and optionally ``env_overrides`` (dotted env-config keys applied to the task config, e.g.
``observations.slr_history: true``). Top-level keys are the fields of :class:`TrainCfg`, so a misspelt one fails at
load time. ``algorithm``, ``actor`` and ``critic`` name a class (``class_name: "package.module:Class"``) and hold its
keyword arguments: those are checked against the class's constructor signature (names and annotated types), also
at load time, so ``train.algorithm.learnig_rate`` fails before any env is built. Nested dicts inside a section
(e.g. ``distribution_cfg``) are checked when the class is built.
"""

from __future__ import annotations

import dataclasses
import inspect
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from tron1_env.utils.config import ConfigError, from_dict, suggest, to_dict, yaml_error_message

ALGO_DIR = Path(__file__).resolve().parents[1] / "configs" / "algos"

# Constructor arguments the runner supplies itself (rsl-rl's PPO.construct_algorithm), never the YAML.
RUNNER_ARGS = {
    "algorithm": {"actor", "critic", "storage", "device", "multi_gpu_cfg"},
    "actor": {"obs", "obs_groups", "obs_set", "output_dim"},
    "critic": {"obs", "obs_groups", "obs_set", "output_dim"},
}
# Section keys that construct_algorithm consumes before calling the constructor.
CONSUMED_KEYS = {"algorithm": {"share_cnn_encoders"}, "actor": set(), "critic": set()}


@dataclass
class TrainCfg:
    """rsl-rl's train config (the keys ``OnPolicyRunner`` reads) plus the workflow's run-level keys."""

    num_steps_per_env: int = 24
    """Env steps per env and iteration (the rollout length)."""
    max_iterations: int = 1500
    """Learning iterations of one ``train.py`` call (on ``--resume``: iterations added to the checkpoint's)."""
    save_interval: int = 50
    """A checkpoint ``model_<it>.pt`` every this many iterations, and one at the end."""
    seed: int = 1
    """Seed of torch, numpy and random (network initialisation, sampling); ``--seed`` also sets ``env.seed``."""
    experiment_name: str = "barlowwalk"
    """Kept for rsl-rl compatibility; run directories are grouped by task (``logs/<task>/``)."""
    run_name: str = ""
    """Suffix of the run directory name (``--run_name``)."""
    init_at_random_ep_len: bool = True
    """Start each env at a random point of its first episode (decorrelates resets; rsl-rl's ``learn`` flag)."""
    check_for_nan: bool = False
    """rsl-rl's check of every env step for NaNs (syncs the GPU every step, so off; to debug an env). Without it
    the env's own guard, which needs no sync, resets and counts envs with a non-finite state or action
    (``Sim/blowups``, ``Sim/bad_actions``) and zeroes their rewards, so no NaN reaches the learner."""
    torch_compile_mode: str | None = None
    logger: str | dict[str, Any] = "tensorboard"
    """``tensorboard``, or rsl-rl's ``{class_name: WandbLogWriter, ...}`` form."""
    obs_groups: dict[str, list[str]] = field(default_factory=lambda: {"actor": ["policy"], "critic": ["critic"]})
    """Observation sets (what each model reads) -> env observation groups."""
    algorithm: dict[str, Any] = field(default_factory=lambda: {"class_name": "rsl_rl.algorithms:PPO"})
    actor: dict[str, Any] = field(default_factory=lambda: {"class_name": "rsl_rl.models:MLPModel"})
    critic: dict[str, Any] = field(default_factory=lambda: {"class_name": "rsl_rl.models:MLPModel"})


def list_algos() -> list[str]:
    """Names of the algo YAMLs in ``configs/algos/``."""
    return sorted(p.stem for p in ALGO_DIR.glob("*.yaml"))


def algo_path(algo: str) -> Path:
    """The YAML of ``algo``; an unknown name is a :class:`ConfigError` naming the closest ones."""
    if algo not in list_algos():
        raise ConfigError(f"Unknown algo '{algo}'.{suggest(algo, list_algos())}")
    return ALGO_DIR / f"{algo}.yaml"


def load_algo(algo: str) -> tuple[TrainCfg, dict[str, Any]]:
    """The train config of ``algo`` and its ``env_overrides`` (dotted env-config keys -> values)."""
    from barlow_rsl.config import load_algo_config  # the learning engineer's reader (refuses YAML's "1e-3" strings)

    try:
        data = load_algo_config(algo_path(algo))
    except ValueError as err:
        raise ConfigError(f"{algo_path(algo)}: {err}") from None
    except yaml.YAMLError as err:
        raise ConfigError(yaml_error_message(algo_path(algo), err)) from None
    env_overrides = data.pop("env_overrides", None) or {}
    return parse_train_cfg(data, "train"), env_overrides


def parse_train_cfg(data: dict, path: str = "train") -> TrainCfg:
    """A :class:`TrainCfg` from a plain dict, with every key checked (see the module docstring)."""
    cfg = from_dict(TrainCfg, data, path)
    for section in RUNNER_ARGS:
        setattr(cfg, section, check_class_section(getattr(cfg, section), section, f"{path}.{section}"))
    return cfg


def train_dict(cfg: TrainCfg) -> dict:
    """The plain dict ``OnPolicyRunner`` takes (a fresh copy: rsl-rl writes into it)."""
    return to_dict(cfg)


def check_class_section(section: dict[str, Any], kind: str, path: str) -> dict[str, Any]:
    """Check ``section``'s keys and value types against the constructor of its ``class_name``.

    Returns the section with values converted to the annotated types (e.g. ``1`` -> ``1.0`` for a float).
    """
    from rsl_rl.utils import resolve_callable

    if "class_name" not in section:
        raise ConfigError(f"'{path}.class_name' is missing: name the class, e.g. 'rsl_rl.models:MLPModel'.")
    try:
        cls = resolve_callable(section["class_name"])
    except (ImportError, AttributeError, ValueError, TypeError) as err:
        raise ConfigError(f"'{path}.class_name' = {section['class_name']!r} cannot be imported: {err}") from None
    accepted, open_ended = constructor_kwargs(cls)
    for name in RUNNER_ARGS[kind]:
        accepted.pop(name, None)
    kwargs = {k: v for k, v in section.items() if k != "class_name" and k not in CONSUMED_KEYS[kind]}
    for key in kwargs:
        if key in RUNNER_ARGS[kind]:
            raise ConfigError(f"'{path}.{key}' is passed by the runner and cannot be configured.")
        if key not in accepted and not open_ended:
            raise ConfigError(
                f"Unknown config key '{path}.{key}' for {cls.__name__}.{suggest(key, accepted)}"
            )
    typed = [(k, accepted.get(k, Any)) for k in kwargs]
    checker = dataclasses.make_dataclass(f"{cls.__name__}Kwargs", typed)
    converted = from_dict(checker, kwargs, path)
    return {**section, **{k: getattr(converted, k) for k in kwargs}}


def constructor_kwargs(cls: type) -> tuple[dict[str, Any], bool]:
    """Keyword arguments ``cls(...)`` accepts, with their types, following ``**kwargs`` up the class hierarchy.

    Returns ``(name -> type, open_ended)``; ``open_ended`` is true if some ``**kwargs`` is never resolved
    (then unknown names cannot be refused here and are left to the constructor).
    """
    accepted: dict[str, Any] = {}
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        if klass is object:
            return accepted, True
        try:
            hints = typing.get_type_hints(init)
        except Exception:  # unresolvable annotations: check names only
            hints = {}
        params = list(inspect.signature(init).parameters.values())[1:]
        for p in params:
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
                accepted.setdefault(p.name, hints.get(p.name, Any))
        if not any(p.kind is p.VAR_KEYWORD for p in params):
            return accepted, False
    return accepted, True
