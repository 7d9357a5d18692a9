"""Typed configuration of a TRON1 locomotion task.

Every field has the default of ``tron1_flat``; the YAML files under ``configs/tasks/`` only state what differs
and are loaded strictly (:func:`tron1_env.utils.config.from_dict`), so a misspelt key fails at load time.
Units are SI (m, s, rad, N, kg) unless a name says otherwise. Joint lists are in LimX's SDK order:
abad_L, hip_L, knee_L, ankle_L, abad_R, hip_R, knee_R, ankle_R.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from tron1_env.terrain import TerrainCfg
from tron1_env.utils.config import ConfigError


@dataclass
class RobotCfg:
    mjcf: str = "resources/robots/tron1/tron1.xml"
    """MJCF of the robot, relative to the repository root (or absolute)."""
    default_joint_pos: list[float] = field(
        default_factory=lambda: [0.0, 0.2, 0.4, -0.2, 0.0, -0.2, -0.4, -0.2]
    )
    """Nominal pose the actions are offsets from (rad): the MJCF's ``home`` key, knees bent 0.2 rad more than
    at the zero pose (room to extend in swing and to absorb touchdowns, CoM 5.7 cm lower; see tron1.xml)."""
    init_base_height: float = 0.772
    """Base height above the ground at reset before the feet are placed (m): the soles 2 mm above the ground in the
    default pose. Every reset then moves the base vertically so that the lowest sole point is ``spawn_clearance``
    above the terrain under it, whatever the joint noise and the terrain."""
    spawn_clearance: float = 0.002
    """Height of the lowest sole point above the terrain under it at reset (m)."""
    kp: list[float] = field(default_factory=lambda: [100.0, 100.0, 150.0, 45.0] * 2)
    """PD stiffness per joint (N m/rad), the paper's gains."""
    kd: list[float] = field(default_factory=lambda: [1.5, 1.5, 1.5, 0.8] * 2)
    """PD damping per joint (N m s/rad), the paper's gains."""
    action_scale: float = 0.25
    """Joint target = default_joint_pos + action_scale * action."""
    sole_offset: list[float] = field(default_factory=lambda: [0.01, 0.0, -0.06])
    """Centre of the sole in the foot body's frame (m): where foot heights are measured."""
    reset_joint_pos_noise: float = 0.1
    """Joint angles at reset: default pose + uniform noise of this half-width (rad)."""
    reset_base_vel_noise: float = 0.2
    """Base linear and angular velocity at reset: uniform noise of this half-width (m/s, rad/s)."""
    foot_bodies: list[str] = field(default_factory=lambda: ["ankle_L_Link", "ankle_R_Link"])
    foot_contact_sensors: list[str] = field(default_factory=lambda: ["foot_L_contact", "foot_R_contact"])
    termination_contact_sensors: list[str] = field(
        default_factory=lambda: [
            "base_Link_contact",
            "hip_L_Link_contact",
            "hip_R_Link_contact",
            "knee_L_Link_contact",
            "knee_R_Link_contact",
        ]
    )
    """Contact sensors whose any contact with the ground ends the episode as a fall."""


@dataclass
class SimCfg:
    """Physics settings. See the comment in :mod:`tron1_env.sim` for the reasoning behind the defaults."""

    dt: float = 0.005
    """Physics step (s): 200 Hz."""
    decimation: int = 4
    """Physics steps per policy step: 50 Hz control."""
    integrator: Literal["implicitfast", "euler"] = "implicitfast"
    cone: Literal["pyramidal", "elliptic"] = "pyramidal"
    solver: Literal["newton", "cg"] = "newton"
    iterations: int = 10
    """Newton iterations per substep at most. On a GPU the solver loop runs until the slowest world converges, so
    this cap sets its cost; tron1_flat lowers it to 5 (configs/tasks/tron1_flat.yaml), tron1_rough's heightfield
    needs 10 (docs/benchmarks.md, twenty-sixth session)."""
    ls_iterations: int = 20
    nconmax: int = 16
    """Contacts allocated per world (one pool shared by all worlds)."""
    njmax: int = 64
    """Constraint rows per world (a strict cap: rows past it would be dropped, so overflow is reported)."""
    drop_downward_hfield_contacts: bool = True
    """Take heightfield contacts whose normal points down out of the solver (:mod:`tron1_env.hfield_contacts`):
    MuJoCo Warp 4.0.0 makes them at the foot of stair risers, where they pull the feet into the ground. No effect
    on a plane."""
    drop_too_deep_hfield_contacts: bool = True
    """Likewise sphere-heightfield contacts deeper than the sphere's radius while its centre is above the ground;
    where the centre is below the surface, clamp a contact's depth to the radius plus that depth. MuJoCo Warp 4.0.0
    makes such contacts on riser ramps and under soles pressed into a tread, where they throw the feet up."""
    sphere_hfield_collider: Literal["mujoco_warp", "analytic"] = "analytic"
    """Who makes the sphere-heightfield contacts (the sole spheres' on every heightfield task): the closed form of
    :mod:`tron1_env.sphere_hfield` per triangle of the surface (MuJoCo Warp's contact choice and materials; closer to
    MuJoCo C at risers, and a sunk sphere is pushed up, not sideways), or MuJoCo Warp's GJK/EPA per prism. The closed
    form makes tron1_rough's step at 4096 envs 8.9 ms instead of 11.5 on an H100, and a policy trained with it climbed
    the curriculum as far (docs/benchmarks.md, docs/rough_curriculum.md section 17). No effect on a plane."""
    graph_capture: bool = True
    """On CUDA, replay the substeps of a policy step as one captured CUDA graph."""
    capture_torch: bool = True
    """On CUDA, also replay the torch code between the physics and the resets (state, terminations, rewards) as one
    CUDA graph (``LeggedRobot._post_physics``): ~300 kernel launches become one."""
    capture_resets: bool = True
    """With ``capture_torch``: capture everything of a step after the physics instead (``LeggedRobot._after_physics``:
    also the episode logging, the resets with Warp's reset kernels, the new commands and the observations, ~700 aten
    ops, most of a step's host time on a GPU: tron1_flat's step at 4096 envs takes 5.3 ms instead of 9.5 on an H200,
    docs/benchmarks.md). Checked against the eager code on a GPU by ``tests/test_env_cuda.py``; tasks that recompute
    mass constants at every reset run those steps eagerly."""
    compile_torch: bool | Literal["cuda"] = "cuda"
    """Compile ``LeggedRobot._post_physics`` (state, terminations, rewards: ~300 aten ops per step), the episode log
    and the observations (~160 more; their noise draw, which dynamo cannot trace with a generator, runs eagerly) with
    ``torch.compile``: inductor fuses them into a few kernels, which the CUDA graph of the step then captures.
    ``"cuda"`` (the default) compiles on a CUDA device only: there it pays (H100, 2026-12-24, 4096 envs: the step
    from 8.32 to 7.63 ms on tron1_rough, 4.78 to 4.28 ms on tron1_flat; docs/benchmarks.md), while
    on the CPU, where the step is dispatch-bound elsewhere, its ~15 s of compiling at start would outweigh it.
    ``tests/test_env.py`` checks the compiled step against the eager code on the CPU, ``tests/test_env_cuda.py`` on a
    GPU."""

    def compiles_torch_on(self, device_type: str) -> bool:
        """Whether :attr:`compile_torch` compiles on a device of this type (``"cpu"``, ``"cuda"``)."""
        return self.compile_torch is True or (self.compile_torch == "cuda" and device_type == "cuda")


@dataclass
class CommandsCfg:
    resampling_time: float = 5.0
    """Seconds between command resamples (each env on its own clock)."""
    lin_vel_x: list[float] = field(default_factory=lambda: [-0.8, 1.0])
    lin_vel_y: list[float] = field(default_factory=lambda: [-0.5, 0.5])
    ang_vel_yaw: list[float] = field(default_factory=lambda: [-1.0, 1.0])
    standing_fraction: float = 0.1
    """Share of resampled commands that are exactly zero (standing still)."""
    min_norm: float = 0.1
    """Planar commands below this speed (m/s) are zeroed, so 'moving' commands really move."""


@dataclass
class GaitCfg:
    frequency: float = 1.25
    """Gait clock frequency (Hz): one full stride per period."""
    stance_ratio: float = 0.55
    """A foot is in stance while its phase is below this (Table IV: phi < 0.55)."""
    offsets: list[float] = field(default_factory=lambda: [0.0, 0.5])
    """Phase offset of the left and right foot."""


@dataclass
class NoiseCfg:
    """Uniform noise half-widths in physical units (Table I), applied to the actor's observations only."""

    enabled: bool = True
    lin_vel: float = 0.1
    ang_vel: float = 0.2
    gravity: float = 0.05
    joint_pos: float = 0.01
    joint_vel: float = 1.5
    actions: float = 0.01


@dataclass
class ObsScalesCfg:
    lin_vel: float = 2.0
    ang_vel: float = 0.25
    gravity: float = 1.0
    commands: list[float] = field(default_factory=lambda: [2.0, 2.0, 0.25])
    joint_pos: float = 1.0
    joint_vel: float = 0.05
    actions: float = 1.0
    heights: float = 5.0


@dataclass
class ObservationsCfg:
    history_length: int = 5
    """Frames in ``history`` and ``history_prev`` (the paper's obs_new_hist[5:10])."""
    slr_history: bool = False
    """Also return ``slr_history`` / ``slr_history_prev`` (10 frames each) for the SLR baseline."""
    slr_history_length: int = 10
    clip: float = 100.0
    scales: ObsScalesCfg = field(default_factory=ObsScalesCfg)
    noise: NoiseCfg = field(default_factory=NoiseCfg)
    height_grid_x: list[float] = field(default_factory=lambda: [-0.8, 0.8])
    """Forward extent of the critic's height grid (m, 17 points at 0.1 m)."""
    height_grid_y: list[float] = field(default_factory=lambda: [-0.5, 0.5])
    """Lateral extent of the critic's height grid (m, 11 points at 0.1 m)."""
    height_grid_resolution: float = 0.1


@dataclass
class RewardsCfg:
    """Reward weights by term name: each name ``n`` calls ``LeggedRobot._reward_<n>``; weight 0 disables it.

    Convention (legged_gym): each term is multiplied by ``weight * policy_dt``, so weights are per second.
    Defaults are Table IV; the three rows whose printed sign is evidently a typo use the standard sign
    (``feet_clearance``, ``dof_vel``) and form (``action_smoothness``): see ``docs/rewards.md``.
    """

    weights: dict[str, float] = field(
        default_factory=lambda: {
            "tracking_lin_vel": 5.0,
            "tracking_ang_vel": 2.5,
            "action_smoothness": -0.01,
            "ang_vel_xy": -0.05,
            "base_height": -10.0,
            "orientation": -1.0,
            "feet_clearance": -1.0,
            "torques": -8e-5,
            "power": -2e-3,
            "dof_vel": -1e-3,
            "dof_acc": -2.5e-7,
            "feet_swing_height": -20.0,
            "contact": 0.18,
            "base_acc": 0.2,
            "feet_contact_forces": -0.002,
            "feet_air_time": 1.0,
            "feet_contact_number": 1.2,
        }
    )
    tracking_sigma: float = 0.25
    base_height_target: float = 0.75
    """Target base height above the terrain (m)."""
    foot_clearance_target: float = 0.1
    """Swing-foot height the feet_clearance term pulls towards (m)."""
    swing_height_target: float = 0.1
    """Swing-foot height of the feet_swing_height term (m, Table IV's 0.1)."""
    foot_height_radius: float = 0.0
    """The foot height of both terms is taken above the highest ground within this distance of the sole centre (m;
    0: the ground right under it). The paper does not say over which ground; with the point under the sole a swing
    foot 0.1 m above a tread meets a riser of more than 0.1 m (docs/rough_curriculum.md, section 9)."""
    max_contact_force: float = 300.0
    """Foot contact force above which feet_contact_forces penalizes (N; ~1.5 x body weight)."""
    feet_air_time_target: float = 0.5
    base_acc_scale: float = 3.0
    """exp(-scale * |delta base velocity|) in base_acc (Table IV's ||.||_3)."""
    contact_force_threshold: float = 1.0
    """Vertical foot force (N) above which a foot counts as in contact (Table IV's F_z > 1)."""
    contact_number_force_threshold: float = 5.0
    """The same threshold for feet_contact_number (Table IV's F_z > 5)."""
    only_positive_rewards: bool = True
    """Clip the total reward at zero from below (legged_gym), which stops early training learning to die."""

    def __post_init__(self) -> None:
        if not self.foot_height_radius >= 0.0:
            raise ConfigError(f"'rewards.foot_height_radius' must be >= 0 (m), got {self.foot_height_radius}.")


@dataclass
class TerminationCfg:
    max_tilt: float = 1.0
    """Episode ends as a fall when the base tilts more than this from upright (rad)."""
    min_base_height: float = 0.3
    """Episode ends as a fall when the base is lower than this above the terrain (m)."""
    max_joint_vel: float = 100.0
    """Any joint faster than this (rad/s), or a non-finite state, counts as a blow-up: reset and counted."""
    body_contact: Literal["sensors", "probes"] = "probes"
    """How a ground contact of the geoms of ``robot.termination_contact_sensors``' bodies is found: ``probes`` (the
    default), the geoms collide with nothing and probe spheres test them against the ground once per step
    (:mod:`tron1_env.ground_touch`: the same falls without MuJoCo Warp's capsule and box heightfield collisions, 0.32
    ms of an H100's 8.85 ms rough step); ``sensors``, those MuJoCo contact sensors (the geoms collide with the ground;
    they tell which body touched, e.g. for ``scripts/rough_probe.py``'s causes)."""


@dataclass
class EnvCfg:
    num_envs: int = 4096
    episode_length_s: float = 20.0
    seed: int = 0
    robot: RobotCfg = field(default_factory=RobotCfg)
    sim: SimCfg = field(default_factory=SimCfg)
    commands: CommandsCfg = field(default_factory=CommandsCfg)
    gait: GaitCfg = field(default_factory=GaitCfg)
    observations: ObservationsCfg = field(default_factory=ObservationsCfg)
    rewards: RewardsCfg = field(default_factory=RewardsCfg)
    termination: TerminationCfg = field(default_factory=TerminationCfg)
    terrain: TerrainCfg = field(default_factory=TerrainCfg)
