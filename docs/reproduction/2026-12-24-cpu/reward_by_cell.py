"""What each reward term pays per second, by terrain cell: does a term make the stairs costly to climb fast?

    PYTHONPATH=. python docs/reproduction/2026-12-24-cpu/reward_by_cell.py CHECKPOINT [ENVS_PER_CELL]

The fixed-level evaluation's setup (barlowwalk.terrain_eval: 20 s at 0.5 m/s, randomization, pushes and noise on),
on rough / stairs_up / stairs_down at levels 3 and 6. Over the steps of every env's first episode it sums each
term's reward (weight * dt * term, as in training) and prints, per cell, each term per second of life, the
first-episode fall rate and the mean forward speed in the base frame. Dev box CPU: 64 envs per cell, about 8 minutes
(measured beside another evaluation on the 2 cores).
"""

import sys

import torch

from barlowwalk.evaluate import rollout
from barlowwalk.loading import load_policy
from barlowwalk.terrain_eval import assign_cells, eval_overrides, terrain_env_cfg

source = sys.argv[1]
per_cell = int(sys.argv[2]) if len(sys.argv) > 2 else 64
types, levels = ["rough", "stairs_up", "stairs_down"], [3, 6]
n = per_cell * len(types) * len(levels)
task, _ = terrain_env_cfg(source, None)
loaded = load_policy(source, "cpu", n, task=task, overrides=eval_overrides(0.5))
env, policy = loaded.env, loaded.policy
cells = assign_cells(env.terrain, types, levels, n, env.device)
env.place_on_tiles(cells.levels, cells.cols)
names = list(env.reward_scales)
sums = torch.zeros(n, len(names))
alive = torch.ones(n, dtype=torch.bool)
life = torch.zeros(n)
speed = torch.zeros(n)
previous = env.episode_sum_table.clone()


def accumulate(env) -> None:
    # The step's terms are the change of the running episode sums; an env that ended this step was reset (sums 0),
    # so it and every env past its first episode are left out.
    keep = alive & ~env.reset_buf.bool()
    sums[keep] += (env.episode_sum_table - previous)[keep]
    life[keep] += 1
    speed[keep] += env.base_lin_vel[keep, 0]
    alive.copy_(keep)
    previous.copy_(env.episode_sum_table)


stats = rollout(env, policy, int(env.max_episode_length), on_step=accumulate)
print(f"iteration {loaded.iteration}, {per_cell} envs per cell; reward per second of life of the first episode")
print("| term | " + " | ".join(f"{t} L{lv}" for t, lv in cells.cells) + " |")
print("|---|" + "---|" * len(cells.cells))
ids = cells.cell_ids


def cell_mean(values: torch.Tensor, weights: torch.Tensor) -> list[float]:
    k = len(cells.cells)
    num = torch.zeros(k).index_add_(0, ids, values)
    den = torch.zeros(k).index_add_(0, ids, weights)
    return (num / den.clamp(min=1e-9)).tolist()


seconds = life * env.dt
for k, name in enumerate(names):
    print(f"| {name} | " + " | ".join(f"{v:+.3f}" for v in cell_mean(sums[:, k], seconds)) + " |")
print("| **total** | " + " | ".join(f"{v:+.3f}" for v in cell_mean(sums.sum(1), seconds)) + " |")
print("| fall rate | " + " | ".join(f"{v:.2f}" for v in cell_mean(stats["first_fell"].float(), torch.ones(n))) + " |")
print("| forward speed (m/s) | " + " | ".join(f"{v:.3f}" for v in cell_mean(speed, life)) + " |")
