"""Domain randomization (Table V) and pushes: per-env physics drawn on the device (masses once, the rest at every
reset).

Nothing is rebuilt: each quantity lives in a MuJoCo Warp model field that is given one copy per world
(``put_model(batch_sizes=...)``, see :meth:`DomainRandomizer.per_world_fields`) and is overwritten in place
through its torch view (``Simulation.model_views[name]``, shape ``[N, ...]``). Where it goes:

| quantity (Table V)   | model field (per world)                          | note                                   |
|----------------------|--------------------------------------------------|----------------------------------------|
| link mass x s        | ``body_mass``, ``body_inertia``                  | one factor per body, inertia scaled too |
| payload on the base  | ``body_mass[base]``                              | a point mass at the base CoM           |
| base CoM offset      | ``body_ipos[base]``                              | in the base frame                      |
| friction             | ``geom_friction[feet, 0]``                       | feet have priority 1: theirs is used   |
| restitution e        | ``geom_solref[feet]``                            | e -> damping ratio, see below          |
| Kp, Kd, motor str.   | ``actuator_gainprm`` / ``actuator_biasprm``      | written by ``LeggedRobot._set_gains``  |

Masses, inertias and CoMs feed constants MuJoCo Warp precomputes (subtree masses, inverse weights that scale
the constraint regularisation, ``actuator_acc0``): those are per world too and :meth:`Simulation.set_const`
recomputes them after the masses were drawn.

MuJoCo has no restitution coefficient. A contact is a spring-damper in the constraint solver with
``solref = (timeconst, dampratio)``: stiffness ``k = 1 / (dmax^2 timeconst^2 dampratio^2)``, damping
``b = 2 / (dmax timeconst)``. A linear spring-damper with damping ratio zeta rebounds with
``e = exp(-zeta pi / sqrt(1 - zeta^2))``; we invert that for zeta (clipped to ``[min_dampratio, 1]``) and set
``solref = (timeconst0 * dampratio0 / zeta, zeta)``, which keeps the nominal stiffness and scales the damping.
See docs/domain_randomization.md for the measured rebound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import torch

from tron1_env.sim import MASS_DERIVED_FIELDS, Simulation
from tron1_env.utils.config import ConfigError, suggest


@dataclass
class DomainRandCfg:
    """Table V. Each range ``[low, high]`` is sampled uniformly per env (``mass_resampling`` says when); a range
    set to ``null`` switches that quantity off (the MJCF's value stays); ``enabled: false`` switches all off."""

    enabled: bool = True
    link_mass_scale: list[float] | None = field(default_factory=lambda: [0.8, 1.2])
    """Factor on the mass and inertia of every body, drawn per body."""
    payload_mass: list[float] | None = field(default_factory=lambda: [-1.0, 3.0])
    """Mass added to the base at its CoM (kg)."""
    base_com_offset: list[list[float]] | None = field(
        default_factory=lambda: [[-0.075, 0.075], [-0.05, 0.05], [-0.05, 0.05]]
    )
    """Shift of the base's CoM along its x, y, z axes (m): +-7.5, +-5, +-5 cm."""
    friction: list[float] | None = field(default_factory=lambda: [0.2, 1.25])
    """Sliding friction of the foot geoms (one value per env for both feet)."""
    restitution: list[float] | None = field(default_factory=lambda: [0.0, 1.0])
    """Coefficient of restitution of the feet's contacts, mapped onto their solref (module docstring)."""
    kp_scale: list[float] | None = field(default_factory=lambda: [0.9, 1.1])
    """Factor on each joint's PD stiffness, drawn per joint."""
    kd_scale: list[float] | None = field(default_factory=lambda: [0.9, 1.1])
    """Factor on each joint's PD damping, drawn per joint."""
    motor_strength: list[float] | None = field(default_factory=lambda: [0.8, 1.2])
    """Factor on each joint's motor torque, drawn per joint: scales both Kp and Kd of its position actuator."""
    foot_geoms: list[str] = field(default_factory=lambda: [f"foot_{side}_{k}" for side in "LR" for k in range(4)])
    """Geoms whose friction and restitution are randomized: the four sole spheres of each foot."""
    mass_resampling: Literal["startup", "reset"] = "startup"
    """When link masses, payload and CoM offset are drawn: once per env at construction (legged_gym's and Isaac
    Lab's convention), or at every reset. ``reset`` recomputes the derived constants (``Simulation.set_const``, a
    ~2 ms graph on an H100 at 4096 envs) on every policy step in which an env resets, which is nearly every step.
    The other quantities are drawn at every reset either way."""
    min_dampratio: float = 0.02
    """Lower clip of the damping ratio that restitution maps to (e = 1 -> 0.02, a measured rebound of ~0.92)."""
    restitution_bounce_steps: int | None = None
    """None: every contact of the feet has the restitution drawn for as long as it lasts (a MuJoCo contact has no
    bounce rule), so a stance sole's contact stays under-damped too. K: PhysX's rule, approximately: a sole's contact
    has it only for the first K policy steps after a touchdown that came down faster than ``bounce_threshold``, and
    is the nominal (critically damped) contact otherwise: in stance, and after a slower touchdown
    (:meth:`DomainRandomizer.gate_restitution`, docs/domain_randomization.md)."""
    bounce_threshold: float = 0.5
    """Downward sole speed (m/s) above which a touchdown bounces, with ``restitution_bounce_steps``: PhysX's
    ``bounce_threshold_velocity`` in legged_gym."""

    def __post_init__(self) -> None:
        for name in ("link_mass_scale", "payload_mass", "friction", "restitution", "kp_scale", "kd_scale",
                     "motor_strength"):
            _check_range(getattr(self, name), f"domain_rand.{name}")
        steps = self.restitution_bounce_steps  # an int or None: the config's types are checked where it is read
        if steps is not None and steps < 1:
            raise ConfigError("'domain_rand.restitution_bounce_steps' must be a whole number of policy steps >= 1 "
                              f"(or null: the restitution on every contact), got {steps!r}.")
        if self.bounce_threshold < 0:
            raise ConfigError(f"'domain_rand.bounce_threshold' must be >= 0 (m/s), got {self.bounce_threshold}.")
        if self.base_com_offset is not None:
            if len(self.base_com_offset) != 3:
                raise ConfigError("'domain_rand.base_com_offset' needs three ranges: x, y, z.")
            for axis, bounds in zip("xyz", self.base_com_offset):
                _check_range(bounds, f"domain_rand.base_com_offset.{axis}")


@dataclass
class PushCfg:
    """Random pushes of the torso: a velocity impulse on the base (Isaac Lab's push_by_setting_velocity)."""

    enabled: bool = True
    interval_s: float = 8.0
    """Each env is pushed every ``interval_s`` seconds of its own episode."""
    max_vel_xy: float = 0.5
    """A push adds a change of the base's world-frame x and y velocity, each uniform in +-max_vel_xy (m/s)."""


def _check_range(bounds: list[float] | None, path: str) -> None:
    if bounds is not None and (len(bounds) != 2 or bounds[0] > bounds[1]):
        raise ConfigError(f"'{path}' must be [low, high] with low <= high (or null to switch it off), got {bounds}.")


def restitution_to_dampratio(e: torch.Tensor, min_dampratio: float) -> torch.Tensor:
    """Damping ratio zeta of a linear spring-damper contact that rebounds with restitution ``e`` (any shape):
    ``e = exp(-zeta pi / sqrt(1 - zeta^2))``, i.e. ``zeta = -ln e / sqrt(pi^2 + ln^2 e)`` (e = 0: 1, critical),
    clipped to ``[min_dampratio, 1]``."""
    log_e = torch.log(e.clamp(min=1e-12))
    zeta = -log_e / torch.sqrt(math.pi**2 + log_e.square())
    return torch.where(e <= 0.0, torch.ones_like(zeta), zeta).clamp(min_dampratio, 1.0)


def dampratio_to_solref(zeta: torch.Tensor, nominal: torch.Tensor) -> torch.Tensor:
    """Contact ``solref`` [..., 2] with damping ratio ``zeta`` [...] and the stiffness of ``nominal`` [..., 2]
    (positive, i.e. (timeconst, dampratio)): ``(timeconst0 * dampratio0 / zeta, zeta)``."""
    timeconst = nominal[..., 0] * nominal[..., 1] / zeta
    return torch.stack([timeconst, zeta.expand_as(timeconst)], dim=-1)


class DomainRandomizer:
    """Per-env physical parameters, resampled for the envs that reset and written into the model.

    Args:
        cfg: What to randomize and in which ranges.
        sim: The simulation, built with :meth:`per_world_fields` among its per-world fields.
        base_body: Body id of the base (payload and CoM offset).
        generator: Torch generator on the sim's device (the env's, for reproducible runs).
        foot_bodies: Body ids of the feet, in the order of the contacts that :meth:`gate_restitution` is given
            (needed with ``restitution_bounce_steps`` only).

    Attributes (N = num_envs; quantities that are switched off keep their nominal values):
        mass_scale [N, nbody], payload [N] (kg), com_offset [N, 3] (m), friction [N], restitution [N],
        kp_scale, kd_scale, motor_strength [N, nu]; ``kp_factor`` / ``kd_factor`` [N, nu] are the
        resulting factors on the nominal PD gains.
    """

    def __init__(self, cfg: DomainRandCfg, sim: Simulation, base_body: int, generator: torch.Generator,
                 foot_bodies: list[int] | None = None) -> None:
        self.cfg = cfg
        self.sim = sim
        self.base_body = base_body
        self.generator = generator
        self.active = self.active_terms(cfg)
        mjm, dev, n = sim.mjm, sim.device, sim.num_envs
        geom_names = [mjm.geom(g).name for g in range(mjm.ngeom)]
        for name in cfg.foot_geoms:
            if name not in geom_names:
                hint = suggest(name, geom_names)
                raise ConfigError(f"'domain_rand.foot_geoms': the model has no geom '{name}'.{hint}")
        self.foot_geoms = torch.tensor([geom_names.index(g) for g in cfg.foot_geoms], device=dev)
        self.gates_restitution = "restitution" in self.active and cfg.restitution_bounce_steps is not None
        if self.gates_restitution:
            bodies = [int(mjm.geom_bodyid[g]) for g in self.foot_geoms.tolist()]
            if foot_bodies is None or any(b not in foot_bodies for b in bodies):
                raise ConfigError("'domain_rand.restitution_bounce_steps' needs every geom of 'domain_rand.foot_geoms' "
                                  f"on one of the robot's foot bodies {foot_bodies}; they are on bodies {bodies}.")
            self.foot_of_geom = torch.tensor([foot_bodies.index(b) for b in bodies], device=dev)  # [G]
            self.contact_steps = torch.zeros(n, len(foot_bodies), dtype=torch.long, device=dev)
            self.bouncing = torch.zeros(n, len(foot_bodies), dtype=torch.bool, device=dev)

        def host(array) -> torch.Tensor:
            return torch.as_tensor(array, dtype=torch.float32, device=dev).clone()

        self.nominal_mass = host(mjm.body_mass)  # [nbody]
        self.nominal_inertia = host(mjm.body_inertia)  # [nbody, 3]
        self.nominal_ipos = host(mjm.body_ipos)  # [nbody, 3]
        self.nominal_friction = host(mjm.geom_friction)[self.foot_geoms]  # [feet, 3]
        self.nominal_solref = host(mjm.geom_solref)[self.foot_geoms]  # [feet, 2]
        if "restitution" in self.active and not bool((self.nominal_solref > 0).all()):
            raise ConfigError("Restitution randomization needs the foot geoms' solref in (timeconst, dampratio) form.")

        self.mass_scale = torch.ones(n, mjm.nbody, device=dev)
        self.payload = torch.zeros(n, device=dev)
        self.com_offset = torch.zeros(n, 3, device=dev)
        self.friction = self.nominal_friction[0, 0].repeat(n)
        self.restitution = torch.zeros(n, device=dev)
        self.drawn_solref = self.nominal_solref.repeat(n, 1, 1)  # [N, G, 2]: the restitution's, where it acts
        self.kp_scale = torch.ones(n, mjm.nu, device=dev)
        self.kd_scale = torch.ones(n, mjm.nu, device=dev)
        self.motor_strength = torch.ones(n, mjm.nu, device=dev)
        self._masses_drawn = False

    # ------------------------------------------------------------------------------------------------
    @staticmethod
    def active_terms(cfg: DomainRandCfg) -> set[str]:
        """Names of the quantities that are randomized (none when ``cfg.enabled`` is false)."""
        names = ("link_mass_scale", "payload_mass", "base_com_offset", "friction", "restitution", "kp_scale",
                 "kd_scale", "motor_strength")
        return {name for name in names if cfg.enabled and getattr(cfg, name) is not None}

    @classmethod
    def per_world_fields(cls, cfg: DomainRandCfg) -> tuple[str, ...]:
        """Model fields that need one copy per world for ``cfg`` (besides the PD gains, which always have)."""
        active, fields = cls.active_terms(cfg), []
        if active & {"link_mass_scale", "payload_mass", "base_com_offset"}:
            fields += ["body_mass", "body_inertia", "body_ipos", *MASS_DERIVED_FIELDS]
        if "friction" in active:
            fields.append("geom_friction")
        if "restitution" in active:
            fields.append("geom_solref")
        return tuple(fields)

    @property
    def changes_masses(self) -> bool:
        return bool(self.active & {"link_mass_scale", "payload_mass", "base_com_offset"})

    @property
    def kp_factor(self) -> torch.Tensor:
        """[N, nu] factor on the nominal stiffness: Kp scale x motor strength."""
        return self.kp_scale * self.motor_strength

    @property
    def kd_factor(self) -> torch.Tensor:
        """[N, nu] factor on the nominal damping: Kd scale x motor strength."""
        return self.kd_scale * self.motor_strength

    # ------------------------------------------------------------------------------------------------
    MASS_TERMS = frozenset({"link_mass_scale", "payload_mass", "base_com_offset"})

    def resample(self, mask: torch.Tensor) -> bool:
        """Draw new values for the envs in ``mask`` [N] (bool); the others keep theirs. Mass properties are drawn
        only the first time unless ``cfg.mass_resampling == "reset"``. Returns whether they were drawn."""
        cfg, n, nu, nbody = self.cfg, self.sim.num_envs, self.sim.mjm.nu, self.sim.mjm.nbody
        draws = {
            "link_mass_scale": (self.mass_scale, lambda: self._uniform(cfg.link_mass_scale, (n, nbody))),
            "payload_mass": (self.payload, lambda: self._uniform(cfg.payload_mass, (n,))),
            "base_com_offset": (self.com_offset, lambda: torch.stack(
                [self._uniform(bounds, (n,)) for bounds in cfg.base_com_offset or []], dim=1)),
            "friction": (self.friction, lambda: self._uniform(cfg.friction, (n,))),
            "restitution": (self.restitution, lambda: self._uniform(cfg.restitution, (n,))),
            "kp_scale": (self.kp_scale, lambda: self._uniform(cfg.kp_scale, (n, nu))),
            "kd_scale": (self.kd_scale, lambda: self._uniform(cfg.kd_scale, (n, nu))),
            "motor_strength": (self.motor_strength, lambda: self._uniform(cfg.motor_strength, (n, nu))),
        }
        masses = self.cfg.mass_resampling == "reset" or not self._masses_drawn
        self._masses_drawn = True
        for name in sorted(self.active if masses else self.active - self.MASS_TERMS):
            values, draw = draws[name]
            new = draw()
            values.copy_(torch.where(mask.view(-1, *[1] * (values.dim() - 1)), new, values))
        return masses and self.changes_masses

    def apply(self, when: torch.Tensor | None = None, masses: bool = True) -> None:
        """Write the current values of every env into the model (PD gains excepted: ``kp_factor``/``kd_factor``
        are for the env's ``_set_gains``). ``masses``: also the mass properties; ``when`` [] (bool, optional):
        whether they changed this step; the derived constants are recomputed only then
        (see :meth:`Simulation.set_const`)."""
        views = self.sim.model_views
        if masses and self.changes_masses:
            mass = self.nominal_mass * self.mass_scale
            base_mass = self.nominal_mass[self.base_body]
            mass[:, self.base_body] = (mass[:, self.base_body] + self.payload).clamp(min=0.1 * base_mass)
            views["body_mass"].copy_(mass)
            views["body_inertia"].copy_(self.nominal_inertia * self.mass_scale.unsqueeze(-1))
            ipos = self.nominal_ipos.expand_as(views["body_ipos"]).clone()
            ipos[:, self.base_body] += self.com_offset
            views["body_ipos"].copy_(ipos)
            self.sim.set_const(when)
        if "friction" in self.active:
            friction = views["geom_friction"]  # [N, ngeom, 3]
            friction[:, self.foot_geoms, 0] = self.friction.unsqueeze(1)
        if "restitution" in self.active:
            zeta = restitution_to_dampratio(self.restitution, self.cfg.min_dampratio)  # [N]
            self.drawn_solref.copy_(dampratio_to_solref(zeta.unsqueeze(1), self.nominal_solref))
            if not self.gates_restitution:  # else gate_restitution writes it, step by step
                views["geom_solref"][:, self.foot_geoms] = self.drawn_solref

    def gate_restitution(self, contacts: torch.Tensor, sole_vel_z: torch.Tensor, restart: torch.Tensor) -> None:
        """PhysX's bounce rule for the next physics step (``restitution_bounce_steps`` = K): a foot that is not
        touching and comes down faster than ``bounce_threshold`` gets the restitution drawn (its touchdown
        bounces), keeps it for the first K policy steps of the contact, and gets the nominal contact otherwise.

        Args:
            contacts: [N, F] (bool) whether each foot touched at the end of the last policy step.
            sole_vel_z: [N, F] vertical velocity of each sole then (m/s, up positive).
            restart: [N] (bool) envs whose episode has just begun: their feet start afresh, not bouncing.
        """
        steps, bouncing = self.contact_steps, self.bouncing
        steps.copy_(torch.where(contacts & ~restart.unsqueeze(1), steps + 1, torch.zeros_like(steps)))
        approaching = -sole_vel_z > self.cfg.bounce_threshold
        bouncing.copy_(torch.where(contacts, bouncing & (steps <= self.cfg.restitution_bounce_steps), approaching))
        bouncing.masked_fill_(restart.unsqueeze(1), False)
        per_geom = bouncing[:, self.foot_of_geom].unsqueeze(-1)  # [N, G, 1]
        self.sim.model_views["geom_solref"][:, self.foot_geoms] = torch.where(
            per_geom, self.drawn_solref, self.nominal_solref)

    def _uniform(self, bounds: list[float], shape: tuple[int, ...]) -> torch.Tensor:
        u = torch.rand(shape, device=self.sim.device, generator=self.generator)
        return bounds[0] + (bounds[1] - bounds[0]) * u


class Pusher:
    """Velocity impulses on the base of every env, each on its own episode clock.

    Args:
        cfg: Interval and strength.
        dt: Policy step (s).
        generator: Torch generator on the sim's device.
    """

    def __init__(self, cfg: PushCfg, dt: float, generator: torch.Generator) -> None:
        self.cfg = cfg
        self.interval = max(1, round(cfg.interval_s / dt))
        self.generator = generator

    def push(self, qvel: torch.Tensor, episode_length: torch.Tensor) -> None:
        """Add a random horizontal velocity to ``qvel[:, 0:2]`` (the free joint's world-frame linear velocity,
        [N, nv], in place) of the envs whose ``episode_length`` [N] (steps) is a positive multiple of the interval."""
        due = (episode_length > 0) & (episode_length % self.interval == 0)
        kick = torch.rand(qvel.shape[0], 2, device=qvel.device, generator=self.generator) * 2 - 1
        qvel[:, 0:2] += kick * self.cfg.max_vel_xy * due.unsqueeze(1)
