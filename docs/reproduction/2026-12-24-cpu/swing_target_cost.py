"""A probe (docs/rough_curriculum.md, "Recommended GPU runs"), run from the repository root with PYTHONPATH=.:

    python docs/reproduction/2026-12-24-cpu/swing_target_cost.py CHECKPOINT ENVS_PER_CELL

What the swing-height terms cost a policy's gait as it is, read with the trained targets (0.1 m) and with the
`swing15` arm's (0.15 m), against the tracking reward: the weighted terms per second of the first 6 s, on fixed
cells walked forward at 0.5 m/s with no randomization or pushes (swing_apex's setup). Both terms are the env's own
reward methods and weights, called with each target in turn after every step of the same rollout."""
import sys, torch
from scripts.swing_apex import placed_on_cells
ckpt, per_cell = sys.argv[1], int(sys.argv[2])
types, levels = ["rough", "stairs_up", "stairs_down"], [4, 6]
loaded, cells = placed_on_cells(ckpt, types, levels, per_cell, "cpu", seed=0)
env, policy = loaded.env, loaded.policy
rewards = env.cfg.rewards
w = rewards.weights
targets = (0.10, 0.15)
trained = (rewards.swing_height_target, rewards.foot_clearance_target)
sums = {k: torch.zeros(env.num_envs) for k in ["track", *[f"swing{t}" for t in targets], *[f"clear{t}" for t in targets]]}
alive = torch.ones(env.num_envs, dtype=torch.bool)
alive_steps = torch.zeros(env.num_envs)
steps = int(6.0 / env.dt)
obs = env.get_observations()
with torch.inference_mode():
    for _ in range(steps):
        obs, _, dones, extras = env.step(policy(obs))
        live = alive.float()
        alive_steps += live
        sums["track"] += live * (w["tracking_lin_vel"] * env._reward_tracking_lin_vel()
                                 + w["tracking_ang_vel"] * env._reward_tracking_ang_vel())
        for t in targets:
            rewards.swing_height_target = rewards.foot_clearance_target = t
            sums[f"swing{t}"] += live * w["feet_swing_height"] * env._reward_feet_swing_height()
            sums[f"clear{t}"] += live * w["feet_clearance"] * env._reward_feet_clearance()
        rewards.swing_height_target, rewards.foot_clearance_target = trained  # the env's next step as trained
        alive &= ~dones
print(f"{ckpt}: weighted terms per second of walking (first 6 s, {per_cell} envs per cell; an env counts until it "
      "falls)\n")
print("| cell | feet_swing_height 0.10 / 0.15 | feet_clearance 0.10 / 0.15 | tracking (lin + ang) | falls |")
print("|---|---|---|---|---|")
for c, (name, level) in enumerate(cells.cells):
    m = cells.cell_ids == c
    def per_s(key):  # the weighted term per policy step is the term per second (weights are per second)
        return (sums[key][m].sum() / alive_steps[m].sum()).item()
    print(f"| {name} {level} | {per_s('swing0.1'):+.3f} / {per_s('swing0.15'):+.3f} | "
          f"{per_s('clear0.1'):+.4f} / {per_s('clear0.15'):+.4f} | {per_s('track'):+.2f} | "
          f"{int((~alive[m]).sum())} of {int(m.sum())} |")
