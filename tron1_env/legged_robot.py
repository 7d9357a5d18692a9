"""The legged locomotion task: N robots in MuJoCo Warp, observed and rewarded in batched torch.

One ``step`` is one 50 Hz policy step: PD targets in, ``cfg.sim.decimation`` physics substeps (one CUDA graph on
a GPU), then state, terminations and rewards (another CUDA graph on a GPU), masked resets and observations, all
vectorised over environments with no host synchronisation. Reward terms are the ``_reward_<name>`` methods named in
``cfg.rewards.weights``; a task is a subclass plus a config.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from tron1_env.config import EnvCfg
from tron1_env.sim import Simulation
from tron1_env.terrain import Terrain
from tron1_env.utils.config import ConfigError, suggest
from tron1_env.utils.cuda_graph import GraphedCall
from tron1_env.utils.device import resolve_device
from tron1_env.utils.math import quat_from_yaw, quat_rotate, quat_rotate_inverse, quat_yaw
from tron1_env.visual import strip_visual

REPO_ROOT = Path(__file__).resolve().parents[1]
GRAVITY_DIR = (0.0, 0.0, -1.0)


class FlatGround:
    """Height lookup of the plane z = 0 (the interface of :meth:`Terrain.sampler`)."""

    def sample(self, points_xy: torch.Tensor) -> torch.Tensor:
        return torch.zeros(points_xy.shape[:-1], device=points_xy.device)


def ground_probe_offsets(radius: float, device: torch.device) -> torch.Tensor:
    """``[P, 2]`` (x, y) offsets around a point at which to sample the ground: the point itself, and for
    ``radius > 0`` two rings of eight, at ``radius`` and ``radius / 2`` (P = 17)."""
    if radius <= 0.0:
        return torch.zeros(1, 2, device=device)
    angles = torch.arange(8, device=device) * (math.pi / 4)
    ring = torch.stack([angles.cos(), angles.sin()], dim=-1)
    return torch.cat([torch.zeros(1, 2, device=device), ring * radius, ring * (radius / 2)])


class LeggedRobot(VecEnv):
    """A legged robot task for rsl-rl: ``step(actions) -> (obs, rewards, dones, extras)``.

    Args:
        cfg: The task's typed config (``tron1_env.config.EnvCfg``).
        device: Torch device of the simulation and of every returned tensor.
    """

    def __init__(self, cfg: EnvCfg, device: str | torch.device = "cpu") -> None:
        self.cfg = cfg
        self.device = resolve_device(device)
        self.num_envs = cfg.num_envs
        self.dt = cfg.sim.dt * cfg.sim.decimation
        self.max_episode_length = int(math.ceil(cfg.episode_length_s / self.dt))
        self.generator = torch.Generator(device=self.device).manual_seed(cfg.seed)

        self.terrain = Terrain(cfg.terrain) if cfg.terrain.type != "plane" else None
        self.ground = self.terrain.sampler(self.device) if self.terrain is not None else FlatGround()
        mjm = self._build_model()
        touch_geoms = self._termination_geoms(mjm) if cfg.termination.body_contact == "probes" else ()
        self.sim = Simulation(mjm, self.num_envs, self.device, cfg.sim, self._per_world_fields(), touch_geoms)
        self._find_indices(mjm)
        self._init_buffers()
        self._prepare_rewards()
        capture = cfg.sim.capture_torch
        whole_step = capture and cfg.sim.capture_resets and self._resets_capturable()
        compiled = cfg.sim.compiles_torch_on(self.device.type)
        maybe_compiled = (lambda fn: torch.compile(fn, dynamic=False)) if compiled else (lambda fn: fn)
        self._post_physics_graph = GraphedCall(maybe_compiled(self._post_physics), self.device,
                                               capture and not whole_step, owner=self)
        # The step's episode log and observations (a task's overrides included), compiled where the post-physics part
        # is; the observation noise is drawn eagerly between two compiled graphs (dynamo cannot trace a generator).
        self._log_episode = maybe_compiled(self._episode_log)
        self._observe = maybe_compiled(self._compute_observations)
        self._after_physics_graph = GraphedCall(self._after_physics, self.device, whole_step, owner=self,
                                                generators=(self.generator,))
        self._set_gains()
        self.reset()

    # ------------------------------------------------------------------------------------------------
    # Construction
    # ------------------------------------------------------------------------------------------------
    def build_spec(self, visual: bool = False) -> mujoco.MjSpec:
        """The robot's MJCF plus the ground (a plane, or the terrain's heightfield); without ``visual``, less its
        visual-only geoms (:func:`~tron1_env.visual.strip_visual`). Renderers compile it with ``visual=True``: the
        same bodies and joints as :attr:`sim`'s model, so a ``qpos`` of the env fits it."""
        path = Path(self.cfg.robot.mjcf)
        spec = mujoco.MjSpec.from_file(str(path if path.is_absolute() else REPO_ROOT / path))
        if not visual:
            strip_visual(spec)
        if self.terrain is None:
            spec.worldbody.add_geom(
                name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], contype=0, conaffinity=1
            )
        else:
            self.terrain.add_to_spec(spec)
        return spec

    def _build_model(self) -> mujoco.MjModel:
        """The simulation's model: :meth:`build_spec` compiled, without visual geometry."""
        return self.build_spec().compile()

    def _per_world_fields(self) -> tuple[str, ...]:
        """Model fields that get one copy per world: the PD gains (kp, kd), so they can vary per env."""
        return ("actuator_gainprm", "actuator_biasprm")

    def _find_indices(self, mjm: mujoco.MjModel) -> None:
        robot = self.cfg.robot
        self.num_actions = mjm.nu  # one position actuator per joint, in action order
        self.joint_ids = [int(mjm.actuator_trnid[a, 0]) for a in range(mjm.nu)]
        self.joint_names = [mjm.joint(j).name for j in self.joint_ids]
        self.qpos_ids = torch.tensor([mjm.jnt_qposadr[j] for j in self.joint_ids], device=self.device)
        self.dof_ids = torch.tensor([mjm.jnt_dofadr[j] for j in self.joint_ids], device=self.device)
        self.base_body = int(mjm.jnt_bodyid[0])
        self.foot_bodies = torch.tensor([self._named(mjm, "body", n).id for n in robot.foot_bodies], device=self.device)

        def sensor_columns(names: list[str], width: int) -> torch.Tensor:
            adr = [int(self._named(mjm, "sensor", n).adr[0]) for n in names]
            return torch.tensor([[a + k for k in range(width)] for a in adr], dtype=torch.long,
                                device=self.device).reshape(len(adr), width)  # [0, width] for no sensors

        self.sole_geoms, self.sole_points, self.sole_radius = self._sole_points(mjm)
        self.foot_sensor_cols = sensor_columns(robot.foot_contact_sensors, 4)  # [2, 4]: found, fx, fy, fz
        self.termination_sensor_cols = sensor_columns(robot.termination_contact_sensors, 1)[:, 0]
        n = self.num_actions
        for name in ("default_joint_pos", "kp", "kd"):
            if len(getattr(robot, name)) != n:
                raise ConfigError(f"'robot.{name}' needs {n} values, one per joint {self.joint_names}.")

    def _termination_geoms(self, mjm: mujoco.MjModel) -> tuple[int, ...]:
        """The colliding geoms that ``robot.termination_contact_sensors`` watch: those of a sensor's body (``body1``),
        subtree (``subtree1``) or geom (``geom1``)."""
        geoms = []
        for name in self.cfg.robot.termination_contact_sensors:
            sensor = self._named(mjm, "sensor", name)
            kind, obj = int(mjm.sensor_objtype[sensor.id]), int(mjm.sensor_objid[sensor.id])
            if kind == mujoco.mjtObj.mjOBJ_GEOM:
                watched = [obj]
            elif kind == mujoco.mjtObj.mjOBJ_BODY:
                watched = np.flatnonzero(mjm.geom_bodyid == obj).tolist()
            elif kind == mujoco.mjtObj.mjOBJ_XBODY:
                in_subtree = [b for b in range(mjm.nbody) if self._in_subtree(mjm, b, obj)]
                watched = np.flatnonzero(np.isin(mjm.geom_bodyid, in_subtree)).tolist()
            else:
                raise ConfigError(f"termination.body_contact 'probes': sensor '{name}' watches no geom, body or "
                                  "subtree (body1, subtree1 or geom1).")
            geoms += [g for g in watched if mjm.geom_contype[g] or mjm.geom_conaffinity[g]]
        return tuple(sorted(set(geoms)))

    @staticmethod
    def _in_subtree(mjm: mujoco.MjModel, body: int, root: int) -> bool:
        while body != root and body != 0:
            body = int(mjm.body_parentid[body])
        return body == root

    def _sole_points(self, mjm: mujoco.MjModel) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The foot bodies' colliding geoms [G], and per geom 4 points in its frame [G, 4, 3] with a radius [G, 1]:
        the lowest point of the geom is the lowest of ``point - radius * z`` (a box's bottom corners with radius 0,
        a sphere's centre, a capsule's two end centres, with theirs)."""
        foot_bodies = self.foot_bodies.tolist()
        geoms = [g for g in range(mjm.ngeom)
                 if mjm.geom_bodyid[g] in foot_bodies and mjm.geom_contype[g] | mjm.geom_conaffinity[g]]
        points, radii = [], []
        for g in geoms:
            size, kind = mjm.geom_size[g], mjm.geom_type[g]
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                points.append([[sx * size[0], sy * size[1], -size[2]] for sx in (1, -1) for sy in (1, -1)])
                radii.append(0.0)
            elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                points.append([[0.0, 0.0, 0.0]] * 4)
                radii.append(size[0])
            elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                points.append([[0.0, 0.0, size[1]], [0.0, 0.0, -size[1]]] * 2)
                radii.append(size[0])
            else:
                raise ConfigError(f"Geom '{mjm.geom(g).name}' of 'robot.foot_bodies' is a {mujoco.mjtGeom(kind).name}:"
                                  " resets place soles made of boxes, spheres or capsules.")
        if not geoms:
            raise ConfigError(f"'robot.foot_bodies' {self.cfg.robot.foot_bodies} have no colliding geoms (soles).")
        return (torch.tensor(geoms, device=self.device), torch.tensor(points, dtype=torch.float, device=self.device),
                torch.tensor(radii, dtype=torch.float, device=self.device).unsqueeze(1))

    def _lowest_sole_clearance(self) -> torch.Tensor:
        """[N] height of the lowest sole point above the terrain under it, from the current geom poses."""
        pos = self.sim.geom_xpos[:, self.sole_geoms]  # [N, G, 3]
        rot = self.sim.geom_xmat[:, self.sole_geoms]  # [N, G, 3, 3]
        points = pos.unsqueeze(2) + torch.einsum("ngij,gcj->ngci", rot, self.sole_points)  # [N, G, 4, 3]
        clearance = points[..., 2] - self.sole_radius - self.ground.sample(points[..., :2])
        return clearance.flatten(1).amin(dim=1)

    @staticmethod
    def _named(mjm: mujoco.MjModel, kind: str, name: str):
        try:
            return getattr(mjm, kind)(name)
        except KeyError:
            count = {"body": mjm.nbody, "sensor": mjm.nsensor}[kind]
            names = [getattr(mjm, kind)(i).name for i in range(count)]
            raise ConfigError(f"The model has no {kind} '{name}'.{suggest(name, names)}") from None

    def _init_buffers(self) -> None:
        n, a, dev = self.num_envs, self.num_actions, self.device
        cfg, obs_cfg = self.cfg, self.cfg.observations

        def zeros(*shape, dtype=torch.float):
            return torch.zeros(*shape, dtype=dtype, device=dev)

        self.default_joint_pos = torch.tensor(cfg.robot.default_joint_pos, device=dev)
        self.kp = torch.tensor(cfg.robot.kp, device=dev).repeat(n, 1)
        self.kd = torch.tensor(cfg.robot.kd, device=dev).repeat(n, 1)
        self.sole_offset = torch.tensor(cfg.robot.sole_offset, device=dev)
        self.foot_height_probes = ground_probe_offsets(cfg.rewards.foot_height_radius, dev)
        self.env_origins = zeros(n, 3)
        self._episode_length = zeros(n, dtype=torch.long)
        self.reset_buf = zeros(n, dtype=torch.bool)
        self.time_out_buf = zeros(n, dtype=torch.bool)
        self.actions = zeros(n, a)
        self.action_history = zeros(n, 2, a)  # a_{t-1}, a_{t-2}
        self.last_actions, self.last_last_actions = self.action_history[:, 0], self.action_history[:, 1]
        self.last_joint_vel = zeros(n, a)
        self.last_base_vel = zeros(n, 6)
        self.commands = zeros(n, 3)
        self.feet_air_time = zeros(n, 2)
        self.last_contacts = zeros(n, 2, dtype=torch.bool)
        self.feet_vel = zeros(n, 2, 3)  # the soles' velocity after the last step (_update_state); none moved yet
        self.blowup_buf = zeros(n, dtype=torch.bool)
        self.bad_action_buf = zeros(n, dtype=torch.bool)
        self.gait_offsets = torch.tensor(cfg.gait.offsets, device=dev)
        self.gravity_dir = torch.tensor(GRAVITY_DIR, device=dev).expand(n, 3)
        cmd = cfg.commands
        self.command_lows = torch.tensor([cmd.lin_vel_x[0], cmd.lin_vel_y[0], cmd.ang_vel_yaw[0]], device=dev)
        self.command_highs = torch.tensor([cmd.lin_vel_x[1], cmd.lin_vel_y[1], cmd.ang_vel_yaw[1]], device=dev)

        # One observation frame (Table I) and the noise scale of each of its 38 entries.
        s, noise = obs_cfg.scales, obs_cfg.noise
        self.frame_scales = torch.tensor(
            [s.lin_vel] * 3 + [s.ang_vel] * 3 + [s.gravity] * 3 + list(s.commands)
            + [s.joint_pos] * a + [s.joint_vel] * a + [s.actions] * a + [1.0, 1.0],
            device=dev,
        )
        noise_half_width = torch.tensor(
            [noise.lin_vel] * 3 + [noise.ang_vel] * 3 + [noise.gravity] * 3 + [0.0] * 3
            + [noise.joint_pos] * a + [noise.joint_vel] * a + [noise.actions] * a + [0.0, 0.0],
            device=dev,
        )
        self.frame_noise = noise_half_width * self.frame_scales * float(noise.enabled)
        self.num_frames = max(obs_cfg.history_length, obs_cfg.slr_history_length if obs_cfg.slr_history else 0) + 1
        self.policy_frames = zeros(n, self.num_frames, self.frame_scales.numel() - 3)

        gx = torch.arange(obs_cfg.height_grid_x[0], obs_cfg.height_grid_x[1] + 1e-6, obs_cfg.height_grid_resolution)
        gy = torch.arange(obs_cfg.height_grid_y[0], obs_cfg.height_grid_y[1] + 1e-6, obs_cfg.height_grid_resolution)
        grid_x, grid_y = torch.meshgrid(gx, gy, indexing="ij")
        self.height_points = torch.stack([grid_x.flatten(), grid_y.flatten(), torch.zeros(grid_x.numel())], -1).to(dev)

    def _prepare_rewards(self) -> None:
        """Bind every non-zero weight to its ``_reward_<name>`` method; weights are scaled by the policy dt."""
        available = sorted(m[len("_reward_"):] for m in dir(self) if m.startswith("_reward_"))
        self.reward_scales, self.reward_functions = {}, {}
        for name, weight in self.cfg.rewards.weights.items():
            if name not in available:
                raise ConfigError(f"Unknown reward term 'rewards.weights.{name}'.{suggest(name, available)}")
            if weight != 0.0:
                self.reward_scales[name] = weight * self.dt
                self.reward_functions[name] = getattr(self, f"_reward_{name}")
        # Per-term sums of the running and of the last finished episode, [N, K] in the order of reward_scales (one
        # kernel per update for all terms), and a view [N] of each term by name.
        self.episode_sum_table = torch.zeros(self.num_envs, len(self.reward_scales), device=self.device)
        self.last_episode_sum_table = torch.zeros_like(self.episode_sum_table)
        self.episode_sums = {name: self.episode_sum_table[:, k] for k, name in enumerate(self.reward_scales)}
        self.last_episode_sums = {name: self.last_episode_sum_table[:, k] for k, name in enumerate(self.reward_scales)}
        # How each env's last finished episode ended (both false before its first end).
        self.last_episode_fell = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        self.last_episode_timed_out = torch.zeros_like(self.last_episode_fell)

    def _set_gains(self) -> None:
        """Write the per-env PD gains into the position actuators: force = kp (target - q) - kd qdot."""
        gain = self.sim.model_views["actuator_gainprm"]  # [N, nu, 10]
        bias = self.sim.model_views["actuator_biasprm"]  # [N, nu, 10]
        gain[:, :, 0] = self.kp
        bias[:, :, 1] = -self.kp
        bias[:, :, 2] = -self.kd

    # ------------------------------------------------------------------------------------------------
    # rsl-rl VecEnv
    # ------------------------------------------------------------------------------------------------
    def get_observations(self) -> TensorDict:
        return self.obs

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """Apply ``actions`` [N, num_actions] for one policy step; reset done envs in place. An env whose action
        row holds a NaN or inf gets zero actions and ends like a blow-up (``Sim/bad_actions``), so that no
        non-finite value reaches the physics, the observations or the learner."""
        self.bad_action_buf.copy_(~torch.isfinite(actions).all(dim=1))  # in place: the post-physics graph reads it
        actions = torch.where(self.bad_action_buf.unsqueeze(1), torch.zeros_like(actions), actions)
        self.actions.copy_(actions.clamp(-self.cfg.observations.clip, self.cfg.observations.clip))
        self.sim.ctrl.copy_(self.default_joint_pos + self.cfg.robot.action_scale * self.actions)
        self._pre_physics_step()
        self.sim.step()
        obs, rewards, dones, time_outs, episode = self._after_physics_graph()
        if self._after_physics_graph.captured:  # the graph's memory, which its next replay overwrites
            obs, rewards, dones, time_outs = obs.clone(), rewards.clone(), dones.clone(), time_outs.clone()
            episode = {name: value.clone() for name, value in episode.items()}
        self.obs = obs
        return obs, rewards, dones, {"time_outs": time_outs, "episode": episode}

    @property
    def episode_length_buf(self) -> torch.Tensor:
        """[N] (long) policy steps since each env's reset."""
        return self._episode_length

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        # In place (rsl-rl assigns it for init_at_random_ep_len): the captured graph of a step reads this tensor.
        self._episode_length.copy_(value)

    def _after_physics(self) -> tuple[TensorDict, torch.Tensor, torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """Everything of a step after the physics: ``(obs, rewards [N], dones [N], time_outs [N], episode log)``.
        With ``sim.capture_resets`` it is replayed as one CUDA graph (the contract of :meth:`_post_physics` then
        holds for the resets and observations too, and their random draws use ``self.generator``)."""
        rewards = self._post_physics_graph().clone()
        dones = self.reset_buf.clone()
        time_outs = self.time_out_buf.clone()
        episode = self._log_episode(dones)
        self._reset(dones)  # also draws the reset envs' first command
        resample_steps = max(1, round(self.cfg.commands.resampling_time / self.dt))
        self._resample_commands((self.episode_length_buf % resample_steps == 0) & (self.episode_length_buf > 0))
        return self._observe(dones), rewards, dones, time_outs, episode

    def _resets_capturable(self) -> bool:
        """Whether the resets keep the CUDA-graph contract (``sim.capture_resets``); a task whose resets launch
        other graphs or branch on the host says no, and its steps after the physics run eagerly."""
        return True

    def _post_physics(self) -> torch.Tensor:
        """Everything of a step between the physics and the resets, as pure torch without host synchronisation:
        state, terminations, rewards [N] (returned) and the last-step buffers. On CUDA it is replayed as one CUDA
        graph (``sim.capture_torch``), so a task that overrides the methods it calls must keep their contract
        (:class:`~tron1_env.utils.cuda_graph.GraphedCall`): state they read is updated in place; the attributes it
        assigns are bound to the graph's tensors again after each replay, so the code after it reads this step's."""
        self.episode_length_buf += 1
        self._update_state()
        self._check_termination()
        rewards = self._compute_rewards()
        self._end_of_step_bookkeeping()
        return rewards

    # ------------------------------------------------------------------------------------------------
    # State
    # ------------------------------------------------------------------------------------------------
    def _refresh_base_state(self) -> None:
        """Base, joint and gait-clock state of every env from the current qpos/qvel (all [N, ...])."""
        sim = self.sim
        self.base_pos = sim.qpos[:, 0:3]
        self.base_quat = sim.qpos[:, 3:7]
        self.base_lin_vel = quat_rotate_inverse(self.base_quat, sim.qvel[:, 0:3])
        self.base_ang_vel = sim.qvel[:, 3:6]  # MuJoCo's free-joint angular velocity is in the body frame
        self.projected_gravity = quat_rotate_inverse(self.base_quat, self.gravity_dir)
        self.joint_pos = sim.qpos[:, self.qpos_ids]
        self.joint_vel = sim.qvel[:, self.dof_ids]
        self.gait_phase = (self.episode_length_buf * self.dt * self.cfg.gait.frequency) % 1.0

    def _update_state(self) -> None:
        """State after the physics step that rewards and terminations read (all [N, ...])."""
        sim = self.sim
        self._refresh_base_state()
        self.torques = sim.actuator_force
        self.base_height = self.base_pos[:, 2] - self.ground.sample(self.base_pos[:, :2])

        # Feet: the sole centre, its height above the terrain under it, its velocity, its contact force.
        foot_pos = sim.xpos[:, self.foot_bodies]  # [N, 2, 3]
        foot_rot = sim.xmat[:, self.foot_bodies]  # [N, 2, 3, 3]
        self.sole_pos = foot_pos + torch.einsum("nfij,j->nfi", foot_rot, self.sole_offset)
        probes = self.sole_pos[..., :2].unsqueeze(-2) + self.foot_height_probes  # [N, 2, P, 2]
        self.feet_height = self.sole_pos[..., 2] - self.ground.sample(probes).amax(dim=-1)
        cvel = sim.cvel[:, self.foot_bodies]  # velocity of the point at the root's subtree CoM, moving with the foot
        lever = self.sole_pos - sim.subtree_com[:, self.base_body].unsqueeze(1)
        self.feet_vel = cvel[..., 3:6] + torch.cross(cvel[..., 0:3], lever, dim=-1)
        sensors = sim.sensordata[:, self.foot_sensor_cols]  # [N, 2, 4]
        self.feet_force = sensors[..., 1:4]
        self.feet_force_z = self.feet_force[..., 2].abs()
        self.contacts = self.feet_force_z > self.cfg.rewards.contact_force_threshold
        self.feet_touching = self.contacts | self.last_contacts  # [N, 2] this step or the last: one-step flicker filtered
        self.first_contact = (self.feet_air_time > 0.0) & self.feet_touching
        self.feet_air_time.add_(self.dt)

        self.feet_phase = (self.gait_phase.unsqueeze(1) + self.gait_offsets) % 1.0  # [N, 2]
        self.stance = self.feet_phase < self.cfg.gait.stance_ratio

    def _check_termination(self) -> None:
        """Falls (ground contact of the torso/legs, tilt, base too low, blow-ups: non-finite state or action, joint
        speed past ``termination.max_joint_vel``, physics overflow) and time-outs."""
        term = self.cfg.termination
        torso_contact = self._body_contacts().any(dim=1)
        tilted = -self.projected_gravity[:, 2] < math.cos(term.max_tilt)
        too_low = self.base_height < term.min_base_height
        state = torch.cat([self.sim.qpos, self.sim.qvel], dim=1)
        self.blowup_buf = ~torch.isfinite(state).all(dim=1) | (self.joint_vel.abs() > term.max_joint_vel).any(dim=1)
        self.blowup_buf |= self.sim.physics_overflow() | self.bad_action_buf
        self.fall_buf = torso_contact | tilted | too_low | self.blowup_buf
        self.time_out_buf = self.episode_length_buf >= self.max_episode_length
        self.reset_buf = self.fall_buf | self.time_out_buf
        # Tracking errors (logged; 0 where blown up), here: the observations overwrite the base velocities later.
        lin_vel_error = (self.commands[:, :2] - self.base_lin_vel[:, :2]).norm(dim=1)
        ang_vel_error = (self.commands[:, 2] - self.base_ang_vel[:, 2]).abs()
        self.lin_vel_error = torch.where(self.blowup_buf, torch.zeros_like(lin_vel_error), lin_vel_error)
        self.ang_vel_error = torch.where(self.blowup_buf, torch.zeros_like(ang_vel_error), ang_vel_error)

    def _body_contacts(self) -> torch.Tensor:
        """[N, S] bool: ground contacts of the bodies that end an episode, one column per
        ``robot.termination_contact_sensors`` entry, or a single column with ``termination.body_contact: probes``
        (they tell a touch, not whose)."""
        if self.sim.ground_touch is not None:
            return (self.sim.ground_touch > 0).unsqueeze(1)
        return self.sim.sensordata[:, self.termination_sensor_cols] > 0

    def _compute_rewards(self) -> torch.Tensor:
        """Sum of ``weight * dt * term`` [N]; blown-up envs get 0 (their state is meaningless), also in the
        episode sums, so that one NaN world cannot poison the logged means or the curricula that read them."""
        if not self.reward_functions:
            return torch.zeros(self.num_envs, device=self.device)
        terms = torch.stack([f() * self.reward_scales[name] for name, f in self.reward_functions.items()], dim=1)
        terms = torch.where(self.blowup_buf.unsqueeze(1) | ~torch.isfinite(terms), torch.zeros_like(terms), terms)
        self.episode_sum_table.add_(terms)
        total = terms.sum(dim=1)
        if self.cfg.rewards.only_positive_rewards:
            total.clamp_(min=0.0)
        # Blown-up envs already sum to 0; finite terms can still overflow to inf together.
        return torch.where(torch.isfinite(total), total, torch.zeros_like(total))

    def _end_of_step_bookkeeping(self) -> None:
        self.feet_air_time.mul_(~self.feet_touching)
        self.last_contacts.copy_(self.contacts)
        # One write for both: with sim.compile_torch, `last_last.copy_(last); last.copy_(actions)` would put the new
        # a_{t-1} into a_{t-2} (inductor drops the copy of an input mutated later: pytorch/pytorch#198131).
        self.action_history.copy_(torch.stack([self.actions, self.last_actions], dim=1))
        self.last_joint_vel.copy_(self.joint_vel)
        self.last_base_vel.copy_(torch.cat([self.base_lin_vel, self.base_ang_vel], dim=1))

    def _episode_log(self, dones: torch.Tensor) -> dict[str, torch.Tensor]:
        """TensorBoard scalars. Per reward term: each env's last finished episode sum per second of episode
        (legged_gym's normalisation), so that averaging over envs needs no host-side masking; likewise the share of
        envs whose last episode ended in a fall or a time-out."""
        last = self.last_episode_sum_table
        last.copy_(torch.where(dones.unsqueeze(1), self.episode_sum_table / self.cfg.episode_length_s, last))
        snapshot = last.clone()
        log = {f"Episode_Reward/{name}": snapshot[:, k] for k, name in enumerate(self.reward_scales)}
        log["Metrics/lin_vel_error"] = self.lin_vel_error.clone()
        log["Metrics/ang_vel_error"] = self.ang_vel_error.clone()
        # Shares of envs whose last finished episode ended so (not of the envs ending at this step, which for
        # 20 s episodes is ~1000 times smaller and rounds to 0 in the console).
        fell = self.fall_buf & ~self.time_out_buf
        self.last_episode_fell.copy_(torch.where(dones, fell, self.last_episode_fell))
        self.last_episode_timed_out.copy_(torch.where(dones, ~fell, self.last_episode_timed_out))
        log["Episode_Termination/fall"] = self.last_episode_fell.float().mean()
        log["Episode_Termination/time_out"] = self.last_episode_timed_out.float().mean()
        log["Sim/blowups"] = self.blowup_buf.float().sum()
        log["Sim/overflow_worlds"] = self.sim.physics_overflow().float().sum()
        log["Sim/bad_actions"] = self.bad_action_buf.float().sum()
        return log

    # ------------------------------------------------------------------------------------------------
    # Resets and commands
    # ------------------------------------------------------------------------------------------------
    def _reset(self, mask: torch.Tensor) -> None:
        """Reset the envs where ``mask`` [N] is true, in place and without host synchronisation."""
        self._before_reset(mask)
        self.sim.reset(mask)
        qpos, qvel = self._initial_state()
        m = mask.unsqueeze(1)
        self.sim.qpos.copy_(torch.where(m, qpos, self.sim.qpos))
        self.sim.qvel.copy_(torch.where(m, qvel, self.sim.qvel))
        # Stand the new episodes on the terrain: with joint noise (and on rough ground) the nominal base height
        # would put a sole up to centimetres into the ground (or above it).
        self.sim.kinematics()
        lift = self.cfg.robot.spawn_clearance - self._lowest_sole_clearance()
        self.sim.qpos[:, 2] += torch.where(mask, lift, torch.zeros_like(lift))
        for buf in (self.actions, self.last_joint_vel, self.last_base_vel, self.feet_air_time):
            buf.masked_fill_(m, 0.0)
        self.action_history.masked_fill_(m.unsqueeze(2), 0.0)  # last_actions and last_last_actions
        self.last_contacts.masked_fill_(m, False)
        self.episode_length_buf.masked_fill_(mask, 0)
        self.episode_sum_table.masked_fill_(m, 0.0)
        self._resample_commands(mask)
        self._after_reset(mask)

    def curriculum_state(self) -> dict[str, dict[str, torch.Tensor]]:
        """The curricula's state (CPU tensors by curriculum name), stored in checkpoints so that a resumed run
        continues its curricula; none here (see tron1_env/tasks/rough.py)."""
        return {}

    def load_curriculum_state(self, state: dict[str, dict[str, torch.Tensor]]) -> None:
        """Continue the curricula of :meth:`curriculum_state`; none here."""

    def reset(self) -> TensorDict:
        """Start a new episode in every env now (outside :meth:`step`, which resets the envs that end by itself),
        e.g. to evaluate a policy from fresh episodes. Returns the observations, as :meth:`get_observations`."""
        everyone = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        self._reset(everyone)
        self.obs = self._compute_observations(everyone)
        return self.obs

    # Hooks for tasks (no-ops here; see tron1_env/tasks/rough.py).
    def _pre_physics_step(self) -> None:
        """Called in :meth:`step` after the PD targets are set, right before the physics (e.g. pushes)."""

    def _before_reset(self, mask: torch.Tensor) -> None:
        """Called first in :meth:`_reset`, while the envs in ``mask`` [N] still hold their final state
        (e.g. curricula that judge the finished episodes and choose where the envs restart)."""

    def _after_reset(self, mask: torch.Tensor) -> None:
        """Called last in :meth:`_reset`, once the envs in ``mask`` [N] hold their new state and commands
        (e.g. domain randomization of the new episodes)."""

    def _command_ranges(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Lower and upper bounds [3] of (vx, vy, yaw rate) that new commands are drawn from."""
        return self.command_lows, self.command_highs

    def _initial_state(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Candidate reset state for every env: ``qpos`` [N, nq], ``qvel`` [N, nv] (only masked rows are used)."""
        n, robot = self.num_envs, self.cfg.robot
        qpos = torch.zeros_like(self.sim.qpos)
        qpos[:, 0:3] = self.env_origins
        qpos[:, 2] += robot.init_base_height
        yaw = (torch.rand(n, device=self.device, generator=self.generator) * 2 - 1) * math.pi
        qpos[:, 3:7] = quat_from_yaw(yaw)
        joint_noise = (torch.rand(n, self.num_actions, device=self.device, generator=self.generator) * 2 - 1)
        qpos[:, self.qpos_ids] = self.default_joint_pos + robot.reset_joint_pos_noise * joint_noise
        qvel = torch.zeros_like(self.sim.qvel)
        qvel[:, 0:6] = (torch.rand(n, 6, device=self.device, generator=self.generator) * 2 - 1) * robot.reset_base_vel_noise
        return qpos, qvel

    def _resample_commands(self, mask: torch.Tensor) -> None:
        """New commands (vx, vy, yaw rate) for the envs in ``mask`` [N]; a share of them stand still."""
        cmd = self.cfg.commands
        lows, highs = self._command_ranges()
        new = lows + (highs - lows) * torch.rand(self.num_envs, 3, device=self.device, generator=self.generator)
        new[:, :2] *= (new[:, :2].norm(dim=1, keepdim=True) >= cmd.min_norm)
        standing = torch.rand(self.num_envs, 1, device=self.device, generator=self.generator) < cmd.standing_fraction
        new.masked_fill_(standing, 0.0)
        self.commands.copy_(torch.where(mask.unsqueeze(1), new, self.commands))

    # ------------------------------------------------------------------------------------------------
    # Observations
    # ------------------------------------------------------------------------------------------------
    def _frame(self) -> torch.Tensor:
        """The 38 scaled, noise-free observation values of Table I per env: [N, 38]."""
        self._refresh_base_state()
        phase = 2 * math.pi * self.gait_phase
        frame = torch.cat(
            [
                self.base_lin_vel,
                self.base_ang_vel,
                self.projected_gravity,
                self.commands,
                self.joint_pos - self.default_joint_pos,
                self.joint_vel,
                self.actions,
                torch.sin(phase).unsqueeze(1),
                torch.cos(phase).unsqueeze(1),
            ],
            dim=1,
        )
        return frame * self.frame_scales

    def _terrain_heights(self) -> torch.Tensor:
        """[N, 187] terrain heights on the yaw-aligned grid around the base, relative to the base (offset by
        the target base height, so that flat ground at the nominal height reads 0), clipped to +-1 m, scaled."""
        base_pos = self.base_pos
        yaw = quat_from_yaw(quat_yaw(self.base_quat)).unsqueeze(1).expand(-1, self.height_points.shape[0], -1)
        points = base_pos.unsqueeze(1) + quat_rotate(yaw, self.height_points.expand(self.num_envs, -1, -1))
        relative = base_pos[:, 2:3] - self.cfg.rewards.base_height_target - self.ground.sample(points[..., :2])
        return relative.clamp(-1.0, 1.0) * self.cfg.observations.scales.heights

    def _compute_observations(self, reset: torch.Tensor) -> TensorDict:
        """Observation groups of docs/architecture.md. Every returned tensor is new (rsl-rl keeps references)."""
        obs_cfg, clip = self.cfg.observations, self.cfg.observations.clip
        frame = self._frame()
        noise = (torch.rand(frame.shape, device=self.device, generator=self.generator) * 2 - 1) * self.frame_noise
        policy = (frame + noise)[:, 3:].clamp(-clip, clip)
        shifted = torch.cat([self.policy_frames[:, 1:], policy.unsqueeze(1)], dim=1)
        repeated = policy.unsqueeze(1).expand_as(shifted)
        self.policy_frames.copy_(torch.where(reset.view(-1, 1, 1), repeated, shifted))  # in place: a graph reads it

        def window(length: int, end: int) -> torch.Tensor:
            stop = self.num_frames - end
            return self.policy_frames[:, stop - length : stop].reshape(self.num_envs, -1).clone()  # not a view

        groups = {
            "policy": policy,
            "history": window(obs_cfg.history_length, 0),
            "history_prev": window(obs_cfg.history_length, 1),
            "critic": torch.cat([frame, self._terrain_heights()], dim=1).clamp(-clip, clip),
        }
        if obs_cfg.slr_history:
            groups["slr_history"] = window(obs_cfg.slr_history_length, 0)
            groups["slr_history_prev"] = window(obs_cfg.slr_history_length, 1)
        return TensorDict(groups, batch_size=[self.num_envs], device=self.device)

    # ------------------------------------------------------------------------------------------------
    # Reward terms (Table IV). Each returns [N]; the sign lives in the weight. See docs/rewards.md.
    # ------------------------------------------------------------------------------------------------
    def _reward_tracking_lin_vel(self) -> torch.Tensor:
        error = (self.commands[:, :2] - self.base_lin_vel[:, :2]).square().sum(dim=1)
        return torch.exp(-error / self.cfg.rewards.tracking_sigma)

    def _reward_tracking_ang_vel(self) -> torch.Tensor:
        error = (self.commands[:, 2] - self.base_ang_vel[:, 2]).square()
        return torch.exp(-error / self.cfg.rewards.tracking_sigma)

    def _reward_action_smoothness(self) -> torch.Tensor:
        # Table IV prints a_t - 2a_{t-1} - a_{t-2}; the second difference is a_t - 2a_{t-1} + a_{t-2}.
        return (self.actions - 2 * self.last_actions + self.last_last_actions).square().sum(dim=1)

    def _reward_ang_vel_xy(self) -> torch.Tensor:
        return self.base_ang_vel[:, :2].square().sum(dim=1)

    def _reward_base_height(self) -> torch.Tensor:
        return (self.cfg.rewards.base_height_target - self.base_height).square()

    def _reward_orientation(self) -> torch.Tensor:
        return self.projected_gravity[:, :2].square().sum(dim=1)

    def _reward_feet_clearance(self) -> torch.Tensor:
        # A penalty (negative weight): Table IV's +1.0 would reward feet far from the target height.
        speed = self.feet_vel[..., :2].norm(dim=-1)
        return ((self.cfg.rewards.foot_clearance_target - self.feet_height).square() * speed).sum(dim=1)

    def _reward_torques(self) -> torch.Tensor:
        return self.torques.square().sum(dim=1)

    def _reward_power(self) -> torch.Tensor:
        # Table IV's "||tq||^2" is the mechanical power; we use its standard L1 form sum |tau * qdot|.
        return (self.torques * self.joint_vel).abs().sum(dim=1)

    def _reward_dof_vel(self) -> torch.Tensor:
        # Table IV prints -||qdot||^2 with weight -1e-3 (a double negative); the penalty is ||qdot||^2.
        return self.joint_vel.square().sum(dim=1)

    def _reward_dof_acc(self) -> torch.Tensor:
        return ((self.joint_vel - self.last_joint_vel) / self.dt).square().sum(dim=1)

    def _reward_feet_swing_height(self) -> torch.Tensor:
        error = (self.feet_height - self.cfg.rewards.swing_height_target).square()
        return (error * ~self.contacts).sum(dim=1)

    def _reward_contact(self) -> torch.Tensor:
        # Rewards feet whose contact agrees with the gait clock (Table IV's XOR read as "agrees": XNOR).
        return (self.stance == self.contacts).float().sum(dim=1)

    def _reward_base_acc(self) -> torch.Tensor:
        base_vel = torch.cat([self.base_lin_vel, self.base_ang_vel], dim=1)
        return torch.exp(-self.cfg.rewards.base_acc_scale * (base_vel - self.last_base_vel).norm(dim=1))

    def _reward_feet_contact_forces(self) -> torch.Tensor:
        # The standard form penalises force above the limit (Table IV's max(0, limit - |F|) would penalise
        # light contacts instead).
        return (self.feet_force.norm(dim=-1) - self.cfg.rewards.max_contact_force).clamp(min=0.0).sum(dim=1)

    def _reward_feet_air_time(self) -> torch.Tensor:
        reward = ((self.feet_air_time - self.cfg.rewards.feet_air_time_target) * self.first_contact).sum(dim=1)
        return reward * (self.commands[:, :2].norm(dim=1) > 0.1)

    def _reward_feet_contact_number(self) -> torch.Tensor:
        contact = self.feet_force_z > self.cfg.rewards.contact_number_force_threshold
        return torch.where(contact == self.stance, 1.0, -0.3).mean(dim=1)
