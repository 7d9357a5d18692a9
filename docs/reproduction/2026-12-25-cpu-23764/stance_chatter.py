"""Do the soles chatter in stance where their restitution is high? The bar's evaluation on chosen cells; for every
env, the mean |vertical velocity| of its soles over the steps in which they have been in contact for at least K policy
steps (stance, after the touchdown; ``stance=K``, default 3), and the share of those steps in which the contact is
lost, both by the third of the env's restitution draw.

    PYTHONPATH=. python docs/reproduction/2026-12-25-cpu-23764/stance_chatter.py CHECKPOINT [ENVS_PER_CELL]
        [TYPE:LEVEL ...] [stance=K] [bounce=K]

Cells default to level 6 of stairs up and rough ground; one 20 s episode per env forward at 0.5 m/s with randomization,
pushes and noise on, as in ``barlowwalk.terrain_eval``. A throwaway probe (thirty-fourth session), not a test.
"""

from __future__ import annotations

import sys

import torch

from barlowwalk.evaluate import rollout
from cells import placed_cells

STANCE_STEPS = 3  # or stance=K on the command line


def main() -> None:
    probe = placed_cells(sys.argv[1:], ("stairs_up:6", "rough:6"))
    env, assignment = probe.env, probe.assignment
    stance_steps = int(probe.options.get("stance", STANCE_STEPS))
    restitution = env.domain_rand.restitution.clone()  # drawn at the placement's reset: the first episode's
    n = env.num_envs
    run = torch.zeros(n, 2)  # consecutive steps in contact
    speed_sum, counted, lost = torch.zeros(n), torch.zeros(n), torch.zeros(n)  # per env, over its soles' stance steps
    alive = torch.ones(n, dtype=torch.bool)

    def record(env) -> None:
        nonlocal run, alive
        alive &= env.episode_length_buf > 0  # the first episode only: a reset zeroes the counter
        stance = run >= stance_steps  # in contact for the last stance_steps steps, before this one
        contact = env.contacts
        vz = env.feet_vel[..., 2].abs()
        take = stance & alive.unsqueeze(1)
        speed_sum.add_((vz * take).sum(1))
        counted.add_(take.sum(1))
        lost.add_((take & ~contact).sum(1))
        run = torch.where(contact, run + 1, torch.zeros_like(run))

    rollout(env, probe.loaded.policy, int(env.max_episode_length), on_step=record)
    edges = torch.quantile(restitution, torch.tensor([1 / 3, 2 / 3]))
    third = torch.bucketize(restitution, edges)
    print(f"{probe.checkpoint}: soles in stance (in contact for >= {stance_steps} steps), by the third of the "
          f"restitution draw (edges {edges[0]:.2f}, {edges[1]:.2f}), {probe.per_cell} envs per cell\n")
    print("| cell | restitution third | envs | mean stance |vz| (m/s) | stance steps that lose contact |")
    print("|---|---|---|---|---|")
    for c, terrain_type, level in probe.in_cells():
        for t, name in enumerate(("lower", "middle", "upper")):
            m = (assignment.cell_ids == c) & (third == t)
            speed = (speed_sum[m].sum() / counted[m].sum().clamp(min=1)).item()
            share = (lost[m].sum() / counted[m].sum().clamp(min=1)).item()
            print(f"| {terrain_type} L{level} | {name} | {int(m.sum())} | {speed:.3f} | {share:.1%} |")


if __name__ == "__main__":
    main()
