"""What the terrain curriculum decides for a policy walking as in training: per (type, level) cell, the share of
episodes that move up, stay, and move down (by a fall, or by walking too little of the commanded distance), and how
much of the commanded distance the policy walked.

    python scripts/curriculum_moves.py CHECKPOINT [--types stairs_up stairs_down] [--levels 1 2 3 4 5]
        [--envs_per_cell 20] [--steps 1100] [--task tron1_rough] [--set env.KEY=VALUE ...]

Every env starts on its cell with the checkpoint's own config: randomization, pushes, observation noise and random
commands as in training. At each episode end the curriculum's rule (``curriculum.terrain``, rule
``commanded_distance``) is read and recorded, but not applied: the levels stay where they were put. Besides the
rule's own threshold (``up_fraction``) the table gives, of the episodes that did not fall and were commanded at least
``min_distance``, the median walked fraction and the share that walked at least 0.6 and 0.7 of it: what a lower
``up_fraction`` would promote on the same walks.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import torch

from barlowwalk.cli import add_cell_walk_args
from barlowwalk.loading import load_policy
from barlowwalk.terrain_eval import assign_cells
from tron1_env.utils.config import ConfigError
from tron1_env.terrain import commanded_progress

FRACTIONS = (0.6, 0.7)
"""Walked fractions of the commanded distance whose share the table reports besides the rule's own."""


@dataclass
class Episodes:
    """The curriculum's reading of every episode that ended, one entry per episode."""

    env_ids: torch.Tensor
    """[E] the env of each episode."""
    up: torch.Tensor
    """[E] bool, the rule moved it up."""
    down: torch.Tensor
    """[E] bool, the rule moved it down."""
    fell: torch.Tensor
    """[E] bool, it ended in a fall."""
    walked: torch.Tensor
    """[E] displacement along the commanded one (m)."""
    commanded: torch.Tensor
    """[E] length of the commanded displacement (m)."""


def record_frozen(env) -> list[dict[str, torch.Tensor]]:
    """Replace ``env``'s terrain-curriculum update by one that records the rule's decisions and moves no env; return
    the list it appends to (one dict of [M] tensors per call, for the M envs whose episodes ended)."""
    curriculum = env.terrain_curriculum
    if curriculum is None or curriculum.cfg.rule != "commanded_distance":
        raise ConfigError("curriculum_moves: needs the terrain curriculum with 'curriculum.terrain.rule: "
                          "commanded_distance'")
    calls = []

    def update(mask, base_xy, command_xy, fell):
        up, down = curriculum.moves(base_xy, command_xy, fell)
        walked, length = commanded_progress(base_xy - curriculum.start_xy, curriculum.commanded_xy)
        ids = mask.nonzero()[:, 0]
        calls.append({"env_ids": ids, "up": up[ids], "down": down[ids], "fell": fell[ids], "walked": walked[ids],
                      "commanded": length[ids]})

    curriculum.update = update
    return calls


def walk_frozen(checkpoint, types: list[str], levels: list[int], envs_per_cell: int, steps: int, device: str = "cpu",
                task: str | None = None, sets: list[str] | None = None, seed: int = 1):
    """Run the checkpoint's policy for ``steps`` policy steps with ``envs_per_cell`` envs on every (type, level)
    cell and the curriculum frozen: ``(Episodes, CellAssignment, env)``."""
    num_envs = envs_per_cell * len(types) * len(levels)
    # The recorder is Python: a captured CUDA step would replay the resets without it, so the torch code runs eagerly.
    eager = [*(sets or []), "env.sim.capture_torch=false"]
    loaded = load_policy(checkpoint, device, num_envs, task=task, sets=eager, seed=seed)
    env = loaded.env
    cells = assign_cells(env.terrain, types, levels, num_envs, env.device)
    calls = record_frozen(env)
    env.terrain_curriculum.place(cells.levels, cells.cols)
    obs = env.reset()  # judges no episode (none has run yet) and respawns every env on its placed tile
    with torch.inference_mode():
        for _ in range(steps):
            obs, _, _, _ = env.step(loaded.policy(obs))
    episodes = Episodes(**{key: torch.cat([call[key] for call in calls]) for key in calls[0]}) if calls else None
    return episodes, cells, env


def share(flags: torch.Tensor) -> float:
    """The fraction of ``flags`` that are true (NaN for none)."""
    return float(flags.float().mean()) if flags.numel() else float("nan")


def cell_rows(episodes: Episodes, cells, min_distance: float) -> list[dict[str, object]]:
    """One row per cell: episodes, the shares up / stay / down by a fall / down by walking too little, and of the
    judged episodes without a fall the median walked fraction and the share at each of ``FRACTIONS``."""
    rows = []
    cell_of = cells.cell_ids[episodes.env_ids]
    for c, (terrain_type, level) in enumerate(cells.cells):
        mine = cell_of == c
        count = int(mine.sum())
        up, down, fell = episodes.up[mine], episodes.down[mine], episodes.fell[mine]
        judged = mine & ~episodes.fell & (episodes.commanded >= min_distance)
        fraction = episodes.walked[judged] / episodes.commanded[judged]
        rows.append({
            "type": terrain_type, "level": level, "episodes": count, "up": share(up), "stay": share(~up & ~down),
            "down_fall": share(down & fell), "down_slow": share(down & ~fell), "judged": int(judged.sum()),
            "median_walked": float(fraction.median()) if fraction.numel() else float("nan"),
            **{f"walked_{f}": share(fraction >= f) for f in FRACTIONS},
        })
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint")
    parser.add_argument("--types", nargs="+", default=["stairs_up", "stairs_down"])
    parser.add_argument("--levels", nargs="+", type=int, default=[1, 2, 3, 4, 5])
    parser.add_argument("--envs_per_cell", type=int, default=20)
    parser.add_argument("--steps", type=int, default=1100, help="policy steps (default 1100: one 20 s episode each)")
    add_cell_walk_args(parser)
    args = parser.parse_args(argv)

    episodes, cells, env = walk_frozen(args.checkpoint, args.types, args.levels, args.envs_per_cell, args.steps,
                                       args.device, args.task, args.set, args.seed)
    if episodes is None:
        raise SystemExit(f"no episode ended in {args.steps} steps: raise --steps")
    cfg = env.terrain_curriculum.cfg
    print(f"{args.checkpoint}: {args.envs_per_cell} envs per cell, {args.steps} steps; up_fraction "
          f"{cfg.up_fraction}, down_fraction {cfg.down_fraction}, min_distance {cfg.min_distance} m")
    walked_heads = " | ".join(f"walked >= {f}" for f in FRACTIONS)
    print(f"| type | level | episodes | up | stay | down: fall | down: walked too little | judged, no fall | median "
          f"walked fraction | {walked_heads} |\n|{'---|' * (9 + len(FRACTIONS))}")
    for row in cell_rows(episodes, cells, cfg.min_distance):
        walked = " | ".join(f"{row[f'walked_{f}']:.0%}" for f in FRACTIONS)
        print(f"| {row['type']} | {row['level']} | {row['episodes']} | {row['up']:.0%} | {row['stay']:.0%} | "
              f"{row['down_fall']:.0%} | {row['down_slow']:.0%} | {row['judged']} | {row['median_walked']:.2f} | "
              f"{walked} |")


if __name__ == "__main__":
    main()
