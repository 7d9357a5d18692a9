"""Experimental task ``tron1_rough_sphere_soles``: tron1_rough with each sole box replaced by four spheres.

MuJoCo Warp's box / heightfield contact lets a standing robot slide off its box soles on a flat heightfield
(docs/rough_curriculum.md, rows S); spheres do not. This module makes that testable without touching the robot
model or the env: ``--import scripts.sphere_soles --task tron1_rough_sphere_soles`` (play.py, train.py,
scripts/rough_probe.py). The spheres (radius 1 cm) sit at the bottom corners of the sole box, so the sole keeps its
height and footprint; the reset places the lowest sphere ``robot.spawn_clearance`` above the terrain.
The spheres make about twice the contacts of the boxes (benchmarks/contact_budget.py: 25 contacts and 102 constraint
rows per world at most, against 12 and 50): train with ``--set env.sim.nconmax=48 --set env.sim.njmax=192``.
"""

from __future__ import annotations

import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import torch

from tron1_env.config import RobotCfg
from tron1_env.domain_rand import DomainRandCfg
from tron1_env.legged_robot import REPO_ROOT
from tron1_env.registry import register
from tron1_env.tasks.rough import LeggedRobotRough, RoughEnvCfg

FOOT_GEOM = re.compile(
    r'<geom name="(foot_[LR])" class="foot" pos="([-\d.]+) 0 ([-\d.]+)" size="([\d.]+) ([\d.]+) ([\d.]+)"/>'
)
RADIUS = 0.01
SPHERE_GEOMS = [f"foot_{side}_{k}" for side in "LR" for k in range(4)]


def sphere_sole_mjcf() -> Path:
    """The robot's MJCF with each sole box replaced by four spheres at its bottom corners, written to the same path
    in the temp directory on every machine (saved run configs name it; importing this module rewrites it)."""
    xml = (REPO_ROOT / "resources/robots/tron1/tron1.xml").read_text()

    def spheres(m: re.Match) -> str:
        name, x, z, sx, sy, sz = m.group(1), *map(float, m.groups()[1:])
        r = min(RADIUS, sy)
        corners = [(x + a * (sx - r), b * (sy - r)) for a in (1, -1) for b in (1, -1)]
        return "".join(f'<geom name="{name}_{k}" class="foot" type="sphere" pos="{px:.4f} {py:.4f} {z - sz + r:.4f}" '
                       f'size="{r}"/>' for k, (px, py) in enumerate(corners))

    xml, count = FOOT_GEOM.subn(spheres, xml)
    if count != 2:
        raise RuntimeError(f"expected two sole boxes in tron1.xml, found {count}")
    path = Path(tempfile.gettempdir()) / "tron1_sphere_soles.xml"
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(xml)
    tmp.replace(path)  # atomic: parallel imports never read a half-written file
    return path


MJCF = sphere_sole_mjcf()


class SphereSoles(LeggedRobotRough):
    """tron1_rough whose reset places sphere soles (the base class's spawn needs boxes)."""

    def _sole_corners(self, mjm):
        geoms = [g for g in range(mjm.ngeom)
                 if mjm.geom_bodyid[g] in self.foot_bodies.tolist() and mjm.geom_contype[g] | mjm.geom_conaffinity[g]]
        self.sole_radius = torch.tensor(mjm.geom_size[geoms, 0], dtype=torch.float, device=self.device)
        return torch.tensor(geoms, device=self.device), torch.zeros(len(geoms), 1, 3, device=self.device)

    def _lowest_sole_clearance(self) -> torch.Tensor:
        centres = self.sim.geom_xpos[:, self.sole_geoms]  # [N, G, 3]
        return (centres[..., 2] - self.sole_radius - self.ground.sample(centres[..., :2])).amin(dim=1)


@dataclass
class SphereSoleCfg(RoughEnvCfg):
    robot: RobotCfg = field(default_factory=lambda: RobotCfg(mjcf=str(MJCF)))
    domain_rand: DomainRandCfg = field(default_factory=lambda: DomainRandCfg(foot_geoms=list(SPHERE_GEOMS)))


register("tron1_rough_sphere_soles", SphereSoles, SphereSoleCfg, "tron1_rough.yaml")
