"""How high a policy swings its feet on fixed terrain cells: the apex of every swing above the ground under the sole
and above the highest ground within ``--radius`` of it (the reading of ``env.rewards.foot_height_radius``).

    python scripts/swing_apex.py CHECKPOINT --types stairs_up stairs_down --levels 2 4 6 [--envs_per_cell 16]
        [--task tron1_rough] [--set env.KEY=VALUE ...]

The envs of each (type, level) cell walk forward at 0.5 m/s (no randomization, no pushes) for ``--steps`` policy
steps; a swing runs from a foot's lift-off to its next contact (the rewards' contact threshold), and the swings of
an env's first episode count once ``--skip`` steps have passed. Prints per cell the falls and the 10th / 50th / 90th
percentiles of the two apex heights (m). A negative apex above the highest nearby ground is a swing whose foot
stayed below the next tread: on stairs up, a toe that meets the riser.
"""

from __future__ import annotations

import argparse

import torch

from barlowwalk.cli import add_cell_walk_args
from barlowwalk.loading import load_policy
from barlowwalk.terrain_eval import assign_cells, eval_overrides
from tron1_env.legged_robot import ground_probe_offsets


def placed_on_cells(checkpoint, types: list[str], levels: list[int], envs_per_cell: int, device: str,
                    task: str | None = None, sets: list[str] | None = None, seed: int = 1, overrides=None):
    """``(loaded policy and env, CellAssignment)``: ``envs_per_cell`` envs on every (type, level) cell, walking
    forward at 0.5 m/s with no randomization and no pushes, or as ``overrides`` (an
    :func:`~barlowwalk.terrain_eval.eval_overrides`) say."""
    num_envs = envs_per_cell * len(types) * len(levels)
    if overrides is None:
        overrides = eval_overrides(0.5, False, False)
    loaded = load_policy(checkpoint, device, num_envs, task=task, overrides=overrides, sets=sets, seed=seed)
    cells = assign_cells(loaded.env.terrain, types, levels, num_envs, loaded.env.device)
    loaded.env.place_on_tiles(cells.levels, cells.cols)
    return loaded, cells


def swing_apexes(env, policy, probes: torch.Tensor, steps: int, skip: int) -> tuple[torch.Tensor, ...]:
    """The swings of the first episodes after ``skip`` steps: ``([K] env ids, [K, 2] apexes (above the ground under
    the sole, above the highest ground at ``probes`` [P, 2] around it), [N] whether the first episode fell)``."""
    n = env.num_envs
    apex = torch.full((n, 2, 2), -1.0, device=env.device)  # [env, foot, reading]
    alive = torch.ones(n, dtype=torch.bool, device=env.device)
    fell = torch.zeros_like(alive)
    env_ids, apexes = [], []
    obs = env.get_observations()
    for t in range(steps):
        obs, _, dones, extras = env.step(policy(obs))
        sole = env.sole_pos  # [N, 2, 3]
        under = sole[..., 2] - env.ground.sample(sole[..., :2])
        near = sole[..., 2] - env.ground.sample(sole[..., :2].unsqueeze(-2) + probes).amax(dim=-1)
        height = torch.stack([under, near], dim=-1)
        apex = torch.where((~env.contacts).unsqueeze(-1), torch.maximum(apex, height), apex)
        landed = env.contacts & (apex[..., 0] > -1.0)
        counted = landed & (alive & (t >= skip)).unsqueeze(1)
        env_ids.append(counted.nonzero()[:, 0])
        apexes.append(apex[counted])
        apex[landed] = -1.0
        fell |= dones & alive & ~extras["time_outs"]
        alive &= ~dones
    return torch.cat(env_ids), torch.cat(apexes), fell


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint")
    parser.add_argument("--types", nargs="+", default=["stairs_up", "stairs_down"])
    parser.add_argument("--levels", nargs="+", type=int, default=[2, 4, 6])
    parser.add_argument("--envs_per_cell", type=int, default=16)
    parser.add_argument("--radius", type=float, default=0.15, help="m (default 0.15)")
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--skip", type=int, default=20, help="first steps whose swings do not count")
    add_cell_walk_args(parser)
    args = parser.parse_args(argv)

    loaded, cells = placed_on_cells(args.checkpoint, args.types, args.levels, args.envs_per_cell, args.device,
                                    task=args.task, sets=args.set, seed=args.seed)
    env = loaded.env
    with torch.inference_mode():
        ids, apexes, fell = swing_apexes(env, loaded.policy, ground_probe_offsets(args.radius, env.device),
                                         args.steps, args.skip)
    quantiles = torch.tensor([0.1, 0.5, 0.9], device=env.device)
    print(f"iteration {loaded.iteration}; swing apex (m), p10 / p50 / p90")
    print(f"| type | level | falls | swings | above the ground under the sole | above the highest ground within "
          f"{args.radius} m |\n|---|---|---|---|---|---|")
    for c, (terrain_type, level) in enumerate(cells.cells):
        mine = apexes[cells.cell_ids[ids] == c]
        in_cell = cells.cell_ids == c
        text = [" / ".join(f"{v:.3f}" for v in mine[:, k].quantile(quantiles).tolist()) if len(mine) else "-"
                for k in range(2)]
        print(f"| {terrain_type} | {level} | {int(fell[in_cell].sum())} of {int(in_cell.sum())} | {len(mine)} | "
              f"{text[0]} | {text[1]} |")


if __name__ == "__main__":
    main()
