"""Under the training commands, which command was a robot walking when it fell? One episode on fixed stairs cells.

    PYTHONPATH=. python docs/reproduction/2026-12-25-cpu/fall_commands.py CHECKPOINT [ENVS_PER_CELL] [env.KEY=VALUE ...]

Each env walks one 20 s episode on its tile (the terrain curriculum off) with randomization, pushes and noise on, as
in ``barlowwalk.terrain_eval``, but under the training commands: drawn from the task's ranges every 5 s (the command
curriculum off, so the ranges stay the checkpoint's start). For each cell the script prints the share of envs that
fell in that episode and, of the falls, the command in force at the falling step, by the sign of ``vx``; beside
them, the share of all the cell's steps under each kind of command. A throwaway probe (thirty-second session), not a
test.
"""

from __future__ import annotations

import sys

import torch

from barlowwalk.evaluate import rollout
from barlowwalk.loading import load_policy
from barlowwalk.terrain_eval import assign_cells

CELLS = [("stairs_up", 4), ("stairs_up", 5), ("stairs_up", 6), ("stairs_down", 6)]
KINDS = {"backward (vx < -0.1)": lambda vx: vx < -0.1, "forward (vx > 0.1)": lambda vx: vx > 0.1,
         "-0.1 <= vx <= 0.1 (sideways, turning, standing)": lambda vx: vx.abs() <= 0.1}


class FallCommands:
    """``rollout`` callback: the command of every env's step, and the one in force where its first episode ended."""

    def __init__(self, env) -> None:
        n = env.num_envs
        self.in_force = env.commands[:, 0].clone()
        self.first_done = torch.zeros(n, dtype=torch.bool)
        self.ended_under = torch.full((n,), float("nan"))
        self.steps = {kind: torch.zeros(n) for kind in KINDS}

    def __call__(self, env) -> None:
        vx = self.in_force
        alive = ~self.first_done
        for kind, test in KINDS.items():
            self.steps[kind] += (alive & test(vx)).float()
        ended = alive & (env.episode_length_buf == 0)  # a reset has just started a new episode
        self.ended_under[ended] = vx[ended]
        self.first_done |= ended
        self.in_force = env.commands[:, 0].clone()  # what the next step walks under


def main() -> None:
    checkpoint = sys.argv[1]
    per_cell = int(sys.argv[2]) if len(sys.argv) > 2 and "=" not in sys.argv[2] else 128
    sets = [a for a in sys.argv[2:] if "=" in a]
    types = list(dict.fromkeys(t for t, _ in CELLS))
    levels = sorted({level for _, level in CELLS})
    num_envs = per_cell * len(types) * len(levels)
    overrides = {"curriculum.terrain.enabled": False, "curriculum.commands.enabled": False}
    loaded = load_policy(checkpoint, "cpu", num_envs, overrides=lambda cfg: overrides, sets=sets)
    env = loaded.env
    assignment = assign_cells(env.terrain, types, levels, env.num_envs, env.device)
    env.place_on_tiles(assignment.levels, assignment.cols)
    probe = FallCommands(env)
    stats = rollout(env, loaded.policy, int(env.max_episode_length), on_step=probe)

    print(f"{checkpoint} {' '.join(sets)}: falls under the training commands, {per_cell} envs per cell\n")
    print("| cell | fell | " + " | ".join(f"{k}: falls / steps" for k in KINDS) + " |")
    print("|---|---|" + "---|" * len(KINDS))
    for c, cell in enumerate(assignment.cells):
        if cell not in CELLS:
            continue
        in_cell = assignment.cell_ids == c
        fell = in_cell & stats["first_fell"]
        total_steps = sum(s[in_cell].sum() for s in probe.steps.values())
        shares = []
        for kind, test in KINDS.items():
            falls = test(probe.ended_under[fell]).float().mean() if fell.any() else torch.tensor(float("nan"))
            shares.append(f"{falls:.0%} / {probe.steps[kind][in_cell].sum() / total_steps:.0%}")
        print(f"| {cell[0]} L{cell[1]} | {fell.float().sum() / in_cell.sum():.0%} | " + " | ".join(shares) + " |")


if __name__ == "__main__":
    main()
