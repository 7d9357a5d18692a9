"""How far the envs that neither fall nor succeed get: the bar's evaluation on chosen cells, with the first-episode
distance of every env binned for the three outcomes (success, fall, short: no fall and less than the required
distance).

    PYTHONPATH=. python docs/reproduction/2026-12-25-cpu-20009/stall_distances.py CHECKPOINT [ENVS_PER_CELL] [TYPE:LEVEL ...]
        [speed=S]

Cells default to level 6 of both stairs types; each env walks one 20 s episode forward at 0.5 m/s (or S) with
randomization, pushes and noise on, as in ``barlowwalk.terrain_eval``; success is judged against the bar's distance,
that of 0.5 m/s, whatever the command. A throwaway probe (thirty-third session), not a test.
"""

from __future__ import annotations

import sys

import torch

from barlowwalk.evaluate import rollout
from barlowwalk.loading import load_policy
from barlowwalk.terrain_eval import DEFAULT_SPEED, assign_cells, eval_overrides, first_episode_success

BINS = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 100.0]


def main() -> None:
    checkpoint = sys.argv[1]
    per_cell = int(sys.argv[2]) if len(sys.argv) > 2 else 128
    speed = next((float(a.split("=")[1]) for a in sys.argv[3:] if a.startswith("speed=")), DEFAULT_SPEED)
    specs = [a for a in sys.argv[3:] if not a.startswith("speed=")] or ["stairs_up:6", "stairs_down:6"]
    cells = [(s.split(":")[0], int(s.split(":")[1])) for s in specs]
    types = list(dict.fromkeys(t for t, _ in cells))
    levels = sorted({level for _, level in cells})
    loaded = load_policy(checkpoint, "cpu", per_cell * len(types) * len(levels), overrides=eval_overrides(speed))
    env = loaded.env
    assignment = assign_cells(env.terrain, types, levels, env.num_envs, env.device)
    env.place_on_tiles(assignment.levels, assignment.cols)
    stats = rollout(env, loaded.policy, int(env.max_episode_length))
    success, required = first_episode_success(stats, DEFAULT_SPEED, env.max_episode_length * env.dt)
    fell = stats["first_fell"]
    distance = stats["first_distance"]
    outcomes = {"success": success, "fell": fell, "short": ~success & ~fell}
    edges = torch.tensor(BINS)
    labels = [f"{a:g}-{b:g} m" if b < 100 else f">= {a:g} m" for a, b in zip(BINS[:-1], BINS[1:])]
    print(f"{checkpoint}: first-episode distance from the start by outcome, {per_cell} envs per cell, forward at "
          f"{speed} m/s (required {required:.2f} m)\n")
    for c, (terrain_type, level) in enumerate(assignment.cells):
        if (terrain_type, level) not in cells:
            continue
        in_cell = assignment.cell_ids == c
        print(f"## {terrain_type}, level {level}\n")
        print("| outcome | envs | mean distance (m) | " + " | ".join(labels) + " |")
        print("|---|---|---|" + "---|" * len(labels))
        for name, mask in outcomes.items():
            d = distance[in_cell & mask]
            counts = torch.histogram(d.clamp(max=99.0), bins=edges).hist.int().tolist() if len(d) else [0] * len(labels)
            mean = f"{d.mean():.2f}" if len(d) else "-"
            print(f"| {name} | {len(d)} | {mean} | " + " | ".join(str(n) for n in counts) + " |")
        print()


if __name__ == "__main__":
    main()
