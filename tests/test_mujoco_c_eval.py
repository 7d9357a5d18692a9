"""scripts/mujoco_c_terrain_eval.py: MuJoCo C steps the env's worlds in place of MuJoCo Warp, from the same state to
the same state where the two simulators agree (a plane), and refuses what it cannot carry over (pushes)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import tron1_env
from repo_scripts import load_script

STATE = ("qpos", "qvel", "ctrl", "qacc_warmstart")


@pytest.fixture(scope="module")
def tool():
    return load_script("scripts/mujoco_c_terrain_eval.py")


@pytest.fixture(scope="module")
def env():
    env = tron1_env.make("tron1_rough", num_envs=2, device="cpu",
                         **{"terrain.type": "plane", "push.enabled": False, "domain_rand.enabled": False})
    env.reset()
    actions = 0.3 * torch.randn(10, 2, env.num_actions, generator=torch.Generator().manual_seed(0))
    for a in actions:  # a moving, stepping state
        env.step(a)
    return env


def test_mujoco_c_step_matches_mujoco_warp_on_a_plane(tool, env):
    sim = env.sim
    start = {name: getattr(sim.data, name).numpy().copy() for name in STATE}
    sim._substeps()
    warp_qpos, warp_qvel = sim.data.qpos.numpy().copy(), sim.data.qvel.numpy().copy()
    for name, values in start.items():
        getattr(sim.data, name).assign(values)
    sim.data.xpos.zero_()  # stale poses: only the forward pass after C's step puts them back
    tool.mujoco_c_substeps(sim)
    assert np.abs(warp_qpos - start["qpos"]).max() > 1e-3  # the step moved the robot
    np.testing.assert_allclose(sim.data.qpos.numpy(), warp_qpos, atol=1e-4)
    np.testing.assert_allclose(sim.data.qvel.numpy(), warp_qvel, atol=2e-2)
    # Warp's forward has refreshed the derived quantities of C's state: the base body sits where qpos puts it.
    base = int(sim.mjm.jnt_bodyid[0])
    np.testing.assert_allclose(sim.data.xpos.numpy()[:, base], sim.data.qpos.numpy()[:, 0:3], atol=1e-6)


def test_mujoco_c_step_refuses_pushes(tool, env):
    force = env.sim.data.xfrc_applied.numpy()
    force[0, 1, 0] = 10.0
    env.sim.data.xfrc_applied.assign(force)
    try:
        with pytest.raises(SystemExit, match="--no_push"):
            tool.mujoco_c_substeps(env.sim)
    finally:
        env.sim.data.xfrc_applied.zero_()
