"""Visual-only geometry: geoms that are only drawn, and a model for the simulation without them.

A geom is visual only when it takes part in no contact (``contype == conaffinity == 0``) and lies in a visual group
(:data:`VISUAL_GROUPS`); ``resources/robots/tron1/tron1.xml`` puts LimX's meshes there. Bodies carry explicit
``<inertial>`` elements, so such geoms change no physics; :func:`strip_visual` removes them (and the meshes only they
used) so that the simulation's model, and MuJoCo Warp's copy of it, carry no mesh data at all.
"""

from __future__ import annotations

import mujoco

VISUAL_GROUPS = (1, 2)


def is_visual(geom: mujoco.MjsGeom) -> bool:
    """Whether ``geom`` only renders: no contacts and a visual group."""
    return geom.contype == 0 and geom.conaffinity == 0 and geom.group in VISUAL_GROUPS


def strip_visual(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """Delete ``spec``'s visual-only geoms, then the meshes no remaining geom uses; returns ``spec``."""
    for geom in [g for g in spec.geoms if is_visual(g)]:
        spec.delete(geom)
    used = {g.meshname for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH}
    for mesh in [m for m in spec.meshes if m.name not in used]:
        spec.delete(mesh)
    return spec
