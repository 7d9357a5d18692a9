"""Fixed-level terrain evaluation: the success rate of a policy on each (terrain type, level) of the grid.

    python -m barlowwalk.terrain_eval CHECKPOINT_OR_RUN [--types ...] [--levels ...] [--num_envs N] [--device DEV]
        [--speed 0.5] [--episode_s S] [--no_domain_rand] [--no_push] [--out DIR]

One env holds every cell: the envs are split evenly over the cells (types x levels) and each is put on a tile of its
cell's type and level (spread over that type's columns) with the terrain curriculum off, so a robot that falls
respawns on the same tile. Every env walks one full episode under the forward command ``(speed, 0, 0)`` in its own
frame (heading random, as in training). An env succeeds when its first episode ends without a fall and it ended at
least half the commanded distance (``0.5 * speed * episode length``) from where it started: the curriculum's rule
for keeping a level (``tron1_env.terrain.curriculum_moves``), so "passes level N" means what it means in training.

Everything else is as in training (the checkpoint's env config; a policy trained on a plane gets tron1_rough's):
domain randomization, pushes and observation noise stay on unless ``--no_domain_rand`` / ``--no_push`` /
``--set env.observations.noise.enabled=false``. A tile is 8 m and a 20 s episode at 0.5 m/s asks for 5 m, so a robot
that succeeds leaves its tile (4 m from the centre to an edge) and ends on a neighbour: a tile of the next or the
previous level of its type, another type's tile, or the flat border, as in training. So the tables also give the
share of envs that reached the edge of their own tile before any fall (``exit_rate``, the curriculum's rule for
moving up a level), which only the cell's own tile decides; ``--episode_s 8`` (4 m at 0.5 m/s) keeps most of the
walk on the tile.

Writes ``terrain_eval.json`` (every cell's numbers), ``terrain_eval.csv``, ``terrain_eval.md`` (the tables printed)
and ``terrain_eval.png`` (heatmaps of the success rate and the tracking error) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

import torch

from tron1_env.utils.config import ConfigError

DEFAULT_SPEED = 0.5
"""Forward command (m/s) of the evaluation."""
SUCCESS_FRACTION = 0.5
"""An episode succeeds when the robot ends at least this share of the commanded distance from its start."""
PASS_RATE = 0.8
"""A type's passed level is the highest level at which this share of the envs (and of every easier level's) succeed."""
ENVS_PER_CELL = {"cuda": 64, "cpu": 2}
"""Default envs per cell by device type."""
METRICS = ("success_rate", "exit_rate", "fall_rate", "distance", "lin_vel_error", "yaw_rate_error", "episode_length")


@dataclass
class CellAssignment:
    """Which tile every env stands on, and which grid cell it counts for."""

    cells: list[tuple[str, int]]
    """The grid cells ``(terrain type, level)``, types major."""
    levels: torch.Tensor
    """[N] level of each env's tile."""
    cols: torch.Tensor
    """[N] terrain column of each env's tile."""
    cell_ids: torch.Tensor
    """[N] index into ``cells`` of each env."""


def assign_cells(terrain, types: list[str], levels: list[int], num_envs: int, device) -> CellAssignment:
    """Split ``num_envs`` envs evenly over the cells ``types x levels`` of ``terrain`` (a ``Terrain``).

    Env i counts for cell ``floor(i * K / N)`` of the K cells; the envs of a cell take the columns of its type in
    turn (a type has several columns, each with its own random tiles).
    """
    present = list(dict.fromkeys(terrain.tile_types))
    unknown = [t for t in types if t not in present]
    if unknown:
        raise ConfigError(f"--types {' '.join(unknown)}: not on this terrain. Choose from: {', '.join(present)}.")
    num_levels = terrain.cfg.num_levels
    bad = [level for level in levels if not 0 <= level < num_levels]
    if bad:
        raise ConfigError(f"--levels {' '.join(map(str, bad))}: the terrain has levels 0 to {num_levels - 1}.")
    cells = [(t, level) for t in types for level in levels]
    k = len(cells)
    check_grid_size(num_envs, types, levels)
    columns = [[c for c, name in enumerate(terrain.tile_types) if name == t] for t, _ in cells]
    width = max(len(c) for c in columns)
    padded = torch.tensor([c + c[:1] * (width - len(c)) for c in columns], device=device)  # [K, width]
    num_columns = torch.tensor([len(c) for c in columns], device=device)
    cell_levels = torch.tensor([level for _, level in cells], device=device)

    env = torch.arange(num_envs, device=device)
    cell_ids = torch.div(env * k, num_envs, rounding_mode="floor")
    first_of_cell = torch.div(cell_ids * num_envs + k - 1, k, rounding_mode="floor")  # ceil(cell * N / K)
    rank = env - first_of_cell
    cols = padded[cell_ids, rank % num_columns[cell_ids]]
    return CellAssignment(cells, cell_levels[cell_ids], cols, cell_ids)


def check_grid_size(num_envs: int, types: list[str], levels: list[int]) -> None:
    """At least one env per cell, or a :class:`ConfigError`."""
    if num_envs < len(types) * len(levels):
        raise ConfigError(f"--num_envs {num_envs}: the grid has {len(types) * len(levels)} cells ({len(types)} "
                          f"types x {len(levels)} levels); give at least one env per cell.")


def eval_overrides(speed: float, domain_rand: bool = True, push: bool = True, episode_s: float | None = None):
    """The env-config overrides of the evaluation (a function of the env config, for ``load_policy``)."""
    from barlowwalk.evaluate import command_overrides

    def overrides(cfg) -> dict[str, object]:
        out = command_overrides([speed, 0.0, 0.0], cfg)
        out["curriculum.terrain.enabled"] = False
        if not domain_rand:
            out["domain_rand.enabled"] = False
        if not push:
            out["push.enabled"] = False
        if episode_s is not None:
            out["episode_length_s"] = float(episode_s)
        return out

    return overrides


class TileExits:
    """``rollout`` callback: which envs reached the edge of their own tile in their first episode, i.e. before any
    fall (the terrain curriculum's rule for moving up a level). Call it after every step from the placement on."""

    def __init__(self, env) -> None:
        self.half_tile = env.terrain_curriculum.tile_size / 2
        self.steps = 0
        self.exited = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)

    def __call__(self, env) -> None:
        self.steps += 1
        first_episode = env.episode_length_buf == self.steps  # 0 after a reset
        offset = env.terrain_curriculum.tile_offset(env.sim.qpos[:, 0:2])  # placed: the assignment's tiles
        self.exited |= first_episode & (offset >= self.half_tile)


def first_episode_success(stats: dict[str, torch.Tensor], speed: float, duration: float) -> tuple[torch.Tensor, float]:
    """``([N] bool, required distance in m)``: which envs of a :func:`~barlowwalk.evaluate.rollout` succeeded, i.e.
    had no fall in their first episode of ``duration`` s and ended it at least ``SUCCESS_FRACTION`` of the distance
    commanded at ``speed`` (m/s) from their start."""
    required = SUCCESS_FRACTION * abs(speed) * duration
    return ~stats["first_fell"] & (stats["first_distance"] >= required), required


def evaluate_cells(env, policy, assignment: CellAssignment, speed: float, num_steps: int | None = None) -> list[dict]:
    """Place the envs (``env.place_on_tiles``), run one episode of ``policy`` and measure every cell.

    Returns one dict per cell of ``assignment.cells``: ``type``, ``level``, ``envs``, ``success_rate`` (share of
    envs whose first episode had no fall and ended at least ``SUCCESS_FRACTION`` of the commanded distance from its
    start), ``fall_rate``, ``distance`` (mean distance from start to end, m), ``required_distance`` (m),
    ``lin_vel_error`` (m/s), ``yaw_rate_error`` (rad/s) (mean over the steps of the first episodes),
    ``episode_length`` (mean first-episode length as a share of the steps run) and ``exit_rate`` (share of envs
    that reached the edge of their own tile before any fall: the curriculum's move-up rule, which the neighbouring
    tiles cannot spoil).
    """
    from barlowwalk.evaluate import check_command, rollout

    check_command(env, [speed, 0.0, 0.0])
    env.place_on_tiles(assignment.levels, assignment.cols)
    steps = int(num_steps or env.max_episode_length)
    exits = TileExits(env)
    stats = rollout(env, policy, steps, on_step=exits)
    episode_steps = min(steps, int(env.max_episode_length))
    success, required = first_episode_success(stats, speed, episode_steps * env.dt)

    k, ids = len(assignment.cells), assignment.cell_ids

    def per_cell(values: torch.Tensor) -> list[float]:
        return torch.zeros(k, device=values.device).index_add_(0, ids, values.float()).tolist()

    envs = per_cell(torch.ones_like(ids))
    sums = {name: per_cell(stats[name]) for name in ("first_fell", "first_distance", "first_lin_error",
                                                     "first_yaw_error", "first_length")}
    successes, exited = per_cell(success), per_cell(exits.exited)
    results = []
    for c, (terrain_type, level) in enumerate(assignment.cells):
        n, length = envs[c], max(sums["first_length"][c], 1.0)
        results.append({
            "type": terrain_type,
            "level": level,
            "envs": int(n),
            "success_rate": successes[c] / n,
            "exit_rate": exited[c] / n,
            "fall_rate": sums["first_fell"][c] / n,
            "distance": sums["first_distance"][c] / n,
            "required_distance": required,
            "lin_vel_error": sums["first_lin_error"][c] / length,
            "yaw_rate_error": sums["first_yaw_error"][c] / length,
            "episode_length": sums["first_length"][c] / n / episode_steps,
        })
    return results


def passed_levels(results: list[dict], pass_rate: float = PASS_RATE) -> dict[str, int | None]:
    """Per type: the highest evaluated level whose success rate, and that of every easier evaluated level, is at
    least ``pass_rate`` (None: not even the easiest)."""
    passed: dict[str, int | None] = {}
    for terrain_type in dict.fromkeys(r["type"] for r in results):
        best = None
        for r in sorted((r for r in results if r["type"] == terrain_type), key=lambda r: r["level"]):
            if r["success_rate"] < pass_rate:
                break
            best = r["level"]
        passed[terrain_type] = best
    return passed


def format_tables(results: list[dict], pass_rate: float = PASS_RATE) -> str:
    """Markdown: the success rate per type (rows) and level (columns) with each type's passed level, then the share
    of envs that fell (the other failures walked too little), the share that left their tile before any fall, and
    the mean linear-velocity error per cell."""
    types = list(dict.fromkeys(r["type"] for r in results))
    levels = sorted({r["level"] for r in results})
    by_cell = {(r["type"], r["level"]): r for r in results}
    passed = passed_levels(results, pass_rate)
    header = "| type | " + " | ".join(f"L{level}" for level in levels)

    def table(key: str, fmt: str, extra: str = "") -> list[str]:
        lines = [header + (f" | {extra} |" if extra else " |"), "|---" * (len(levels) + 1 + bool(extra)) + "|"]
        for t in types:
            row = [format(by_cell[t, level][key], fmt) if (t, level) in by_cell else "" for level in levels]
            tail = [("-" if passed[t] is None else str(passed[t]))] if extra else []
            lines.append(f"| {t} | " + " | ".join(row + tail) + " |")
        return lines

    n = sorted({r["envs"] for r in results})
    envs = f"{n[0]}" if len(n) == 1 else f"{n[0]}-{n[-1]}"
    return "\n".join([
        f"Success rate ({envs} envs per cell; no fall and at least {SUCCESS_FRACTION:.0%} of the commanded distance, "
        f"{results[0]['required_distance']:.2f} m); passed: highest level with >= {pass_rate:.0%} there and below",
        "",
        *table("success_rate", ".0%", "passed"),
        "",
        "Fell in the first episode (the other failures ended less than the required distance from their start)",
        "",
        *table("fall_rate", ".0%"),
        "",
        "Reached the edge of the own tile before any fall (the terrain curriculum's move-up rule)",
        "",
        *table("exit_rate", ".0%"),
        "",
        "Linear-velocity tracking error (m/s, mean over the steps of the first episodes)",
        "",
        *table("lin_vel_error", ".3f"),
    ])


def plot_heatmaps(results: list[dict], out: str | Path, title: str = "") -> None:
    """PNG: success rate and linear-velocity error per type (rows) and level (columns), values written in."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    types = list(dict.fromkeys(r["type"] for r in results))
    levels = sorted({r["level"] for r in results})
    panels = [("success_rate", "success rate", "RdYlGn", (0.0, 1.0), "{:.0%}"),
              ("lin_vel_error", "lin vel error (m/s)", "viridis_r", (0.0, None), "{:.2f}")]
    figure, axes = plt.subplots(1, 2, figsize=(2.2 + 1.1 * len(levels) * 2, 1.2 + 0.5 * len(types)),
                                constrained_layout=True, squeeze=False)
    for axis, (key, label, cmap, (vmin, vmax), fmt) in zip(axes[0], panels):
        grid = np.full((len(types), len(levels)), np.nan)
        for r in results:
            grid[types.index(r["type"]), levels.index(r["level"])] = r[key]
        image = axis.imshow(grid, cmap=cmap, vmin=vmin, vmax=vmax, aspect="auto")
        for (i, j), value in np.ndenumerate(grid):
            if np.isfinite(value):
                axis.text(j, i, fmt.format(value), ha="center", va="center", fontsize=8,
                          bbox={"facecolor": "white", "alpha": 0.6, "linewidth": 0, "pad": 1})
        axis.set_xticks(range(len(levels)), [str(level) for level in levels])
        axis.set_yticks(range(len(types)), types)
        axis.set_xlabel("terrain level")
        axis.set_title(label)
        figure.colorbar(image, ax=axis, shrink=0.8)
    if title:
        figure.suptitle(title)
    figure.savefig(out, dpi=110)
    plt.close(figure)


def write_outputs(results: list[dict], meta: dict, out_dir: str | Path, pass_rate: float = PASS_RATE) -> str:
    """Write ``terrain_eval.{json,csv,md,png}`` into ``out_dir``; return the markdown tables."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tables = format_tables(results, pass_rate)
    payload = {"meta": meta, "passed_level": passed_levels(results, pass_rate), "cells": results}
    (out_dir / "terrain_eval.json").write_text(json.dumps(payload, indent=1))
    columns = ["type", "level", "envs", *METRICS, "required_distance"]
    rows = [",".join(columns)] + [",".join(str(r[c]) for c in columns) for r in results]
    (out_dir / "terrain_eval.csv").write_text("\n".join(rows) + "\n")
    (out_dir / "terrain_eval.md").write_text(tables + "\n")
    title = (f"{Path(meta['checkpoint']).name} (iteration {meta['iteration']}): {meta['speed']} m/s, "
             f"{meta['episode_s']} s")
    plot_heatmaps(results, out_dir / "terrain_eval.png", title)
    return tables


def terrain_env_cfg(source: str | Path, task: str | None, sets: list[str] | None = None):
    """``(task, env config)`` of the evaluation: ``task``'s, else the checkpoint's when it trained on the
    heightfield terrain, else tron1_rough's (``task`` None: the checkpoint's own)."""
    from barlowwalk import run_config
    from barlowwalk.checkpoint import read_checkpoint
    from barlowwalk.loading import checkpoint_file, saved_config

    path = checkpoint_file(source)
    saved = saved_config(path, read_checkpoint(path))
    if task is None and saved["env"].get("terrain", {}).get("type") != "heightfield":
        task = "tron1_rough"
    if task == saved["task"]:
        task = None
    env_cfg = run_config.resolve(config=saved, sets=sets, env_from_task=task,
                                 env_overrides=lambda cfg: {"curriculum.terrain.enabled": False}
                                 if hasattr(cfg, "curriculum") else {}).env
    if env_cfg.terrain.type != "heightfield":
        raise ConfigError(f"the terrain evaluation needs a heightfield terrain; this env config has "
                          f"'terrain.type: {env_cfg.terrain.type}' (pass --task tron1_rough).")
    return task, env_cfg


def run_terrain_eval(
    source: str | Path,
    out_dir: str | Path,
    device: str,
    types: list[str] | None = None,
    levels: list[int] | None = None,
    num_envs: int | None = None,
    speed: float = DEFAULT_SPEED,
    episode_s: float | None = None,
    domain_rand: bool = True,
    push: bool = True,
    task: str | None = None,
    sets: list[str] | None = None,
    seed: int | None = None,
    pass_rate: float = PASS_RATE,
) -> tuple[list[dict], str]:
    """Evaluate checkpoint ``source`` on the grid ``types x levels`` (default: every type of the terrain, every
    level) and write the outputs into ``out_dir``. Returns the per-cell results and the markdown tables."""
    from barlowwalk.loading import load_policy

    task, env_cfg = terrain_env_cfg(source, task, sets)
    terrain_cfg = env_cfg.terrain
    types = list(dict.fromkeys(types or [t for t, p in zip(terrain_cfg.types, terrain_cfg.proportions) if p > 0]))
    levels = sorted(set(levels)) if levels else list(range(terrain_cfg.num_levels))
    if num_envs is None:
        num_envs = ENVS_PER_CELL["cuda" if device.startswith("cuda") else "cpu"] * len(types) * len(levels)
    check_grid_size(num_envs, types, levels)  # before the env is built

    overrides = eval_overrides(speed, domain_rand, push, episode_s)
    loaded = load_policy(source, device, num_envs, task=task, overrides=overrides, sets=sets, seed=seed)
    assignment = assign_cells(loaded.env.terrain, types, levels, num_envs, device)
    start = time.perf_counter()
    results = evaluate_cells(loaded.env, loaded.policy, assignment, speed)
    meta = {
        "checkpoint": str(loaded.checkpoint), "iteration": loaded.iteration, "algo": loaded.run.algo,
        "task": loaded.run.task, "device": device, "num_envs": num_envs, "speed": speed,
        "episode_s": loaded.env.max_episode_length * loaded.env.dt, "domain_rand": domain_rand, "push": push,
        "observation_noise": loaded.run.env.observations.noise.enabled, "seed": loaded.run.env.seed,
        "seconds": round(time.perf_counter() - start, 1), "sets": list(sets or []),
    }
    return results, write_outputs(results, meta, out_dir, pass_rate)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", metavar="CHECKPOINT_OR_RUN", help="a model_<it>.pt file or a run directory")
    parser.add_argument("--types", nargs="+", help="terrain types (default: every type of the terrain)")
    parser.add_argument("--levels", nargs="+", type=int, help="levels (default: all)")
    parser.add_argument("--num_envs", type=int, help="envs in all, split evenly over the cells "
                        "(default: 64 per cell on a GPU, 2 on the CPU)")
    parser.add_argument("--device", help="cuda:0, cpu, ... (default: the first GPU, else the CPU)")
    parser.add_argument("--speed", type=float, default=DEFAULT_SPEED, help="forward command, m/s (default 0.5)")
    parser.add_argument("--episode_s", type=float, help="episode length, s (default: the task's, 20)")
    parser.add_argument("--no_domain_rand", action="store_true", help="switch domain randomization off")
    parser.add_argument("--no_push", action="store_true", help="switch the pushes off")
    parser.add_argument("--task", help="use this task's env config (default: the checkpoint's if it trained on the "
                        "terrain, else tron1_rough)")
    parser.add_argument("--seed", type=int, help="env seed (default: the checkpoint's)")
    parser.add_argument("--pass_rate", type=float, default=PASS_RATE, help="success rate that passes a level (0.8)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override an env config value, e.g. --set env.observations.noise.enabled=false")
    parser.add_argument("--out", default="terrain_eval", help="output directory (default: terrain_eval)")
    args = parser.parse_args(argv)

    from barlowwalk.cli import exit_on_config_error, setup_device

    with exit_on_config_error():
        device = setup_device(args.device)
        results, tables = run_terrain_eval(
            args.source, args.out, device, args.types, args.levels, args.num_envs, args.speed, args.episode_s,
            not args.no_domain_rand, not args.no_push, args.task, args.set, args.seed, args.pass_rate,
        )
    print(tables)
    print(f"Wrote {Path(args.out) / 'terrain_eval.png'} and terrain_eval.{{json,csv,md}}")


if __name__ == "__main__":
    main()
