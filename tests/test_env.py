"""tron1_env on Warp's CPU device: physics, the observation contract, rewards, resets, seeding."""

from __future__ import annotations

import math

import mujoco
import mujoco_warp as mjw
import numpy as np
import pytest
import torch
import warp as wp

import tron1_env
from mujoco_reference import lowest_sole_corner
from warp_state import restore, snapshot, warp_arrays
from tron1_env.config import SimCfg
from tron1_env.utils.config import ConfigError

N = 4
QUIET = {"robot.reset_joint_pos_noise": 0.0, "robot.reset_base_vel_noise": 0.0}


def paper_gains(scale_kp: float, scale_kd: float) -> dict:
    return {
        "robot.kp": [k * scale_kp for k in [100.0, 100.0, 150.0, 45.0] * 2],
        "robot.kd": [k * scale_kd for k in [1.5, 1.5, 1.5, 0.8] * 2],
    }


@pytest.fixture(scope="module")
def env():
    return tron1_env.make("tron1_flat", num_envs=N, device="cpu")


def hold(env, steps: int) -> list[float]:
    heights = []
    for _ in range(steps):
        _, _, dones, _ = env.step(torch.zeros(env.num_envs, env.num_actions))
        heights.append(float(env.base_pos[0, 2]))
        if dones[0]:
            break
    return heights


def test_stands_under_stiff_pd_and_collapses_without(env):
    stiff = tron1_env.make("tron1_flat", num_envs=1, device="cpu", **QUIET, **paper_gains(4.0, 2.0))
    heights = hold(stiff, 100)  # 2 s
    assert len(heights) == 100, "the robot fell although PD held its default pose"
    assert min(heights) > 0.74
    weight = 20.81 * 9.81
    assert stiff.feet_force_z.sum().item() == pytest.approx(weight, rel=0.05)
    assert stiff.contacts.all()

    limp = tron1_env.make("tron1_flat", num_envs=1, device="cpu", **QUIET, **paper_gains(0.0, 0.0))
    heights = hold(limp, 50)
    assert len(heights) < 50 and min(heights) < 0.6, "without PD the robot should collapse within 1 s"


def test_observation_groups_shapes_and_order(env):
    obs = env.get_observations()
    assert obs.batch_size == torch.Size([N])
    shapes = {k: tuple(v.shape) for k, v in obs.items()}
    assert shapes == {"policy": (N, 35), "history": (N, 175), "history_prev": (N, 175), "critic": (N, 225)}
    assert env.joint_names == [
        "abad_L_Joint", "hip_L_Joint", "knee_L_Joint", "ankle_L_Joint",
        "abad_R_Joint", "hip_R_Joint", "knee_R_Joint", "ankle_R_Joint",
    ]


def test_history_windows_shift_by_one_step(env):
    actions = torch.zeros(N, 8)
    before = env.get_observations().clone()
    after, _, dones, _ = env.step(actions)
    kept = ~dones
    assert kept.any()
    assert torch.equal(after["history_prev"][kept], before["history"][kept])
    assert torch.equal(after["history"][kept, -35:], after["policy"][kept])
    assert torch.equal(after["history"][kept, :-35], before["history"][kept, 35:])


def test_after_reset_windows_repeat_the_first_frame(env):
    obs = env.reset()
    frames = obs["history"].view(N, 5, 35)
    assert torch.equal(frames, obs["policy"].unsqueeze(1).expand(-1, 5, -1))
    assert torch.equal(obs["history_prev"], obs["history"])


def test_observations_match_plain_mujoco(env):
    """Critic (noise-free) values of env 0 against MuJoCo's own computations on the same state."""
    torch.manual_seed(0)
    for _ in range(5):
        obs, _, _, _ = env.step(0.3 * torch.randn(N, 8))
    mjm = env.sim.mjm
    d = mujoco.MjData(mjm)
    d.qpos[:] = env.sim.qpos[0].numpy()
    d.qvel[:] = env.sim.qvel[0].numpy()
    mujoco.mj_forward(mjm, d)
    scales = env.cfg.observations.scales
    critic = obs["critic"][0].numpy().astype(np.float64)

    base = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, "base_Link")
    velocity = np.zeros(6)
    mujoco.mj_objectVelocity(mjm, d, mujoco.mjtObj.mjOBJ_XBODY, base, velocity, 1)  # [ang, lin], local frame
    rotation = d.xmat[base].reshape(3, 3)
    np.testing.assert_allclose(critic[0:3], velocity[3:6] * scales.lin_vel, atol=1e-4)
    np.testing.assert_allclose(critic[3:6], velocity[0:3] * scales.ang_vel, atol=1e-4)
    np.testing.assert_allclose(critic[6:9], rotation.T @ np.array([0, 0, -1.0]) * scales.gravity, atol=1e-5)
    np.testing.assert_allclose(critic[9:12], env.commands[0].numpy() * np.array(scales.commands), atol=1e-6)
    default = np.array(env.cfg.robot.default_joint_pos)
    np.testing.assert_allclose(critic[12:20], (d.qpos[7:15] - default) * scales.joint_pos, atol=1e-5)
    np.testing.assert_allclose(critic[20:28], d.qvel[6:14] * scales.joint_vel, atol=1e-5)
    np.testing.assert_allclose(critic[28:36], env.actions[0].numpy() * scales.actions, atol=1e-6)
    phase = 2 * math.pi * (env.episode_length_buf[0].item() * env.dt * env.cfg.gait.frequency % 1.0)
    np.testing.assert_allclose(critic[36:38], [math.sin(phase), math.cos(phase)], atol=1e-5)
    # Flat ground: every height sample reads the floor at z = 0 relative to the base.
    expected = np.clip(d.qpos[2] - env.cfg.rewards.base_height_target, -1, 1) * scales.heights
    np.testing.assert_allclose(critic[38:], expected, atol=1e-5)
    # The policy group is the same frame without base linear velocity, plus bounded noise.
    noise = env.frame_noise[3:].numpy()
    assert np.all(np.abs(obs["policy"][0].numpy() - critic[3:38]) <= noise + 1e-5)

    # Feet: sole centres from MuJoCo's body poses, heights above the floor.
    env._update_state()
    for k, name in enumerate(env.cfg.robot.foot_bodies):
        foot = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, name)
        sole = d.xpos[foot] + d.xmat[foot].reshape(3, 3) @ np.array(env.cfg.robot.sole_offset)
        np.testing.assert_allclose(env.sole_pos[0, k].numpy(), sole, atol=1e-5)
        np.testing.assert_allclose(env.feet_height[0, k].item(), sole[2], atol=1e-5)
        foot_velocity = np.zeros(6)
        mujoco.mj_objectVelocity(mjm, d, mujoco.mjtObj.mjOBJ_XBODY, foot, foot_velocity, 0)  # world frame
        expected_vel = foot_velocity[3:6] + np.cross(foot_velocity[0:3], sole - d.xpos[foot])
        np.testing.assert_allclose(env.feet_vel[0, k].numpy(), expected_vel, atol=1e-4)


def test_reward_terms_on_constructed_states(env):
    env._update_state()
    env.commands[:] = torch.tensor([1.0, 0.0, 0.5])
    env.base_lin_vel = torch.tensor([[1.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.5, 0.0]])
    sigma = env.cfg.rewards.tracking_sigma
    expected = torch.exp(-torch.tensor([0.0, 0.25, 1.0, 0.25]) / sigma)
    torch.testing.assert_close(env._reward_tracking_lin_vel(), expected)

    env.actions[:] = 1.0
    env.last_actions[:] = 1.0
    env.last_last_actions[:] = 1.0
    torch.testing.assert_close(env._reward_action_smoothness(), torch.zeros(N))  # constant actions are smooth
    env.last_actions[:] = 0.0
    torch.testing.assert_close(env._reward_action_smoothness(), torch.full((N,), 8 * 4.0))

    env.projected_gravity = torch.tensor([[0.0, 0.0, -1.0]] * 2 + [[0.6, 0.0, -0.8]] * 2)
    torch.testing.assert_close(env._reward_orientation(), torch.tensor([0.0, 0.0, 0.36, 0.36]))

    # Feet clearance: zero at the target height or for a still foot, grows away from it while moving.
    target = env.cfg.rewards.foot_clearance_target
    env.feet_height = torch.tensor([[target, target], [0.0, target], [0.0, target], [0.0, 0.0]])
    env.feet_vel = torch.tensor([[[1.0, 0, 0]] * 2, [[0.0, 0, 0]] * 2, [[2.0, 0, 0]] * 2, [[1.0, 0, 0]] * 2])
    torch.testing.assert_close(
        env._reward_feet_clearance(), torch.tensor([0.0, 0.0, 2 * target**2, 2 * target**2])
    )
    assert env.cfg.rewards.weights["feet_clearance"] < 0

    # Contact agrees with the gait clock: stance & contact, or swing & no contact.
    env.stance = torch.tensor([[True, False]] * N)
    env.contacts = torch.tensor([[True, False], [True, True], [False, False], [False, True]])
    torch.testing.assert_close(env._reward_contact(), torch.tensor([2.0, 1.0, 1.0, 0.0]))

    env.feet_force = torch.tensor([[[0.0, 0.0, -400.0], [0.0, 0.0, -100.0]]] * N)
    limit = env.cfg.rewards.max_contact_force
    torch.testing.assert_close(env._reward_feet_contact_forces(), torch.full((N,), 400.0 - limit))

    env.feet_air_time = torch.tensor([[0.7, 0.2]] * N)
    env.first_contact = torch.tensor([[True, False]] * N)
    env.commands[:] = torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.05, 0.0, 1.0], [0.0, 0.5, 0.0]])
    torch.testing.assert_close(env._reward_feet_air_time(), torch.tensor([0.2, 0.0, 0.0, 0.2]))


def test_unknown_reward_term_names_it():
    with pytest.raises(ConfigError, match=r"rewards\.weights\.tracking_lin_vell.*tracking_lin_vel"):
        tron1_env.make("tron1_flat", num_envs=1, device="cpu", **{"rewards.weights.tracking_lin_vell": 1.0})
    with pytest.raises(ConfigError, match=r"commands\.lin_vel_z"):
        tron1_env.load_cfg("tron1_flat", {"commands.lin_vel_z": [0, 1]})
    with pytest.raises(ConfigError, match="tron1_flat"):
        tron1_env.make("tron1_flatt")


def test_masked_reset_touches_only_done_envs(env):
    for _ in range(3):
        env.step(0.2 * torch.randn(N, 8))
    qpos, qvel = env.sim.qpos.clone(), env.sim.qvel.clone()
    lengths, commands = env.episode_length_buf.clone(), env.commands.clone()
    mask = torch.tensor([False, True, False, False])
    env._reset(mask)
    keep = ~mask
    assert torch.equal(env.sim.qpos[keep], qpos[keep]) and torch.equal(env.sim.qvel[keep], qvel[keep])
    assert torch.equal(env.episode_length_buf[keep], lengths[keep])
    assert torch.equal(env.commands[keep], commands[keep])
    assert env.episode_length_buf[1] == 0
    assert lowest_sole_corner(env.sim.mjm, env.sim.qpos[1].numpy())[2] == pytest.approx(0.002, abs=1e-5)
    assert torch.all(env.actions[1] == 0)


def test_reset_starts_every_episode_and_returns_its_observations(env):
    for _ in range(3):
        env.step(0.2 * torch.randn(N, 8))
    assert (env.episode_length_buf > 0).all()
    obs = env.reset()
    assert obs is env.get_observations()
    assert (env.episode_length_buf == 0).all() and torch.all(env.actions == 0)
    for k in range(N):
        assert lowest_sole_corner(env.sim.mjm, env.sim.qpos[k].numpy())[2] == pytest.approx(0.002, abs=1e-5)


def test_time_outs_are_reported_apart_from_falls(env):
    env._reset(torch.ones(N, dtype=torch.bool))
    env.episode_length_buf[0] = env.max_episode_length - 1
    env.sim.qpos[1, 3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0])  # upside down: a fall
    _, _, dones, extras = env.step(torch.zeros(N, 8))
    assert extras["time_outs"].tolist() == [True, False, False, False]
    assert dones[0] and dones[1]
    assert not dones[2] and not dones[3]
    # Logged as shares of envs by how their last finished episode ended, which persists until the next end.
    assert env.last_episode_timed_out[:2].tolist() == [True, False] and env.last_episode_fell[:2].tolist() == [False, True]
    episode = extras["episode"]
    assert episode["Episode_Termination/fall"] == pytest.approx(env.last_episode_fell.float().mean().item())
    assert episode["Episode_Termination/time_out"] == pytest.approx(env.last_episode_timed_out.float().mean().item())
    assert episode["Episode_Termination/fall"] >= 1 / N and episode["Episode_Termination/time_out"] >= 1 / N
    _, _, dones, extras = env.step(torch.zeros(N, 8))
    assert not extras["time_outs"].any(), "time_outs must be rewritten every step"
    assert not dones[:2].any()
    assert env.last_episode_timed_out[:2].tolist() == [True, False] and env.last_episode_fell[:2].tolist() == [False, True]


def test_commands_resample_from_ranges_with_standing_share():
    env = tron1_env.make("tron1_flat", num_envs=512, device="cpu", **{"commands.standing_fraction": 0.25})
    env._resample_commands(torch.ones(512, dtype=torch.bool))
    c = env.commands
    cfg = env.cfg.commands
    assert (c[:, 0] >= cfg.lin_vel_x[0]).all() and (c[:, 0] <= cfg.lin_vel_x[1]).all()
    assert (c[:, 2].abs() <= 1.0).all()
    standing = (c == 0).all(dim=1).float().mean().item()
    assert 0.18 < standing < 0.32


def test_commands_resample_every_resampling_time(env):
    env._reset(torch.ones(N, dtype=torch.bool))
    period = round(env.cfg.commands.resampling_time / env.dt)
    env.episode_length_buf[:] = torch.tensor([period - 1, period - 2, 2 * period - 1, 3])
    env.commands[:] = 5.0  # outside every range: any new draw differs
    before = env.commands.clone()
    _, _, dones, _ = env.step(torch.zeros(N, 8))
    assert not dones.any()
    changed = (env.commands != before).any(dim=1)
    assert changed[0] and changed[2], "envs whose clock reached a resampling time draw a new command"
    assert not changed[1] and not changed[3]


def test_seeding_reproduces_rollouts():
    def rollout(seed):
        env = tron1_env.make("tron1_flat", num_envs=2, device="cpu", seed=seed)
        generator = torch.Generator().manual_seed(123)
        for _ in range(5):
            obs, rewards, _, _ = env.step(torch.randn(2, 8, generator=generator))
        return obs["policy"], rewards

    first, second, other = rollout(1), rollout(1), rollout(2)
    assert torch.equal(first[0], second[0]) and torch.equal(first[1], second[1])
    assert not torch.equal(first[0], other[0])


def test_returned_observations_are_not_mutated_later(env):
    obs = env.get_observations()
    snapshot = obs.clone()
    for _ in range(3):
        env.step(torch.randn(N, 8))
    for key in snapshot.keys():
        assert torch.equal(obs[key], snapshot[key]), key


def test_resets_stand_the_lowest_sole_corner_just_above_the_ground(env):
    """Whatever the joint noise, no sole starts inside the ground (or high above it): checked in plain MuJoCo."""
    mask = torch.tensor([True, False, True, False])
    env._reset(mask)
    for i in mask.nonzero()[:, 0].tolist():
        corner = lowest_sole_corner(env.sim.mjm, env.sim.qpos[i].numpy())
        assert corner[2] == pytest.approx(env.cfg.robot.spawn_clearance, abs=1e-5)


def test_contact_terminations_can_be_switched_off():
    """``robot.termination_contact_sensors: []`` (only falls by tilt, height or blow-up end episodes) builds and
    still ends the episode of an upside-down robot."""
    env = tron1_env.make("tron1_flat", num_envs=2, device="cpu", **{"robot.termination_contact_sensors": []})
    assert env.termination_sensor_cols.shape == (0,)
    env.sim.qpos[1, 3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0])
    _, _, dones, _ = env.step(torch.zeros(2, 8))
    assert dones.tolist() == [False, True]


def test_sensors_run_in_the_last_substep_only_with_the_same_results(env):
    """``Simulation.step`` skips the sensor pipeline in all but the last substep; every array of the simulation's
    data (state, contacts, constraints, sensor readings) ends as with sensors in every substep, from the same state."""
    sim = env.sim
    for _ in range(5):  # a state with contacts, and a world with a foot in the air
        env.step(torch.randn(N, 8))
    arrays = warp_arrays(sim.data)
    start = snapshot(arrays)
    sim.step()
    fast = snapshot(arrays)
    restore(arrays, start)
    with wp.ScopedDevice(sim.wp_device):  # the substeps as before: mj_step with every sensor, then the refresh
        for _ in range(env.cfg.sim.decimation):
            mjw.step(sim.model, sim.data)
        mjw.kinematics(sim.model, sim.data)
        mjw.com_pos(sim.model, sim.data)
        mjw.com_vel(sim.model, sim.data)
    assert (sim.sensordata[:, env.foot_sensor_cols[:, 0]] > 0).any(), "no foot contact: the sensors were not tested"
    for name, array in arrays.items():
        assert torch.equal(fast[name], array), name


def test_flat_solver_cap_buys_converged_velocities(env):
    """tron1_flat caps the Newton solver at 5 iterations per substep (configs/tasks/tron1_flat.yaml): from states with
    feet on the ground and in the air, one policy step ends within 5 cm/s of a solve run to convergence (0.018 m/s
    at worst here, 0.56 with a cap of 4), where a cap of 1 does not (so the check can fail)."""
    sim, cap = env.sim, env.cfg.sim.iterations
    assert cap == 5
    arrays = warp_arrays(sim.data)
    generator = torch.Generator().manual_seed(0)
    qvel = {50: [], cap: [], 1: []}
    try:
        for _ in range(8):
            env.step(torch.rand(N, 8, generator=generator) * 2 - 1)
            start = snapshot(arrays)
            for iterations in qvel:
                restore(arrays, start)
                sim.model.opt.iterations = iterations
                sim.step()
                qvel[iterations].append(sim.qvel.clone())
            restore(arrays, start)  # the next env.step goes on from the start
    finally:
        sim.model.opt.iterations = cap
    error = {iterations: (torch.cat(v) - torch.cat(qvel[50])).abs().max().item() for iterations, v in qvel.items()}
    assert error[cap] < 0.05 < error[1], error


def test_action_history_holds_the_last_two_actions(env):
    env.reset()
    first, second = torch.full((N, 8), 0.1), torch.full((N, 8), -0.2)
    env.step(first)
    env.step(second)
    assert torch.equal(env.last_actions, second) and torch.equal(env.last_last_actions, first)


def test_default_compiles_the_step_on_cuda_only(env):
    """``sim.compile_torch: cuda``, the default: the CPU env steps the eager code, without a compile at start."""
    assert env.cfg.sim.compile_torch == "cuda" and env._post_physics_graph.fn == env._post_physics
    assert env._log_episode == env._episode_log and env._observe == env._compute_observations
    assert [SimCfg(compile_torch=flag).compiles_torch_on(device) for flag in ("cuda", True, False)
            for device in ("cpu", "cuda")] == [False, True, True, True, False, False]


@pytest.mark.parametrize("task", ["tron1_flat", "tron1_rough"])
def test_compiled_step_matches_eager(task):
    """``sim.compile_torch``: the same rewards, terminations, observations and episode log (with the curricula's on
    tron1_rough) as the eager code, step by step through random actions, falls and resets (inductor reorders float
    sums: rewards agree to rounding). And the compiled step keeps the env's state in the tensors it had, as the
    eager one does: a buffer that the compiled code rebinds to a new tensor (dynamo did so for ``self.x += y``) is
    still right on the CPU, but a CUDA graph keeps reading the old tensor, which the resets no longer update."""
    eager, compiled = (tron1_env.make(task, num_envs=8, device="cpu", seed=3, **{"sim.compile_torch": flag})
                       for flag in (False, True))
    tensors_before = [{name: value for name, value in vars(env).items() if isinstance(value, torch.Tensor)}
                      for env in (eager, compiled)]
    generator = torch.Generator().manual_seed(0)
    dones_seen = 0
    for _ in range(40):
        actions = torch.randn(8, 8, generator=generator)
        (obs_e, rew_e, done_e, info_e), (obs_c, rew_c, done_c, info_c) = eager.step(actions), compiled.step(actions)
        torch.testing.assert_close(rew_c, rew_e, rtol=1e-5, atol=1e-6)
        assert torch.equal(done_c, done_e)
        for key in obs_e.keys():  # the critic's heights: float32 rounding of terrain coordinates (~10 m), scaled
            torch.testing.assert_close(obs_c[key], obs_e[key], rtol=1e-5, atol=1e-5 if key == "critic" else 1e-6)
        for key, value in info_e["episode"].items():
            torch.testing.assert_close(info_c["episode"][key], value, rtol=1e-5, atol=1e-6, msg=key)
        torch.testing.assert_close(compiled.action_history, eager.action_history)
        dones_seen += int(done_e.sum())
    assert dones_seen > 0  # the comparison went through resets
    rebound_eager, rebound_compiled = ({name for name, value in before.items() if getattr(env, name) is not value}
                                       for env, before in zip((eager, compiled), tensors_before))
    assert rebound_compiled == rebound_eager
