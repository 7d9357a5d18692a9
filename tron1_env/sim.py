"""A thin layer over MuJoCo Warp: N independent worlds of one model, seen from torch without copies.

Solver choices (``SimCfg`` defaults), for speed and stability at 200 Hz:
- ``implicitfast`` integrates the position actuators' damping implicitly, so the PD gains (kd up to 1.5 on
  ~0.02 kg m^2 of reflected inertia) stay stable at dt = 5 ms, and costs no more than Euler here.
- a ``pyramidal`` friction cone gives linear constraint rows that the Newton solver handles cheaply;
  10 Newton iterations with 20 line-search steps converge for a biped on the ground (mjlab's settings); on a
  plane 5 do nearly as well (tron1_flat's setting).
- contact buffers are sized to what the robot can touch: only the two box feet (4 contacts each against a
  plane) plus the few fall-detecting geoms collide with the ground, and only with the ground. ``njmax``
  is a strict per-world cap in MuJoCo Warp (rows past it are silently dropped), so every step the
  overflow bitmask is read on the device and the env reports the number of worlds that overflowed.
"""

from __future__ import annotations

import contextlib
import copy
import gc
import warnings

import mujoco
import mujoco_warp as mjw
import torch
import warp as wp

from tron1_env.config import SimCfg
from tron1_env.ground_touch import GroundTouch
from tron1_env.hfield_contacts import HfieldContactFilter
from tron1_env.sphere_hfield import SphereHfieldCollider, collides, route_sphere_hfield_pairs
from tron1_env.utils.device import resolve_device

# Model fields MuJoCo Warp derives from masses, inertias and CoMs: per-world (batched) wherever body_mass,
# body_inertia or body_ipos are, so that ``set_const`` writes each world's own values.
MASS_DERIVED_FIELDS = ("body_subtreemass", "body_invweight0", "dof_invweight0", "actuator_acc0")

# Overflows that mean lost physics. Iteration limits only mean a not fully converged solve.
PHYSICS_OVERFLOWS = int(mjw.OverflowType.ALL & ~(mjw.OverflowType.ITERATIONS | mjw.OverflowType.LS_ITERATIONS))

_INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
_CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
_SOLVERS = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG}


def apply_sim_options(mjm: mujoco.MjModel, cfg: SimCfg) -> None:
    """Write the solver settings of ``cfg`` into a host model before it is put on the device."""
    mjm.opt.timestep = cfg.dt
    mjm.opt.integrator = _INTEGRATORS[cfg.integrator]
    mjm.opt.cone = _CONES[cfg.cone]
    mjm.opt.solver = _SOLVERS[cfg.solver]
    mjm.opt.iterations = cfg.iterations
    mjm.opt.ls_iterations = cfg.ls_iterations


class ContactCallbacks(list):
    """Several ``Model.callback.contactfilter`` callables, run in order (the analytic collider, then the filter)."""

    def __call__(self, m: mjw.Model, d: mjw.Data) -> None:
        for callback in self:
            callback(m, d)


class Simulation:
    """``num_envs`` MuJoCo Warp worlds with torch views of their state and of per-world model fields.

    Every tensor attribute shares memory with a Warp array: writing into it (in place) changes the simulation,
    and the simulation's updates are visible without a copy. Shapes use N = num_envs.

    Args:
        mjm: The compiled host model (solver options are taken from ``cfg``).
        num_envs: Number of worlds N.
        device: Torch device, ``"cpu"``, ``"cuda"``, ``"cuda:k"`` or a ``torch.device``.
        cfg: Physics settings.
        per_world_fields: Model fields given a leading N dimension, so they can differ per world
            (e.g. ``actuator_gainprm`` for per-env PD gains); see :attr:`model_views`.
        touch_geoms: Geoms that only have to detect the ground (:mod:`tron1_env.ground_touch`): they collide with
            nothing, and :attr:`ground_touch` [N] (int32) is 1 where one of them touches it after a :meth:`step`.
    """

    def __init__(
        self,
        mjm: mujoco.MjModel,
        num_envs: int,
        device: str | torch.device,
        cfg: SimCfg,
        per_world_fields: tuple[str, ...] = (),
        touch_geoms: tuple[int, ...] = (),
    ) -> None:
        wp.init()
        wp.config.log_level = wp.LOG_WARNING
        self.cfg = cfg
        self.num_envs = num_envs
        self.device = resolve_device(device)
        self.wp_device = wp.device_from_torch(self.device)
        self.mjm = mjm
        apply_sim_options(mjm, cfg)
        device_mjm, spheres, hfields, grounds = mjm, [], [], []
        if cfg.sphere_hfield_collider == "analytic" or touch_geoms:
            device_mjm = copy.deepcopy(mjm)  # the host model keeps its bits (MuJoCo C, renderers)
        if touch_geoms:
            others = [g for g in range(mjm.ngeom) if g not in touch_geoms]
            grounds = [g for g in others if any(collides(mjm, t, g) for t in touch_geoms)]
            device_mjm.geom_contype[list(touch_geoms)] = 0
            device_mjm.geom_conaffinity[list(touch_geoms)] = 0
        if cfg.sphere_hfield_collider == "analytic":
            spheres, hfields = route_sphere_hfield_pairs(device_mjm)
        with wp.ScopedDevice(self.wp_device):
            self.model = mjw.put_model(device_mjm, batch_sizes={name: num_envs for name in per_world_fields})
            self.model.opt.warn_overflow = PHYSICS_OVERFLOWS
            callbacks = []
            if spheres:
                callbacks.append(SphereHfieldCollider(wp.array(spheres, dtype=int), wp.array(hfields, dtype=int)))
            has_hfield = (mjm.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD).any()
            if has_hfield and (cfg.drop_downward_hfield_contacts or cfg.drop_too_deep_hfield_contacts):
                drops = (cfg.drop_downward_hfield_contacts, cfg.drop_too_deep_hfield_contacts)
                callbacks.append(HfieldContactFilter(*drops))
            if callbacks:
                self.model.callback.contactfilter = callbacks[0] if len(callbacks) == 1 else ContactCallbacks(callbacks)
            self.data = mjw.make_data(mjm, nworld=num_envs, nconmax=cfg.nconmax, njmax=cfg.njmax)
            self._ground_touch = GroundTouch(mjm, list(touch_geoms), grounds, num_envs) if touch_geoms else None
        d = self.data
        self.qpos = wp.to_torch(d.qpos)  # [N, nq]
        self.qvel = wp.to_torch(d.qvel)  # [N, nv]
        self.qacc = wp.to_torch(d.qacc)  # [N, nv]
        self.ctrl = wp.to_torch(d.ctrl)  # [N, nu]
        self.actuator_force = wp.to_torch(d.actuator_force)  # [N, nu]
        self.xpos = wp.to_torch(d.xpos)  # [N, nbody, 3]
        self.xquat = wp.to_torch(d.xquat)  # [N, nbody, 4] (w, x, y, z)
        self.xmat = wp.to_torch(d.xmat)  # [N, nbody, 3, 3]
        self.geom_xpos = wp.to_torch(d.geom_xpos)  # [N, ngeom, 3]
        self.geom_xmat = wp.to_torch(d.geom_xmat)  # [N, ngeom, 3, 3]
        self.cvel = wp.to_torch(d.cvel)  # [N, nbody, 6] (angular, linear) at subtree_com of the root
        self.subtree_com = wp.to_torch(d.subtree_com)  # [N, nbody, 3]
        self.xfrc_applied = wp.to_torch(d.xfrc_applied)  # [N, nbody, 6] (force, torque) in world frame
        self.sensordata = wp.to_torch(d.sensordata)  # [N, nsensordata]
        self.overflow = wp.to_torch(d.overflow)  # [N] int bitmask, sticky until the world is reset
        self.ground_touch = wp.to_torch(self._ground_touch.touch) if self._ground_touch is not None else None  # [N]
        self.model_views = {name: wp.to_torch(getattr(self.model, name)) for name in per_world_fields}
        self._reset_mask = torch.zeros(num_envs, dtype=torch.bool, device=self.device)
        self._reset_mask_wp = wp.from_torch(self._reset_mask)
        self._graph = None
        self._set_const_flag = torch.zeros(1, dtype=torch.int32, device=self.device)
        self._set_const_flag_wp = wp.from_torch(self._set_const_flag)
        self._set_const_graph = None
        self.set_const_mode: str | None = None
        if self.device.type == "cuda":
            self._wp_stream = wp.get_stream(self.wp_device)
            self._wp_stream_torch = wp.stream_to_torch(self._wp_stream)

    # ---------------------------------------------------------------------------------------------------
    def step(self) -> None:
        """Advance every world by ``cfg.decimation`` physics steps (one policy step)."""
        with self._on_warp():
            if self._graph is not None:
                wp.capture_launch(self._graph)
            else:
                self._substeps()  # the first call also compiles and loads every kernel
                if self.device.type == "cuda" and self.cfg.graph_capture:
                    self._graph = self._capture(self._substeps)

    def reset(self, mask: torch.Tensor) -> None:
        """Reset the worlds where ``mask`` [N] (bool) is true to the model defaults (qpos0, zero velocity,
        cleared warm start, forces and overflow flags); the caller then writes the new state in place.
        Derived quantities (poses, sensors) of those worlds are refreshed by the next :meth:`step`."""
        self._reset_mask.copy_(mask)
        with self._on_warp():
            mjw.reset_data(self.model, self.data, reset=self._reset_mask_wp)

    def kinematics(self) -> None:
        """Recompute body and geom poses (``xpos``, ``xmat``, ``geom_xpos``, ``geom_xmat``) from ``qpos``."""
        with self._on_warp():
            mjw.kinematics(self.model, self.data)

    def forward(self) -> None:
        """Recompute derived quantities (kinematics, sensors) of the current state of every world."""
        with self._on_warp():
            mjw.forward(self.model, self.data)

    def set_const(self, when: torch.Tensor | None = None) -> None:
        """Recompute the constants MuJoCo Warp derives from masses, inertias and CoMs (``body_subtreemass``,
        ``body_invweight0``, ``dof_invweight0``, ``actuator_acc0``, ...) in every world, after per-world
        ``body_mass`` / ``body_inertia`` / ``body_ipos`` were written in place (``mjw.set_const``, all groups).
        The derived fields must be per-world as well (``MASS_DERIVED_FIELDS``), or every world writes slot 0.

        ``when``: optional bool scalar on the device; the update runs only where it is true. How it runs is
        picked at the first call (:attr:`set_const_mode`): ``"eager"`` (CPU, or graph capture off) reads
        ``when`` on the host; on CUDA, ``"conditional_graph"`` replays one captured graph whose body a
        conditional node runs only if ``when`` holds, with no host synchronisation; where the driver cannot
        build that, ``"graph"`` replays it unconditionally (recomputing unchanged constants is harmless), and
        where no graph can be captured it runs eagerly.
        """
        if self.set_const_mode is None:
            self.set_const_mode = self._prepare_set_const()
        if self.set_const_mode == "eager":
            if when is None or bool(when):
                with self._on_warp():
                    mjw.set_const(self.model, self.data)
            return
        if when is None:
            self._set_const_flag.fill_(1)
        else:
            self._set_const_flag.copy_(when)
        with self._on_warp():
            wp.capture_launch(self._set_const_graph)

    def _prepare_set_const(self, prefer: str = "conditional_graph") -> str:
        """Load the kernels of ``mjw.set_const`` (one eager run) and capture its graph; returns the mode."""
        if self.device.type != "cuda" or not self.cfg.graph_capture or prefer == "eager":
            return "eager"

        def launch() -> None:
            mjw.set_const(self.model, self.data)

        with self._on_warp():
            launch()
            if prefer == "conditional_graph":
                try:
                    self._set_const_graph = self._capture(
                        lambda: wp.capture_if(self._set_const_flag_wp, on_true=launch)
                    )
                    return "conditional_graph"
                except Exception as error:  # noqa: BLE001 - any capture failure falls back to the plain graph
                    warnings.warn(f"set_const: no conditional CUDA graph ({error}); replaying an unconditional one.")
            try:
                self._set_const_graph = self._capture(launch)
            except Exception as error:  # noqa: BLE001 - last resort: eager launches after a host-side check
                warnings.warn(f"set_const: no CUDA graph ({error}); running it eagerly.")
                return "eager"
        return "graph"

    def update_ground_touch(self) -> None:
        """Test the ``touch_geoms`` against the ground on the current geom poses (:attr:`ground_touch`); a
        :meth:`step` does it itself."""
        if self._ground_touch is not None:
            with self._on_warp():
                self._ground_touch(self.model, self.data)

    def physics_overflow(self) -> torch.Tensor:
        """[N] bool: worlds whose contact or constraint buffers overflowed since their last reset."""
        return (self.overflow & PHYSICS_OVERFLOWS) != 0

    # ---------------------------------------------------------------------------------------------------
    @contextlib.contextmanager
    def _on_warp(self):
        """Run Warp launches on this device, ordered after pending torch work and before later torch work.

        Warp has its own CUDA stream; stream waits order the two without blocking the host.
        """
        cuda = self.device.type == "cuda"
        if cuda:
            self._wp_stream_torch.wait_stream(torch.cuda.current_stream(self.device))
        with wp.ScopedDevice(self.wp_device):
            yield
        if cuda:
            torch.cuda.current_stream(self.device).wait_stream(self._wp_stream_torch)

    def _substeps(self) -> None:
        # Only the last substep's sensor readings are ever read (each mj_step overwrites sensordata, and sensors do
        # not feed back into the dynamics), so the sensor pipeline runs in that substep alone; MuJoCo Warp reads the
        # flag on the host, so a captured graph holds the skipped launches as skipped.
        opt = self.model.opt
        flags = opt.disableflags
        try:
            for substep in range(self.cfg.decimation):
                last = substep == self.cfg.decimation - 1
                opt.disableflags = flags if last else flags | mjw.DisableBit.SENSOR
                mjw.step(self.model, self.data)
        finally:
            opt.disableflags = flags
        if self._ground_touch is not None:  # on the poses the sensors read: the last substep's, before integrating
            self._ground_touch(self.model, self.data)
        # mj_step computes positions before integrating: refresh body poses and velocities so that they
        # belong to the final qpos/qvel (sensors keep the last substep's contact forces).
        mjw.kinematics(self.model, self.data)
        mjw.com_pos(self.model, self.data)
        mjw.com_vel(self.model, self.data)

    def _capture(self, launches):
        """A CUDA graph of the Warp launches that ``launches()`` makes."""
        gc_was_enabled = gc.isenabled()
        gc.disable()  # a collection during capture could free arrays the graph records
        try:
            with wp.ScopedCapture(device=self.wp_device) as capture:
                launches()
        finally:
            if gc_was_enabled:
                gc.enable()
        return capture.graph
