"""A contact filter for MuJoCo Warp's heightfield collisions (``SimCfg.drop_downward_hfield_contacts`` and
``SimCfg.drop_too_deep_hfield_contacts``).

MuJoCo Warp 4.0.0's sphere-heightfield collider (``ccd_hfield_kernel``: GJK/EPA per heightfield prism) makes two
kinds of contact at stair risers that MuJoCo C never makes on the same scenes (docs/terrain.md, "Wrong contacts
at stair risers"):

- *downward*: in the inside corner at the foot of a riser, a contact whose normal points down, centimetres deep,
  which pulls the sphere into the ground. The surface of a heightfield is the graph of a function, so every true
  contact normal on it points up (out of the solid): a normal pointing down is never right.
- *too deep*: on a riser's ramp, or under a sole sphere pressed into a tread, a contact as deep as the riser is
  high, which throws the sphere up. A sphere is never deeper in the solid (nor in any one prism of it) than its
  radius plus the depth of its centre below the surface point straight above it, a point outside the solid: the
  radius alone when its centre is above the ground.

The filter runs in MuJoCo Warp between its narrowphase and the constraint assembly (``Model.callback.contactfilter``),
one kernel launch per physics step, captured in the step's CUDA graph. It takes downward contacts and, for a sphere
whose centre is above the ground, too-deep ones out of the constraint solver (contact sensors skip them too: they
read a contact's force through its constraint rows). A too-deep contact of a sphere whose centre is inside the solid
keeps its normal, with its depth clamped to the bound, so that the sunk sphere keeps its support.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import mujoco_warp as mjw
import warp as wp

_HFIELD = int(mujoco.mjtGeom.mjGEOM_HFIELD)
_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)
CONSTRAINT_BIT = 1  # mujoco_warp's ContactType.CONSTRAINT (not exported): the Contact.type bit "goes to the solver"


@wp.func
def _hfield_height(
    data: wp.array(dtype=float), adr: int, nrow: int, ncol: int, size: wp.vec4, x: float, y: float
) -> float:
    """MuJoCo's heightfield surface at (x, y) of the heightfield's frame (each cell split along its (0,0)-(1,1)
    diagonal, as ``tron1_env.terrain.sample_heights``); -1e10 outside the heightfield."""
    u = (x + size[0]) * float(ncol - 1) / (2.0 * size[0])
    v = (y + size[1]) * float(nrow - 1) / (2.0 * size[1])
    if u < 0.0 or v < 0.0 or u > float(ncol - 1) or v > float(nrow - 1):
        return -1.0e10
    c = wp.min(int(wp.floor(u)), ncol - 2)
    r = wp.min(int(wp.floor(v)), nrow - 2)
    fx = u - float(c)
    fy = v - float(r)
    h00 = data[adr + r * ncol + c]
    h10 = data[adr + r * ncol + c + 1]
    h01 = data[adr + (r + 1) * ncol + c]
    h11 = data[adr + (r + 1) * ncol + c + 1]
    z = float(0.0)
    if fx >= fy:
        z = h00 + fx * (h10 - h00) + fy * (h11 - h10)
    else:
        z = h00 + fy * (h01 - h00) + fx * (h11 - h01)
    return z * size[2]


@wp.kernel
def _filter_hfield_contacts(
    drop_downward: bool,
    drop_too_deep: bool,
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
    nacon: wp.array(dtype=int),
    contact_geom: wp.array(dtype=wp.vec2i),
    contact_frame: wp.array(dtype=wp.mat33),
    contact_worldid: wp.array(dtype=int),
    contact_dist: wp.array(dtype=float),
    contact_type: wp.array(dtype=int),
):
    cid = wp.tid()
    if cid >= nacon[0]:
        return
    geoms = contact_geom[cid]
    if geoms[0] < 0 or geoms[1] < 0:  # flex contacts
        return
    # The contact normal (row 0 of the frame) points from geom 0 to geom 1: "up" is away from the heightfield.
    up = float(0.0)
    hfield = int(0)
    other = int(0)
    if geom_type[geoms[0]] == _HFIELD:
        up = contact_frame[cid][0, 2]
        hfield = geoms[0]
        other = geoms[1]
    elif geom_type[geoms[1]] == _HFIELD:
        up = -contact_frame[cid][0, 2]
        hfield = geoms[1]
        other = geoms[0]
    else:
        return
    drop = drop_downward and up < 0.0
    if drop_too_deep and not drop and geom_type[other] == _SPHERE:
        world = contact_worldid[cid]
        radius = geom_size[world % geom_size.shape[0], other][0]
        if -contact_dist[cid] > radius:
            dataid = geom_dataid[world % geom_dataid.shape[0], hfield]
            centre = wp.transpose(geom_xmat[world, hfield]) @ (geom_xpos[world, other] - geom_xpos[world, hfield])
            ground = _hfield_height(hfield_data, hfield_adr[dataid], hfield_nrow[dataid], hfield_ncol[dataid],
                                    hfield_size[dataid], centre[0], centre[1])
            sunk = ground - centre[2]  # ground is -1e10 off the heightfield
            if sunk > 0.0:  # the centre is inside the solid: the contact keeps its normal, at most this deep
                contact_dist[cid] = wp.max(contact_dist[cid], -(radius + sunk))
            else:
                drop = True
    if drop:
        contact_type[cid] = contact_type[cid] & ~CONSTRAINT_BIT


@dataclass(frozen=True)
class HfieldContactFilter:
    """A ``Model.callback.contactfilter`` that takes the chosen kinds of wrong heightfield contact out of the
    solver, or clamps a sunk sphere's too-deep contact (see the module docstring)."""

    drop_downward: bool = True
    drop_too_deep: bool = True

    def __call__(self, m: mjw.Model, d: mjw.Data) -> None:
        wp.launch(
            _filter_hfield_contacts,
            dim=d.naconmax,
            inputs=[self.drop_downward, self.drop_too_deep, m.geom_type, m.geom_dataid, m.geom_size, m.hfield_size,
                    m.hfield_nrow, m.hfield_ncol, m.hfield_adr, m.hfield_data, d.geom_xpos, d.geom_xmat, d.nacon,
                    d.contact.geom, d.contact.frame, d.contact.worldid],
            outputs=[d.contact.dist, d.contact.type],
        )
