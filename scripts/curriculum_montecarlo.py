"""How the terrain-curriculum rules judge a kinematic tracker of the commands.

``python scripts/curriculum_montecarlo.py``.

No physics: a tracker walks ``k`` times its commanded body velocity and turns at exactly the commanded yaw rate
(or, with heading commands, legged_gym's ``0.5 * heading error`` clipped to 1 rad/s) for one 20 s episode, under the
command process of ``CommandsCfg`` (uniform ranges, resampled on a clock, 10 % standing, planar commands under
0.1 m/s zeroed), from a spawn uniform within +-1 m of the tile centre. Prints the share of episodes each rule
moves up, down or keeps (docs/rough_curriculum.md, section 3). The rules are the env's own functions.
"""

from __future__ import annotations

import math

import torch

from tron1_env.terrain import commanded_distance_moves, curriculum_moves

EPISODE_S, DT, TILE = 20.0, 0.02, 8.0


def episodes(ranges, resample_s=5.0, heading=False, k=1.0, n=20000, seed=0) -> dict[str, torch.Tensor]:
    """Simulate ``n`` episodes; returns end positions, starts, commanded displacement, last command (all [n, 2])."""
    g = torch.Generator().manual_seed(seed)

    def uniform(lo, hi):
        return lo + (hi - lo) * torch.rand(n, generator=g)

    start = uniform(-1.0, 1.0).unsqueeze(1).repeat(1, 2)
    start[:, 1] = uniform(-1.0, 1.0)
    pos, commanded = start.clone(), torch.zeros(n, 2)
    yaw = uniform(-math.pi, math.pi)
    steps, per = round(EPISODE_S / DT), round(resample_s / DT)
    for step in range(steps):
        if step % per == 0:
            cmd = torch.stack([uniform(*r) for r in ranges], dim=1)
            cmd[:, :2] *= cmd[:, :2].norm(dim=1, keepdim=True) >= 0.1
            cmd[torch.rand(n, generator=g) < 0.1] = 0.0
            target = uniform(-math.pi, math.pi)
        error = torch.atan2(torch.sin(target - yaw), torch.cos(target - yaw))
        rate = (0.5 * error).clamp(-1, 1) if heading else cmd[:, 2]
        c, s = torch.cos(yaw), torch.sin(yaw)
        world = torch.stack([c * cmd[:, 0] - s * cmd[:, 1], s * cmd[:, 0] + c * cmd[:, 1]], dim=1)
        commanded += DT * world
        pos += DT * k * world
        yaw += DT * rate
    return {"pos": pos, "start": start, "commanded": commanded, "last_command": cmd[:, :2]}


def judge(e: dict[str, torch.Tensor], rule: str) -> tuple[float, float]:
    """Shares of episodes moved (up, down) by ``rule``; the tracker never falls."""
    if rule == "legged_gym":
        up, down = curriculum_moves(e["pos"].norm(dim=1), e["last_command"].norm(dim=1), EPISODE_S, TILE)
    else:
        fell = torch.zeros(len(e["pos"]), dtype=torch.bool)
        up, down = commanded_distance_moves(e["pos"] - e["start"], e["commanded"], fell, TILE)
    return float(up.float().mean()), float(down.float().mean())


START = [(-0.5, 0.5), (-0.3, 0.3), (-0.5, 0.5)]
WIDEST = [(-0.8, 1.0), (-0.5, 0.5), (-1.0, 1.0)]
LEGGED_GYM = [(-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)]


def main() -> None:
    print("legged_gym's rule, a perfect tracker:")
    for name, kwargs in [
        ("start ranges, 5 s", dict(ranges=START)),
        ("widest ranges, 5 s", dict(ranges=WIDEST)),
        ("start ranges, no yaw command, 5 s", dict(ranges=START[:2] + [(0.0, 0.0)])),
        ("start ranges, heading commands, 10 s", dict(ranges=START, resample_s=10.0, heading=True)),
        ("legged_gym [-1,1]^2, heading commands, 10 s", dict(ranges=LEGGED_GYM, resample_s=10.0, heading=True)),
    ]:
        e = episodes(**kwargs)
        up, down = judge(e, "legged_gym")
        print(f"  {name:45s} up {up:6.1%}  down {down:6.1%}  stay {1 - up - down:6.1%}  "
              f"mean distance from the centre {e['pos'].norm(dim=1).mean():.2f} m")
    print("commanded_distance rule (defaults), a tracker at k x the commanded velocity:")
    for name, ranges in [("start ranges", START), ("widest ranges", WIDEST)]:
        for k in (1.0, 0.9, 0.7, 0.4, 0.0):
            up, down = judge(episodes(ranges, k=k), "commanded_distance")
            print(f"  {name:14s} k = {k:.1f}: up {up:6.1%}  down {down:6.1%}  stay {1 - up - down:6.1%}")


if __name__ == "__main__":
    main()
