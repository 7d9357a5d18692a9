"""``tron1_rough``: the paper's full training setup on top of the flat task.

The terrain curriculum over the heightfield grid, the command curriculum, domain randomization (Table V) and
pushes, wired into :class:`LeggedRobot` through its hooks (``_per_world_fields``, ``_pre_physics_step``,
``_before_reset``, ``_after_reset``, ``_command_ranges``, ``_resample_commands``, ``_initial_state``,
``_episode_log``). Observations, rewards and terminations are the base class's, so every algorithm trains on it
unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from tron1_env.config import CommandsCfg, EnvCfg
from tron1_env.curriculum import CommandCurriculum, CurriculumCfg, TerrainCurriculum
from tron1_env.domain_rand import DomainRandCfg, DomainRandomizer, PushCfg, Pusher
from tron1_env.legged_robot import LeggedRobot
from tron1_env.terrain import TERRAIN_TYPES, TerrainCfg
from tron1_env.utils.config import ConfigError
from tron1_env.utils.math import quat_yaw


@dataclass
class RoughCommandsCfg(CommandsCfg):
    """:class:`CommandsCfg` plus the terrain types whose robots walk forward only."""

    forward_only_types: list[str] = field(default_factory=list)
    """Terrain types whose envs draw forward speeds only: a drawn ``vx`` keeps its size and loses its sign, so the
    robots there face the way they walk, as the fixed-level evaluation's do. Empty (the dataclass default, kept by
    tasks without stairs): every env draws from the whole range. tron1_rough lists both stairs types: a blind policy
    climbs level-6 stairs forward, not backward, and trained so it passes many more of them (docs/rough_curriculum.md,
    sections 31 and 33); its policy is then not taught to walk backward on stairs."""


@dataclass
class RoughEnvCfg(EnvCfg):
    """:class:`EnvCfg` plus domain randomization, pushes and curricula; the terrain is a heightfield grid."""

    commands: RoughCommandsCfg = field(default_factory=RoughCommandsCfg)
    terrain: TerrainCfg = field(default_factory=lambda: TerrainCfg(type="heightfield"))
    domain_rand: DomainRandCfg = field(default_factory=DomainRandCfg)
    push: PushCfg = field(default_factory=PushCfg)
    curriculum: CurriculumCfg = field(default_factory=CurriculumCfg)


class LeggedRobotRough(LeggedRobot):
    """The legged robot task with curricula, domain randomization and pushes (see the module docstring).

    Extra attributes: ``domain_rand`` (:class:`DomainRandomizer`), ``pusher`` (:class:`Pusher` or None),
    ``terrain_curriculum`` (:class:`TerrainCurriculum`, None on a plane), ``command_curriculum``
    (:class:`CommandCurriculum` or None), ``common_step_counter`` (policy steps since construction).
    """

    cfg: RoughEnvCfg

    def _per_world_fields(self) -> tuple[str, ...]:
        return super()._per_world_fields() + DomainRandomizer.per_world_fields(self.cfg.domain_rand)

    def _init_buffers(self) -> None:
        super()._init_buffers()
        cfg = self.cfg
        self.nominal_kp = torch.tensor(cfg.robot.kp, device=self.device)
        self.nominal_kd = torch.tensor(cfg.robot.kd, device=self.device)
        self.domain_rand = DomainRandomizer(cfg.domain_rand, self.sim, self.base_body, self.generator,
                                            self.foot_bodies.tolist())
        self.pusher = Pusher(cfg.push, self.dt, self.generator) if cfg.push.enabled else None
        self.terrain_curriculum = None
        if self.terrain is not None:
            self.terrain_curriculum = TerrainCurriculum(
                self.terrain, cfg.curriculum.terrain, self.num_envs, cfg.episode_length_s, self.device,
                self.generator,
            )
            self.env_origins.copy_(self.terrain_curriculum.env_origins())
        self.forward_only_cols = self._forward_only_cols()
        self.command_curriculum = None
        commands = cfg.curriculum.commands
        if commands.enabled:
            weights = cfg.rewards.weights
            if not weights.get("tracking_lin_vel") or not weights.get("tracking_ang_vel"):
                raise ConfigError("'curriculum.commands' reads the tracking rewards: give 'rewards.weights."
                                  "tracking_lin_vel' and 'tracking_ang_vel' non-zero weights or disable it.")
            self.command_curriculum = CommandCurriculum(commands, cfg.commands, self.device)
            interval_s = commands.update_interval_s or cfg.episode_length_s
            self.command_curriculum_interval = max(1, round(interval_s / self.dt))
        self._step_counter = torch.zeros((), dtype=torch.long, device=self.device)

    # ------------------------------------------------------------------------------------------------
    # Hooks
    # ------------------------------------------------------------------------------------------------
    @property
    def common_step_counter(self) -> torch.Tensor:
        """[] (long) policy steps since the env was built (legged_gym's name), on the device."""
        return self._step_counter

    @common_step_counter.setter
    def common_step_counter(self, value: int | torch.Tensor) -> None:
        self._step_counter.fill_(value)  # in place: the captured step reads this tensor

    def _resets_capturable(self) -> bool:
        # Mass properties drawn at every reset recompute MuJoCo Warp's constants with a graph of their own.
        return not (self.cfg.domain_rand.mass_resampling == "reset" and self.domain_rand.changes_masses)

    def _pre_physics_step(self) -> None:
        self._step_counter += 1
        if self.domain_rand.gates_restitution:  # from the feet's state at the end of the last step
            restart = self.episode_length_buf == 0
            self.domain_rand.gate_restitution(self.last_contacts, self.feet_vel[..., 2], restart)
        if self.pusher is not None:
            self.pusher.push(self.sim.qvel, self.episode_length_buf)
        if self.terrain_curriculum is not None:
            self.terrain_curriculum.accumulate(quat_yaw(self.sim.qpos[:, 3:7]), self.commands[:, 0:2], self.dt)

    def _before_reset(self, mask: torch.Tensor) -> None:
        """Curricula judge the episodes that end (only envs that ran: not the construction-time reset)."""
        if self.terrain_curriculum is not None:
            ended = mask & (self.episode_length_buf > 0)
            fell = mask & ~self.time_out_buf
            self.terrain_curriculum.update(ended, self.sim.qpos[:, 0:2], self.commands[:, 0:2], fell)
            self.env_origins.copy_(self.terrain_curriculum.env_origins())
        if self.command_curriculum is not None:
            counter = self._step_counter
            due = (counter > 0) & (counter % self.command_curriculum_interval == 0)
            self.command_curriculum.update(self._tracking_fraction(), when=due)

    def _after_reset(self, mask: torch.Tensor) -> None:
        """The terrain curriculum's start points, and new physical parameters for the new episodes (gains for every
        env: unchanged rows stay)."""
        if self.terrain_curriculum is not None:
            self.terrain_curriculum.begin(mask, self.sim.qpos[:, 0:2])
        randomizer = self.domain_rand
        if not randomizer.active:
            return
        masses = randomizer.resample(mask)
        randomizer.apply(when=mask.any(), masses=masses)
        self.kp.copy_(self.nominal_kp * randomizer.kp_factor)
        self.kd.copy_(self.nominal_kd * randomizer.kd_factor)
        self._set_gains()

    def _initial_state(self) -> tuple[torch.Tensor, torch.Tensor]:
        qpos, qvel = super()._initial_state()
        if self.terrain_curriculum is not None:
            qpos[:, 0:2] = self.terrain_curriculum.spawn_xy()
        return qpos, qvel

    def _forward_only_cols(self) -> torch.Tensor | None:
        """[C] bool: the terrain columns of ``commands.forward_only_types``; None when no column has one of those types
        (none listed, a grid without them, or a plane). Names must be registered terrain types (``TERRAIN_TYPES``), so
        that a task with its own ``terrain.types`` keeps tron1_rough's list and a misspelt name is an error."""
        names = self.cfg.commands.forward_only_types
        unknown = [name for name in names if name not in TERRAIN_TYPES]
        if unknown:
            raise ConfigError(f"'commands.forward_only_types': unknown terrain type(s) {unknown}; "
                              f"the registered types: {sorted(TERRAIN_TYPES)}.")
        if self.terrain_curriculum is None:
            return None
        cols = torch.tensor([t in names for t in self.terrain_curriculum.column_types], device=self.device)
        return cols if bool(cols.any()) else None

    def _resample_commands(self, mask: torch.Tensor) -> None:
        super()._resample_commands(mask)
        if self.forward_only_cols is not None:
            forward = mask & self.forward_only_cols[self.terrain_curriculum.cols]
            self.commands[:, 0] = torch.where(forward, self.commands[:, 0].abs(), self.commands[:, 0])

    def _command_ranges(self) -> tuple[torch.Tensor, torch.Tensor]:
        if self.command_curriculum is None:
            return super()._command_ranges()
        return self.command_curriculum.lows, self.command_curriculum.highs

    def _episode_log(self, dones: torch.Tensor) -> dict[str, torch.Tensor]:
        log = super()._episode_log(dones)
        if self.terrain_curriculum is not None:
            log.update(self.terrain_curriculum.log())
        if self.command_curriculum is not None:
            log.update(self.command_curriculum.log())
        return log

    def curriculum_state(self) -> dict[str, dict[str, torch.Tensor]]:
        state = {}
        if self.terrain_curriculum is not None and self.cfg.curriculum.terrain.enabled:
            state["terrain"] = self.terrain_curriculum.state_dict()
        if self.command_curriculum is not None:
            state["commands"] = self.command_curriculum.state_dict()
        return state

    def load_curriculum_state(self, state: dict[str, dict[str, torch.Tensor]]) -> None:
        """Continue the saved curricula (those this config has enabled); every env then starts a new episode on its
        restored tile, so that no episode begun elsewhere is judged at the restored level."""
        if self.command_curriculum is not None and "commands" in state:
            self.command_curriculum.load_state_dict(state["commands"])
        if self.terrain_curriculum is not None and self.cfg.curriculum.terrain.enabled and "terrain" in state:
            self.terrain_curriculum.load_state_dict(state["terrain"])
            self.episode_length_buf.zero_()  # no finished episodes: the reset below judges none
            self.reset()

    # ------------------------------------------------------------------------------------------------
    def place_on_tiles(self, levels: torch.Tensor, cols: torch.Tensor) -> None:
        """Move env i to terrain tile (``levels[i]``, ``cols[i]``) (both [N] int) and start a new episode in
        every env: an evaluation at fixed terrain levels. Needs ``curriculum.terrain.enabled: false`` (else the
        curriculum would move the robots again at their next reset, where they otherwise respawn on their tile)."""
        if self.terrain_curriculum is None:
            raise ConfigError("place_on_tiles needs a heightfield terrain ('terrain.type: heightfield').")
        if self.cfg.curriculum.terrain.enabled:
            raise ConfigError("place_on_tiles: set 'curriculum.terrain.enabled' to false, or the terrain curriculum "
                              "moves the robots off their tiles.")
        self.terrain_curriculum.place(levels.to(self.device), cols.to(self.device))
        self._after_physics_graph.reset()  # place() rebuilt the per-type weights that the episode log reads
        self.reset()

    def _tracking_fraction(self) -> torch.Tensor:
        """[3] mean tracking reward per second of the envs' last finished episodes over its weight, for the
        (vx, vy, yaw rate) commands: 1 is perfect tracking for a whole episode."""
        weights = self.cfg.rewards.weights
        lin = self.last_episode_sums["tracking_lin_vel"].mean() / weights["tracking_lin_vel"]
        ang = self.last_episode_sums["tracking_ang_vel"].mean() / weights["tracking_ang_vel"]
        return torch.stack([lin, lin, ang])
