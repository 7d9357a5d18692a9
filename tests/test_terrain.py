"""Terrain generator (tron1_env/terrain.py): geometry measured on the generated heights, the torch height
lookup against MuJoCo's own rays and contacts, spawn platforms, the registry and the curriculum helpers.

Plain MuJoCo and torch on CPU, small maps (4 m tiles), a few seconds in all.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest
import torch

from tron1_env.terrain import (
    TERRAIN_TYPES,
    Terrain,
    TerrainCfg,
    assign_tiles,
    commanded_distance_moves,
    curriculum_moves,
    register_terrain_type,
    spawn_positions,
    tile_grid,
    update_levels,
)

TYPES = ["rough", "slope_up", "slope_down", "stairs_up", "stairs_down", "obstacles"]
H = 0.05  # horizontal scale of the small map


def small_cfg(**overrides) -> TerrainCfg:
    kw = dict(
        type="heightfield",
        tile_size=4.0,
        num_levels=4,
        num_cols=len(TYPES),
        border=1.0,
        horizontal_scale=H,
        types=list(TYPES),
        proportions=[1.0] * len(TYPES),
        platform_size=1.0,
        rough_platform_size=1.0,
        seed=3,
    )
    kw.update(overrides)
    return TerrainCfg(**kw)


@pytest.fixture(scope="module")
def terrain() -> Terrain:
    return Terrain(small_cfg())


def compile_terrain(terrain: Terrain):
    spec = mujoco.MjSpec()
    terrain.add_to_spec(spec)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d


@pytest.fixture(scope="module")
def model_data(terrain):
    return compile_terrain(terrain)


def col_of(terrain: Terrain, name: str) -> int:
    return terrain.tile_types.index(name)


def d_of(level: int, num_levels: int = 4) -> float:
    return level / num_levels


def ray_heights(m, d, xy: np.ndarray, z0: float = 10.0) -> np.ndarray:
    """MuJoCo's terrain height under each point: mj_ray straight down."""
    out = np.empty(len(xy))
    gid = np.zeros(1, np.int32)
    down = np.array([0.0, 0.0, -1.0])
    for k, (x, y) in enumerate(xy):
        dist = mujoco.mj_ray(m, d, np.array([x, y, z0]), down, None, 1, -1, gid)
        assert dist >= 0, f"ray at ({x}, {y}) missed the terrain"
        out[k] = z0 - dist
    return out


def sample64(terrain: Terrain, xy: np.ndarray) -> np.ndarray:
    return terrain.sampler("cpu").sample(torch.as_tensor(xy, dtype=torch.float64)).numpy()


# ----------------------------------------------------------------------------------------------------
# Layout
# ----------------------------------------------------------------------------------------------------
def test_layout(terrain):
    cfg = terrain.cfg
    n = round(cfg.tile_size / H)
    b = round(cfg.border / H)
    assert terrain.heights.dtype == np.float32
    assert terrain.heights.shape == (2 * b + cfg.num_levels * n + 1, 2 * b + cfg.num_cols * n + 1)
    assert terrain.tile_types == TYPES
    assert terrain.env_origins.shape == (cfg.num_levels, cfg.num_cols, 3)
    for level in range(cfg.num_levels):
        for col in range(cfg.num_cols):
            x, y, z = terrain.env_origins[level, col]
            assert x == pytest.approx((level + 0.5) * cfg.tile_size)
            assert y == pytest.approx((col + 0.5) * cfg.tile_size)
            assert z == terrain.tile(level, col)[n // 2, n // 2]
    # the border is flat at 0
    assert np.all(terrain.heights[:b] == 0) and np.all(terrain.heights[-b:] == 0)
    assert np.all(terrain.heights[:, :b] == 0) and np.all(terrain.heights[:, -b:] == 0)


def test_column_assignment():
    cfg = TerrainCfg(
        num_cols=20,
        types=["flat", "rough", "stairs_up", "stairs_down", "obstacles"],
        proportions=[0.1, 0.1, 0.35, 0.25, 0.2],
    )
    names, ids = Terrain._column_types(cfg)
    assert list(ids) == sorted(ids)  # columns grouped by type
    assert [names.count(t) for t in cfg.types] == [2, 2, 7, 5, 4]
    cfg12 = TerrainCfg(num_cols=12)
    assert [Terrain._column_types(cfg12)[0].count(t) for t in TYPES] == [2] * 6


def test_config_validation():
    with pytest.raises(ValueError):
        TerrainCfg(tile_size=4.01)
    with pytest.raises(ValueError):
        TerrainCfg(stair_tread=0.33)
    with pytest.raises(ValueError):
        TerrainCfg(types=["flat"], proportions=[0.5, 0.5])
    with pytest.raises(KeyError):
        Terrain(small_cfg(types=["no_such_type"], proportions=[1.0], num_cols=1))


# ----------------------------------------------------------------------------------------------------
# Difficulty, measured on the heights
# ----------------------------------------------------------------------------------------------------
def max_step(tile: np.ndarray) -> float:
    return float(max(np.abs(np.diff(tile, axis=0)).max(), np.abs(np.diff(tile, axis=1)).max()))


def outward_profiles(tile: np.ndarray) -> list[np.ndarray]:
    """Heights from the centre vertex to the tile edge along +x, -x, +y, -y."""
    c = tile.shape[0] // 2
    return [tile[c:, c], tile[c::-1, c], tile[c, c:], tile[c, c::-1]]


@pytest.mark.parametrize("name,sign", [("stairs_up", 1.0), ("stairs_down", -1.0)])
def test_stairs(terrain, name, sign):
    col = col_of(terrain, name)
    risers = []
    for level in range(terrain.cfg.num_levels):
        tile = terrain.tile(level, col).astype(np.float64)
        riser = max_step(tile)
        assert riser == pytest.approx(0.05 + 0.18 * d_of(level), abs=1e-6)
        risers.append(riser)
        for prof in outward_profiles(tile):
            steps = np.diff(prof)
            # "up": walking outwards from the spawn point only climbs; "down": only descends
            assert np.all(sign * steps >= -1e-9)
            edges = np.flatnonzero(np.abs(steps) > 1e-9)
            assert len(edges) == 5  # (2 m - 0.5 m platform) / 0.30 m treads
            # vertical risers at the grid resolution: each riser is one cell, treads are 6 cells = 0.30 m
            assert np.allclose(np.abs(steps[edges]), riser, atol=1e-6)
            assert np.all(np.diff(edges) == 6)
        assert tile[0, tile.shape[1] // 2] == 0.0  # pyramids return to 0 at the tile edge
    assert np.all(np.diff(risers) > 0)


@pytest.mark.parametrize("name,sign", [("slope_up", 1.0), ("slope_down", -1.0)])
def test_slopes(terrain, name, sign):
    col = col_of(terrain, name)
    grades = []
    for level in range(terrain.cfg.num_levels):
        tile = terrain.tile(level, col).astype(np.float64)
        grade = max_step(tile) / H
        assert grade == pytest.approx(0.4 * d_of(level), abs=1e-5)
        grades.append(grade)
        for prof in outward_profiles(tile):
            steps = np.diff(prof)
            assert np.all(sign * steps >= -1e-9)
            face = steps[10:]  # outside the 0.5 m platform: constant grade up to the tile edge
            assert np.allclose(sign * face / H, grade, atol=1e-5)
    assert np.all(np.diff(grades) > 0)


def test_rough(terrain):
    col = col_of(terrain, "rough")
    spans = []
    for level in range(terrain.cfg.num_levels):
        tile = terrain.tile(level, col).astype(np.float64)
        a = 0.01 + 0.07 * d_of(level)
        assert np.abs(tile).max() <= a + terrain.cfg.vertical_scale / 2 + 1e-9
        assert np.abs(tile).max() >= 0.5 * a
        # quantized to the vertical scale
        q = tile / terrain.cfg.vertical_scale
        assert np.allclose(q, np.round(q), atol=1e-4)
        spans.append(tile.max() - tile.min())
    assert np.all(np.diff(spans) > 0)


def test_obstacles(terrain):
    col = col_of(terrain, "obstacles")
    tops = []
    for level in range(terrain.cfg.num_levels):
        tile = terrain.tile(level, col).astype(np.float64)
        top = 0.03 + 0.15 * d_of(level)
        assert np.abs(tile).max() == pytest.approx(top, abs=1e-6)
        assert tile.min() < 0 < tile.max()  # some blocks stand up, some are pits
        values = np.unique(np.round(tile, 6))
        assert set(values) <= set(np.round([-top, -top / 2, 0.0, top / 2, top], 6))
        tops.append(np.abs(tile).max())
    assert np.all(np.diff(tops) > 0)


def test_default_map_matches_documented_levels():
    """The default config (10 levels): level 6 stairs 0.158 m, slope 0.24; geoms at most one tile wide."""
    cfg = TerrainCfg(type="heightfield")
    t = Terrain(cfg)
    assert t.heights.shape == (1801, 2121)
    assert t.tile_types == [x for x in TYPES for _ in range(2)]
    stairs, slope = t.tile_types.index("stairs_up"), t.tile_types.index("slope_up")
    assert max_step(t.tile(6, stairs)) == pytest.approx(0.158, abs=1e-6)
    assert max_step(t.tile(6, slope)) / cfg.horizontal_scale == pytest.approx(0.24, abs=1e-5)
    spec = mujoco.MjSpec()
    t.add_to_spec(spec)
    m = spec.compile()
    assert m.ngeom == (cfg.num_levels + 2) * (cfg.num_cols + 2)  # one per tile + border pieces
    assert m.nhfield > 0 and np.all(m.hfield_size[:, :2] <= cfg.max_geom_size / 2 + 1e-9)
    assert np.all(m.geom_size[m.geom_type == mujoco.mjtGeom.mjGEOM_BOX][:, :2] <= cfg.max_geom_size / 2 + 1e-9)


@pytest.mark.parametrize("max_geom_size", [0.0, 1.5, 4.0, 100.0])
def test_chunks_cover_the_grid_once(max_geom_size):
    t = Terrain(small_cfg(max_geom_size=max_geom_size))
    nx, ny = t.heights.shape
    cover = np.zeros((nx - 1, ny - 1), dtype=int)  # cells
    for i0, i1, j0, j1 in t.chunks():
        assert (i1 - i0) * H <= max(max_geom_size, 0) + 1e-9 or max_geom_size in (0.0, 100.0)
        cover[i0:i1, j0:j1] += 1
    assert np.all(cover == 1)
    if max_geom_size == 0.0:
        assert len(t.chunks()) == 1


# ----------------------------------------------------------------------------------------------------
# The torch lookup is MuJoCo's surface
# ----------------------------------------------------------------------------------------------------
def special_points(terrain: Terrain, rng: np.random.Generator) -> np.ndarray:
    """Points on vertex lines, cell diagonals and riser cells of the stairs, obstacles and rough tiles."""
    pts = []
    t = terrain.cfg.tile_size
    for name in ("stairs_up", "stairs_down", "obstacles", "rough"):
        col = col_of(terrain, name)
        for level in (1, 3):
            x0, y0 = level * t, col * t
            # on vertices and vertex lines
            ij = rng.integers(0, round(t / H), size=(150, 2))
            pts.append(np.c_[x0 + ij[:, 0] * H, y0 + ij[:, 1] * H])
            pts.append(np.c_[x0 + ij[:, 0] * H, y0 + rng.uniform(0, t, 150)])
            # on the cell diagonals (fx == fy) and near them on both sides
            f = rng.uniform(0, 1, 150)
            for eps in (0.0, 1e-3, -1e-3):
                pts.append(np.c_[x0 + (ij[:, 0] + f) * H, y0 + (ij[:, 1] + np.clip(f + eps, 0, 1)) * H])
    # riser cells of the stairs: the first riser is between vertices 5 and 6 from the edge
    col = col_of(terrain, "stairs_up")
    x_riser = 3 * t + np.array([5, 11, 17]) * H
    xs = np.repeat(x_riser, 100) + rng.uniform(0, H, 300)
    pts.append(np.c_[xs, col * t + rng.uniform(0, t, 300)])
    # up to 1e-5 m off the exact lines: a ray exactly on a triangle edge can slip between MuJoCo's two
    # triangles (rounding in its inside test) and report the solid below; the surface is continuous there
    pts = np.concatenate(pts)
    return pts + rng.uniform(-1e-5, 1e-5, size=pts.shape)


@pytest.mark.parametrize("max_geom_size", [None, 0.0, 1.5])
def test_sampler_matches_mujoco_rays(terrain, model_data, max_geom_size):
    """Rays on the per-tile geoms (default), on one hfield for the whole map, and on sub-tile chunks."""
    m, d = model_data if max_geom_size is None else compile_terrain(Terrain(small_cfg(max_geom_size=max_geom_size)))
    rng = np.random.default_rng(0)
    xmin, xmax, ymin, ymax = terrain.bounds
    xy = np.concatenate([rng.uniform([xmin, ymin], [xmax, ymax], size=(2000, 2)), special_points(terrain, rng)])
    xy = xy[(xy[:, 0] > xmin + 1e-6) & (xy[:, 0] < xmax - 1e-6) & (xy[:, 1] > ymin + 1e-6) & (xy[:, 1] < ymax - 1e-6)]
    want = ray_heights(m, d, xy)
    got = sample64(terrain, xy)
    assert np.abs(got - want).max() < 1e-4
    # float32 queries (what the env uses) agree too
    got32 = terrain.sampler("cpu").sample(torch.as_tensor(xy, dtype=torch.float32)).numpy()
    assert np.abs(got32 - want).max() < 1e-4
    # the test can tell triangulations apart: the other diagonal would be mm to cm off
    assert np.abs(anti_diagonal(terrain, xy) - want).max() > 1e-3


def anti_diagonal(terrain: Terrain, xy: np.ndarray) -> np.ndarray:
    """The surface MuJoCo does NOT use: cells split along (i+1, j)-(i, j+1)."""
    hh = terrain.heights.astype(np.float64)
    u = (xy[:, 0] - terrain.origin_xy[0]) / terrain.cell_size
    v = (xy[:, 1] - terrain.origin_xy[1]) / terrain.cell_size
    i = np.clip(np.floor(u).astype(int), 0, hh.shape[0] - 2)
    j = np.clip(np.floor(v).astype(int), 0, hh.shape[1] - 2)
    fx, fy = u - i, v - j
    h00, h10, h01, h11 = hh[i, j], hh[i + 1, j], hh[i, j + 1], hh[i + 1, j + 1]
    low = h00 + fx * (h10 - h00) + fy * (h01 - h00)
    high = h11 + (1 - fx) * (h01 - h11) + (1 - fy) * (h10 - h11)
    return np.where(fx + fy <= 1, low, high)


def test_sampler_matches_mujoco_contacts(terrain):
    """Spheres pressed 1 mm into the sampled surface: MuJoCo's hfield collider reports -1 mm penetration."""
    rng = np.random.default_rng(1)
    t, r, pen, num = terrain.cfg.tile_size, 0.004, 1e-3, 120
    cols = [col_of(terrain, "rough"), col_of(terrain, "slope_up")]
    # triangle centroids of random cells in the level-3 rough and slope tiles
    ij = rng.integers(0, round(t / H), size=(num, 2))
    lower = rng.integers(0, 2, num).astype(bool)
    f = np.where(lower[:, None], [2 / 3, 1 / 3], [1 / 3, 2 / 3])
    col = np.array(cols)[rng.integers(0, 2, num)]
    xy = np.c_[3 * t + (ij[:, 0] + f[:, 0]) * H, col * t + (ij[:, 1] + f[:, 1]) * H]
    sampler = terrain.sampler("cpu")
    q = torch.as_tensor(xy, dtype=torch.float64)
    z = sampler.sample(q).numpy()
    e = 1e-4  # gradient by finite differences inside the triangle
    gx = (sampler.sample(q + torch.tensor([e, 0.0], dtype=torch.float64)).numpy() - z) / e
    gy = (sampler.sample(q + torch.tensor([0.0, e], dtype=torch.float64)).numpy() - z) / e
    zc = z + (r - pen) * np.sqrt(1 + gx**2 + gy**2)  # centre at distance r - pen from the plane

    spec = mujoco.MjSpec()
    terrain.add_to_spec(spec)
    for k in range(num):
        body = spec.worldbody.add_body(name=f"s{k}", pos=[xy[k, 0], xy[k, 1], zc[k]])
        body.add_freejoint()
        body.add_geom(name=f"s{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0], contype=1, conaffinity=0)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    dist = np.full(num, np.inf)
    sphere0 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "s0")
    for c in d.contact[: d.ncon]:
        k = max(c.geom) - sphere0
        dist[k] = min(dist[k], c.dist)
    assert np.all(np.isfinite(dist)), "every sphere touches the terrain"
    assert np.abs(dist + pen).max() < 1e-4
    # with the other diagonal the spheres would be off by far more than the tolerance
    alt = anti_diagonal(terrain, xy)
    assert np.abs(alt - z).max() > 1e-3


def test_sampler_outside_and_batch_shapes(terrain):
    s = terrain.sampler("cpu")
    xmin, xmax, ymin, ymax = terrain.bounds
    far = torch.tensor([[xmin - 3.0, 5.0], [xmax + 0.1, 1.0], [2.0, ymin - 1.0], [2.0, ymax + 50.0]])
    assert torch.all(s.sample(far) == 0.0)
    pts = torch.rand(7, 5, 3, 2) * 10
    out = s.sample(pts)
    assert out.shape == (7, 5, 3) and out.dtype == torch.float32
    assert torch.equal(out.reshape(-1), s.sample(pts.reshape(-1, 2)))


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_sampler_cuda(terrain):
    pts = torch.rand(1000, 2) * 16
    cpu = terrain.sampler("cpu").sample(pts)
    gpu = terrain.sampler("cuda").sample(pts.cuda())
    assert torch.allclose(cpu, gpu.cpu(), atol=1e-5)


# ----------------------------------------------------------------------------------------------------
# Spawn platforms and curriculum helpers
# ----------------------------------------------------------------------------------------------------
def test_origins_on_flat_platform(terrain):
    s = terrain.sampler("cpu")
    rng = np.random.default_rng(2)
    for level in range(terrain.cfg.num_levels):
        for col in range(terrain.cfg.num_cols):
            x, y, z = terrain.env_origins[level, col]
            rad = terrain.platform_radius[level, col]
            assert rad >= 0.5 - 1e-6  # platform_size and rough_platform_size are 1 m here
            xy = np.c_[x + rng.uniform(-rad, rad, 200), y + rng.uniform(-rad, rad, 200)]
            xy = np.r_[xy, [[x, y]]]
            zz = s.sample(torch.as_tensor(xy, dtype=torch.float64)).numpy()
            assert np.abs(zz - z).max() < 1e-6


def test_origins_match_mujoco(terrain, model_data):
    m, d = model_data
    o = terrain.env_origins.reshape(-1, 3)
    assert np.abs(ray_heights(m, d, o[:, :2]) - o[:, 2]).max() < 1e-5
    assert o[:, 2].min() < -0.5 and o[:, 2].max() > 0.5  # pits (up types) and tops (down types)


def test_curriculum_helpers(terrain):
    g = torch.Generator().manual_seed(0)
    levels, cols = assign_tiles(600, 4, 6, max_init_level=1, generator=g)
    assert levels.min() == 0 and levels.max() == 1
    assert torch.equal(torch.bincount(cols), torch.full((6,), 100))

    up, down = curriculum_moves(torch.tensor([2.5, 0.2, 1.0]), torch.tensor([1.0, 1.0, 0.05]), 20.0, 4.0)
    assert up.tolist() == [True, False, False] and down.tolist() == [False, True, False]

    # displacement, commanded displacement, fell -> up / down (8 m tiles, min 2 m, up 0.8, down 0.5)
    nan = float("nan")
    displacement = torch.tensor([[2.5, 0.0], [1.8, 0.0], [0.5, 3.0], [2.9, 0.0], [4.5, 0.0], [0.0, 0.0], [nan, 0.0]])
    commanded = torch.tensor([[3.0, 0.0], [3.0, 0.0], [3.0, 0.0], [3.0, 0.0], [9.0, 0.0], [1.5, 0.0], [3.0, 0.0]])
    fell = torch.tensor([False, False, False, True, True, False, True])
    up, down = commanded_distance_moves(displacement, commanded, fell, 8.0, 2.0, 0.8, 0.5)
    assert up.tolist() == [True, False, False, False, True, False, False]
    assert down.tolist() == [False, False, True, True, False, False, False]
    up_no_fall, down = commanded_distance_moves(displacement, commanded, fell, 8.0, 2.0, 0.8, 0.5, fall_moves_down=False)
    assert torch.equal(up_no_fall, up) and down.tolist() == [False, False, True, False, False, False, False]

    new = update_levels(torch.tensor([0, 0, 2, 3]), torch.tensor([0, 0, 1, 1]).bool(),
                        torch.tensor([1, 0, 0, 0]).bool(), 4, generator=g)
    assert new[:3].tolist() == [0, 0, 3] and 0 <= new[3] < 4

    origins = terrain.origins_tensor()
    radius = torch.as_tensor(terrain.platform_radius)
    levels, cols = assign_tiles(2000, 4, 6, max_init_level=3, generator=g)
    pos = spawn_positions(origins, levels, cols, xy_range=1.0, platform_radius=radius, margin=0.2, generator=g)
    off = (pos[:, :2] - origins[levels, cols, :2]).abs().max(dim=1).values
    assert torch.all(off <= radius[levels, cols] - 0.2 + 1e-6)
    assert torch.allclose(terrain.sampler("cpu").sample(pos[:, :2]), pos[:, 2], atol=1e-5)


def test_plane():
    t = Terrain(TerrainCfg())
    assert t.cfg.type == "plane" and t.tile_types == ["plane"] * t.cfg.num_cols
    spec = mujoco.MjSpec()
    (geom,) = t.add_to_spec(spec)
    assert geom.type == mujoco.mjtGeom.mjGEOM_PLANE and geom.contype == 0 and geom.conaffinity == 1
    m = spec.compile()
    assert m.nhfield == 0
    assert torch.all(t.sampler("cpu").sample(torch.rand(100, 2) * 200 - 50) == 0)
    assert np.all(t.env_origins[..., 2] == 0)


def test_geom_properties(model_data, terrain):
    m, _ = model_data
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 1) and np.all(m.geom_condim == 3)
    assert np.allclose(m.geom_friction, [1.0, 0.005, 0.0001])
    types = set(m.geom_type.tolist())
    assert types == {mujoco.mjtGeom.mjGEOM_HFIELD, mujoco.mjtGeom.mjGEOM_BOX}  # flat chunks are boxes
    i0, i1, j0, j1 = terrain.chunks()[0]
    assert m.geom(0).name == "terrain_0"
    single = compile_terrain(Terrain(small_cfg(max_geom_size=0.0)))[0]
    nx, ny = terrain.heights.shape
    assert single.ngeom == 1 and (single.hfield_nrow[0], single.hfield_ncol[0]) == (ny, nx)  # rows run along y


# ----------------------------------------------------------------------------------------------------
# Extension: a new type in a few lines
# ----------------------------------------------------------------------------------------------------
@dataclass
class TrenchCfg(TerrainCfg):
    trench_depth: tuple[float, float] = (0.05, 0.2)  # depth = 0.05 + 0.2 d
    trench_width: float = 0.2


def test_registry_extension():
    assert "trench" not in TERRAIN_TYPES
    try:

        @register_terrain_type("trench")
        def trench(tile, difficulty, rng, cfg: TrenchCfg):
            """A square trench ring around the platform, 1 m from the centre."""
            _, _, r = tile_grid(tile.shape[0])
            inner = round(1.0 / cfg.horizontal_scale)
            ring = (r >= inner) & (r < inner + round(cfg.trench_width / cfg.horizontal_scale))
            tile[ring] -= cfg.trench_depth[0] + cfg.trench_depth[1] * difficulty

        with pytest.raises(KeyError):
            register_terrain_type("trench")(trench)

        cfg = TrenchCfg(type="heightfield", tile_size=4.0, num_levels=2, num_cols=2, border=1.0,
                        types=["flat", "trench"], proportions=[1.0, 1.0])
        t = Terrain(cfg)
        assert t.tile_types == ["flat", "trench"]
        assert np.all(t.tile(1, 0) == 0)
        for level in range(2):
            tile = t.tile(level, 1)
            assert tile.min() == pytest.approx(-(0.05 + 0.2 * level / 2), abs=1e-6)
            assert t.platform_radius[level, 1] == pytest.approx(0.95)  # flat up to the vertex before the trench
    finally:
        TERRAIN_TYPES.pop("trench", None)
