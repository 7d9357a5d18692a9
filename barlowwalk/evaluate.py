"""Play metrics of a policy under one fixed velocity command: :func:`evaluate`.

Build the env with :func:`command_overrides` so that every episode, including those after a reset, gets the same
command::

    cfg = tron1_env.load_cfg("tron1_flat")
    env = tron1_env.make("tron1_flat", num_envs=64, cfg=cfg, **command_overrides([0.5, 0.0, 0.0], cfg))
    metrics = evaluate(env, policy, env.max_episode_length, [0.5, 0.0, 0.0])

A freshly built env starts every env at the beginning of an episode, so each env's first episode is a fresh
episode under a fresh command.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch

TRACKING_WINDOW = 50
"""Steps after a command (an episode start) over which the tracking errors are averaged."""


def command_overrides(command: Sequence[float], cfg=None) -> dict[str, object]:
    """Env-config overrides (dotted keys, for ``tron1_env.make`` or ``--set env.``) that give every episode the
    command ``(vx, vy, yaw_rate)``. Given the env config ``cfg``, also switch off its command curriculum if it has
    one (it would widen the ranges) and its forward-only terrain types (they would turn a backward command)."""
    vx, vy, wz = (float(c) for c in command)
    overrides: dict[str, object] = {
        "commands.lin_vel_x": [vx, vx],
        "commands.lin_vel_y": [vy, vy],
        "commands.ang_vel_yaw": [wz, wz],
        "commands.standing_fraction": 0.0,
        "commands.min_norm": 0.0,
    }
    if hasattr(getattr(cfg, "curriculum", None), "commands"):
        overrides["curriculum.commands.enabled"] = False
    if getattr(getattr(cfg, "commands", None), "forward_only_types", None):
        overrides["commands.forward_only_types"] = []
    return overrides


@torch.inference_mode()
def rollout(
    env,
    policy,
    num_steps: int,
    window: int = TRACKING_WINDOW,
    on_step: Callable[[object], None] | None = None,
) -> dict[str, torch.Tensor]:
    """Run the deterministic ``policy`` for ``num_steps`` steps on every env of ``env``; per-env statistics.

    Args:
        env: A ``LeggedRobot`` (every env at the start of an episode, as after construction).
        policy: ``policy(obs) -> actions``, e.g. ``runner.get_inference_policy()``; its ``reset(dones)`` is called
            at episode ends when it has one (recurrent policies).
        num_steps: Policy steps; ``env.max_episode_length`` gives every env one full episode.
        window: Steps after each episode start that the ``window_*`` sums cover.
        on_step: Called with ``env`` after every step (e.g. a video recorder).

    Returns:
        ``{name: [N] tensor}`` on the env's device. Of each env's first episode: ``first_length`` (steps),
        ``first_fell`` (bool: it ended in a fall), ``first_distance`` (planar distance from its start to its end, m),
        ``first_lin_error``, ``first_yaw_error`` (sums over its steps of |command - base velocity| (planar, m/s)
        and |command - yaw rate| (rad/s)). Of all episodes: ``window_lin_error``, ``window_yaw_error``,
        ``window_steps`` (the same sums and the step count over the first ``window`` steps of every episode),
        ``lin_error``, ``yaw_error`` (sums over all steps), ``falls``, ``episodes`` (episodes that ended in a fall;
        that ended at all).
    """
    n, dev = env.num_envs, env.device
    stats = {k: torch.zeros(n, device=dev) for k in (
        "first_length", "first_lin_error", "first_yaw_error", "window_lin_error", "window_yaw_error", "window_steps",
        "lin_error", "yaw_error", "falls", "episodes")}
    first_alive = torch.ones(n, dtype=torch.bool, device=dev)
    first_fell = torch.zeros(n, dtype=torch.bool, device=dev)
    displacement = torch.zeros(n, 2, device=dev)
    since_start = torch.zeros(n, dtype=torch.long, device=dev)

    if hasattr(policy, "reset"):
        policy.reset()
    obs = env.get_observations()
    for _ in range(num_steps):
        position = env.sim.qpos[:, 0:2].clone()
        obs, _, dones, extras = env.step(policy(obs))
        if hasattr(policy, "reset"):
            policy.reset(dones)
        dones = dones.bool()
        fell = dones & ~extras["time_outs"].bool()
        lin, yaw = extras["episode"]["Metrics/lin_vel_error"], extras["episode"]["Metrics/ang_vel_error"]
        in_window = (since_start < window).float()
        first = first_alive.float()
        stats["window_lin_error"] += lin * in_window
        stats["window_yaw_error"] += yaw * in_window
        stats["window_steps"] += in_window
        stats["lin_error"] += lin
        stats["yaw_error"] += yaw
        stats["first_lin_error"] += lin * first
        stats["first_yaw_error"] += yaw * first
        stats["first_length"] += first
        stats["falls"] += fell.float()
        stats["episodes"] += dones.float()

        moved = first_alive & ~dones  # a done env's new position is its reset position
        displacement += (env.sim.qpos[:, 0:2] - position) * moved.unsqueeze(1)
        first_fell |= first_alive & fell
        first_alive &= ~dones
        since_start = torch.where(dones, 0, since_start + 1)
        if on_step is not None:
            on_step(env)
    stats["first_fell"] = first_fell
    stats["first_distance"] = displacement.norm(dim=1)
    return stats


def evaluate(
    env,
    policy,
    num_steps: int,
    command: Sequence[float],
    window: int = TRACKING_WINDOW,
    on_step: Callable[[object], None] | None = None,
) -> dict[str, float]:
    """Run the deterministic ``policy`` for ``num_steps`` steps on every env of ``env`` and measure it.

    Args:
        env: A ``LeggedRobot`` built with :func:`command_overrides` of ``command`` (checked).
        policy, num_steps, window, on_step: As for :func:`rollout`.
        command: ``(vx, vy, yaw_rate)`` in m/s and rad/s.

    Returns:
        ``episode_length``: mean length of each env's first episode as a fraction of the episode's maximum,
        ``env.max_episode_length`` (1.0: every env lived a whole episode; with ``num_steps`` below the maximum the
        episodes are cut at ``num_steps``, so at most ``num_steps / env.max_episode_length``);
        ``episode_length_steps``: the same in steps; ``max_episode_length``: the maximum, in steps;
        ``lin_vel_error`` (m/s), ``yaw_rate_error`` (rad/s): mean |command - base velocity| (planar) and
        |command - yaw rate| over the first ``window`` steps of every episode;
        ``lin_vel_error_all``, ``yaw_rate_error_all``: the same over all steps;
        ``falls``: episodes that ended in a fall (all episodes); ``fall_fraction``: share of envs whose first
        episode ended in a fall; ``episodes``: episodes that ended (falls and time-outs);
        ``distance``: mean planar distance (m) from start to end of each env's first episode;
        ``num_envs``, ``num_steps``, ``window``.
    """
    check_command(env, command)
    n = env.num_envs
    per_env = rollout(env, policy, num_steps, window, on_step)
    s = {k: float(v.float().sum()) for k, v in per_env.items()}  # one host sync per metric, at the end
    steps = max(num_steps, 1) * n
    return {
        "episode_length": s["first_length"] / n / int(env.max_episode_length),
        "episode_length_steps": s["first_length"] / n,
        "max_episode_length": int(env.max_episode_length),
        "lin_vel_error": s["window_lin_error"] / max(s["window_steps"], 1.0),
        "yaw_rate_error": s["window_yaw_error"] / max(s["window_steps"], 1.0),
        "lin_vel_error_all": s["lin_error"] / steps,
        "yaw_rate_error_all": s["yaw_error"] / steps,
        "falls": int(s["falls"]),
        "fall_fraction": s["first_fell"] / n,
        "episodes": int(s["episodes"]),
        "distance": s["first_distance"] / n,
        "num_envs": n,
        "num_steps": num_steps,
        "window": window,
    }


def check_command(env, command: Sequence[float]) -> None:
    """Raise ``ValueError`` unless every env of ``env`` has the command ``(vx, vy, yaw_rate)``."""
    target = torch.tensor([float(c) for c in command], device=env.device)
    if not torch.allclose(env.commands, target.expand_as(env.commands)):
        raise ValueError(f"The env's commands are not {list(command)}: build it with command_overrides(command).")


def format_metrics(metrics: dict[str, float]) -> str:
    """A short human-readable report of :func:`evaluate`'s metrics."""
    m = metrics
    cut = f"; runs of {m['num_steps']} steps end it earlier" if m["num_steps"] < m["max_episode_length"] else ""
    return "\n".join([
        f"Evaluation: {m['num_envs']} envs x {m['num_steps']} steps",
        f"  episode length     {m['episode_length']:.3f} of the max ({m['episode_length_steps']:.0f} of "
        f"{m['max_episode_length']} steps{cut})",
        f"  lin vel error      {m['lin_vel_error']:.3f} m/s (first {m['window']} steps), "
        f"{m['lin_vel_error_all']:.3f} m/s (all steps)",
        f"  yaw rate error     {m['yaw_rate_error']:.3f} rad/s (first {m['window']} steps), "
        f"{m['yaw_rate_error_all']:.3f} rad/s (all steps)",
        f"  falls              {m['falls']} ({m['fall_fraction']:.1%} of first episodes), "
        f"{m['episodes']} episodes ended",
        f"  distance           {m['distance']:.2f} m per first episode",
    ])
