"""A contact filter for MuJoCo Warp's heightfield collisions (``SimCfg.drop_downward_hfield_contacts``).

MuJoCo Warp 4.0.0's sphere-heightfield collider (``ccd_hfield_kernel``: GJK/EPA per heightfield prism) gives some
spheres in the inside corner at the foot of a riser a contact whose normal points *down*, centimetres deep, which
pulls the sphere into the ground. MuJoCo C gives none on the same scenes (docs/terrain.md, "Downward contacts at the
foot of a riser"). The surface of a heightfield is the graph of a function, so every true contact normal on it
points up (out of the solid, towards the other geom): a normal pointing down is never right. This filter, run by
MuJoCo Warp between its narrowphase and the constraint assembly (``Model.callback.contactfilter``), takes such
contacts out of the constraint solver; contact sensors skip them too (they read a contact's force through its
constraint rows). It is one kernel launch per physics step, captured in the step's CUDA graph with the rest.
"""

from __future__ import annotations

import mujoco
import mujoco_warp as mjw
import warp as wp

_HFIELD = int(mujoco.mjtGeom.mjGEOM_HFIELD)
_CONSTRAINT = 1  # mujoco_warp ContactType.CONSTRAINT (its Contact.type bit for "goes to the solver")


@wp.kernel
def _drop_downward_hfield_contacts(
    geom_type: wp.array(dtype=int),
    nacon: wp.array(dtype=int),
    contact_geom: wp.array(dtype=wp.vec2i),
    contact_frame: wp.array(dtype=wp.mat33),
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
    if geom_type[geoms[0]] == _HFIELD:
        up = contact_frame[cid][0, 2]
    elif geom_type[geoms[1]] == _HFIELD:
        up = -contact_frame[cid][0, 2]
    else:
        return
    if up < 0.0:
        contact_type[cid] = contact_type[cid] & ~_CONSTRAINT


def drop_downward_hfield_contacts(m: mjw.Model, d: mjw.Data) -> None:
    """``Model.callback.contactfilter``: contacts with a heightfield whose normal points down leave the solver."""
    wp.launch(
        _drop_downward_hfield_contacts,
        dim=d.naconmax,
        inputs=[m.geom_type, d.nacon, d.contact.geom, d.contact.frame],
        outputs=[d.contact.type],
    )
