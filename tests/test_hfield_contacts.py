"""The heightfield contact filter (tron1_env/hfield_contacts.py): spheres resting against stair risers, MuJoCo Warp
with and without the filter against MuJoCo C. Warp's CPU device, one world of 300 free spheres."""

from __future__ import annotations

import mujoco
import mujoco_warp as mjw
import numpy as np
import pytest
import torch
import warp as wp

from tron1_env.config import RobotCfg, SimCfg
from tron1_env.hfield_contacts import CONSTRAINT_BIT, HfieldContactFilter, _hfield_height
from tron1_env.legged_robot import REPO_ROOT
from tron1_env.sim import Simulation
from tron1_env.sphere_hfield import SphereHfieldCollider, route_sphere_hfield_pairs
from tron1_env.terrain import Terrain, TerrainCfg
from tron1_env.utils.config import ConfigError

RADIUS = mujoco.MjModel.from_xml_path(str(REPO_ROOT / RobotCfg().mjcf)).geom("foot_L_0").size[0]  # the soles' radius
DEPTH, NUM = 1e-3, 300  # the deepest point of each sphere is DEPTH into the ground


def stairs() -> Terrain:
    """Two levels of stairs up on 4 m tiles: 0.05 and 0.14 m risers."""
    return Terrain(TerrainCfg(type="heightfield", tile_size=4.0, num_levels=2, num_cols=1, border=1.0,
                              types=["stairs_up"], proportions=[1.0], platform_size=1.0, seed=0))


_ANGLES = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
RING = np.stack([np.cos(_ANGLES), np.sin(_ANGLES)], axis=1)  # [24, 2] unit circle


def ground_at(sampler, xy: np.ndarray) -> np.ndarray:
    """Terrain height at ``xy`` [..., 2]."""
    return sampler.sample(torch.as_tensor(xy, dtype=torch.float64)).numpy()


def beside_a_riser(sampler, xy: np.ndarray) -> np.ndarray:
    """[...] whether the ground within 3 cm of each point ``xy`` [..., 2] spans at least 5 cm of height."""
    return np.ptp(ground_at(sampler, xy[..., None, :] + 0.03 * RING), axis=-1) >= 0.05


def spheres_at_risers(terrain: Terrain, rng: np.random.Generator) -> np.ndarray:
    """[NUM, 3] centres of spheres within 3 cm of a riser of the level-1 tile, each touching the ground DEPTH deep at
    its deepest point (the highest ground under the sphere, sampled on rings)."""
    sampler, t = terrain.sampler("cpu"), terrain.cfg.tile_size
    centres = []
    while len(centres) < NUM:
        xy = np.array([t + rng.uniform(0.3, t - 0.3), rng.uniform(0.3, t - 0.3)])
        if not beside_a_riser(sampler, xy):
            continue
        top = -np.inf
        for rho in np.linspace(0.0, RADIUS - DEPTH, 9):
            ground = ground_at(sampler, xy + rho * RING)
            top = max(top, (ground + np.sqrt((RADIUS - DEPTH) ** 2 - rho**2)).max())
        centres.append([*xy, top])
    return np.array(centres)


def sphere_scene(terrain: Terrain, centres: np.ndarray) -> mujoco.MjModel:
    """The terrain and one free sphere of the soles' radius at each of ``centres`` [K, 3] (bodies 1..K)."""
    spec = mujoco.MjSpec()
    terrain.add_to_spec(spec)
    for k, c in enumerate(centres):
        body = spec.worldbody.add_body(name=f"s{k}", pos=[float(v) for v in c])
        body.add_freejoint()
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[RADIUS, 0, 0], contype=1, conaffinity=0)
    return spec.compile()


@pytest.fixture(scope="module")
def scene() -> mujoco.MjModel:
    terrain = stairs()
    return sphere_scene(terrain, spheres_at_risers(terrain, np.random.default_rng(0)))


def warp_forward(mjm: mujoco.MjModel, contact_filter, num: int = NUM) -> dict[str, np.ndarray]:
    with wp.ScopedDevice("cpu"):
        m = mjw.put_model(mjm)
        m.callback.contactfilter = contact_filter
        d = mjw.make_data(mjm, nworld=1, nconmax=20 * num, njmax=100 * num)
        mjw.forward(m, d)
    n = int(d.nacon.numpy()[0])
    geom = d.contact.geom.numpy()[:n]
    up = d.contact.frame.numpy()[:n, 0, 2] * np.where(mjm.geom_type[geom[:, 0]] == mujoco.mjtGeom.mjGEOM_HFIELD, 1, -1)
    sphere = mjm.geom_bodyid[geom.max(axis=1)] - 1
    return {"up": up, "sphere": sphere, "in_solver": (d.contact.type.numpy()[:n] & CONSTRAINT_BIT) > 0,
            "depth": -d.contact.dist.numpy()[:n], "qacc": d.qacc.numpy()[0].reshape(num, 6)[:, :3]}


def test_wrong_heightfield_contacts_leave_the_solver(scene):
    c = mujoco.MjData(scene)
    mujoco.mj_forward(scene, c)
    normals_up = np.array([con.frame[2] for con in c.contact[: c.ncon]])
    assert (normals_up >= 0).all(), "MuJoCo C: no contact normal on a heightfield points down"
    qacc_c = c.qacc.reshape(NUM, 6)[:, :3]
    off_c = lambda warp: np.linalg.norm(warp["qacc"] - qacc_c, axis=1)  # noqa: E731

    # Plain MuJoCo Warp: some spheres are pulled into the ground (downward contacts), some thrown up (contacts
    # deeper than the radius). If a MuJoCo Warp upgrade fixes its collider, this fails: then the filter may no longer
    # be needed (docs/terrain.md).
    plain = warp_forward(scene, None)
    pulled = np.unique(plain["sphere"][plain["up"] < 0])
    assert len(pulled) >= 3, f"only {len(pulled)} spheres with a downward contact in plain MuJoCo Warp"
    assert (plain["qacc"][pulled, 2] < qacc_c[pulled, 2] - 20.0).mean() > 0.5
    assert (off_c(plain) > 20.0).sum() > len(pulled)  # the too-deep ones besides

    downward = warp_forward(scene, HfieldContactFilter(drop_too_deep=False))
    np.testing.assert_array_equal(downward["in_solver"], downward["up"] >= 0)  # exactly the downward ones dropped
    np.testing.assert_allclose(downward["up"], plain["up"])  # the same contacts: the collider is untouched
    assert off_c(downward)[pulled].max() < 3.0  # from more than 20 m/s^2

    both = warp_forward(scene, HfieldContactFilter())
    assert not both["in_solver"][both["up"] < 0].any()
    # With both kinds gone, every sphere accelerates like MuJoCo C's.
    assert off_c(both).max() < 5.0, np.sort(off_c(both))[-5:]
    assert np.median(off_c(both)) < 1e-2


def test_simulation_installs_the_filter_on_heightfields_only(scene):
    """With MuJoCo Warp's own sphere-heightfield collider, the filter is the only callback, and only on heightfields."""
    def callback(mjm, **options):
        cfg = SimCfg(sphere_hfield_collider="mujoco_warp", **options)
        return Simulation(mjm, 1, "cpu", cfg).model.callback.contactfilter

    assert callback(scene) == HfieldContactFilter(True, True)
    assert callback(scene, drop_too_deep_hfield_contacts=False) == HfieldContactFilter(True, False)
    assert callback(scene, drop_downward_hfield_contacts=False, drop_too_deep_hfield_contacts=False) is None
    plane = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom type='plane' size='1 1 1'/></worldbody></mujoco>")
    assert callback(plane) is None
    assert Simulation(plane, 1, "cpu", SimCfg()).model.callback.contactfilter is None  # the analytic default too


_HFIELD_TYPE = int(mujoco.mjtGeom.mjGEOM_HFIELD)


@wp.kernel
def _ground_under(
    geom_type: wp.array(dtype=int),
    geom_dataid: wp.array2d(dtype=int),
    geom_xpos: wp.array2d(dtype=wp.vec3),
    hfield_size: wp.array(dtype=wp.vec4),
    hfield_nrow: wp.array(dtype=int),
    hfield_ncol: wp.array(dtype=int),
    hfield_adr: wp.array(dtype=int),
    hfield_data: wp.array(dtype=float),
    points: wp.array(dtype=wp.vec2),
    heights: wp.array(dtype=float),
):
    """The filter's ``_hfield_height`` at each point, in world coordinates: the highest heightfield geom under it."""
    i = wp.tid()
    best = float(-1.0e10)
    for g in range(geom_type.shape[0]):
        if geom_type[g] == _HFIELD_TYPE:
            k = geom_dataid[0, g]
            p = geom_xpos[0, g]
            z = _hfield_height(hfield_data, hfield_adr[k], hfield_nrow[k], hfield_ncol[k], hfield_size[k],
                               points[i][0] - p[0], points[i][1] - p[1])
            if z > -1.0e9:
                best = wp.max(best, z + p[2])
    heights[i] = best


def test_filter_ground_height_is_the_terrain_height():
    """``_hfield_height`` (the filter's "is the centre above the ground") against ``Terrain.sampler`` on every
    heightfield chunk of a map with all terrain types, at random points and at cell corners."""
    terrain = Terrain(TerrainCfg(type="heightfield", tile_size=4.0, num_levels=3, num_cols=6, border=1.0, seed=0))
    spec = mujoco.MjSpec()
    terrain.add_to_spec(spec)
    mjm = spec.compile()
    assert (mjm.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD).sum() >= 2  # more than one chunk is exercised
    x0, x1, y0, y1 = terrain.bounds
    rng = np.random.default_rng(1)
    random = rng.uniform([x0, y0], [x1, y1], size=(20000, 2))
    corners = terrain.origin_xy + terrain.cell_size * rng.integers(0, terrain.heights.shape, size=(2000, 2))
    points = np.concatenate([random, corners]).astype(np.float32)
    with wp.ScopedDevice("cpu"):
        m = mjw.put_model(mjm)
        d = mjw.make_data(mjm)
        mjw.kinematics(m, d)
        out = wp.zeros(len(points), dtype=float)
        wp.launch(_ground_under, dim=len(points), inputs=[m.geom_type, m.geom_dataid, d.geom_xpos, m.hfield_size,
                  m.hfield_nrow, m.hfield_ncol, m.hfield_adr, m.hfield_data, wp.array(points, dtype=wp.vec2)],
                  outputs=[out])
    warp_heights = out.numpy()
    expected = ground_at(terrain.sampler("cpu"), points)
    on_hfield = warp_heights > -1e9  # the rest lies on the flat chunks (boxes)
    assert on_hfield.mean() > 0.5
    np.testing.assert_allclose(warp_heights[on_hfield], expected[on_hfield], atol=2e-5)


def sunk_spheres_beside_risers() -> tuple[mujoco.MjModel, int]:
    """The stairs and up to NUM spheres whose centres are 3 mm under the surface within 3 cm of a riser (a sole
    pressed into a tread by a landing); and their number."""
    terrain, rng = stairs(), np.random.default_rng(2)
    sampler, t = terrain.sampler("cpu"), terrain.cfg.tile_size
    xy = np.stack([t + rng.uniform(0.3, t - 0.3, 4000), rng.uniform(0.3, t - 0.3, 4000)], axis=1)
    xy = xy[beside_a_riser(sampler, xy)][:NUM]
    return sphere_scene(terrain, np.column_stack([xy, ground_at(sampler, xy) - 0.003])), len(xy)


def test_sunk_spheres_keep_their_support_at_most_as_deep_as_possible():
    """Spheres whose centre is 3 mm inside the solid near the risers (a sole pressed into a tread by a landing):
    plain MuJoCo Warp makes some contacts far deeper than possible (the radius plus the centre's depth below the
    surface straight above it); the filter keeps those contacts, clamped to that bound, so the sphere keeps its
    support."""
    mjm, num = sunk_spheres_beside_risers()
    bound = RADIUS + 0.003
    plain = warp_forward(mjm, None, num=num)
    assert (plain["depth"] > bound + 0.01).sum() >= 3, "plain MuJoCo Warp no longer makes too-deep contacts here"
    both = warp_forward(mjm, HfieldContactFilter(), num=num)
    kept = both["in_solver"] & (both["up"] > 0.5)
    assert (both["depth"][both["in_solver"]] <= bound + 1e-5).all()
    # Every sphere that plain MuJoCo Warp supported from below is still supported.
    assert set(plain["sphere"][plain["up"] > 0.5]) <= set(both["sphere"][kept])


# ---- the analytic sphere-heightfield collider (tron1_env/sphere_hfield.py) -----------------------------------------
def analytic_forward(mjm: mujoco.MjModel, num: int = NUM) -> dict[str, np.ndarray]:
    """``warp_forward`` with the analytic collider making the sphere-heightfield contacts (no filter)."""
    sim = Simulation(mjm, 1, "cpu", SimCfg(sphere_hfield_collider="analytic", drop_downward_hfield_contacts=False,
                                          drop_too_deep_hfield_contacts=False, nconmax=20 * num, njmax=100 * num))
    with wp.ScopedDevice("cpu"):
        mjw.forward(sim.model, sim.data)
    d = sim.data
    n = int(d.nacon.numpy()[0])
    geom = d.contact.geom.numpy()[:n]
    assert (mjm.geom_type[geom[:, 0]] == mujoco.mjtGeom.mjGEOM_HFIELD).all()  # (heightfield, sphere) pairs only
    return {"up": d.contact.frame.numpy()[:n, 0, 2], "sphere": mjm.geom_bodyid[geom[:, 1]] - 1,
            "depth": -d.contact.dist.numpy()[:n], "qacc": d.qacc.numpy()[0].reshape(num, 6)[:, :3]}


def test_analytic_collider_matches_mujoco_c_at_risers(scene):
    """Spheres touching the ground 1 mm deep beside stair risers: every sphere accelerates like MuJoCo C's, closer
    than MuJoCo Warp's own collider with both filters (max 2.6 m/s^2 off), with no normal pointing down."""
    c = mujoco.MjData(scene)
    mujoco.mj_forward(scene, c)
    analytic = analytic_forward(scene)
    off = np.linalg.norm(analytic["qacc"] - c.qacc.reshape(NUM, 6)[:, :3], axis=1)
    assert off.max() < 1.0, np.sort(off)[-5:]
    assert np.median(off) < 1e-2
    assert (analytic["up"] >= 0).all()
    assert set(analytic["sphere"]) == set(range(NUM))  # every sphere touches
    assert (analytic["depth"] < 3 * DEPTH).all()  # about as deep as placed (placed by sampled rings; up to 2.1 mm)


def test_analytic_collider_holds_a_sunk_sphere_up():
    """A sphere whose centre is 3 mm under the surface beside a riser (a sole pressed into a tread): it is pushed
    out through the surface, up, never sideways by the walls between the heightfield's prisms (MuJoCo C's prism
    contacts do that, and in training the feet then sank until the shanks touched the ground)."""
    mjm, num = sunk_spheres_beside_risers()
    analytic = analytic_forward(mjm, num)
    assert (analytic["up"] >= 0).all()
    assert len(np.unique(analytic["sphere"][analytic["up"] > 0.2])) == num  # up, or up a ~75-degree riser ramp
    assert (analytic["depth"] <= RADIUS + 0.003 + 1e-4).all()
    assert (analytic["qacc"][:, 2] > 0).all()  # pushed up, out of the ground


def test_simulation_routes_only_the_sphere_heightfield_pairs(scene):
    """With the analytic collider MuJoCo Warp's narrowphase no longer sees a sphere-heightfield pair, still sees every
    other pair, and the host model (MuJoCo C's, the renderers') keeps its bits."""
    spec = mujoco.MjSpec()
    terrain = stairs()
    terrain.add_to_spec(spec)
    body = spec.worldbody.add_body(pos=[terrain.cfg.tile_size * 1.5, 1.0, 1.0])
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.02, 0.1, 0], contype=1, conaffinity=0)
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[RADIUS, 0, 0], pos=[0, 0, -0.2], contype=1, conaffinity=0)
    mjm = spec.compile()
    contype, conaffinity = mjm.geom_contype.copy(), mjm.geom_conaffinity.copy()
    sim = Simulation(mjm, 1, "cpu", SimCfg())  # the analytic collider is the default
    np.testing.assert_array_equal(sim.mjm.geom_contype, contype)
    np.testing.assert_array_equal(sim.mjm.geom_conaffinity, conaffinity)
    collider, contact_filter = sim.model.callback.contactfilter
    assert isinstance(collider, SphereHfieldCollider) and contact_filter == HfieldContactFilter()
    hfields = set(np.flatnonzero(mjm.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD))
    capsule, sphere = mjm.ngeom - 2, mjm.ngeom - 1
    assert set(collider.hfields.numpy()) == hfields and list(collider.spheres.numpy()) == [sphere]
    pairs = {tuple(p) for p in sim.model.nxn_geom_pair_filtered.numpy()}
    assert {(h, capsule) for h in hfields} <= pairs  # the capsule still meets every heightfield in MuJoCo Warp
    boxes = set(np.flatnonzero(mjm.geom_type == mujoco.mjtGeom.mjGEOM_BOX))
    assert boxes and {(b, sphere) for b in boxes} <= pairs  # and the sphere every flat chunk
    assert not {(h, sphere) for h in hfields} & pairs

    routed = scene.__copy__()
    spheres, hfields = route_sphere_hfield_pairs(routed)
    assert len(spheres) == NUM
    with wp.ScopedDevice("cpu"):
        m = mjw.put_model(routed)
        d = mjw.make_data(routed, nworld=1, nconmax=20 * NUM, njmax=100 * NUM)
        mjw.forward(m, d)
    assert int(d.nacon.numpy()[0]) == 0  # MuJoCo Warp alone now makes none of the spheres' contacts


def test_analytic_collider_refuses_spheres_wider_than_three_cells(scene):
    wide = scene.__copy__()
    sphere = int(np.flatnonzero(wide.geom_type == mujoco.mjtGeom.mjGEOM_SPHERE)[0])
    wide.geom_size[sphere, 0] = 0.1  # 0.2 m across, the cells are 0.05 m
    with pytest.raises(ConfigError, match=f"sphere geom {sphere} is 0.200 m wide"):
        route_sphere_hfield_pairs(wide)
