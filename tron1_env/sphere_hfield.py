"""A closed-form sphere-heightfield collider for MuJoCo Warp (``SimCfg.sphere_hfield_collider = "analytic"``).

MuJoCo (C and Warp) collides a geom with a heightfield prism by prism: each cell's two triangles, extruded down to
the heightfield's base, are convex solids, and every prism the geom touches gives a contact (MuJoCo Warp keeps up to
four per pair: the deepest, then the ones spread furthest from it). MuJoCo Warp 4.0.0 finds each prism's contact by
GJK/EPA (``ccd_hfield_kernel``), the rough step's largest GPU cost (docs/benchmarks.md) and the source of the wrong
riser contacts that ``tron1_env/hfield_contacts.py`` filters. For a sphere a contact has a closed form, here per
*triangle of the surface* rather than per prism (:func:`point_triangle`): a sphere whose centre is under a triangle
leaves along the triangle's normal, not through the walls between prisms (a sunk sole then sinks on: MuJoCo C does
that, and so did this module's first, prism-wise version in training, docs/rough_curriculum.md section 15), and a
triangle never pushes down. Otherwise the contacts are MuJoCo Warp's: the same triangles, contact choice, material
mixing and contact writer (its functions).

How it plugs in: before ``put_model`` the collision bits route the spheres' heightfield pairs away from MuJoCo Warp's
narrowphase (:func:`route_sphere_hfield_pairs`; spheres still meet planes and boxes there), and
:class:`SphereHfieldCollider`, run as ``Model.callback.contactfilter`` (after the narrowphase, before the constraints,
captured in the step's CUDA graph), appends their contacts: one thread per world and sphere.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import mujoco_warp as mjw
import numpy as np
import warp as wp
from mujoco_warp._src.collision_core import contact_margin_gap, contact_material_params, write_contact
from mujoco_warp._src.math import make_frame
from mujoco_warp._src.types import vec5

from tron1_env.utils.config import ConfigError

MAX_TRIANGLES = 32
"""Triangle contacts a sphere may have with one heightfield: at most 3 cells wide (checked), it spans 4 x 4 cells."""
MIN_DIST_TO_NEXT_CONTACT = 1.0e-3  # as MuJoCo Warp's selection: a contact this close to a chosen one is a duplicate

_vec_triangles = wp.types.vector(length=MAX_TRIANGLES, dtype=float)
_mat_triangles = wp.types.matrix(shape=(MAX_TRIANGLES, 3), dtype=float)


@wp.func
def closest_on_triangle(p: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3) -> wp.vec3:
    """The point of triangle ``abc`` closest to ``p`` (Ericson, Real-Time Collision Detection, 5.1.5)."""
    ab = b - a
    ac = c - a
    ap = p - a
    d1 = wp.dot(ab, ap)
    d2 = wp.dot(ac, ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return a
    bp = p - b
    d3 = wp.dot(ab, bp)
    d4 = wp.dot(ac, bp)
    if d3 >= 0.0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        return a + ab * (d1 / (d1 - d3))
    cp = p - c
    d5 = wp.dot(ab, cp)
    d6 = wp.dot(ac, cp)
    if d6 >= 0.0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        return a + ac * (d2 / (d2 - d6))
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))
    denom = 1.0 / (va + vb + vc)
    return a + ab * (vb * denom) + ac * (vc * denom)


@wp.func
def point_triangle(p: wp.vec3, t0: wp.vec3, t1: wp.vec3, t2: wp.vec3):
    """Signed distance from ``p`` to the heightfield surface triangle ``t0 t1 t2`` and the unit normal that pushes
    ``p`` out, in the heightfield's frame: where ``p`` lies over the triangle and below it, minus its depth under the
    triangle's plane, with the triangle's upward normal; elsewhere the distance to the triangle's closest point and
    the direction from that point to ``p``. A normal that points down is no contact of this triangle (``p`` is under
    the surface beside it, where a neighbouring triangle holds it): distance 1e10."""
    up = wp.normalize(wp.cross(t1 - t0, t2 - t0))
    if up[2] < 0.0:
        up = -up
    height = wp.dot(up, p - t0)
    # over the triangle: p's xy inside its xy projection (the same side of all three edges)
    e0 = (t1[0] - t0[0]) * (p[1] - t0[1]) - (t1[1] - t0[1]) * (p[0] - t0[0])
    e1 = (t2[0] - t1[0]) * (p[1] - t1[1]) - (t2[1] - t1[1]) * (p[0] - t1[0])
    e2 = (t0[0] - t2[0]) * (p[1] - t2[1]) - (t0[1] - t2[1]) * (p[0] - t2[0])
    over = (e0 >= 0.0 and e1 >= 0.0 and e2 >= 0.0) or (e0 <= 0.0 and e1 <= 0.0 and e2 <= 0.0)
    if over and height <= 0.0:
        return height, up
    q = closest_on_triangle(p, t0, t1, t2)
    distance = wp.length(p - q)
    if distance < 1.0e-12:
        return 0.0, up
    normal = (p - q) / distance
    if normal[2] < 0.0:
        return 1.0e10, up
    return distance, normal


@wp.func
def cells_within(p: wp.vec3, reach: float, size: wp.vec4, nrow: int, ncol: int):
    """``(cmin, cmax, rmin, rmax)``: the heightfield cells whose xy lies within ``reach`` of ``p`` (heightfield
    frame), clamped to the grid."""
    dx = 2.0 * size[0] / float(ncol - 1)
    dy = 2.0 * size[1] / float(nrow - 1)
    cmin = wp.max(0, int(wp.floor((p[0] - reach + size[0]) / dx)))
    cmax = wp.min(ncol - 2, int(wp.floor((p[0] + reach + size[0]) / dx)))
    rmin = wp.max(0, int(wp.floor((p[1] - reach + size[1]) / dy)))
    rmax = wp.min(nrow - 2, int(wp.floor((p[1] + reach + size[1]) / dy)))
    return cmin, cmax, rmin, rmax


@wp.func
def cell_corners(c: int, r: int, size: wp.vec4, nrow: int, ncol: int, adr: int, hfield_data: wp.array(dtype=float)):
    """``(v00, v10, v01, v11)``: the corners of cell (column ``c``, row ``r``) in the heightfield's frame. MuJoCo
    splits the cell into the triangles ``v00 v10 v11`` and ``v00 v01 v11``."""
    dx = 2.0 * size[0] / float(ncol - 1)
    dy = 2.0 * size[1] / float(nrow - 1)
    x0 = float(c) * dx - size[0]
    y0 = float(r) * dy - size[1]
    v00 = wp.vec3(x0, y0, hfield_data[adr + r * ncol + c] * size[2])
    v10 = wp.vec3(x0 + dx, y0, hfield_data[adr + r * ncol + c + 1] * size[2])
    v01 = wp.vec3(x0, y0 + dy, hfield_data[adr + (r + 1) * ncol + c] * size[2])
    v11 = wp.vec3(x0 + dx, y0 + dy, hfield_data[adr + (r + 1) * ncol + c + 1] * size[2])
    return v00, v10, v01, v11


@wp.kernel
def _sphere_hfield_contacts(
    spheres: wp.array(dtype=int),
    hfields: wp.array(dtype=int),
    # Model:
    geom_condim: wp.array(dtype=int),
    geom_priority: wp.array(dtype=int),
    geom_solmix: wp.array2d(dtype=float),
    geom_solref: wp.array2d(dtype=wp.vec2),
    geom_solimp: wp.array2d(dtype=vec5),
    geom_friction: wp.array2d(dtype=wp.vec3),
    geom_adhesion: wp.array2d(dtype=float),
    geom_margin: wp.array2d(dtype=float),
    geom_gap: wp.array2d(dtype=float),
    geom_dataid: wp.array2d(dtype=int),
    geom_size: wp.array2d(dtype=wp.vec3),
    hfield_size: wp.array(dtype=wp.vec4),
    hfield_nrow: wp.array(dtype=int),
    hfield_ncol: wp.array(dtype=int),
    hfield_adr: wp.array(dtype=int),
    hfield_data: wp.array(dtype=float),
    pair_dim: wp.array(dtype=int),
    pair_solref: wp.array2d(dtype=wp.vec2),
    pair_solreffriction: wp.array2d(dtype=wp.vec2),
    pair_solimp: wp.array2d(dtype=vec5),
    pair_margin: wp.array2d(dtype=float),
    pair_gap: wp.array2d(dtype=float),
    pair_adhesion: wp.array2d(dtype=float),
    pair_friction: wp.array2d(dtype=vec5),
    # Data in:
    geom_xpos: wp.array2d(dtype=wp.vec3),
    geom_xmat: wp.array2d(dtype=wp.mat33),
    naconmax: int,
    # Data out:
    contact_dist: wp.array(dtype=float),
    contact_pos: wp.array(dtype=wp.vec3),
    contact_frame: wp.array(dtype=wp.mat33),
    contact_includemargin: wp.array(dtype=float),
    contact_friction: wp.array(dtype=vec5),
    contact_solref: wp.array(dtype=wp.vec2),
    contact_solreffriction: wp.array(dtype=wp.vec2),
    contact_solimp: wp.array(dtype=vec5),
    contact_dim: wp.array(dtype=int),
    contact_geom: wp.array(dtype=wp.vec2i),
    contact_efc_address: wp.array2d(dtype=int),
    contact_worldid: wp.array(dtype=int),
    contact_type: wp.array(dtype=int),
    contact_geomcollisionid: wp.array(dtype=int),
    contact_adhesion: wp.array(dtype=float),
    nacon: wp.array(dtype=int),
):
    world, k = wp.tid()
    sphere = spheres[k]
    centre = geom_xpos[world, sphere]
    radius = geom_size[world % geom_size.shape[0], sphere][0]
    for i in range(hfields.shape[0]):
        hfield = hfields[i]
        geoms = wp.vec2i(hfield, sphere)  # MuJoCo's order: the lower geom type first, the normal points to geom 1
        margin, gap = contact_margin_gap(geom_margin, geom_gap, pair_margin, pair_gap, geoms, -1, world)
        reach = radius + margin + gap
        hf_pos = geom_xpos[world, hfield]
        hf_mat = geom_xmat[world, hfield]
        p = wp.transpose(hf_mat) @ (centre - hf_pos)
        dataid = geom_dataid[world % geom_dataid.shape[0], hfield]
        size = hfield_size[dataid]
        if wp.abs(p[0]) > size[0] + reach or wp.abs(p[1]) > size[1] + reach:
            continue
        if p[2] - reach > size[2] or p[2] + reach < -size[3]:
            continue
        nrow = hfield_nrow[dataid]
        ncol = hfield_ncol[dataid]
        adr = hfield_adr[dataid]
        cmin, cmax, rmin, rmax = cells_within(p, reach, size, nrow, ncol)
        dists = _vec_triangles()
        points = _mat_triangles()
        normals = _mat_triangles()
        count = int(0)
        deepest = int(-1)
        for r in range(rmin, rmax + 1):
            for c in range(cmin, cmax + 1):
                v00, v10, v01, v11 = cell_corners(c, r, size, nrow, ncol, adr, hfield_data)
                for half in range(2):
                    t1 = v10
                    if half == 1:
                        t1 = v01
                    if wp.max(wp.max(v00[2], v11[2]), t1[2]) < p[2] - reach:
                        continue
                    signed, normal = point_triangle(p, v00, t1, v11)
                    dist = signed - radius
                    if dist >= margin + gap or count >= MAX_TRIANGLES:
                        continue
                    point = p - normal * (0.5 * (signed + radius))  # midway between the two surfaces
                    dists[count] = dist
                    for j in range(3):
                        points[count, j] = point[j]
                        normals[count, j] = normal[j]
                    if deepest < 0 or dist < dists[deepest]:
                        deepest = count
                    count += 1
        if count == 0:
            continue
        condim, friction, solref, solreffriction, solimp, adhesion = contact_material_params(
            geom_condim, geom_priority, geom_solmix, geom_solref, geom_solimp, geom_friction, geom_adhesion,
            pair_dim, pair_solref, pair_solreffriction, pair_solimp, pair_adhesion, pair_friction, geoms, -1, world,
        )  # fmt: skip
        # MuJoCo Warp's choice of at most four: the deepest, the one furthest from it, the one furthest from the
        # line of those two, the one furthest from the triangle's other sides.
        chosen = wp.vec4i(deepest, -1, -1, -1)
        base = wp.vec3(points[deepest, 0], points[deepest, 1], points[deepest, 2])
        up = wp.vec3(normals[deepest, 0], normals[deepest, 1], normals[deepest, 2])
        for slot in range(1, 4):
            best = int(-1)
            best_score = float(MIN_DIST_TO_NEXT_CONTACT)
            for j in range(count):
                if j == chosen[0] or j == chosen[1] or j == chosen[2]:
                    continue
                q = wp.vec3(points[j, 0], points[j, 1], points[j, 2])
                score = float(0.0)
                if slot == 1:
                    score = wp.length(q - base)
                else:
                    p1 = wp.vec3(points[chosen[1], 0], points[chosen[1], 1], points[chosen[1], 2])
                    if slot == 2:
                        score = wp.abs(wp.dot(q - base, wp.cross(up, base - p1)))
                    else:
                        p2 = wp.vec3(points[chosen[2], 0], points[chosen[2], 1], points[chosen[2], 2])
                        score = wp.abs(wp.dot(q - base, wp.cross(up, base - p2)))
                        score += wp.abs(wp.dot(p1 - q, wp.cross(up, p1 - p2)))
                if score > best_score:
                    best = j
                    best_score = score
            if best < 0:
                break
            chosen[slot] = best
        for slot in range(4):
            j = chosen[slot]
            if j < 0:
                break
            point = wp.vec3(points[j, 0], points[j, 1], points[j, 2])
            normal = wp.vec3(normals[j, 0], normals[j, 1], normals[j, 2])
            write_contact(
                naconmax, slot, dists[j], hf_mat @ point + hf_pos, make_frame(hf_mat @ normal), margin, gap, condim,
                friction, solref, solreffriction, solimp, adhesion, geoms, wp.vec2i(-1, -1), world,
                contact_dist, contact_pos, contact_frame, contact_includemargin, contact_friction, contact_solref,
                contact_solreffriction, contact_solimp, contact_dim, contact_geom, contact_efc_address,
                contact_worldid, contact_type, contact_geomcollisionid, contact_adhesion, nacon,
            )  # fmt: skip


def collides(mjm: mujoco.MjModel, g1: int, g2: int) -> bool:
    """Whether MuJoCo's collision bits (``contype`` / ``conaffinity``) let geoms ``g1`` and ``g2`` collide."""
    return bool((mjm.geom_contype[g1] & mjm.geom_conaffinity[g2]) or (mjm.geom_contype[g2] & mjm.geom_conaffinity[g1]))


def route_sphere_hfield_pairs(mjm: mujoco.MjModel) -> tuple[list[int], list[int]]:
    """Change ``mjm``'s collision bits so that MuJoCo Warp skips every sphere-heightfield pair and keeps every other
    pair; return the spheres and heightfields of the skipped pairs, for :class:`SphereHfieldCollider`.

    The heightfields get a bit that no geom used (as their only ``conaffinity``, and no ``contype``), and every
    non-sphere geom that collided with them gets it in its ``contype``. Needs one such bit free, the same bits on
    every heightfield, no explicit ``<pair>`` with a heightfield, and spheres at most three cells of any heightfield
    wide; otherwise a :class:`~tron1_env.config.ConfigError` says which.
    """
    geom_type = mjm.geom_type
    hfields = [g for g in range(mjm.ngeom) if geom_type[g] == mujoco.mjtGeom.mjGEOM_HFIELD]
    if not hfields:
        return [], []
    bits = {(int(mjm.geom_contype[g]), int(mjm.geom_conaffinity[g])) for g in hfields}
    if len(bits) > 1:
        raise ConfigError(f"sim.sphere_hfield_collider 'analytic' needs the same contype/conaffinity on every "
                          f"heightfield geom, got {sorted(bits)}")
    if mjm.npair and (np.isin(mjm.pair_geom1, hfields) | np.isin(mjm.pair_geom2, hfields)).any():
        raise ConfigError("sim.sphere_hfield_collider 'analytic' does not support explicit <pair>s with a heightfield")
    used = int(np.bitwise_or.reduce(np.concatenate([mjm.geom_contype, mjm.geom_conaffinity])))
    free = [1 << b for b in range(31) if not used & (1 << b)]
    if not free:
        raise ConfigError("sim.sphere_hfield_collider 'analytic' needs one collision bit that no geom uses")
    touching = [g for g in range(mjm.ngeom) if g not in hfields and collides(mjm, g, hfields[0])]
    spheres = [g for g in touching if geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
    rest = [g for g in touching if g not in spheres]
    size, ncol, nrow = mjm.hfield_size, mjm.hfield_ncol, mjm.hfield_nrow
    cell = min(min(2 * size[k][0] / (ncol[k] - 1), 2 * size[k][1] / (nrow[k] - 1)) for k in mjm.geom_dataid[hfields])
    hfield_reach = max(mjm.geom_margin[h] + mjm.geom_gap[h] for h in hfields)
    for g in spheres:
        width = 2 * (mjm.geom_size[g][0] + mjm.geom_margin[g] + mjm.geom_gap[g] + hfield_reach)
        if width > 3 * cell:
            raise ConfigError(f"sim.sphere_hfield_collider 'analytic': sphere geom {g} is {width:.3f} m wide, more "
                              f"than three heightfield cells ({cell:.3f} m each)")
    for g in hfields:
        mjm.geom_contype[g], mjm.geom_conaffinity[g] = 0, free[0]
    for g in rest:
        mjm.geom_contype[g] |= free[0]
    return spheres, hfields


@dataclass
class SphereHfieldCollider:
    """Appends the contacts of ``spheres`` with ``hfields`` (geom ids) to MuJoCo Warp's contact buffer; for
    ``Model.callback.contactfilter``, on a model whose bits :func:`route_sphere_hfield_pairs` changed."""

    spheres: wp.array
    hfields: wp.array

    def __call__(self, m: mjw.Model, d: mjw.Data) -> None:
        wp.launch(
            _sphere_hfield_contacts,
            dim=(d.nworld, self.spheres.shape[0]),
            inputs=[self.spheres, self.hfields, m.geom_condim, m.geom_priority, m.geom_solmix, m.geom_solref,
                    m.geom_solimp, m.geom_friction, m.geom_adhesion, m.geom_margin, m.geom_gap, m.geom_dataid,
                    m.geom_size, m.hfield_size, m.hfield_nrow, m.hfield_ncol, m.hfield_adr, m.hfield_data, m.pair_dim,
                    m.pair_solref, m.pair_solreffriction, m.pair_solimp, m.pair_margin, m.pair_gap, m.pair_adhesion,
                    m.pair_friction, d.geom_xpos, d.geom_xmat, d.naconmax],
            outputs=[d.contact.dist, d.contact.pos, d.contact.frame, d.contact.includemargin, d.contact.friction,
                     d.contact.solref, d.contact.solreffriction, d.contact.solimp, d.contact.dim, d.contact.geom,
                     d.contact.efc_address, d.contact.worldid, d.contact.type, d.contact.geomcollisionid,
                     d.contact.adhesion, d.nacon],
        )
