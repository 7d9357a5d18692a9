"""``termination.body_contact: probes`` (tron1_env/ground_touch.py): the fall-detecting geoms as probe spheres,
against MuJoCo C's collisions of the same poses and against the contact sensors in rollouts. Warp's CPU device."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch

import tron1_env
from tron1_env.ground_touch import BOX_PROBE_SPACING, probe_spheres
from tron1_env.utils.config import ConfigError
from tron1_env.utils.math import quat_from_yaw

NUM_POSES = 96


@pytest.fixture(scope="module")
def rough_probes():
    return tron1_env.make("tron1_rough", num_envs=NUM_POSES, device="cpu", seed=1,
                          **{"termination.body_contact": "probes"})


def test_probe_spheres_cover_capsules_and_box_faces():
    mjm = mujoco.MjModel.from_xml_string("""<mujoco><worldbody>
        <geom name="c" type="capsule" size="0.02 0.11"/><geom name="b" type="box" size="0.135 0.13 0.095"/>
        <geom name="y" type="cylinder" size="0.02 0.1"/></worldbody></mujoco>""")
    centres, radii = probe_spheres(mjm, mjm.geom("c").id)
    assert np.allclose(centres[:, :2], 0.0) and np.allclose(radii, 0.02)
    assert centres[0, 2] == pytest.approx(-0.11) and centres[-1, 2] == pytest.approx(0.11)
    assert np.diff(centres[:, 2]).max() <= 0.02 + 1e-9  # the chain's surface dips at most 0.134 radii
    points, radii = probe_spheres(mjm, mjm.geom("b").id)
    half = mjm.geom("b").size
    assert np.allclose(radii, 0.0)
    assert (np.isclose(np.abs(points), half).any(axis=1)).all() and (np.abs(points) <= half + 1e-9).all()
    for axis in range(3):  # every face's grid reaches its edges at most BOX_PROBE_SPACING apart
        levels = np.unique(np.round(points[:, axis], 9))
        assert levels[0] == pytest.approx(-half[axis]) and np.diff(levels).max() <= BOX_PROBE_SPACING + 1e-9
    with pytest.raises(ConfigError, match="geom y is a mjGEOM_CYLINDER"):
        probe_spheres(mjm, mjm.geom("y").id)


def random_low_poses(env, generator: torch.Generator) -> torch.Tensor:
    """``qpos`` [N, nq] (CPU): each env's spawn point, the base 0.3-0.9 m above the ground under it, tilted up to 0.6 rad
    about a random horizontal axis, joints at the default pose +-0.6 rad: many knees, thighs and bases in the ground,
    many clear of it."""
    n = env.num_envs
    u = lambda *shape: torch.rand(*shape, generator=generator)  # noqa: E731
    qpos = env.sim.qpos.cpu().clone()  # on the CPU whatever the env's device
    qpos[:, 2] = env.ground.sample(qpos[:, :2].to(env.device)).cpu() + 0.3 + 0.6 * u(n)
    yaw, tilt, axis = 2 * math.pi * u(n), 0.6 * u(n), 2 * math.pi * u(n)
    half = quat_from_yaw(yaw)
    tilt_q = torch.stack([torch.cos(tilt / 2), torch.sin(tilt / 2) * torch.cos(axis),
                          torch.sin(tilt / 2) * torch.sin(axis), torch.zeros(n)], dim=1)
    w1, v1 = tilt_q[:, :1], tilt_q[:, 1:]
    w2, v2 = half[:, :1], half[:, 1:]
    qpos[:, 3:7] = torch.cat([w1 * w2 - (v1 * v2).sum(1, keepdim=True),
                              w1 * v2 + w2 * v1 + torch.cross(v1, v2, dim=1)], dim=1)
    qpos[:, env.qpos_ids.cpu()] = env.default_joint_pos.cpu() + 0.6 * (2 * u(n, len(env.qpos_ids)) - 1)
    return qpos


def mujoco_c_touch(mjm: mujoco.MjModel, geoms: tuple[int, ...], qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per pose: whether MuJoCo C makes a contact of one of ``geoms`` (the host model collides them), and the
    deepest such contact's penetration (m, 0 without)."""
    data = mujoco.MjData(mjm)
    touched, depth = np.zeros(len(qpos), bool), np.zeros(len(qpos))
    for i, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_fwdPosition(mjm, data)
        dists = [c.dist for c in data.contact[: data.ncon] if c.geom1 in geoms or c.geom2 in geoms]
        touched[i] = any(d < 0 for d in dists)
        depth[i] = max([-d for d in dists] + [0.0])
    return touched, depth


def test_touch_matches_mujoco_c_collisions(rough_probes):
    env = rough_probes
    geoms = env._termination_geoms(env.sim.mjm)
    assert len(geoms) == 5  # base box, two thighs, two shanks
    qpos = random_low_poses(env, torch.Generator().manual_seed(0))
    env.sim.qpos.copy_(qpos)
    env.sim.kinematics()
    env.sim.update_ground_touch()
    probes = env.sim.ground_touch.numpy() > 0
    reference, depth = mujoco_c_touch(env.sim.mjm, geoms, qpos.double().numpy())
    assert 0.2 < reference.mean() < 0.8, "the poses should be a mix of touching and clear"
    assert (probes == reference).mean() >= 0.95, f"agree on {(probes == reference).mean():.0%} of poses"
    assert probes[depth > 0.01].all(), "every contact deeper than 1 cm is found"


@pytest.mark.parametrize("task", ["tron1_flat", "tron1_rough"])
def test_falls_match_the_contact_sensors(task):
    """Random-action rollouts with the tilt and base-height terminations off, so that a body contact ends each
    fall: the physics is the same until a watched geom touches the ground (the step the episode ends), so each
    env's first fall comes at the same step with the probes as with the sensors."""
    first_falls = []
    for mode in ("sensors", "probes"):
        env = tron1_env.make(task, num_envs=32, device="cpu", **{"termination.body_contact": mode,
                             "termination.max_tilt": 4.0, "termination.min_base_height": -1.0})
        generator = torch.Generator().manual_seed(0)
        first = torch.full((32,), -1)
        with torch.inference_mode():
            for step in range(60):
                env.step(2.0 * torch.randn(32, 8, generator=generator))
                fell = env.fall_buf & ~env.time_out_buf & ~env.blowup_buf & (first < 0)
                first[fell] = step
        first_falls.append(first)
    assert (first_falls[0] >= 0).float().mean() > 0.5
    assert (first_falls[0] == first_falls[1]).float().mean() >= 0.95, first_falls


def test_body_contact_names_its_choices():
    with pytest.raises(ConfigError, match="body_contact.*rays.*probes, sensors"):
        tron1_env.make("tron1_flat", num_envs=2, device="cpu", **{"termination.body_contact": "rays"})
