"""Ground touch of the fall-detecting geoms without MuJoCo collisions (``termination.body_contact: probes``).

A touch of the base, thigh or shank with the ground ends the episode (``robot.termination_contact_sensors``), so
those geoms' contacts never steer a robot that keeps walking: they only have to be *detected*. As colliding geoms
they cost MuJoCo Warp a GJK/EPA heightfield collision per pair and physics substep (``[hfield-capsule]`` and
``[hfield-box]``: 0.89 ms of the rough step's 5.4 ms of GPU work on an H100, docs/benchmarks.md). Here they collide
with nothing, and one kernel at the end of each policy step, in the physics graph, tests them against the ground:

- each geom is a set of probe spheres in its frame (:func:`probe_spheres`): a capsule a chain of spheres of its
  radius at most one radius apart along its axis (the chain's surface dips at most 0.134 radii between two spheres),
  a box the points of a grid over its faces at most ``BOX_PROBE_SPACING`` apart (radius 0), a sphere itself;
- a probe touches a heightfield when its centre is closer than its radius to the heightfield's surface triangles
  (:func:`~tron1_env.sphere_hfield.point_triangle`, the analytic collider's distance), and a plane or a box (the
  terrain's flat border pieces) when its centre is closer than its radius to it or inside it;
- one thread per world and geom skips every ground geom that its probes cannot reach (a sphere around the geom's
  centre: most of the map's tiles), then tests its probes against the rest;
- ``touch[world]`` is 1 where any probe of the world touches: what the contact sensors' "found" says, on the same
  poses (the last substep's, before its integration), with no contact forces in the step where the touch begins
  (the episode ends there).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import warp as wp

from tron1_env.sphere_hfield import cell_corners, cells_within, point_triangle
from tron1_env.utils.config import ConfigError

BOX_PROBE_SPACING = 0.05
"""Largest gap between a box's probe points (m): a ground edge can reach that far into a face between them."""

_HFIELD = int(mujoco.mjtGeom.mjGEOM_HFIELD)
_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)
_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)


def probe_spheres(mjm: mujoco.MjModel, geom: int) -> tuple[np.ndarray, np.ndarray]:
    """``(centres [P, 3] in the geom's frame, radii [P])`` that stand for geom ``geom`` (see the module docstring)."""
    kind, size = int(mjm.geom_type[geom]), mjm.geom_size[geom]
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.zeros((1, 3)), np.array([size[0]])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        radius, half = float(size[0]), float(size[1])
        z = np.linspace(-half, half, math.ceil(2 * half / radius) + 1)
        return np.stack([np.zeros_like(z), np.zeros_like(z), z], axis=1), np.full(len(z), radius)
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        axes = [np.linspace(-h, h, math.ceil(2 * h / BOX_PROBE_SPACING) + 1) for h in size]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        on_face = (np.isclose(np.abs(grid), size)).any(axis=1)
        return grid[on_face], np.zeros(int(on_face.sum()))
    name = mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_GEOM, geom) or f"#{geom}"
    raise ConfigError(f"termination.body_contact 'probes': geom {name} is a {mujoco.mjtGeom(kind).name}; "
                      "the probes stand for spheres, capsules and boxes only (use 'sensors').")


@wp.func
def _hfield_clearance(
    p: wp.vec3, radius: float, size: wp.vec4, nrow: int, ncol: int, adr: int, hfield_data: wp.array(dtype=float)
) -> float:
    """Distance from a sphere (centre ``p`` in the heightfield's frame) to the heightfield's surface, negative
    inside; 1e10 where no triangle is within its radius."""
    clearance = float(1.0e10)
    if wp.abs(p[0]) > size[0] + radius or wp.abs(p[1]) > size[1] + radius or p[2] - radius > size[2]:
        return clearance
    cmin, cmax, rmin, rmax = cells_within(p, radius, size, nrow, ncol)
    for r in range(rmin, rmax + 1):
        for c in range(cmin, cmax + 1):
            v00, v10, v01, v11 = cell_corners(c, r, size, nrow, ncol, adr, hfield_data)
            for half in range(2):
                t1 = v10
                if half == 1:
                    t1 = v01
                if wp.max(wp.max(v00[2], v11[2]), t1[2]) < p[2] - radius:
                    continue
                signed, normal = point_triangle(p, v00, t1, v11)
                clearance = wp.min(clearance, signed - radius)
    return clearance


@wp.func
def _box_clearance(p: wp.vec3, radius: float, half: wp.vec3) -> float:
    """Distance from a sphere (centre ``p`` in the box's frame) to a box of half sizes ``half``, negative inside."""
    q = wp.vec3(wp.abs(p[0]) - half[0], wp.abs(p[1]) - half[1], wp.abs(p[2]) - half[2])
    outside = wp.length(wp.vec3(wp.max(q[0], 0.0), wp.max(q[1], 0.0), wp.max(q[2], 0.0)))
    return outside + wp.min(wp.max(q[0], wp.max(q[1], q[2])), 0.0) - radius


@wp.kernel
def _ground_touch(
    geoms: wp.array(dtype=int),
    geom_reach: wp.array(dtype=float),
    first_probe: wp.array(dtype=int),
    probe_centre: wp.array(dtype=wp.vec3),
    probe_radius: wp.array(dtype=float),
    grounds: wp.array(dtype=int),
    geom_type: wp.array(dtype=int),
    geom_dataid: wp.array2d(dtype=int),
    geom_size: wp.array2d(dtype=wp.vec3),
    hfield_size: wp.array(dtype=wp.vec4),
    hfield_nrow: wp.array(dtype=int),
    hfield_ncol: wp.array(dtype=int),
    hfield_adr: wp.array(dtype=int),
    hfield_data: wp.array(dtype=float),
    geom_xpos: wp.array2d(dtype=wp.vec3),
    geom_xmat: wp.array2d(dtype=wp.mat33),
    touch: wp.array(dtype=int),
):
    world, j = wp.tid()  # one thread per world and watched geom: its probes lie within geom_reach of its centre
    geom = geoms[j]
    geom_pos = geom_xpos[world, geom]
    geom_mat = geom_xmat[world, geom]
    reach = geom_reach[j]
    for i in range(grounds.shape[0]):
        ground = grounds[i]
        ground_pos = geom_xpos[world, ground]
        ground_mat = geom_xmat[world, ground]
        q = wp.transpose(ground_mat) @ (geom_pos - ground_pos)
        kind = geom_type[ground]
        half = geom_size[world % geom_size.shape[0], ground]
        dataid = geom_dataid[world % geom_dataid.shape[0], ground]
        size = wp.vec4(0.0)
        if kind == _HFIELD:
            size = hfield_size[dataid]
        # Skip a ground that no probe can reach (most of the map's tiles).
        if kind == _PLANE and q[2] - reach >= 0.0:
            continue
        if kind == _BOX and _box_clearance(q, reach, half) >= 0.0:
            continue
        if kind == _HFIELD and (wp.abs(q[0]) > size[0] + reach or wp.abs(q[1]) > size[1] + reach
                                or q[2] - reach > size[2]):
            continue
        for k in range(first_probe[j], first_probe[j + 1]):
            radius = probe_radius[k]
            p = wp.transpose(ground_mat) @ (geom_pos + geom_mat @ probe_centre[k] - ground_pos)
            clearance = float(1.0e10)
            if kind == _PLANE:
                clearance = p[2] - radius
            elif kind == _BOX:
                clearance = _box_clearance(p, radius, half)
            else:
                clearance = _hfield_clearance(p, radius, size, hfield_nrow[dataid], hfield_ncol[dataid],
                                              hfield_adr[dataid], hfield_data)
            if clearance < 0.0:
                touch[world] = 1
                return


class GroundTouch:
    """Probes of ``geoms`` against the ground geoms ``grounds`` (heightfields, planes, boxes); :meth:`__call__` writes
    ``touch`` [nworld] (int32: 1 where a probe touches)."""

    def __init__(self, mjm: mujoco.MjModel, geoms: list[int], grounds: list[int], nworld: int):
        for g in grounds:
            if int(mjm.geom_type[g]) not in (_HFIELD, _PLANE, _BOX):
                raise ConfigError(f"termination.body_contact 'probes': the ground geom #{g} is a "
                                  f"{mujoco.mjtGeom(int(mjm.geom_type[g])).name}, not a heightfield, plane or box.")
        spheres = [probe_spheres(mjm, g) for g in geoms]
        self.geoms = wp.array(geoms, dtype=int)
        self.reach = wp.array([float((np.linalg.norm(c, axis=1) + r).max()) for c, r in spheres], dtype=float)
        self.first_probe = wp.array(np.cumsum([0] + [len(r) for _, r in spheres]), dtype=int)
        self.centre = wp.array(np.concatenate([c for c, _ in spheres]).astype(np.float32), dtype=wp.vec3)
        self.radius = wp.array(np.concatenate([r for _, r in spheres]).astype(np.float32), dtype=float)
        self.grounds = wp.array(grounds, dtype=int)
        self.touch = wp.zeros(nworld, dtype=int)

    def __call__(self, m, d) -> None:
        self.touch.zero_()
        wp.launch(
            _ground_touch,
            dim=(d.nworld, self.geoms.shape[0]),
            inputs=[self.geoms, self.reach, self.first_probe, self.centre, self.radius, self.grounds, m.geom_type,
                    m.geom_dataid, m.geom_size, m.hfield_size, m.hfield_nrow, m.hfield_ncol, m.hfield_adr,
                    m.hfield_data, d.geom_xpos, d.geom_xmat],
            outputs=[self.touch],
        )
