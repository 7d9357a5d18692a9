"""Which randomization draws fail a policy on fixed terrain cells: the bar's evaluation with the success of every env
set beside the Table V values it drew for that episode.

    PYTHONPATH=. python docs/reproduction/2026-12-24-cpu/dr_outcomes.py CHECKPOINT [ENVS_PER_CELL] [TYPE:LEVEL ...]
        [env.KEY=VALUE ...]

The cells default to level 6 of both stairs types. Each env walks one 20 s episode forward at 0.5 m/s with
randomization, pushes and observation noise on, as in ``barlowwalk.terrain_eval``, and succeeds as there. For each
quantity the script prints the success rate of the envs in the lower, middle and upper third of its draws, per cell,
and after the slash the share of them that fell (the rest of the failures walked less than the required distance).
Vector quantities are reduced to one number per env first: the mean link-mass scale, the mean of the eight
motor strengths, and so on. A throwaway probe (twenty-ninth session; the falls since the thirty-first), not a test.
"""

from __future__ import annotations

import sys

import torch

from barlowwalk.evaluate import rollout
from barlowwalk.loading import load_policy
from barlowwalk.terrain_eval import DEFAULT_SPEED, assign_cells, eval_overrides, first_episode_success


def drawn_values(dr) -> dict[str, torch.Tensor]:
    """[N] per env: the Table V values of the episode that just started (``dr``: the env's ``DomainRandomizer``)."""
    return {
        "link mass scale (mean)": dr.mass_scale.mean(dim=1),
        "payload (kg)": dr.payload,
        "CoM offset x (m)": dr.com_offset[:, 0],
        "friction": dr.friction,
        "restitution": dr.restitution,
        "kp scale (mean)": dr.kp_scale.mean(dim=1),
        "kd scale (mean)": dr.kd_scale.mean(dim=1),
        "motor strength (mean)": dr.motor_strength.mean(dim=1),
    }


def main() -> None:
    checkpoint = sys.argv[1]
    per_cell = int(sys.argv[2]) if len(sys.argv) > 2 else 128
    sets = [a for a in sys.argv[3:] if "=" in a]  # config overrides, as train.py's --set
    specs = [a for a in sys.argv[3:] if "=" not in a] or ["stairs_up:6", "stairs_down:6"]
    cells = [(s.split(":")[0], int(s.split(":")[1])) for s in specs]
    types = list(dict.fromkeys(t for t, _ in cells))
    levels = sorted({level for _, level in cells})
    num_envs = per_cell * len(types) * len(levels)
    loaded = load_policy(checkpoint, "cpu", num_envs, overrides=eval_overrides(DEFAULT_SPEED), sets=sets)
    env = loaded.env
    assignment = assign_cells(env.terrain, types, levels, env.num_envs, env.device)
    env.place_on_tiles(assignment.levels, assignment.cols)
    values = {name: v.clone() for name, v in drawn_values(env.domain_rand).items()}
    stats = rollout(env, loaded.policy, int(env.max_episode_length))
    success, _ = first_episode_success(stats, DEFAULT_SPEED, env.max_episode_length * env.dt)
    success, fell = success.float(), stats["first_fell"].float()

    print(f"{checkpoint} {' '.join(sets)}: success by the third of each Table V draw, {per_cell} envs per cell\n")
    for c, (terrain_type, level) in enumerate(assignment.cells):
        if (terrain_type, level) not in cells:
            continue
        in_cell = assignment.cell_ids == c
        s, f = success[in_cell], fell[in_cell]
        print(f"## {terrain_type}, level {level}: success {s.mean():.0%} / fell {f.mean():.0%} of {int(in_cell.sum())}\n")
        print("| quantity | range drawn | lower third | middle third | upper third |")
        print("|---|---|---|---|---|")
        for name, v in values.items():
            v = v[in_cell]
            if float(v.max() - v.min()) == 0.0:
                continue
            low, high = torch.quantile(v, torch.tensor([1 / 3, 2 / 3]))
            thirds = [v <= low, (v > low) & (v <= high), v > high]
            rates = " | ".join(f"{s[t].mean():.0%} / {f[t].mean():.0%} ({int(t.sum())})" for t in thirds)
            print(f"| {name} | {v.min():.3g} - {v.max():.3g} | {rates} |")
        print()


if __name__ == "__main__":
    main()
