"""The bar's evaluation with PhysX's bounce rule imitated from outside the env: a sole's contact keeps the restitution
drawn for it only for the first K policy steps after a touchdown that came down faster than 0.5 m/s (PhysX's bounce
threshold in legged_gym), and is the nominal, critically damped contact otherwise: in stance, and after a slower
touchdown. The env itself gives every contact of the feet the drawn restitution throughout
(docs/domain_randomization.md).

    PYTHONPATH=. python docs/reproduction/2026-12-25-cpu-23764/bounce_gate.py CHECKPOINT [ENVS_PER_CELL]
        [TYPE:LEVEL ...] [gate=K]

``gate=0`` leaves the env as it is (the same rollouts as ``stall_distances.py`` with the same arguments); the default
K is 3 (60 ms, about the half period of the contact's spring at the nominal solref). The gate is written after every
policy step, for the next one's physics. Cells default to level 6 of both stairs types; one 20 s episode per env
forward at 0.5 m/s with randomization, pushes and noise on, as in ``barlowwalk.terrain_eval``. A throwaway probe
(thirty-fourth session), not a test.
"""

from __future__ import annotations

import sys

import torch

from barlowwalk.evaluate import rollout
from barlowwalk.terrain_eval import DEFAULT_SPEED, first_episode_success
from cells import placed_cells

BOUNCE_THRESHOLD = 0.5  # m/s, legged_gym's physx.bounce_threshold_velocity


def main() -> None:
    probe = placed_cells(sys.argv[1:], ("stairs_up:6", "stairs_down:6"))
    env, assignment = probe.env, probe.assignment
    gate = int(probe.options.get("gate", 3))

    dr, solref = env.domain_rand, env.sim.model_views["geom_solref"]
    drawn = solref[:, dr.foot_geoms].clone()  # [N, G, 2]: the first episode's draws
    nominal = dr.nominal_solref.expand_as(drawn)
    geom_body = torch.as_tensor(env.sim.mjm.geom_bodyid)[dr.foot_geoms]
    foot_of_geom = torch.stack([torch.nonzero(env.foot_bodies == b)[0, 0] for b in geom_body])  # [G] -> 0 or 1
    steps = torch.zeros(env.num_envs, 2, dtype=torch.long)  # policy steps each sole has been in contact
    bouncing = torch.zeros(env.num_envs, 2, dtype=torch.bool)

    def apply_gate(env) -> None:
        nonlocal steps, bouncing
        contact = env.contacts
        steps = torch.where(contact, steps + 1, torch.zeros_like(steps))
        approaching_fast = -env.feet_vel[..., 2] > BOUNCE_THRESHOLD
        bouncing = torch.where(contact, bouncing & (steps <= gate), approaching_fast)
        solref[:, dr.foot_geoms] = torch.where(bouncing[:, foot_of_geom].unsqueeze(-1), drawn, nominal)

    stats = rollout(env, probe.loaded.policy, int(env.max_episode_length), on_step=apply_gate if gate > 0 else None)
    success, required = first_episode_success(stats, DEFAULT_SPEED, env.max_episode_length * env.dt)
    fell = stats["first_fell"]
    rule = f"bounce for {gate} steps after a touchdown above {BOUNCE_THRESHOLD} m/s" if gate else "the env's own"
    print(f"{probe.checkpoint}: restitution {rule}, {probe.per_cell} envs per cell (required {required:.2f} m)\n")
    print("| cell | success | fell | short |\n|---|---|---|---|")
    for c, terrain_type, level in probe.in_cells():
        m = assignment.cell_ids == c
        print(f"| {terrain_type} L{level} | {success[m].float().mean():.1%} | {fell[m].float().mean():.1%} | "
              f"{(~success & ~fell)[m].float().mean():.1%} |")


if __name__ == "__main__":
    main()
