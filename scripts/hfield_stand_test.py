"""Does a TRON1 that stands still slide off its soles on a heightfield? ``python scripts/hfield_stand_test.py``.

Zero actions with the PD gains x4 (kp) / x2 (kd), so that the robot stands; no joint or velocity noise at reset, no
domain randomization, pushes or noise. After 0.5 s to settle it measures over 2 s: falls, the largest xy motion of a
sole centre (slip) and of the base, on three grounds: a plane, level-0 slope tiles (flat, built as box geoms), and
rough tiles whose noise is +-0.5 mm unquantized (heightfields; the spawn platform itself is exactly flat).
The robot's soles are four spheres of radius 1 cm per foot (resources/robots/tron1/tron1.xml); ``--soles box``
replaces them by the sole box they sit in (same sole height and footprint), the model of the first GPU runs, which
slides on heightfields. docs/rough_curriculum.md, rows S.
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

SOLE_SPHERES = re.compile(r'(\s*<geom name="foot_([LR])_0" class="foot"[^>]*/>)(\s*<geom name="foot_\2_\d"[^>]*/>){3}')


def box_sole_mjcf() -> Path:
    """The robot's MJCF with each foot's four sole spheres replaced by their sole box (in the temp directory)."""
    xml = (REPO_ROOT / "resources/robots/tron1/tron1.xml").read_text()
    box = r'\n              <geom name="foot_\2" class="foot" type="box" pos="0.01 0 -0.05" size="0.095 0.03 0.01"/>'
    xml, count = SOLE_SPHERES.subn(box, xml)
    if count != 2:
        raise RuntimeError(f"expected the sole spheres of two feet in tron1.xml, found {count}")
    path = Path(tempfile.mkdtemp()) / "tron1_box_soles.xml"
    path.write_text(xml.replace('meshdir="meshes"', f'meshdir="{REPO_ROOT / "resources/robots/tron1/meshes"}"'))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--soles", choices=["spheres", "box"], default="spheres")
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
    if args.soles == "box":
        base.update({"robot.mjcf": str(box_sole_mjcf()), "domain_rand.foot_geoms": ["foot_L", "foot_R"]})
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
        env = tron1_env.make("tron1_rough", device="cpu", **base, **ground)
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
