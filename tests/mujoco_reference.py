"""Reference computations in plain MuJoCo (the C library), independent of tron1_env's torch code."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np

FOOT_BODIES = ("ankle_L_Link", "ankle_R_Link")


def lowest_sole_corner(mjm: mujoco.MjModel, qpos: np.ndarray, foot_bodies=FOOT_BODIES) -> np.ndarray:
    """World position [3] of the lowest point of the feet's colliding geoms (boxes or spheres) at ``qpos``
    (plain ``mj_kinematics``)."""
    data = mujoco.MjData(mjm)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(mjm, data)
    bodies = {mjm.body(name).id for name in foot_bodies}
    points = []
    for geom in range(mjm.ngeom):
        if mjm.geom_bodyid[geom] not in bodies or not mjm.geom_contype[geom] | mjm.geom_conaffinity[geom]:
            continue
        if mjm.geom_type[geom] == mujoco.mjtGeom.mjGEOM_SPHERE:
            points.append(data.geom_xpos[geom] - [0.0, 0.0, mjm.geom_size[geom][0]])
            continue
        assert mjm.geom_type[geom] == mujoco.mjtGeom.mjGEOM_BOX, mjm.geom(geom).name
        rot = data.geom_xmat[geom].reshape(3, 3)
        for signs in itertools.product((-1.0, 1.0), repeat=3):
            points.append(data.geom_xpos[geom] + rot @ (np.array(signs) * mjm.geom_size[geom]))
    points = np.array(points)
    return points[np.argmin(points[:, 2])]
