"""tron1_rough on Warp's CPU device: curricula, terrain sensing, domain randomization, pushes, robustness.

Small terrains (4 m tiles, 3 levels, one column per terrain type) and few envs, shared by module fixtures.
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np
import pytest
import torch

import tron1_env
from mujoco_reference import lowest_sole_corner
from tron1_env.domain_rand import DomainRandCfg, DomainRandomizer, Pusher, PushCfg
from tron1_env.domain_rand import dampratio_to_solref, restitution_to_dampratio
from tron1_env.legged_robot import ground_probe_offsets
from tron1_env.terrain import TERRAIN_TYPES
from tron1_env.utils.config import ConfigError
from tron1_env.utils.math import quat_from_yaw

N = 12  # two envs per terrain type
TYPES = ["rough", "slope_up", "slope_down", "stairs_up", "stairs_down", "obstacles"]
SMALL_TERRAIN = {
    "terrain.tile_size": 4.0,
    "terrain.num_levels": 3,
    "terrain.num_cols": 6,
    "terrain.border": 2.0,
    "terrain.platform_size": 2.0,
    "curriculum.terrain.max_init_level": 2,
}
QUIET = {"robot.reset_joint_pos_noise": 0.0, "robot.reset_base_vel_noise": 0.0}
STIFF = {"robot.kp": [k * 4 for k in [100.0, 100.0, 150.0, 45.0] * 2],
         "robot.kd": [k * 2 for k in [1.5, 1.5, 1.5, 0.8] * 2]}
ALL_TERMS = ["link_mass_scale", "payload_mass", "base_com_offset", "friction", "restitution", "kp_scale",
             "kd_scale", "motor_strength"]


def only(*terms: str) -> dict:
    """domain_rand overrides that switch off every quantity but ``terms``."""
    return {f"domain_rand.{name}": None for name in ALL_TERMS if name not in terms}


@pytest.fixture(scope="module")
def env():
    return tron1_env.make("tron1_rough", num_envs=N, device="cpu", **SMALL_TERRAIN,
                          **{"push.interval_s": 0.5, "domain_rand.mass_resampling": "reset"})


@pytest.fixture(scope="module")
def flat_pair():
    """Two envs on a plane with stiff PD (they stand still under zero actions); per test, one quantity is set."""
    return tron1_env.make(
        "tron1_rough", num_envs=2, device="cpu", **{"terrain.type": "plane", "push.enabled": False},
        **only("payload_mass", "friction"), **QUIET, **STIFF,
    )


def terrain_height(mjm: mujoco.MjModel, points_xy: np.ndarray) -> np.ndarray:
    """Height of MuJoCo's own ground under ``points_xy`` [P, 2]: a ray straight down (robot moved away)."""
    d = mujoco.MjData(mjm)
    d.qpos[0:3] = [-100.0, -100.0, 0.0]
    mujoco.mj_forward(mjm, d)
    geom = np.zeros(1, dtype=np.int32)
    top = 5.0
    return np.array([top - mujoco.mj_ray(mjm, d, np.array([x, y, top]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)
                     for x, y in points_xy])


# ----------------------------------------------------------------------------------------------------
# Task and config
# ----------------------------------------------------------------------------------------------------
def test_registered_with_the_full_setup(env):
    cfg = tron1_env.load_cfg("tron1_rough")
    assert "tron1_rough" in tron1_env.TASKS and cfg.num_envs == 4096
    assert cfg.terrain.type == "heightfield" and cfg.curriculum.terrain.enabled and cfg.curriculum.commands.enabled
    assert cfg.domain_rand.enabled and cfg.push.enabled and cfg.observations.noise.enabled
    dr = cfg.domain_rand
    assert (dr.link_mass_scale, dr.payload_mass) == ([0.8, 1.2], [-1, 3])
    assert (dr.friction, dr.restitution) == ([0.6, 1.125], [0, 0.5])  # PhysX's averages with the ground's 1 and 0
    assert (dr.restitution_bounce_steps, dr.bounce_threshold) == (3, 0.5)  # and its bounce rule
    assert env.domain_rand.gates_restitution
    assert cfg.curriculum.terrain.rule == "commanded_distance"
    assert (dr.kp_scale, dr.kd_scale, dr.motor_strength) == ([0.9, 1.1], [0.9, 1.1], [0.8, 1.2])
    assert dr.base_com_offset == [[-0.075, 0.075], [-0.05, 0.05], [-0.05, 0.05]]
    shapes = {k: tuple(v.shape) for k, v in env.get_observations().items()}
    assert shapes == {"policy": (N, 35), "history": (N, 175), "history_prev": (N, 175), "critic": (N, 225)}


def test_switches_and_range_checks():
    cfg = DomainRandCfg()
    assert set(DomainRandomizer.per_world_fields(cfg)) >= {"body_mass", "body_subtreemass", "body_invweight0",
                                                           "dof_invweight0", "actuator_acc0", "geom_friction",
                                                           "geom_solref"}
    cfg = DomainRandCfg(link_mass_scale=None, payload_mass=None, base_com_offset=None, restitution=None)
    assert DomainRandomizer.per_world_fields(cfg) == ("geom_friction",)
    assert DomainRandomizer.per_world_fields(DomainRandCfg(enabled=False)) == ()
    with pytest.raises(ConfigError, match=r"domain_rand\.friction"):
        DomainRandCfg(friction=[1.0, 0.5])
    with pytest.raises(ConfigError, match=r"rewards\.foot_height_radius"):
        tron1_env.load_cfg("tron1_rough", {"rewards.foot_height_radius": -0.1})
    with pytest.raises(ConfigError, match=r"domain_rand\.kp_scal"):
        tron1_env.load_cfg("tron1_rough", {"domain_rand.kp_scal": [1, 1]})
    off = tron1_env.make("tron1_rough", num_envs=2, device="cpu", **{"domain_rand.enabled": False}, **SMALL_TERRAIN)
    assert set(off.sim.model_views) == {"actuator_gainprm", "actuator_biasprm"}
    torch.testing.assert_close(off.kp, torch.tensor(off.cfg.robot.kp).expand(2, -1))


# ----------------------------------------------------------------------------------------------------
# Terrain curriculum and spawning
# ----------------------------------------------------------------------------------------------------
def test_envs_spread_over_columns_and_spawn_on_their_tile(env):
    curriculum, terrain = env.terrain_curriculum, env.terrain
    assert sorted(set(curriculum.cols.tolist())) == list(range(6))
    assert curriculum.type_names == TYPES
    env.reset()
    origins = torch.as_tensor(terrain.env_origins)[curriculum.levels, curriculum.cols]
    torch.testing.assert_close(env.env_origins, origins)
    radius = torch.as_tensor(terrain.platform_radius)[curriculum.levels, curriculum.cols]
    offset = (env.sim.qpos[:, 0:2] - origins[:, 0:2]).abs().max(dim=1).values
    assert (offset <= radius - env.cfg.curriculum.terrain.spawn_margin + 1e-5).all()
    for i in range(env.num_envs):  # the platform is flat: the lowest sole corner stands just above it
        corner = lowest_sole_corner(env.sim.mjm, env.sim.qpos[i].numpy())
        assert corner[2] == pytest.approx(float(origins[i, 2]) + env.cfg.robot.spawn_clearance, abs=1e-5)


def test_terrain_curriculum_moves_robots_by_their_commanded_distance(env):
    curriculum, cfg = env.terrain_curriculum, env.cfg.curriculum.terrain
    assert cfg.rule == "commanded_distance" and env.cfg.terrain.tile_size / 2 == 2.0 == cfg.min_distance
    env.reset()
    # env: (start level, displacement from the start, commanded displacement, timed out (else fell), in the mask)
    cases = {
        0: (1, [2.0, 0.3], [2.4, 0.0], True, True),  # walked 0.83 of 2.4 m along it: up
        1: (1, [1.3, 0.0], [2.4, 0.0], True, True),  # 0.54 of it: between the fractions (0.5, 0.6), stays
        2: (1, [0.8, 1.5], [2.4, 0.0], True, True),  # 0.33 along it (the sideways 1.5 m does not count): down
        3: (1, [1.9, 0.0], [2.4, 0.0], False, True),  # fell: down
        4: (1, [0.0, 2.2], [0.0, 2.4], False, True),  # fell, but past the tile edge along its command first: up
        5: (1, [0.0, 0.0], [0.0, 1.0], True, True),  # 1 m commanded < min_distance: says nothing, stays
        6: (2, [0.0, 0.0], [2.4, 0.0], False, True),  # fell on a higher level: down
        7: (1, [2.0, 0.3], [2.4, 0.0], True, False),  # not resetting: untouched
    }
    for i, (level, *_rest) in cases.items():
        curriculum.levels[i] = level
    env.env_origins.copy_(curriculum.env_origins())
    for i, (_, displacement, commanded, timed_out, _) in cases.items():
        env.sim.qpos[i, 0:2] = curriculum.start_xy[i] + torch.tensor(displacement)
        curriculum.commanded_xy[i] = torch.tensor(commanded)
        env.time_out_buf[i] = timed_out
    env.episode_length_buf[:] = 100
    mask = torch.zeros(N, dtype=torch.bool)
    mask[[i for i, case in cases.items() if case[4]]] = True
    env._reset(mask)
    assert curriculum.levels[:8].tolist() == [2, 1, 0, 0, 2, 1, 1, 1]
    torch.testing.assert_close(env.env_origins, curriculum.env_origins())
    # The new episodes start where they spawned, with nothing commanded yet; the others keep theirs.
    torch.testing.assert_close(curriculum.start_xy[mask], env.sim.qpos[mask, 0:2])
    assert (curriculum.commanded_xy[mask] == 0).all() and (curriculum.commanded_xy[7] != 0).any()
    # curriculum.terrain.fall_moves_down off: case 3's fall after 0.79 of its commanded distance keeps its level
    cfg.fall_moves_down = False
    curriculum.levels[3] = 1
    env.sim.qpos[3, 0:2] = curriculum.start_xy[3] + torch.tensor([1.9, 0.0])
    curriculum.commanded_xy[3] = torch.tensor([2.4, 0.0])
    env.time_out_buf[3] = False
    env._reset(torch.arange(N) == 3)
    cfg.fall_moves_down = True
    assert curriculum.levels[3] == 1
    env.time_out_buf[:] = False
    env.reset()


def test_commanded_displacement_integrates_the_command_at_the_robots_heading(env):
    env.reset()
    curriculum = env.terrain_curriculum
    env.commands[:] = torch.tensor([0.6, -0.2, 0.3])
    yaw = torch.atan2(2 * (env.sim.qpos[:, 3] * env.sim.qpos[:, 6]), 1 - 2 * env.sim.qpos[:, 6].square())
    env.step(torch.zeros(N, env.num_actions))
    expected = env.dt * torch.stack([0.6 * torch.cos(yaw) + 0.2 * torch.sin(yaw),
                                     0.6 * torch.sin(yaw) - 0.2 * torch.cos(yaw)], dim=1)
    ran = env.episode_length_buf == 1  # not reset by this step
    assert ran.sum() >= N - 2
    torch.testing.assert_close(curriculum.commanded_xy[ran], expected[ran], atol=1e-6, rtol=1e-5)
    env.reset()


def test_terrain_curriculum_legged_gym_rule(env):
    curriculum, half_tile = env.terrain_curriculum, env.cfg.terrain.tile_size / 2
    curriculum.cfg.rule = "legged_gym"
    env.reset()
    # env: (start level, distance walked from the tile centre, commanded speed, in the reset mask)
    cases = {
        0: (1, half_tile + 0.2, 0.5, True),  # walked past the tile edge: up
        1: (1, 0.5, 1.0, True),  # asked for 1 m/s x 20 s, covered 0.5 m < 10 m: down
        2: (0, 0.5, 1.0, True),  # down from level 0: stays at 0
        3: (1, 2.0, 0.1, True),  # 2 m: neither past the edge nor below half the asked 2 m * 1/2: stays
        4: (1, half_tile + 0.2, 0.5, False),  # not resetting: untouched
    }
    for i, (level, distance, speed, _) in cases.items():
        curriculum.levels[i] = level
    env.env_origins.copy_(curriculum.env_origins())
    for i, (level, distance, speed, _) in cases.items():
        env.sim.qpos[i, 0:2] = env.env_origins[i, 0:2] + torch.tensor([distance * 0.6, distance * 0.8])
        env.commands[i] = torch.tensor([speed, 0.0, 0.0])
    env.episode_length_buf[:] = 100
    mask = torch.zeros(N, dtype=torch.bool)
    mask[[i for i, case in cases.items() if case[3]]] = True
    env._reset(mask)
    assert curriculum.levels[:5].tolist() == [2, 0, 0, 1, 1]
    torch.testing.assert_close(env.env_origins, curriculum.env_origins())
    # From the top level, moving up restarts at a random level.
    top = env.cfg.terrain.num_levels - 1
    seen = set()
    for _ in range(20):
        curriculum.levels[0] = top
        env.env_origins.copy_(curriculum.env_origins())
        env.sim.qpos[0, 0:2] = env.env_origins[0, 0:2] + half_tile + 0.1
        env.episode_length_buf[0] = 100
        env._reset(torch.arange(N) == 0)
        seen.add(int(curriculum.levels[0]))
    assert seen <= set(range(top + 1)) and len(seen) > 1
    log = curriculum.log()
    assert log["Curriculum/terrain_level"] == pytest.approx(curriculum.levels.float().mean().item())
    for name in TYPES:
        of_type = curriculum.levels[torch.as_tensor(env.terrain.col_type_ids)[curriculum.cols] == TYPES.index(name)]
        assert log[f"Curriculum/terrain_level/{name}"] == pytest.approx(of_type.float().mean().item())
    curriculum.cfg.rule = "commanded_distance"
    env.reset()


def test_command_curriculum_widens_with_good_tracking(env):
    curriculum = env.command_curriculum
    lows, highs = curriculum.lows.clone(), curriculum.highs.clone()
    saved = {k: v.clone() for k, v in env.last_episode_sums.items()}
    weights = env.cfg.rewards.weights
    env.last_episode_sums["tracking_lin_vel"][:] = 0.9 * weights["tracking_lin_vel"]
    env.last_episode_sums["tracking_ang_vel"][:] = 0.5 * weights["tracking_ang_vel"]
    env.common_step_counter = env.command_curriculum_interval - 1
    env.step(torch.zeros(N, 8))  # the update runs on this step's resets hook
    torch.testing.assert_close(curriculum.highs, highs + torch.tensor([0.1, 0.1, 0.0]))
    torch.testing.assert_close(curriculum.lows, lows - torch.tensor([0.1, 0.1, 0.0]))
    for _ in range(30):
        curriculum.update(env._tracking_fraction())
    limits = env.cfg.curriculum.commands
    assert curriculum.highs.tolist() == pytest.approx([limits.lin_vel_x[1], limits.lin_vel_y[1], highs[2].item()])
    env._resample_commands(torch.ones(N, dtype=torch.bool))
    assert (env.commands[:, 0] <= limits.lin_vel_x[1]).all() and (env.commands[:, 0] >= limits.lin_vel_x[0]).all()
    log = curriculum.log()
    assert log["Curriculum/lin_vel_x_max"] == pytest.approx(limits.lin_vel_x[1])
    curriculum.lows.copy_(lows)
    curriculum.highs.copy_(highs)
    for k, v in saved.items():
        env.last_episode_sums[k].copy_(v)


def test_forward_only_types_draw_forward_speeds_there_only(env, flat_pair):
    """``commands.forward_only_types`` (tron1_rough: both stairs types): the envs on those types' columns get |vx|
    (the same speeds, forward), the others the whole range; ``[]``, or types the grid lacks, give every env the whole
    range; unregistered names are errors naming the key; on a plane no env stands on a type, so nothing changes.
    (tests/test_sphere_soles.py builds tron1_rough on a grid of rough tiles only, with the default list.)"""
    assert tron1_env.load_cfg("tron1_rough").commands.forward_only_types == ["stairs_up", "stairs_down"]
    types = [env.terrain_curriculum.column_types[c] for c in env.terrain_curriculum.cols.tolist()]
    on_stairs = torch.tensor([t.startswith("stairs") for t in types])
    assert on_stairs.any() and (~on_stairs).any()

    def draw_vx() -> torch.Tensor:
        """[200, N] forward commands of 200 resamplings of every env."""
        drawn = []
        for _ in range(200):
            env._resample_commands(torch.ones(N, dtype=torch.bool))
            drawn.append(env.commands[:, 0].clone())
        return torch.stack(drawn)

    commands = env.commands.clone()
    try:
        vx = draw_vx()
        assert (vx[:, on_stairs] >= 0).all() and (vx[:, ~on_stairs] < -0.1).any(dim=0).all()
        # the same speeds: |vx| is uniform on [0, 0.5] where it is not zeroed (standing, or below min_norm)
        moving = vx[:, on_stairs][vx[:, on_stairs] > 0.1]
        assert moving.max() <= 0.5 and moving.mean().item() == pytest.approx(0.3, abs=0.03)
        kept = env.commands.clone()
        env._resample_commands(torch.zeros(N, dtype=torch.bool))  # a mask of none keeps every command
        torch.testing.assert_close(env.commands, kept)
        env.cfg.commands.forward_only_types = []
        env.forward_only_cols = env._forward_only_cols()
        assert env.forward_only_cols is None
        assert (draw_vx()[:, on_stairs] < -0.1).any(dim=0).all()
        env.cfg.commands.forward_only_types = ["flat"]  # registered, and on none of this grid's columns
        assert "flat" in TERRAIN_TYPES and "flat" not in env.cfg.terrain.types and env._forward_only_cols() is None
        env.cfg.commands.forward_only_types = ["stairs"]
        with pytest.raises(ConfigError, match=r"forward_only_types': unknown terrain type\(s\) \['stairs'\]; "
                                              r"the registered types: \[.*'stairs_up'"):
            env._forward_only_cols()
    finally:
        env.cfg.commands.forward_only_types = ["stairs_up", "stairs_down"]
        env.forward_only_cols = env._forward_only_cols()
        env.commands.copy_(commands)
    assert flat_pair.cfg.commands.forward_only_types == ["stairs_up", "stairs_down"]
    assert flat_pair.forward_only_cols is None


def test_command_overrides_fix_the_command_on_forward_only_types():
    """An evaluation's fixed command holds on the stairs too: ``command_overrides`` of a tron1_rough config switches
    off its forward-only types (they would turn ``-0.5`` into ``0.5``) and its command curriculum; a config without
    those keys gets neither."""
    from barlowwalk.evaluate import command_overrides

    rough = command_overrides([-0.5, 0.0, 0.0], tron1_env.load_cfg("tron1_rough"))
    assert rough["commands.lin_vel_x"] == [-0.5, -0.5]
    assert rough["commands.forward_only_types"] == [] and rough["curriculum.commands.enabled"] is False
    flat = command_overrides([-0.5, 0.0, 0.0], tron1_env.load_cfg("tron1_flat"))
    assert "commands.forward_only_types" not in flat and "curriculum.commands.enabled" not in flat


def test_curricula_continue_from_a_checkpoint(env, tmp_path):
    """A resumed run continues the terrain levels and command ranges of its checkpoint (rsl-rl resumes only the
    learner): saved by ``BarlowRunner.save``, restored by ``load``, every env restarting on its restored tile."""
    from barlowwalk.run_config import resolve
    from barlowwalk.runner import BarlowRunner
    from barlowwalk.train_config import train_dict

    terrain, commands = env.terrain_curriculum, env.command_curriculum
    before = env.curriculum_state()
    run = resolve(task="tron1_rough", algo="barlow", flags={"env.num_envs": N})
    runner = BarlowRunner(env, train_dict(run.train), None, "cpu", run.to_dict())
    levels = torch.arange(N) % env.cfg.terrain.num_levels
    terrain.levels.copy_(levels)
    commands.highs.copy_(commands.limit_highs)
    runner.save(str(tmp_path / "model_0.pt"))

    terrain.levels.zero_()
    commands.highs.copy_(before["commands"]["highs"])
    env.episode_length_buf.fill_(7)
    runner.load(str(tmp_path / "model_0.pt"))
    assert torch.equal(terrain.levels, levels)
    torch.testing.assert_close(commands.highs, commands.limit_highs)
    assert (env.episode_length_buf == 0).all(), "the envs did not restart on their restored tiles"
    origins = terrain.origins[levels, terrain.cols]
    assert ((env.sim.qpos[:, 0:2] - origins[:, 0:2]).abs() <= env.cfg.curriculum.terrain.spawn_xy_range).all()
    torch.testing.assert_close(env.env_origins, origins)

    # Another number of envs: each takes a level of the saved envs on its own column.
    saved = {"levels": torch.tensor([0, 2, 1, 1, 2, 0] * 2), "cols": torch.arange(N) % 6}
    terrain.load_state_dict(saved)
    for col in range(6):
        assert set(terrain.levels[terrain.cols == col].tolist()) <= set(saved["levels"][saved["cols"] == col].tolist())
    with pytest.raises(ValueError, match="no env on column"):
        terrain.load_state_dict({"levels": torch.zeros(3, dtype=torch.long), "cols": torch.zeros(3, dtype=torch.long)})
    # Levels saved on another grid of the same terrain types (other `proportions`, `num_cols`): each env takes a
    # level saved on a column of its own column's type; a type the saved run had no column of is refused.
    assert before["terrain"]["column_types"] == terrain.column_types == list(env.terrain.tile_types)
    types = terrain.column_types
    saved = {"levels": torch.tensor([0, 1, 0, 1, 0, 2, 2, 2]), "cols": torch.tensor([0, 1, 2, 3, 4, 5, 6, 6]),
             "column_types": types[::-1] + [types[0]]}  # 7 columns; types[0] on columns 5 and 6, all at level 2
    terrain.load_state_dict(saved)
    for col, kind in enumerate(types):
        saved_cols = [c for c, t in enumerate(saved["column_types"]) if t == kind]
        expected = set(saved["levels"][torch.isin(saved["cols"], torch.tensor(saved_cols))].tolist())
        assert set(terrain.levels[terrain.cols == col].tolist()) <= expected, kind
    assert set(terrain.levels[terrain.cols == 0].tolist()) == {2}  # not column 0's saved level (0)
    missing = dict(saved, column_types=types[1:] + types[1:3])  # every type but types[0]
    with pytest.raises(ValueError, match=f"no env on a column of type '{types[0]}'.*--init_from"):
        terrain.load_state_dict(missing)
    env.load_curriculum_state(before)
    env.reset()


# ----------------------------------------------------------------------------------------------------
# Terrain sensing
# ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("terrain_type,yaw", [("stairs_up", 0.0), ("obstacles", 0.7), ("slope_down", -2.0)])
def test_height_samples_and_feet_heights_read_the_terrain(env, terrain_type, yaw):
    """The critic's 187 samples and the feet heights equal MuJoCo's ground (rays) under a placed robot."""
    env.reset()
    col, level = env.terrain.tile_types.index(terrain_type), env.cfg.terrain.num_levels - 1
    centre = torch.as_tensor(env.terrain.env_origins[level, col])
    base = centre + torch.tensor([0.83, -0.61, 0.9])  # off the platform, over features
    env.sim.qpos[0, 0:3] = base
    env.sim.qpos[0, 3:7] = quat_from_yaw(torch.tensor([yaw]))[0]
    env.sim.forward()
    env._update_state()
    heights = env._terrain_heights()[0]  # [187]

    offsets = env.height_points[:, :2].numpy().astype(np.float64)
    c, s = math.cos(yaw), math.sin(yaw)
    points = base[:2].numpy() + offsets @ np.array([[c, s], [-s, c]])
    ground = terrain_height(env.sim.mjm, points)
    assert ground.max() - ground.min() > 0.05, "the grid should cover uneven ground"
    scale, target = env.cfg.observations.scales.heights, env.cfg.rewards.base_height_target
    expected = np.clip(base[2].item() - target - ground, -1, 1) * scale
    np.testing.assert_allclose(heights.numpy(), expected, atol=5e-4)
    np.testing.assert_allclose(env._compute_observations(torch.zeros(N, dtype=torch.bool))["critic"][0, 38:],
                               expected, atol=5e-4)

    soles = env.sole_pos[0].numpy().astype(np.float64)
    under = terrain_height(env.sim.mjm, soles[:, :2])
    np.testing.assert_allclose(env.feet_height[0].numpy(), soles[:, 2] - under, atol=1e-4)
    env.reset()


def test_foot_height_over_the_highest_ground_near_the_sole(env):
    """With ``foot_height_radius`` the feet heights are taken above the highest of MuJoCo's ground at 17 points
    around each sole; walking up stairs, that is the next tread before the sole has crossed the riser."""
    assert env.foot_height_probes.shape == (1, 2)  # the task's default: the ground right under the sole
    env.reset()
    col, level = env.terrain.tile_types.index("stairs_up"), env.cfg.terrain.num_levels - 1
    env.sim.qpos[:, 0:3] = torch.as_tensor(env.terrain.env_origins[level, col]) + torch.tensor([0.0, 0.0, 0.9])
    env.sim.qpos[:, 0] += torch.linspace(0.6, 1.7, N)  # outwards over the platform's edge and the first risers
    env.sim.qpos[:, 3:7] = torch.tensor([1.0, 0.0, 0.0, 0.0])
    env.sim.forward()
    default, offsets = env.foot_height_probes, ground_probe_offsets(0.15, env.device)
    try:
        env.foot_height_probes = offsets
        env._update_state()
    finally:
        env.foot_height_probes = default

    soles = env.sole_pos.numpy().astype(np.float64)  # [N, 2, 3]
    probes = soles[:, :, None, :2] + offsets.numpy()  # [N, 2, 17, 2]
    assert np.linalg.norm(offsets.numpy(), axis=-1).max() == pytest.approx(0.15)
    highest = terrain_height(env.sim.mjm, probes.reshape(-1, 2)).reshape(N, 2, -1).max(axis=-1)
    np.testing.assert_allclose(env.feet_height.numpy(), soles[..., 2] - highest, atol=1e-4)
    under = terrain_height(env.sim.mjm, soles[..., :2].reshape(-1, 2)).reshape(N, 2)
    riser = env.cfg.terrain.stair_height[0] + env.cfg.terrain.stair_height[1] * env.terrain.difficulties[level]
    assert (highest - under > 0.9 * riser).any(), "some soles should stand just before a riser"
    env.reset()


# ----------------------------------------------------------------------------------------------------
# Domain randomization
# ----------------------------------------------------------------------------------------------------
def test_randomized_values_stay_in_range_and_reach_the_model(env):
    dr, views = env.domain_rand, env.sim.model_views
    cfg = env.cfg.domain_rand
    before = {name: getattr(dr, name).clone() for name in ("mass_scale", "payload", "friction", "kp_scale")}
    mask = torch.arange(N) < N // 2
    env._reset(mask)
    for name, old in before.items():
        new = getattr(dr, name)
        assert torch.equal(new[~mask], old[~mask]), f"{name} changed for envs that did not reset"
        assert not torch.equal(new[mask], old[mask]), f"{name} was not resampled"

    def within(values, bounds):
        return bool(((values >= bounds[0]) & (values <= bounds[1])).all())

    assert within(dr.mass_scale[:, 1:], cfg.link_mass_scale) and within(dr.payload, cfg.payload_mass)
    for axis in range(3):
        assert within(dr.com_offset[:, axis], cfg.base_com_offset[axis])
    assert within(dr.friction, cfg.friction) and within(dr.restitution, cfg.restitution)
    assert within(dr.kp_scale, cfg.kp_scale) and within(dr.kd_scale, cfg.kd_scale)
    assert within(dr.motor_strength, cfg.motor_strength)
    assert dr.mass_scale.std() > 0.05 and dr.friction.std() > 0.1  # per env, per body

    # The model holds them, per world.
    mjm, base = env.sim.mjm, env.base_body
    mass = torch.as_tensor(mjm.body_mass, dtype=torch.float32) * dr.mass_scale
    mass[:, base] += dr.payload
    torch.testing.assert_close(views["body_mass"], mass)
    ipos = torch.as_tensor(mjm.body_ipos[base]).float() + dr.com_offset
    torch.testing.assert_close(views["body_ipos"][:, base], ipos)
    torch.testing.assert_close(views["geom_friction"][:, dr.foot_geoms, 0], dr.friction.unsqueeze(1).expand(-1, 8))
    zeta = views["geom_solref"][:, dr.foot_geoms, 1]
    assert ((zeta >= cfg.min_dampratio - 1e-6) & (zeta <= 1.0 + 1e-6)).all()
    kp = torch.tensor(env.cfg.robot.kp) * dr.kp_scale * dr.motor_strength
    kd = torch.tensor(env.cfg.robot.kd) * dr.kd_scale * dr.motor_strength
    torch.testing.assert_close(views["actuator_gainprm"][:, :, 0], kp)
    torch.testing.assert_close(views["actuator_biasprm"][:, :, 1], -kp)
    torch.testing.assert_close(views["actuator_biasprm"][:, :, 2], -kd)

    # Derived constants follow each world's masses, as MuJoCo's own mj_setConst computes them.
    for world in (0, N - 1):
        m = copy.deepcopy(mjm)
        m.body_mass[:] = views["body_mass"][world].numpy()
        m.body_inertia[:] = views["body_inertia"][world].numpy()
        m.body_ipos[:] = views["body_ipos"][world].numpy()
        mujoco.mj_setConst(m, mujoco.MjData(m))
        np.testing.assert_allclose(views["body_subtreemass"][world].numpy(), m.body_subtreemass, rtol=1e-5)
        np.testing.assert_allclose(views["dof_invweight0"][world].numpy(), m.dof_invweight0, rtol=2e-3)
        np.testing.assert_allclose(views["body_invweight0"][world].numpy(), m.body_invweight0, rtol=2e-3, atol=1e-6)
        np.testing.assert_allclose(views["actuator_acc0"][world].numpy(), m.actuator_acc0, rtol=2e-3)
    env.reset()


def test_mass_properties_are_drawn_once_by_default(flat_pair):
    env, dr = flat_pair, flat_pair.domain_rand
    assert env.cfg.domain_rand.mass_resampling == "startup"
    payload, friction = dr.payload.clone(), dr.friction.clone()
    model_mass = env.sim.model_views["body_mass"].clone()
    assert payload.abs().min() > 0  # drawn at construction
    env.reset()
    assert torch.equal(dr.payload, payload) and torch.equal(env.sim.model_views["body_mass"], model_mass)
    assert not torch.equal(dr.friction, friction)  # the rest is drawn at every reset


def test_heavier_payload_raises_the_feet_contact_force(flat_pair):
    env = flat_pair
    env.reset()
    env.domain_rand.payload.copy_(torch.tensor([-1.0, 3.0]))
    env.domain_rand.friction.fill_(1.0)  # a reset draws it anew: low friction lets the legs splay
    env.domain_rand.apply()
    forces = []
    for step in range(40):
        _, _, dones, _ = env.step(torch.zeros(2, 8))
        assert not dones.any()
        if step >= 25:
            forces.append(env.feet_force_z.sum(dim=1))
    light, heavy = torch.stack(forces).mean(dim=0).tolist()
    assert heavy - light == pytest.approx(4.0 * 9.81, rel=0.1)


def test_lower_friction_lets_a_pushed_robot_slide_further(flat_pair):
    env = flat_pair
    env.reset()
    env.domain_rand.payload.zero_()
    env.domain_rand.friction.copy_(torch.tensor([0.2, 1.25]))
    env.domain_rand.apply()
    env.sim.qpos[:, 3:7] = torch.tensor([1.0, 0.0, 0.0, 0.0])
    for _ in range(25):
        env.step(torch.zeros(2, 8))
    start = env.sole_pos[..., 0].clone()
    env.sim.qvel[:, 0] = 1.0  # a forward push of the whole robot
    for _ in range(8):
        env.step(torch.zeros(2, 8))
    slide = (env.sole_pos[..., 0] - start).mean(dim=1)  # [2]: mean forward slide of the two soles
    assert slide[0] > 0.04 and slide[0] > 3 * slide[1], slide


def test_restitution_maps_to_the_measured_rebound():
    """A box dropped on a plane rebounds with the coefficient that its solref was set from."""
    for e in (0.2, 0.5, 0.8):
        zeta = restitution_to_dampratio(torch.tensor(e, dtype=torch.float64), 0.02)
        solref = dampratio_to_solref(zeta, torch.tensor([0.02, 1.0], dtype=torch.float64))
        model = mujoco.MjModel.from_xml_string(f"""
          <mujoco><option timestep="0.005" integrator="implicitfast"/><worldbody><geom type="plane" size="1 1 .1"/>
          <body pos="0 0 0.3"><freejoint/><geom type="box" size=".1 .05 .01" mass="1" priority="1"
            solref="{solref[0]:.6f} {solref[1]:.6f}"/></body></worldbody></mujoco>""")
        data = mujoco.MjData(model)
        v_in = None
        for _ in range(400):
            v = data.qvel[2]
            mujoco.mj_step(model, data)
            if data.ncon and v_in is None:
                v_in = v
            if v_in is not None and not data.ncon:
                break
        assert -data.qvel[2] / v_in == pytest.approx(e, abs=0.05)
    assert restitution_to_dampratio(torch.tensor([0.0, 1.0]), 0.02).tolist() == pytest.approx([1.0, 0.02])


def test_restitution_bounce_steps_bounce_fast_touchdowns_and_rest_in_stance():
    """PhysX's bounce rule (``domain_rand.restitution_bounce_steps``): a sole's contact has the restitution drawn for
    the first K steps after a touchdown faster than ``bounce_threshold``, and the nominal contact in stance and after
    a slow touchdown."""
    pair = tron1_env.make("tron1_rough", num_envs=2, device="cpu", **{"terrain.type": "plane", "push.enabled": False},
                          **only("restitution"), **QUIET, **STIFF, **{"domain_rand.restitution": [0.9, 0.9],
                                                                     "domain_rand.restitution_bounce_steps": 3})
    dr = pair.domain_rand
    solref = pair.sim.model_views["geom_solref"]
    nominal, drawn = dr.nominal_solref, dr.drawn_solref[0]
    assert dr.gates_restitution and drawn[0, 0] > 10 * nominal[0, 0]  # e = 0.9: a long, weakly damped contact
    assert dr.foot_of_geom.tolist() == [0] * 4 + [1] * 4

    def bouncy(env: int) -> list[bool]:  # per foot, from the model's own solref
        per_geom = solref[env, dr.foot_geoms, 0] > 2 * nominal[:, 0]
        return [bool(per_geom[dr.foot_of_geom == foot].all()) for foot in range(2)]

    for _ in range(30):  # the stiff robots settle standing: both soles rest
        pair.step(torch.zeros(2, 8))
    assert pair.contacts.all() and (dr.contact_steps > 3).all() and bouncy(0) == bouncy(1) == [False, False]
    pair.sim.qpos[:, 2] += 0.15  # dropped from 15 cm: the soles land at ~1.7 m/s, and their contacts bounce
    pair.sim.qvel.zero_()
    landings = []
    for _ in range(15):
        pair.step(torch.zeros(2, 8))
        landings.append(bool(pair.contacts[0].all()) and bouncy(0) == [True, True])
    assert any(landings), landings

    # The state machine on its own: foot 0 of env 0 comes down fast, foot 1 slowly; env 1 has just restarted.
    dr.contact_steps.zero_()
    dr.bouncing.zero_()
    no_contact, vz = torch.zeros(2, 2, dtype=torch.bool), torch.tensor([[-1.2, -0.3], [-1.2, -1.2]])
    restart = torch.tensor([False, True])
    dr.gate_restitution(no_contact, vz, restart)
    assert bouncy(0) == [True, False] and bouncy(1) == [False, False]
    for step in range(1, 6):  # touchdown: the fast foot bounces for 3 steps of contact, then rests
        dr.gate_restitution(torch.ones(2, 2, dtype=torch.bool), torch.zeros(2, 2), torch.zeros(2, dtype=torch.bool))
        assert bouncy(0) == [step <= 3, False], step
    torch.testing.assert_close(solref[0, dr.foot_geoms], nominal)

    with pytest.raises(ConfigError, match=r"restitution_bounce_steps' must be a whole number"):
        DomainRandCfg(restitution_bounce_steps=0)


def test_pushes_kick_the_base_on_each_envs_clock():
    pusher = Pusher(PushCfg(interval_s=0.1, max_vel_xy=0.5), dt=0.02, generator=torch.Generator().manual_seed(0))
    qvel = torch.zeros(4, 14)
    pusher.push(qvel, torch.tensor([0, 3, 5, 10]))  # interval = 5 steps
    pushed = qvel[:, 0:2].abs().sum(dim=1) > 0
    assert pushed.tolist() == [False, False, True, True]
    assert (qvel[:, 0:2].abs() <= 0.5).all() and (qvel[:, 2:] == 0).all()


# ----------------------------------------------------------------------------------------------------
# Robustness
# ----------------------------------------------------------------------------------------------------
def test_random_rollout_on_every_terrain_type_stays_finite(env):
    env.reset()
    generator = torch.Generator().manual_seed(0)
    max_constraints = 0
    resets = 0
    for _ in range(100):
        obs, rewards, dones, extras = env.step(torch.randn(N, 8, generator=generator))
        for key, value in obs.items():
            assert torch.isfinite(value).all(), key
        assert torch.isfinite(rewards).all()
        log = extras["episode"]
        assert all(torch.isfinite(torch.as_tensor(v)).all() for v in log.values())
        assert log["Sim/overflow_worlds"] == 0
        max_constraints = max(max_constraints, int(env.sim.data.nefc.numpy().max()))
        resets += int(dones.sum())
    assert resets > 0, "random actions should make some robots fall"
    assert max_constraints <= env.cfg.sim.njmax
    assert {f"Curriculum/terrain_level/{name}" for name in TYPES} <= set(log)


def test_nan_in_one_env_is_reset_and_counted_without_affecting_the_others():
    def make():
        return tron1_env.make("tron1_rough", num_envs=4, device="cpu", **SMALL_TERRAIN, **QUIET, **STIFF,
                              **{"push.enabled": False})

    hit, clean = make(), make()
    for _ in range(5):
        hit.step(torch.zeros(4, 8))
        clean.step(torch.zeros(4, 8))
    hit.sim.qvel[2, 4] = float("nan")
    obs, rewards, dones, extras = hit.step(torch.zeros(4, 8))
    clean.step(torch.zeros(4, 8))
    assert dones.tolist() == [False, False, True, False]
    assert extras["episode"]["Sim/blowups"] == 1
    assert torch.isfinite(rewards).all() and all(torch.isfinite(v).all() for v in obs.values())
    assert hit.episode_length_buf[2] == 0 and torch.isfinite(hit.sim.qpos).all()
    others = torch.tensor([0, 1, 3])
    torch.testing.assert_close(hit.sim.qpos[others], clean.sim.qpos[others], rtol=0, atol=1e-6)
    _, _, _, extras = hit.step(torch.zeros(4, 8))
    assert all(torch.isfinite(torch.as_tensor(v)).all() for v in extras["episode"].values())
