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
from cells import placed_cells

BINS = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0, 1.5, 100.0]


def main() -> None:
    probe = placed_cells(sys.argv[1:], ("stairs_up:6", "stairs_down:6"))
    env, assignment = probe.env, probe.assignment
    cell_of_env = assignment.cell_ids.unsqueeze(1).expand(-1, 2)  # [N, 2]
    speeds, cell_ids = [], []
    previous = {"vz": torch.zeros(env.num_envs, 2)}

    def record(env) -> None:
        touchdown = env.first_contact & (env.episode_length_buf > 1).unsqueeze(1)  # not the spawn's first contact
        speeds.append((-previous["vz"])[touchdown])
        cell_ids.append(cell_of_env[touchdown])
        previous["vz"] = env.feet_vel[..., 2].clone()

    rollout(env, probe.loaded.policy, int(env.max_episode_length), on_step=record)
    speed, cell = torch.cat(speeds), torch.cat(cell_ids)
    edges = torch.tensor(BINS)
    labels = [f"{a:g}-{b:g}" if b < 100 else f">= {a:g}" for a, b in zip(BINS[:-1], BINS[1:])]
    print(f"{probe.checkpoint}: downward sole speed before each touchdown (m/s), {probe.per_cell} envs per cell, "
          f"share of the touchdowns per bin\n")
    print("| cell | touchdowns | median | share > 0.5 m/s | " + " | ".join(labels) + " |")
    print("|---|---|---|---|" + "---|" * len(labels))
    for c, terrain_type, level in probe.in_cells():
        s = speed[cell == c]
        shares = torch.histogram(s.clamp(0.0, 99.0), bins=edges).hist / max(len(s), 1)
        print(f"| {terrain_type} L{level} | {len(s)} | {s.median():.2f} | {(s > 0.5).float().mean():.0%} | "
              + " | ".join(f"{x:.0%}" for x in shares.tolist()) + " |")


if __name__ == "__main__":
    main()
