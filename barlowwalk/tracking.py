"""Velocity-tracking error step by step after a new command, for several policies in one figure.

    python -m barlowwalk.tracking barlow=CHECKPOINT_OR_RUN ppo=CHECKPOINT_OR_RUN ... [--command VX VY YAW]
        [--random_commands [--switch_at STEPS]] [--num_envs N] [--task tron1_flat] [--device DEV] [--out DIR]

Each policy walks ``--num_envs`` envs of one task (default tron1_flat for every policy, so that all are measured on
the same ground; ``--task`` picks another, e.g. tron1_rough with its terrain, randomization and pushes). At every
step k = 1..50 after a new command it records each env's planar linear-velocity error |command - base velocity|
(m/s) and yaw-rate error (rad/s), as ``Metrics/*`` in training, and plots their mean over the envs with a band of one
standard deviation. An env that falls leaves the statistics from the step after its fall (the number of envs left
is in the JSON).

The new command: by default every episode's command from its start, ``--command`` (default 0.5 m/s forward), the
paper's "initial 50 walking steps". ``--random_commands``: commands drawn per env from the task's training ranges
(the command curriculum's widest ranges where it has one; no standing commands); with ``--switch_at S`` the envs
walk S steps under a first random command and the window starts at the env's own resample to a second one (a
command change while walking).

Writes ``tracking.png`` and ``tracking.json`` (per method and step: mean, std, envs) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from tron1_env.utils.config import ConfigError

WINDOW = 50
"""Steps after the new command that are recorded."""
DEFAULT_COMMAND = (0.5, 0.0, 0.0)
DEFAULT_TASK = "tron1_flat"


def tracking_overrides(command=DEFAULT_COMMAND, random_commands: bool = False, switch_at: int = 0):
    """Env-config overrides (a function of the env config, for ``load_policy``) that give every env its command:
    ``command`` for the whole episode, or random commands from the training ranges, resampled every ``switch_at``
    policy steps (0: never within an episode)."""
    from barlowwalk.evaluate import command_overrides

    def overrides(cfg) -> dict[str, object]:
        dt = cfg.sim.dt * cfg.sim.decimation
        resampling_time = switch_at * dt if switch_at else cfg.episode_length_s + 1.0
        if not random_commands:
            return {**command_overrides(command, cfg), "commands.resampling_time": resampling_time}
        curriculum = getattr(getattr(cfg, "curriculum", None), "commands", None)
        ranges = curriculum or cfg.commands
        out = {f"commands.{name}": list(getattr(ranges, name)) for name in ("lin_vel_x", "lin_vel_y", "ang_vel_yaw")}
        out.update({"commands.standing_fraction": 0.0, "commands.resampling_time": resampling_time})
        if curriculum is not None:
            out["curriculum.commands.enabled"] = False
        return out

    return overrides


@torch.inference_mode()
def step_errors(env, policy, window: int = WINDOW, start: int = 0) -> dict[str, torch.Tensor]:
    """Tracking errors at steps ``start + 1 .. start + window`` of every env's first episode.

    Args:
        env: A ``LeggedRobot``, every env at the start of an episode (as after construction).
        policy: ``policy(obs) -> actions`` (its ``reset(dones)`` is called at episode ends when it has one).
        window: Steps recorded.
        start: Steps run before the window (the command changes at the end of step ``start``; 0: the episode start).

    Returns:
        ``lin_vel_error``, ``yaw_rate_error``: ``[window, N]`` (m/s, rad/s), NaN once the env's first episode has
        ended; ``commands``: ``[window, N, 3]``, the command each error was measured against.
    """
    n, dev = env.num_envs, env.device
    errors = {name: torch.full((window, n), float("nan"), device=dev) for name in ("lin_vel_error", "yaw_rate_error")}
    commands = torch.zeros(window, n, 3, device=dev)
    alive = torch.ones(n, dtype=torch.bool, device=dev)
    if hasattr(policy, "reset"):
        policy.reset()
    obs = env.get_observations()
    for t in range(start + window):
        # What this step is measured against (a done env's next command comes after it).
        command = env.commands.clone() if t >= start else None
        obs, _, dones, extras = env.step(policy(obs))
        if hasattr(policy, "reset"):
            policy.reset(dones)
        if t >= start:
            k = t - start
            for name, tag in (("lin_vel_error", "Metrics/lin_vel_error"), ("yaw_rate_error", "Metrics/ang_vel_error")):
                errors[name][k] = torch.where(alive, extras["episode"][tag], errors[name][k])
            commands[k] = command
        alive &= ~dones.bool()
    return {**errors, "commands": commands}


def summarize(errors: dict[str, torch.Tensor]) -> dict[str, list[float]]:
    """Per step over the envs still in their first episode: ``<name>_mean``, ``<name>_std`` and ``envs``."""
    valid = ~errors["lin_vel_error"].isnan()  # [window, N]: the env is still in its first episode
    count = valid.sum(dim=1)
    out: dict[str, list[float]] = {"envs": count.tolist()}
    for name in ("lin_vel_error", "yaw_rate_error"):
        values = errors[name].nan_to_num()
        mean = values.sum(dim=1) / count.clamp(min=1)
        var = ((values - mean.unsqueeze(1)) * valid).square().sum(dim=1) / count.clamp(min=1)
        out[f"{name}_mean"] = mean.tolist()
        out[f"{name}_std"] = var.sqrt().tolist()
    return out


def plot(curves: dict[str, dict[str, list[float]]], out: str | Path, title: str = "") -> None:
    """Two panels (linear, yaw rate): mean error per step after the command, one line and band per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    figure, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    panels = [("lin_vel_error", "linear velocity error (m/s)"), ("yaw_rate_error", "yaw rate error (rad/s)")]
    for axis, (name, label) in zip(axes, panels):
        for method, curve in curves.items():
            mean, std = np.array(curve[f"{name}_mean"]), np.array(curve[f"{name}_std"])
            steps = np.arange(1, len(mean) + 1)
            (line,) = axis.plot(steps, mean, label=method)
            axis.fill_between(steps, mean - std, mean + std, color=line.get_color(), alpha=0.2, linewidth=0)
        axis.set_xlabel("steps after the new command (50 Hz)")
        axis.set_ylabel(label)
        axis.set_ylim(bottom=0.0)
        axis.grid(alpha=0.3)
        axis.legend()
    if title:
        figure.suptitle(title)
    figure.savefig(out, dpi=110)
    plt.close(figure)


def format_table(curves: dict[str, dict[str, list[float]]]) -> str:
    """Markdown: per method, the mean error over the window and at steps 1, 10 and the last."""
    last = len(next(iter(curves.values()))["lin_vel_error_mean"])
    marks = [k for k in (1, 10, last) if k <= last]
    header = "| method | " + " | ".join(
        [f"{name} mean" for name in ("lin", "yaw")] + [f"lin @{k}" for k in marks] + [f"yaw @{k}" for k in marks]
        + [f"envs @{last}"]) + " |"
    lines = [header, "|---" * (4 + 2 * len(marks)) + "|"]
    for method, c in curves.items():
        lin, yaw = c["lin_vel_error_mean"], c["yaw_rate_error_mean"]
        row = [sum(lin) / len(lin), sum(yaw) / len(yaw)] + [lin[k - 1] for k in marks] + [yaw[k - 1] for k in marks]
        lines.append(f"| {method} | " + " | ".join(f"{v:.3f}" for v in row) + f" | {c['envs'][-1]} |")
    return "\n".join(lines)


def run_tracking(
    methods: dict[str, Path],
    out_dir: str | Path,
    device: str,
    num_envs: int = 64,
    command=DEFAULT_COMMAND,
    random_commands: bool = False,
    switch_at: int = 0,
    task: str | None = DEFAULT_TASK,
    sets: list[str] | None = None,
    seed: int | None = None,
    window: int = WINDOW,
) -> tuple[dict[str, dict], str]:
    """Measure every method's checkpoint, write ``tracking.{png,json}`` into ``out_dir``; return the curves and the
    markdown table."""
    from barlowwalk.loading import load_policy

    if switch_at and not random_commands:
        raise ConfigError("--switch_at changes the command to a new random one: it needs --random_commands.")
    if switch_at and switch_at < window:
        raise ConfigError(f"--switch_at {switch_at}: give at least {window} steps (the window), or 0.")
    overrides = tracking_overrides(command, random_commands, switch_at)
    curves, meta = {}, {}
    for method, source in methods.items():
        loaded = load_policy(source, device, num_envs, task=task, overrides=overrides, sets=sets, seed=seed)
        curves[method] = summarize(step_errors(loaded.env, loaded.policy, window, switch_at))
        meta[method] = {"checkpoint": str(loaded.checkpoint), "iteration": loaded.iteration, "algo": loaded.run.algo,
                        "task": loaded.run.task}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    what = "random commands" if random_commands else f"command {list(command)}"
    when = f"after a switch at step {switch_at}" if switch_at else "from the episode start"
    settings = {"num_envs": num_envs, "device": device, "window": window, "command": list(command),
                "random_commands": random_commands, "switch_at": switch_at, "task": task, "sets": list(sets or [])}
    (out_dir / "tracking.json").write_text(json.dumps({"settings": settings, "methods": meta, "curves": curves},
                                                      indent=1))
    plot(curves, out_dir / "tracking.png", f"{what}, {when}, {num_envs} envs")
    return curves, format_table(curves)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("methods", nargs="+", metavar="LABEL=CHECKPOINT_OR_RUN")
    parser.add_argument("--command", type=float, nargs=3, default=list(DEFAULT_COMMAND), metavar=("VX", "VY", "YAW"),
                        help="the command of every env (default: 0.5 0 0)")
    parser.add_argument("--random_commands", action="store_true", help="random commands from the training ranges")
    parser.add_argument("--switch_at", type=int, default=0,
                        help="with --random_commands: steps under a first command before the measured change")
    parser.add_argument("--num_envs", type=int, default=64, help="envs per method (default 64)")
    parser.add_argument("--task", default=DEFAULT_TASK, help="env config of every method (default tron1_flat)")
    parser.add_argument("--device", help="cuda:0, cpu, ... (default: the first GPU, else the CPU)")
    parser.add_argument("--seed", type=int, help="env seed (default: each checkpoint's)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override an env config value")
    parser.add_argument("--out", default="tracking", help="output directory (default: tracking)")
    args = parser.parse_args(argv)

    from barlowwalk.cli import exit_on_config_error, setup_device
    from barlowwalk.loading import parse_methods

    with exit_on_config_error():
        device = setup_device(args.device)
        _, table = run_tracking(parse_methods(args.methods), args.out, device, args.num_envs, args.command,
                                args.random_commands, args.switch_at, args.task, args.set, args.seed)
    print(table)
    print(f"Wrote {Path(args.out) / 'tracking.png'} and tracking.json")


if __name__ == "__main__":
    main()
