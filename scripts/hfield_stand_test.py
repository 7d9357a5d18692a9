"""Does a TRON1 that stands still slide off its soles on a heightfield? ``python scripts/hfield_stand_test.py``.

Zero actions with the PD gains x4 (kp) / x2 (kd), so that the robot stands; no joint or velocity noise at reset, no
domain randomization, pushes or noise. After 0.5 s to settle it measures over 2 s: falls, the largest xy motion of a
sole centre (slip) and of the base, on three grounds: a plane, level-0 slope tiles (flat, built as box geoms), and
rough tiles whose noise is +-0.5 mm unquantized (heightfields; the spawn platform itself is exactly flat).
``--soles spheres`` replaces each sole box by four spheres of radius 1 cm at its bottom corners (same sole height),
through a temporary MJCF and a subclass that places sphere soles at reset. docs/rough_curriculum.md, rows S.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

import torch

sys.path.insert(0, ".")
import tron1_env  # noqa: E402
from tron1_env.legged_robot import REPO_ROOT  # noqa: E402
from tron1_env.tasks.rough import LeggedRobotRough  # noqa: E402

FOOT_GEOM = re.compile(r'<geom name="(foot_[LR])" class="foot" pos="([-\d.]+) 0 ([-\d.]+)" size="([\d.]+) ([\d.]+) ([\d.]+)"/>')
RADIUS = 0.01


class SphereSoles(LeggedRobotRough):
    """tron1_rough whose reset places sphere soles (the base class needs boxes)."""

    def _sole_corners(self, mjm):
        geoms = [g for g in range(mjm.ngeom)
                 if mjm.geom_bodyid[g] in self.foot_bodies.tolist() and mjm.geom_contype[g] | mjm.geom_conaffinity[g]]
        self.sole_radius = torch.tensor(mjm.geom_size[geoms, 0], dtype=torch.float, device=self.device)
        return torch.tensor(geoms, device=self.device), torch.zeros(len(geoms), 1, 3, device=self.device)

    def _lowest_sole_clearance(self) -> torch.Tensor:
        centres = self.sim.geom_xpos[:, self.sole_geoms]  # [N, G, 3]
        return (centres[..., 2] - self.sole_radius - self.ground.sample(centres[..., :2])).amin(dim=1)


def sphere_sole_mjcf() -> Path:
    """The robot's MJCF with each sole box replaced by four spheres at its bottom corners."""
    xml = (REPO_ROOT / "resources/robots/tron1/tron1.xml").read_text()

    def spheres(m: re.Match) -> str:
        name, x, z, sx, sy, sz = m.group(1), *map(float, m.groups()[1:])
        r = min(RADIUS, sy)
        corners = [(x + a * (sx - r), b * (sy - r)) for a in (1, -1) for b in (1, -1)]
        return "".join(f'<geom name="{name}_{k}" class="foot" type="sphere" pos="{px:.4f} {py:.4f} {z - sz + r:.4f}" '
                       f'size="{r}"/>' for k, (px, py) in enumerate(corners))

    xml, count = FOOT_GEOM.subn(spheres, xml)
    if count != 2:
        raise SystemExit(f"expected two sole boxes in tron1.xml, found {count}")
    path = Path(tempfile.mkdtemp()) / "tron1_sphere_soles.xml"
    path.write_text(xml)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--soles", choices=["box", "spheres"], default="box")
    parser.add_argument("--num_envs", type=int, default=24)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    base = {
        "num_envs": args.num_envs, "seed": args.seed, "robot.reset_joint_pos_noise": 0.0,
        "robot.reset_base_vel_noise": 0.0, "domain_rand.enabled": False, "push.enabled": False,
        "observations.noise.enabled": False,
        "robot.kp": [k * 4 for k in [100.0, 100.0, 150.0, 45.0] * 2],
        "robot.kd": [k * 2 for k in [1.5, 1.5, 1.5, 0.8] * 2],
    }
    env_class = LeggedRobotRough
    if args.soles == "spheres":
        env_class = SphereSoles
        base["robot.mjcf"] = str(sphere_sole_mjcf())
        base["domain_rand.foot_geoms"] = [f"foot_{side}_{k}" for side in "LR" for k in range(4)]
    tiles = {"terrain.num_levels": 2, "terrain.num_cols": 12, "curriculum.terrain.max_init_level": 0}
    grounds = {
        "plane": {"terrain.type": "plane"},
        "level-0 slope tiles (boxes)": {**tiles, "terrain.types": ["slope_up"], "terrain.proportions": [1.0]},
        "rough tiles +-0.5 mm (heightfields)": {
            **tiles, "terrain.types": ["rough"], "terrain.proportions": [1.0], "terrain.vertical_scale": 0.0,
            "terrain.rough_amplitude": [0.0005, 0.07], "curriculum.terrain.spawn_xy_range": 1.5,
        },
    }
    for name, ground in grounds.items():
        env = env_class(tron1_env.load_cfg("tron1_rough", {**base, **ground}), device="cpu")
        zero = torch.zeros(env.num_envs, env.num_actions)
        for _ in range(26):
            env.step(zero)
        feet, body = env.sole_pos[..., :2].clone(), env.base_pos[:, :2].clone()
        falls = 0
        for _ in range(100):
            _, _, dones, extras = env.step(zero)
            falls += int((dones & ~extras["time_outs"]).sum())
        slip = (env.sole_pos[..., :2] - feet).norm(dim=-1).amax(dim=1) * 1000
        drift = (env.base_pos[:, :2] - body).norm(dim=1) * 1000
        print(f"{args.soles} soles, {name:36s} falls {falls:2d} / {env.num_envs}  sole slip median {slip.median():.1f} "
              f"max {slip.max():.1f} mm  base drift median {drift.median():.1f} max {drift.max():.1f} mm", flush=True)


if __name__ == "__main__":
    main()
