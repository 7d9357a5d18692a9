"""When a run's policy first passed the walking bar, in training minutes and env steps.

    python -m barlowwalk.time_to_bar RUN_DIR [RESUMED_RUN_DIR ...] [--device cuda:0] [--num_envs 64] [--every 1]

The walking bar (docs/results.md): ``play.py``'s metrics (:func:`barlowwalk.evaluate.evaluate`) over one episode
under the forward command ``--command`` (default 0.5 m/s) on ``--num_envs`` envs: mean episode length at least 95%
of the maximum, linear-velocity error below 0.2 m/s and yaw-rate error below 0.3 rad/s over the first 50 steps after
the command. The checkpoints of the run directories (a run resumed across several, in training order) are
evaluated in iteration order (every ``--every``-th one), each on one env built once from the first checkpoint's
config (:func:`barlowwalk.loading.load_policy`), until one passes; the training minutes and env steps up to its
iteration come from the runs' TensorBoard events (:mod:`barlowwalk.curves`). The bar is tron1_flat's: a tron1_rough
run is played on its own terrain.
"""

from __future__ import annotations

import argparse
from pathlib import Path

WALKING_BAR = {"episode_length": 0.95, "lin_vel_error": 0.2, "yaw_rate_error": 0.3}
"""Least episode length (share of the maximum); largest tracking errors (m/s, rad/s) over the first 50 steps."""


def passes_bar(metrics: dict[str, float]) -> bool:
    """Whether :func:`~barlowwalk.evaluate.evaluate`'s ``metrics`` meet :data:`WALKING_BAR`."""
    return (metrics["episode_length"] >= WALKING_BAR["episode_length"]
            and metrics["lin_vel_error"] < WALKING_BAR["lin_vel_error"]
            and metrics["yaw_rate_error"] < WALKING_BAR["yaw_rate_error"])


def run_checkpoints(run_dirs: list[str | Path]) -> dict[int, Path]:
    """``{iteration: path}`` of every ``model_<it>.pt`` of ``run_dirs``, in iteration order (a later run directory's
    checkpoint of the same iteration wins)."""
    from tron1_env.utils.config import ConfigError

    from barlowwalk.run_dir import checkpoints

    found: dict[int, Path] = {}
    for run_dir in run_dirs:
        if not Path(run_dir).is_dir():
            raise ConfigError(f"{run_dir}: no such run directory.")
        found.update(checkpoints(Path(run_dir)))
    if not found:
        raise ConfigError(f"no checkpoint (model_<iteration>.pt) in {', '.join(map(str, run_dirs))}.")
    return dict(sorted(found.items()))


def time_to_bar(run_dirs: list[str | Path], device: str = "cpu", num_envs: int = 64, every: int = 1,
                command: tuple[float, float, float] = (0.5, 0.0, 0.0), sets: list[str] | None = None) -> list[dict]:
    """Evaluate the checkpoints of ``run_dirs`` in iteration order until one passes the bar.

    Returns:
        One row per evaluated checkpoint: ``iteration``, ``minutes`` and ``env_steps`` (training up to the end of
        that iteration, ``None`` where the events do not cover it), ``passed``, and the metrics of
        :func:`~barlowwalk.evaluate.evaluate`. The last row is the first that passed, if any did.
    """
    from barlowwalk.curves import env_steps, read_curves, wall_clock_minutes
    from barlowwalk.evaluate import command_overrides, evaluate
    from barlowwalk.loading import load_policy

    found = run_checkpoints(run_dirs)
    latest = next(reversed(found))
    iterations = list(found)[::every]
    if iterations[-1] != latest:
        iterations.append(latest)  # the latest checkpoint is always judged
    curves = read_curves(run_dirs)
    minutes, steps = wall_clock_minutes(curves), env_steps(curves)

    loaded = load_policy(found[iterations[0]], device, num_envs, sets=sets,
                         overrides=lambda env_cfg: command_overrides(command, env_cfg))
    env = loaded.env
    rows = []
    for iteration in iterations:
        if loaded.checkpoint != found[iteration]:
            loaded.load_actor(found[iteration])
        env.reset()  # every env at the start of an episode under the command, as a fresh env
        metrics = evaluate(env, loaded.policy, int(env.max_episode_length), command)
        row = {"iteration": iteration, "minutes": minutes.get(iteration), "env_steps": steps.get(iteration),
               "passed": passes_bar(metrics), **metrics}
        rows.append(row)
        print(format_row(row), flush=True)
        if row["passed"]:
            break
    return rows


def format_row(row: dict) -> str:
    minutes = "-" if row["minutes"] is None else f"{row['minutes']:6.2f} min"
    steps = "-" if row["env_steps"] is None else f"{row['env_steps'] / 1e6:7.1f} M env steps"
    return (f"iteration {row['iteration']:5d}  {minutes}  {steps}  episode length {row['episode_length']:.3f}  "
            f"lin err {row['lin_vel_error']:.3f}  yaw err {row['yaw_rate_error']:.3f}  "
            f"{'PASSED' if row['passed'] else 'not yet'}")


def main(argv: list[str] | None = None) -> None:
    from barlowwalk import cli

    parser = argparse.ArgumentParser(prog="python -m barlowwalk.time_to_bar", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dirs", nargs="+", help="run directories of one run, in the order they were trained")
    parser.add_argument("--device", help="torch/warp device (default: the first GPU, else cpu)")
    parser.add_argument("--num_envs", type=int, default=64)
    parser.add_argument("--every", type=int, default=1, help="evaluate every N-th checkpoint (and the latest)")
    parser.add_argument("--command", type=float, nargs=3, default=[0.5, 0.0, 0.0], metavar=("VX", "VY", "YAW"))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help=cli.SET_HELP)
    args = parser.parse_args(argv)
    if args.every < 1:
        parser.error(f"--every {args.every}: must be at least 1.")
    with cli.exit_on_config_error():
        device = cli.setup_device(args.device)
        rows = time_to_bar(args.run_dirs, device, args.num_envs, args.every, tuple(args.command), args.set)
    last = rows[-1]
    if last["passed"]:
        where = "" if last["minutes"] is None else (f": {last['minutes']:.2f} training minutes, "
                                                     f"{last['env_steps'] / 1e6:.1f} M env steps")
        print(f"The walking bar was first passed at iteration {last['iteration']}{where}.")
    else:
        print(f"The walking bar was not passed by iteration {last['iteration']} (the latest checkpoint).")


if __name__ == "__main__":
    main()
