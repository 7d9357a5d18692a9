"""How fast the soles come down at their touchdowns: the bar's evaluation on chosen cells, with the downward speed of
each sole in the step before each of its touchdowns (``LeggedRobot.first_contact``) binned per cell. PhysX, which the
paper's Isaac Gym ran, does not bounce contacts slower than its bounce threshold (0.5 m/s in legged_gym); MuJoCo
contacts here bounce at every touchdown with the restitution drawn (docs/domain_randomization.md).

    PYTHONPATH=. python docs/reproduction/2026-12-25-cpu-23764/touchdown_speeds.py CHECKPOINT [ENVS_PER_CELL]
        [TYPE:LEVEL ...]

Cells default to level 6 of both stairs types; every env walks one 20 s episode forward at 0.5 m/s with randomization,
pushes and noise on, as in ``barlowwalk.terrain_eval``. The speed is the sole centre's, at the end of the policy step
before the touchdown was seen (up to 20 ms before it). A throwaway probe (thirty-fourth session), not a test.
"""

from __future__ import annotations

import sys

import torch

from barlowwalk.evaluate import rollout
from barlowwalk.loading import load_policy
from barlowwalk.terrain_eval import DEFAULT_SPEED, assign_cells, eval_overrides

BINS = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0, 1.5, 100.0]


def main() -> None:
    checkpoint = sys.argv[1]
    per_cell = int(sys.argv[2]) if len(sys.argv) > 2 else 128
    specs = sys.argv[3:] or ["stairs_up:6", "stairs_down:6"]
    cells = [(s.split(":")[0], int(s.split(":")[1])) for s in specs]
    types = list(dict.fromkeys(t for t, _ in cells))
    levels = sorted({level for _, level in cells})
    num_envs = per_cell * len(types) * len(levels)
    loaded = load_policy(checkpoint, "cpu", num_envs, overrides=eval_overrides(DEFAULT_SPEED))
    env = loaded.env
    assignment = assign_cells(env.terrain, types, levels, env.num_envs, env.device)
    env.place_on_tiles(assignment.levels, assignment.cols)
    cell_of_env = assignment.cell_ids.unsqueeze(1).expand(-1, 2)  # [N, 2]
    speeds, cell_ids = [], []
    previous = {"vz": torch.zeros(env.num_envs, 2)}

    def record(env) -> None:
        touchdown = env.first_contact & (env.episode_length_buf > 1).unsqueeze(1)  # not the spawn's first contact
        speeds.append((-previous["vz"])[touchdown])
        cell_ids.append(cell_of_env[touchdown])
        previous["vz"] = env.feet_vel[..., 2].clone()

    rollout(env, loaded.policy, int(env.max_episode_length), on_step=record)
    speed, cell = torch.cat(speeds), torch.cat(cell_ids)
    edges = torch.tensor(BINS)
    labels = [f"{a:g}-{b:g}" if b < 100 else f">= {a:g}" for a, b in zip(BINS[:-1], BINS[1:])]
    print(f"{checkpoint}: downward sole speed before each touchdown (m/s), {per_cell} envs per cell, share of the "
          f"touchdowns per bin\n")
    print("| cell | touchdowns | median | share > 0.5 m/s | " + " | ".join(labels) + " |")
    print("|---|---|---|---|" + "---|" * len(labels))
    for c, (terrain_type, level) in enumerate(assignment.cells):
        if (terrain_type, level) not in cells:
            continue
        s = speed[cell == c]
        shares = torch.histogram(s.clamp(0.0, 99.0), bins=edges).hist / max(len(s), 1)
        print(f"| {terrain_type} L{level} | {len(s)} | {s.median():.2f} | {(s > 0.5).float().mean():.0%} | "
              + " | ".join(f"{x:.0%}" for x in shares.tolist()) + " |")


if __name__ == "__main__":
    main()
