"""A probe (docs/rough_curriculum.md, section 22), run from the repository root with PYTHONPATH=.:

    python docs/reproduction/2026-12-24-cpu/fall_positions.py CHECKPOINT ENVS_PER_CELL [HEADING_GAIN [SPEED]]

With HEADING_GAIN k > 0 the yaw-rate command of every step is k times the heading error against the heading at the
start (clipped to +-1 rad/s, training's range) instead of 0: a diagnostic of the yaw drift, not the bar's protocol.
SPEED (m/s, default the bar's 0.5) is the forward command; "5 m from the start" stays 5 m whatever it is.

Where on a stairs tile the first episode's fall happens (Chebyshev distance of the base from the
tile centre -> riser index), for the bar's evaluation setup (randomization, pushes, noise, 20 s at 0.5 m/s)."""
import sys, torch, collections
from barlowwalk.terrain_eval import eval_overrides
from scripts.swing_apex import placed_on_cells
ckpt, per_cell = sys.argv[1], int(sys.argv[2])
gain = float(sys.argv[3]) if len(sys.argv) > 3 else 0.0
speed = float(sys.argv[4]) if len(sys.argv) > 4 else 0.5
from tron1_env.utils.math import quat_yaw
types, levels = ["stairs_up", "stairs_down"], [4, 6]
n = per_cell * len(types) * len(levels)
loaded, cells = placed_on_cells(ckpt, types, levels, per_cell, "cpu", seed=0, overrides=eval_overrides(speed))
env, policy = loaded.env, loaded.policy
centre = env.terrain.origins_tensor()[cells.levels, cells.cols][:, :2]
alive = torch.ones(n, dtype=torch.bool); fall_d = torch.full((n,), float("nan")); fall_t = torch.full((n,), float("nan"))
max_d = torch.zeros(n)
start = env.base_pos[:, :2].clone()
disp = torch.zeros(n)
heading = quat_yaw(env.base_quat).clone()
d_prev = (env.base_pos[:, :2] - centre).abs().amax(dim=1)
obs = env.get_observations()
with torch.inference_mode():
    for t in range(int(20 / env.dt)):
        if gain > 0:
            error = torch.remainder(heading - quat_yaw(env.base_quat) + torch.pi, 2 * torch.pi) - torch.pi
            env.commands[:, 2] = (gain * error).clamp(-1.0, 1.0)
        obs, _, dones, extras = env.step(policy(obs))
        heading = torch.where(dones, quat_yaw(env.base_quat), heading)
        # base position before the reset: the env resets inside step, so track the last pre-step distance
        d_now = (env.base_pos[:, :2] - centre).abs().amax(dim=1)
        fell = dones & alive & ~extras["time_outs"]
        fall_d = torch.where(fell, d_prev, fall_d)
        fall_t = torch.where(fell, torch.tensor(t * env.dt), fall_t)
        alive &= ~dones
        max_d = torch.where(alive, torch.maximum(max_d, d_now), max_d)
        disp = torch.where(alive, (env.base_pos[:, :2] - start).norm(dim=1), disp)
        d_prev = d_now
plat, tread = env.cfg.terrain.platform_size / 2, env.cfg.terrain.stair_tread
print(f"iteration {loaded.iteration}, {per_cell} envs per cell, heading gain {gain}, speed {speed} m/s; riser k is crossed at distance {plat} + k * {tread} m")
for c, (tt, lv) in enumerate(cells.cells):
    m = cells.cell_ids == c
    fd = fall_d[m]; fd = fd[~fd.isnan()]
    risers = ((fd - plat) / tread).floor().clamp(min=-1).long()
    hist = collections.Counter(risers.tolist())
    print(f"{tt} L{lv}: falls {len(fd)}/{int(m.sum())}, fall time median {fall_t[m].nanmedian():.1f} s; "
          f"by riser (-1 = platform): {dict(sorted(hist.items()))}; survivors' max distance median "
          f"{max_d[m & fall_t.isnan()].median():.2f} m; survivors {int((m & fall_t.isnan()).sum())}, of them >= 5 m from the start "
          f"{int((m & fall_t.isnan() & (disp >= 5.0)).sum())}")
