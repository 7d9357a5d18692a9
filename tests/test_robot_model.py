"""Checks of the TRON1 MJCF (resources/robots/tron1/tron1.xml) against LimX's URDF numbers.

Plain MuJoCo on CPU, fast. The expected values are copied from LimX's URDF (SF_TRON1A) so this
test does not read any reference file at run time.
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest

MODEL_PATH = Path(__file__).resolve().parents[1] / "resources" / "robots" / "tron1" / "tron1.xml"

SDK_JOINTS = [
    "abad_L_Joint", "hip_L_Joint", "knee_L_Joint", "ankle_L_Joint",
    "abad_R_Joint", "hip_R_Joint", "knee_R_Joint", "ankle_R_Joint",
]
ACTUATORS = [j.removesuffix("_Joint") for j in SDK_JOINTS]

# URDF (left side): mass, CoM, (ixx, ixy, ixz, iyy, iyz, izz) about the CoM.
# Right side: CoM y, ixy and iyz flip sign. base_Link has no side.
LINKS = {
    "base_Link": (9.585, (45.76e-3, 0.14e-3, -163.98e-3),
                  (140110.479e-6, 534.939e-6, 28184.116e-6, 110641.449e-6, -27.278e-6, 98944.542e-6)),
    "abad": (1.469, (-69.77e-3, 44.79e-3, 0.57e-3),
             (1555.384e-6, 397.78e-6, -13.10e-6, 2359.25e-6, -0.98e-6, 2080.92e-6)),
    "hip": (2.30, (-28.69e-3, -47.7e-3, -39.92e-3),
            (16937.28e-6, 1647.03e-6, -9232.53e-6, 22853.28e-6, 2202.40e-6, 9334.19e-6)),
    "knee": (1.22, (114.52e-3, 1.3e-3, -193.67e-3),
             (10938.43e-6, -7.87e-6, 5986.5e-6, 14358.12e-6, 10.11e-6, 4087.65e-6)),
    "ankle": (0.62, (10.74e-3, -0.61e-3, -33.14e-3),
              (525.46e-6, -3.51e-6, -51.36e-6, 1812.05e-6, 6.54e-6, 1973.81e-6)),
}

RANGES = {
    "abad_L_Joint": (-0.38397, 1.39626), "abad_R_Joint": (-1.39626, 0.38397),
    "hip_L_Joint": (-1.012291, 1.396263), "hip_R_Joint": (-1.396263, 1.012291),
    "knee_L_Joint": (-0.872665, 1.361357), "knee_R_Joint": (-1.361357, 0.872665),
    "ankle_L_Joint": (-1.151917, 1.570796), "ankle_R_Joint": (-1.151917, 1.570796),
}

AXES = {
    "abad_L_Joint": (1, 0, 0), "hip_L_Joint": (0, 1, 0), "knee_L_Joint": (0, -1, 0), "ankle_L_Joint": (0, -1, 0),
    "abad_R_Joint": (1, 0, 0), "hip_R_Joint": (0, -1, 0), "knee_R_Joint": (0, 1, 0), "ankle_R_Joint": (0, -1, 0),
}

FEET = {f"foot_{side}_{k}" for side in "LR" for k in range(4)}  # four sole spheres per foot
GROUND_COLLIDERS = {"base", "thigh_L", "thigh_R", "shank_L", "shank_R", *FEET}


def _expected(body: str):
    if body == "base_Link":
        return LINKS["base_Link"]
    kind, side = body.split("_")[:2]
    mass, com, (ixx, ixy, ixz, iyy, iyz, izz) = LINKS[kind]
    if side == "R":
        com = (com[0], -com[1], com[2])
        ixy, iyz = -ixy, -iyz
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return mass, com, tensor


def _tensor(values):
    ixx, ixy, ixz, iyy, iyz, izz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(MODEL_PATH))


def _with_floor() -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(MODEL_PATH))
    floor = spec.worldbody.add_geom()
    floor.name = "floor"
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [0, 0, 0.05]
    floor.contype = 0
    floor.conaffinity = 1
    return spec.compile()


def _foot_corners(model, data, side):
    """[4, 3] lowest points of the foot's four sole spheres (the bottom corners of its sole)."""
    gids = [model.geom(f"foot_{side}_{k}").id for k in range(4)]
    assert all(model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE for g in gids)
    return np.array([data.geom_xpos[g] - [0.0, 0.0, model.geom_size[g][0]] for g in gids])


def test_options(model):
    assert model.opt.timestep == pytest.approx(0.005)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL


def test_total_mass(model):
    # 20.80 kg of links + 0.01 kg IMU body
    assert model.body_subtreemass[model.body("base_Link").id] == pytest.approx(20.81, abs=0.005)
    assert model.body_mass.sum() == pytest.approx(20.8, abs=0.02)


@pytest.mark.parametrize("body", ["base_Link"] + [f"{k}_{s}_Link" for s in "LR" for k in ("abad", "hip", "knee", "ankle")])
def test_link_mass_properties(model, body):
    mass, com, tensor = _expected(body)
    if body == "base_Link":
        tensor = _tensor(tensor)
    bid = model.body(body).id
    assert model.body_mass[bid] == pytest.approx(mass, abs=1e-9)
    np.testing.assert_allclose(model.body_ipos[bid], com, atol=1e-9)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[bid])
    rot = rot.reshape(3, 3)
    rebuilt = rot @ np.diag(model.body_inertia[bid]) @ rot.T
    assert np.all(model.body_inertia[bid] > 0)
    assert np.all(np.linalg.eigvalsh(rebuilt) > 0)
    np.testing.assert_allclose(rebuilt, tensor, rtol=0, atol=1e-6 * np.abs(tensor).max())


def test_imu(model):
    assert model.body("limx_imu").mass[0] == pytest.approx(0.01)
    assert model.body_parentid[model.body("limx_imu").id] == model.body("base_Link").id
    site = model.site("imu")
    assert model.site_bodyid[site.id] == model.body("base_Link").id
    np.testing.assert_allclose(site.pos, 0.0)
    np.testing.assert_allclose(site.quat, [1, 0, 0, 0])


def test_joint_order_and_types(model):
    assert model.njnt == 9 and model.nq == 15 and model.nv == 14
    assert model.joint(0).name == "floating_base"
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert model.jnt_bodyid[0] == model.body("base_Link").id
    assert [model.joint(i).name for i in range(1, 9)] == SDK_JOINTS
    # qpos address of joint i is 7 + i in SDK order
    assert [int(model.jnt_qposadr[model.joint(j).id]) for j in SDK_JOINTS] == list(range(7, 15))
    for j in SDK_JOINTS:
        assert model.jnt_type[model.joint(j).id] == mujoco.mjtJoint.mjJNT_HINGE
        assert model.body(model.jnt_bodyid[model.joint(j).id]).name == j.replace("_Joint", "_Link")


def test_joint_axes_and_ranges(model):
    for j in SDK_JOINTS:
        jid = model.joint(j).id
        assert model.jnt_limited[jid]
        np.testing.assert_allclose(model.jnt_range[jid], RANGES[j], atol=1e-6)
        np.testing.assert_allclose(model.jnt_axis[jid], AXES[j], atol=1e-12)
        expected_friction = 0.01 if "ankle" in j else 0.0
        assert model.dof_frictionloss[model.jnt_dofadr[jid]] == pytest.approx(expected_friction)


def test_actuators(model):
    assert [model.actuator(i).name for i in range(model.nu)] == ACTUATORS
    kp = {"abad": 100, "hip": 100, "knee": 150, "ankle": 45}
    kv = {"abad": 1.5, "hip": 1.5, "knee": 1.5, "ankle": 0.8}
    for i, name in enumerate(ACTUATORS):
        kind = name.split("_")[0]
        assert model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
        assert model.joint(model.actuator_trnid[i, 0]).name == SDK_JOINTS[i]
        assert model.actuator_forcelimited[i]
        limit = 20.0 if kind == "ankle" else 80.0
        np.testing.assert_allclose(model.actuator_forcerange[i], [-limit, limit])
        assert not model.actuator_ctrllimited[i]
        assert model.actuator_gainprm[i, 0] == pytest.approx(kp[kind])
        np.testing.assert_allclose(model.actuator_biasprm[i, :3], [0, -kp[kind], -kv[kind]])


def test_sensors(model):
    feet = {"foot_L_contact": "ankle_L_Link", "foot_R_contact": "ankle_R_Link"}
    bodies = ["base_Link", "hip_L_Link", "hip_R_Link", "knee_L_Link", "knee_R_Link"]
    for name, body in feet.items():
        s = model.sensor(name)
        assert s.type[0] == mujoco.mjtSensor.mjSENS_CONTACT
        assert s.objtype[0] == mujoco.mjtObj.mjOBJ_XBODY and s.objid[0] == model.body(body).id  # subtree1
        assert s.reftype[0] == mujoco.mjtObj.mjOBJ_UNKNOWN  # no second side
        assert s.dim[0] == 4  # found + force xyz
    for body in bodies:
        s = model.sensor(f"{body}_contact")
        assert s.type[0] == mujoco.mjtSensor.mjSENS_CONTACT
        assert s.objtype[0] == mujoco.mjtObj.mjOBJ_BODY and s.objid[0] == model.body(body).id
        assert s.reftype[0] == mujoco.mjtObj.mjOBJ_UNKNOWN
        assert s.dim[0] == 1


def test_zero_pose_sole_height(model):
    data = mujoco.MjData(model)
    data.qpos[:] = 0
    data.qpos[3] = 1
    mujoco.mj_kinematics(model, data)
    for side in "LR":
        corners = _foot_corners(model, data, side)
        assert corners[:, 2].min() == pytest.approx(-0.84, abs=0.005)
        # bottom face flat and exactly 0.060 m below the ankle axis
        ankle_z = data.xanchor[model.joint(f"ankle_{side}_Joint").id][2]
        assert ankle_z - corners[:, 2].min() == pytest.approx(0.060, abs=1e-9)
        assert np.ptp(corners[:, 2]) < 1e-12


def test_home_keyframe(model):
    key = model.key("home")
    q = key.qpos[7:]
    np.testing.assert_allclose(key.ctrl, q)
    assert q[0] == q[4] == 0.0  # abad
    assert q[1] == -q[5] and q[2] == -q[6] and q[3] == q[7]  # mirror symmetric
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, key.id)
    mujoco.mj_kinematics(model, data)
    for side in "LR":
        bid = model.body(f"ankle_{side}_Link").id
        np.testing.assert_allclose(data.xmat[bid].reshape(3, 3), np.eye(3), atol=1e-9)  # sole flat
        corners = _foot_corners(model, data, side)
        assert corners[:, 2].min() == pytest.approx(0.0, abs=1e-3)  # soles on z = 0
        hip = data.xanchor[model.joint(f"hip_{side}_Joint").id]
        ankle = data.xanchor[model.joint(f"ankle_{side}_Joint").id]
        assert abs(ankle[0] - hip[0]) < 0.02  # ankle under the hip
    base_height = data.qpos[2]
    assert 0.76 <= base_height <= 0.78


def test_collision_filter(model):
    ground_contype, ground_conaffinity = 0, 1
    colliders = {
        model.geom(g).name
        for g in range(model.ngeom)
        if (model.geom_contype[g] & ground_conaffinity) or (ground_contype & model.geom_conaffinity[g])
    }
    assert colliders == GROUND_COLLIDERS
    for i in range(model.ngeom):
        for j in range(i + 1, model.ngeom):
            assert not (model.geom_contype[i] & model.geom_conaffinity[j]) and not (
                model.geom_contype[j] & model.geom_conaffinity[i]
            ), (model.geom(i).name, model.geom(j).name)
    for name in GROUND_COLLIDERS:
        g = model.geom(name)
        if name in FEET:
            assert g.condim[0] == 3 and g.priority[0] == 1
            assert g.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE and g.size[0] == pytest.approx(0.02)
            np.testing.assert_allclose(g.friction, [1.0, 0.005, 0.0001])
        else:
            assert g.condim[0] == 1


def test_sole_spheres_fill_the_sole_box(model):
    """Each sole's four spheres: their lowest points on the mesh's contact patch (z = -0.060 in the ankle frame), their
    outer extent the fitted sole box (x [-0.085, 0.105], y +-0.04, inside the mesh's +-0.041), one per corner."""
    for side in "LR":
        geoms = [model.geom(f"foot_{side}_{k}") for k in range(4)]
        pos = np.array([g.pos for g in geoms])
        radius = np.array([g.size[0] for g in geoms])
        assert {g.bodyid[0] for g in geoms} == {model.body(f"ankle_{side}_Link").id}
        np.testing.assert_allclose(pos[:, 2] - radius, -0.060, atol=1e-9)
        np.testing.assert_allclose([(pos[:, 0] - radius).min(), (pos[:, 0] + radius).max()], [-0.085, 0.105], atol=1e-9)
        np.testing.assert_allclose([(pos[:, 1] - radius).min(), (pos[:, 1] + radius).max()], [-0.04, 0.04], atol=1e-9)
        assert len({(np.sign(x), np.sign(y)) for x, y in pos[:, :2]}) == 4


def test_stands_with_static_torque_offsets_and_foot_sensors():
    """On a floor, with ctrl = home + tau_static / kp, the robot stands for 2 s and the foot
    contact sensors (no second side) carry the weight. (The equilibrium is slowly unstable at
    ankle kp 45: it tips over after ~5 s.) The sensor force is the force the foot exerts on
    the ground, in the world frame: z is negative. `found` is the number of contacts (4 per
    flat sole, one per sphere)."""
    model = _with_floor()
    data = mujoco.MjData(model)
    key = model.key("home").id
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    # static joint torques: gravity = J^T f + tau, min ||tau|| over foot wrenches f
    jacs = []
    for side in "LR":
        bid = model.body(f"ankle_{side}_Link").id
        point = data.xpos[bid] + np.array([0.01, 0.0, -0.06])
        jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jac(model, data, jacp, jacr, point, bid)
        jacs += [jacp, jacr]
    jac = np.vstack(jacs)
    grav = data.qfrc_bias.copy()
    jb, jj = jac[:, :6].T, jac[:, 6:].T
    f0 = np.linalg.lstsq(jb, grav[:6], rcond=None)[0]
    null = np.linalg.svd(jb)[2][6:].T
    f = f0 + null @ np.linalg.lstsq(jj @ null, grav[6:] - jj @ f0, rcond=None)[0]
    tau = grav[6:] - jj @ f
    ctrl = model.key_qpos[key, 7:] + tau / model.actuator_gainprm[:, 0]
    z0 = data.qpos[2]
    for _ in range(400):  # 2 s
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data)
    weight = model.body_subtreemass[model.body("base_Link").id] * -model.opt.gravity[2]
    left = data.sensor("foot_L_contact").data
    right = data.sensor("foot_R_contact").data
    assert left[0] >= 1 and right[0] >= 1
    assert -(left[3] + right[3]) == pytest.approx(weight, rel=0.02)
    assert abs(left[3] - right[3]) < 0.05 * weight
    assert z0 - data.qpos[2] < 0.01
    assert abs(2 * np.arcsin(data.qpos[5])) < 0.1  # base pitch
    for body in ["base_Link", "hip_L_Link", "hip_R_Link", "knee_L_Link", "knee_R_Link"]:
        assert data.sensor(f"{body}_contact").data[0] == 0


def test_termination_sensors_fire_on_a_fall():
    """Lying on its left side, the base and left-leg geoms touch the floor and their contact
    sensors report it (no second side needed)."""
    model = _with_floor()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    data.qpos[2] = 0.128  # base box half-width is 0.13 m
    data.qpos[3:7] = [np.cos(np.pi / 4), -np.sin(np.pi / 4), 0, 0]  # roll -90 deg: left side down
    mujoco.mj_forward(model, data)
    assert data.sensor("base_Link_contact").data[0] >= 1
    assert data.sensor("hip_R_Link_contact").data[0] == 0
    touching = {model.geom(g).name for c in data.contact[: data.ncon] for g in c.geom}
    assert "base" in touching and "floor" in touching


VISUAL_GEOMS = {f"{part}_{side}_vis" for part in ("abad", "hip", "knee", "ankle") for side in "LR"} | {
    "base_vis", "base_top_vis", "base_front_vis", "base_plate_vis"}


def test_visual_geometry_is_visual_only(model):
    """LimX's leg meshes and the modelled base: drawn (group 2), never in a contact, and the link masses are the
    URDF's (checked above) because every body's inertia is explicit."""
    visual = {model.geom(g).name for g in range(model.ngeom) if model.geom_group[g] == 2}
    assert visual == VISUAL_GEOMS
    for name in visual:
        assert model.geom(name).contype == 0 and model.geom(name).conaffinity == 0
    meshes = [model.geom(f"{part}_{side}_vis") for part in ("abad", "hip", "knee", "ankle") for side in "LR"]
    assert all(g.type == mujoco.mjtGeom.mjGEOM_MESH for g in meshes)
    assert model.nmesh == 8 and model.nmeshface < 8 * 2000  # decimated (LimX's originals: 16k-44k faces each)
    assert all(model.geom_group[g] == 3 for g in range(model.ngeom) if model.geom(g).name in GROUND_COLLIDERS)


def test_visual_geometry_changes_no_physics():
    """1 s of the robot dropped onto a floor under a random PD target walk: ``qpos`` is bit-identical with the
    visual geometry and with it stripped (as the env's simulation model is)."""
    from tron1_env.visual import strip_visual

    def floor_spec(strip: bool) -> mujoco.MjSpec:
        spec = mujoco.MjSpec.from_file(str(MODEL_PATH))
        if strip:
            strip_visual(spec)
        spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], contype=0,
                                conaffinity=1)
        return spec

    targets = np.random.default_rng(0).normal(0.0, 0.3, (200, 8))
    trajectories = []
    for strip in (False, True):
        m = floor_spec(strip).compile()
        assert (m.nmesh == 0) == strip
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
        d.qpos[2] += 0.05
        qpos, contacts = [], 0
        for step in range(200):  # 1 s
            d.ctrl[:] = m.key_ctrl[0] + targets[step]
            mujoco.mj_step(m, d)
            qpos.append(d.qpos.copy())
            contacts += d.ncon
        assert contacts > 0  # it stood on (and fell onto) the floor
        trajectories.append(np.array(qpos))
    np.testing.assert_array_equal(trajectories[0], trajectories[1])
