"""Reference computations in plain MuJoCo (the C library), independent of tron1_env's torch code."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np


def lowest_sole_corner(mjm: mujoco.MjModel, qpos: np.ndarray, foot_geoms=("foot_L", "foot_R")) -> np.ndarray:
    """World position [3] of the lowest corner of the foot box geoms at ``qpos`` (plain ``mj_kinematics``)."""
    data = mujoco.MjData(mjm)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(mjm, data)
    corners = []
    for name in foot_geoms:
        geom = mjm.geom(name).id
        rot = data.geom_xmat[geom].reshape(3, 3)
        for signs in itertools.product((-1.0, 1.0), repeat=3):
            corners.append(data.geom_xpos[geom] + rot @ (np.array(signs) * mjm.geom_size[geom]))
    corners = np.array(corners)
    return corners[np.argmin(corners[:, 2])]
