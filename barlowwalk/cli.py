"""Command-line flags of ``train.py`` and ``play.py``, device choice, seeding and error reporting.

Parsing imports neither torch nor MuJoCo, so ``--help`` is instant and ``play.py`` can choose the OpenGL backend
before MuJoCo is imported.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import math
import sys

CPU_NUM_ENVS = 64
"""Envs on the CPU when ``--num_envs`` is not given (the task YAMLs are sized for a GPU)."""
PLAY_NUM_ENVS = 64
"""Envs of ``play.py`` when ``--num_envs`` is not given."""

SET_HELP = (
    "override a config value, repeatable: KEY is env.<EnvCfg path> or train.<train config path>, VALUE is YAML, "
    "e.g. --set env.rewards.weights.torques=0 --set train.algorithm.learning_rate=1e-3"
)


def add_cell_walk_args(parser: argparse.ArgumentParser) -> None:
    """The env options of the scripts that walk a checkpoint's policy on fixed terrain cells: ``--device``,
    ``--seed``, ``--task`` and ``--set``."""
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--task", help="the env of another task (default: the checkpoint's)")
    parser.add_argument("--set", action="append", default=[], metavar="env.KEY=VALUE", help=SET_HELP)


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", help="registered task (default: tron1_flat, or the one of --config)")
    parser.add_argument("--algo", help="algo config in configs/algos/ (default: barlow): barlow, ppo_no_barlow, "
                        "mlp_history, slr")
    parser.add_argument("--config", metavar="YAML", help="a run's saved config.yaml to start from (reproduces it)")
    parser.add_argument("--num_envs", type=int, help="number of parallel envs (env.num_envs)")
    parser.add_argument("--seed", type=int, help="seed of the env and of torch (env.seed and train.seed)")
    parser.add_argument("--device", help="torch/warp device, e.g. cuda:0 or cpu (default: the first GPU, else cpu)")
    parser.add_argument("--log_root", default="logs", help="root of the run directories (default: logs)")
    parser.add_argument("--load_run", help="run to load: directory name, path, run name, -1 for the newest, "
                        "or a checkpoint file (train.py --resume: continue from it with the config it holds)")
    parser.add_argument("--checkpoint", type=int, help="iteration of the checkpoint to load (default: the latest)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help=SET_HELP)
    parser.add_argument("--import", dest="imports", action="append", default=[], metavar="MODULE",
                        help="import MODULE first (a module that registers your own task or terrain type)")


def train_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="train.py", description="Train a TRON1 locomotion policy with rsl-rl (BarlowWalk by default).",
        allow_abbrev=False)  # --num_env or --resum would otherwise start a real run
    _common(parser)
    parser.add_argument("--max_iterations", type=int, help="learning iterations to run (train.max_iterations)")
    parser.add_argument("--run_name", help="suffix of the run directory (train.run_name)")
    parser.add_argument("--init_from", metavar="CHECKPOINT",
                        help="start a new run from the weights (actor, critic, optimizer) of CHECKPOINT, e.g. a "
                        "tron1_flat policy for tron1_rough; unlike --resume, the task, config and iteration count are "
                        "this run's")
    parser.add_argument("--resume", action="store_true",
                        help="continue from a checkpoint (--load_run, --checkpoint) in a new run directory; its "
                        "config.yaml is the base config unless --config is given")
    parser.add_argument("--time_limit", type=positive_seconds, metavar="SECONDS",
                        help="stop after the first iteration that ends SECONDS after the start (a batch queue's or a "
                        "lent machine's limit): save it, print the command that resumes, exit 0")
    return parser


def positive_seconds(text: str) -> float:
    """``--time_limit``'s value: a number of seconds above 0."""
    try:
        seconds = float(text)
    except ValueError:
        seconds = math.nan
    if not (math.isfinite(seconds) and seconds > 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds above 0, e.g. 400")
    return seconds


def play_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="play.py", description="Evaluate a trained policy, print its metrics, export it, optionally film it.",
        allow_abbrev=False)
    _common(parser)
    parser.add_argument("--policy", metavar="FILE.pt",
                        help="play this checkpoint file instead of a run's (e.g. resources/policies/<file>.pt)")
    parser.add_argument("--command", type=float, nargs=3, default=[0.5, 0.0, 0.0], metavar=("VX", "VY", "YAW"),
                        help="velocity command of every env: m/s forward, m/s left, rad/s (default: 0.5 0 0)")
    parser.add_argument("--num_steps", type=int, help="policy steps to run (default: one full episode)")
    parser.add_argument("--video", metavar="OUT.mp4", help="film env 0 with a tracking camera (offscreen)")
    parser.add_argument("--viewer", action="store_true",
                        help="watch env 0 in MuJoCo's interactive viewer, in real time (needs a display)")
    parser.add_argument("--export_dir", help="where to export the policy (default: exported/ beside the checkpoint, or "
                        "exported_<name>/ where exported/ holds another checkpoint's export)")
    parser.add_argument("--no_export", action="store_true", help="do not export the policy")
    return parser


STORAGE_ERRORS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EACCES}
"""``OSError``s of a full disk or an unwritable place: one line says it all (files are written atomically)."""


@contextlib.contextmanager
def exit_on_config_error():
    """Turn a :class:`~tron1_env.utils.config.ConfigError` into ``error: <message>`` on stderr and exit code 2,
    and a full disk or an unwritable file into ``error: <file>: <reason>`` and exit code 1."""
    from tron1_env.utils.config import ConfigError

    try:
        yield
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    except OSError as err:
        if err.errno not in STORAGE_ERRORS:
            raise
        print(f"error: {err.filename or 'writing a file'}: {err.strerror}", file=sys.stderr)
        sys.exit(1)


def resolve_device(requested: str | None) -> str:
    """``requested`` (checked: a device this machine has, :func:`tron1_env.utils.device.resolve_device`), or the
    first GPU if there is one, else ``"cpu"``."""
    import torch
    from tron1_env.utils.device import resolve_device as check_device

    if requested is None:
        return "cuda:0" if torch.cuda.is_available() else "cpu"
    check_device(requested)
    return requested


def setup_device(requested: str | None) -> str:
    """:func:`resolve_device`, then :func:`configure_cpu_threads` for it: the device of an evaluation command."""
    device = resolve_device(requested)
    configure_cpu_threads(device)
    return device


def sets_key(assignments: list[str], key: str) -> bool:
    """Whether one of the ``--set`` assignments sets ``key``."""
    return any(a.split("=", 1)[0].strip() == key for a in assignments)


def configure_cpu_threads(device: str) -> None:
    """On the CPU, one torch thread unless ``OMP_NUM_THREADS`` says otherwise: the small RL batches gain nothing
    from more, and torch's spinning worker threads compete with the simulation (10x slower updates on 2 cores)."""
    import os

    import torch

    if device == "cpu" and "OMP_NUM_THREADS" not in os.environ:
        torch.set_num_threads(1)


def seed_everything(seed: int) -> None:
    """Seed Python's, numpy's and torch's generators."""
    import random

    import numpy as np
    import torch

    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
