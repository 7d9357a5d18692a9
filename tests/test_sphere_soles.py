"""The robot's sphere soles: placed on the terrain at reset, and a robot that stands still on a heightfield does not
slide off them (box soles slide: docs/rough_curriculum.md, rows S; scripts/hfield_stand_test.py --soles box).
Warp's CPU device, 8 envs, 1.5 s of simulation."""

from __future__ import annotations

import torch

import tron1_env

SPHERE_GEOMS = [f"foot_{side}_{k}" for side in "LR" for k in range(4)]

STAND = {
    "robot.reset_joint_pos_noise": 0.0, "robot.reset_base_vel_noise": 0.0, "domain_rand.enabled": False,
    "push.enabled": False, "observations.noise.enabled": False,
    "robot.kp": [k * 4 for k in [100.0, 100.0, 150.0, 45.0] * 2],
    "robot.kd": [k * 2 for k in [1.5, 1.5, 1.5, 0.8] * 2],
    # rough tiles with +-0.5 mm of noise: heightfields, with an exactly flat spawn platform
    "terrain.types": ["rough"], "terrain.proportions": [1.0], "terrain.num_levels": 1, "terrain.num_cols": 4,
    "terrain.rough_amplitude": [0.0005, 0.0], "terrain.vertical_scale": 0.0, "curriculum.terrain.max_init_level": 0,
}


def test_sphere_soles_stand_on_a_heightfield_without_sliding():
    env = tron1_env.make("tron1_rough", num_envs=8, device="cpu", **STAND)
    names = [env.sim.mjm.geom(int(g)).name for g in env.sole_geoms]
    assert sorted(names) == sorted(SPHERE_GEOMS)
    # At reset the lowest sphere bottom stands spawn_clearance above the ground, in every env.
    env.sim.kinematics()  # the geom poses of the reset state (the reset lifted the bases after its kinematics)
    centres = env.sim.geom_xpos[:, env.sole_geoms]
    bottom = centres[..., 2] - env.sole_radius - env.ground.sample(centres[..., :2])
    torch.testing.assert_close(bottom.amin(dim=1), torch.full((8,), env.cfg.robot.spawn_clearance), atol=1e-5, rtol=0)
    zero = torch.zeros(env.num_envs, env.num_actions)
    for _ in range(25):
        env.step(zero)
    feet = env.sole_pos[..., :2].clone()
    for _ in range(50):
        _, _, dones, _ = env.step(zero)
        assert not dones.any()
    slip = (env.sole_pos[..., :2] - feet).norm(dim=-1)
    assert slip.max() < 0.005, slip
