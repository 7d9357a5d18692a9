"""Algorithm train configs (``configs/algos/<name>.yaml``): loading and dotted-key overrides.

A config is rsl-rl's train-config dict (see the comment at the top of each YAML) plus run-level keys
(``max_iterations``, ``seed``, ``experiment_name``, ``env_overrides``) that ``OnPolicyRunner`` ignores.
``env_overrides`` maps dotted env-config keys to values (e.g. ``{"observations.slr_history": True}``) that the
workflow applies to the env config before building the env, e.g. with :func:`apply_overrides`.
"""

from __future__ import annotations

import copy
import os
import re
import yaml
from pathlib import Path
from typing import Any

from barlow_rsl import ALGOS

ALGO_CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs" / "algos"
"""Folder of the algo YAMLs."""

_FLOAT_LIKE = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def algo_config_path(name: str) -> Path:
    """Path of the config of algo ``name`` (one of :data:`barlow_rsl.ALGOS`)."""
    if name not in ALGOS:
        raise ValueError(f"Unknown algo '{name}', expected one of {ALGOS}.")
    return ALGO_CONFIG_DIR / f"{name}.yaml"


def _check_no_float_strings(node: Any, where: str) -> None:
    """PyYAML reads ``1e-3`` as a string (YAML 1.1 wants ``1.0e-3``): refuse such values."""
    if isinstance(node, dict):
        for key, value in node.items():
            _check_no_float_strings(value, f"{where}.{key}" if where else str(key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            _check_no_float_strings(value, f"{where}[{i}]")
    elif isinstance(node, str) and _FLOAT_LIKE.match(node):
        raise ValueError(f"'{where}: {node}' is read as a string by YAML; write it with a dot, e.g. 1.0e-3.")


def load_algo_config(name_or_path: str | os.PathLike, overrides: dict[str, Any] | None = None) -> dict:
    """Load an algo config by name (``"barlow"``) or path, then apply dotted ``overrides``.

    Returns:
        A fresh dict, ready for ``OnPolicyRunner(env, cfg, log_dir, device)``.
    """
    path = algo_config_path(name_or_path) if str(name_or_path) in ALGOS else Path(name_or_path)
    with open(path, encoding="utf-8") as f:
        cfg = yaml.safe_load(f)
    _check_no_float_strings(cfg, "")
    if overrides:
        apply_overrides(cfg, overrides)
    return cfg


def apply_overrides(cfg: Any, overrides: dict[str, Any]) -> Any:
    """Set ``cfg["a"]["b"] = v`` for every ``"a.b": v`` (dicts and attribute objects alike), in place.

    Every key on the path must exist, so a typo fails instead of adding a key.
    """
    for dotted, value in overrides.items():
        *parents, leaf = dotted.split(".")
        node = cfg
        for key in parents:
            node = node[key] if isinstance(node, dict) else getattr(node, key)
        if isinstance(node, dict):
            if leaf not in node:
                raise KeyError(f"Override '{dotted}': no key '{leaf}'.")
            node[leaf] = copy.deepcopy(value)
        else:
            if not hasattr(node, leaf):
                raise AttributeError(f"Override '{dotted}': no attribute '{leaf}'.")
            setattr(node, leaf, copy.deepcopy(value))
    return cfg
