"""Curriculum terrain for TRON1: tile-sized MuJoCo heightfields plus an exact torch height lookup.

Layout (legged_gym's): a grid of square tiles, rows are difficulty levels (along world +x), columns
are terrain types (along world +y, several columns per type), surrounded by a flat border at height 0.
World (0, 0) is the outer corner of tile (level 0, column 0); tile (l, c) covers
x in [l * tile_size, (l + 1) * tile_size), y in [c * tile_size, (c + 1) * tile_size), and robots spawn at
its centre, on a flat platform. In MuJoCo the map is a few heightfield geoms, one per tile plus the
border pieces (flat pieces become boxes), never thousands of boxes: MuJoCo Warp collides every world
with the whole terrain and its broadphase cost grows with the number of terrain geoms, while a
heightfield costs one geom pair per robot geom whatever its resolution. It is not ONE heightfield for
the whole map because MuJoCo Warp's float32 heightfield collider degrades with the distance from the
hfield's centre (NaNs and metre-scale slips at 20-40 m; see docs/terrain.md), so no geom is wider
than ``TerrainCfg.max_geom_size`` (8 m, one tile).

Heights: ``Terrain.heights[i, j]`` (float32, metres) is the height of grid vertex (i, j) at world
``x = -border + i * horizontal_scale``, ``y = -border + j * horizontal_scale``. Between vertices the
surface is MuJoCo's: every cell is split along the diagonal from vertex (i, j) to vertex (i+1, j+1)
into two planar triangles (``mjc_ConvexHField`` for contacts, ``ray_hfield`` for rays; the same in
MuJoCo Warp). :func:`sample_heights` evaluates exactly that piecewise-linear surface.

Difficulty of level ``l`` is ``d = l / num_levels`` (0, 0.1, ..., 0.9 for ten levels) and every type
maps ``d`` to its physical parameters linearly: ``value = base + gain * d`` (the ``(base, gain)``
pairs in :class:`TerrainCfg`). ``python -m tron1_env.terrain --table`` prints the values per level.

Directions: "up" and "down" are seen from the spawn point. On ``stairs_up`` and ``slope_up`` the centre
platform is the lowest point of the tile (a pit, below 0) and a robot climbs when it walks outwards; on
``stairs_down`` / ``slope_down`` the platform is the top of a pyramid and the robot descends. Every
pyramid returns to height 0 at the tile edge, so it meets the border and other pyramids without a
cliff (legged_gym's ``pyramid_*_terrain`` geometry; its "stairs up" is also the negative-step pit);
rough and obstacle tiles end with steps of at most their amplitude.

Extending: a terrain type is a function ``fn(tile, difficulty, rng, cfg) -> None`` that ADDS heights
into ``tile`` (an ``[n, n]`` float64 array of zeros, ``n = tile_size / horizontal_scale``, index
``[ix, iy]``, vertex ``(n/2, n/2)`` is the spawn point) and keeps a flat platform around the centre.
Register it with ``@register_terrain_type("name")`` and list it in ``TerrainCfg.types``.
"""

from __future__ import annotations

import argparse
import math
import warnings
from dataclasses import dataclass, field
from typing import Callable, Literal, Sequence

import mujoco
import numpy as np
import torch

from tron1_env.utils.config import ConfigError

__all__ = [
    "TerrainCfg",
    "Terrain",
    "HeightSampler",
    "TERRAIN_TYPES",
    "register_terrain_type",
    "sample_heights",
    "tile_grid",
    "assign_tiles",
    "curriculum_moves",
    "commanded_distance_moves",
    "commanded_progress",
    "update_levels",
    "spawn_positions",
]


# --------------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------------
DEFAULT_TYPES = ("rough", "slope_up", "slope_down", "stairs_up", "stairs_down", "obstacles")


@dataclass
class TerrainCfg:
    """Terrain configuration (embedded in the env config; field names are a stable contract).

    Lengths in metres. Level ``l`` has difficulty ``d = l / num_levels``; a ``(base, gain)`` pair gives
    the parameter ``base + gain * d``.
    """

    type: Literal["plane", "heightfield"] = "plane"
    """"plane": flat ground, an analytic MuJoCo plane (no tiles); "heightfield": the tile grid below."""
    tile_size: float = 8.0
    """Side of a square tile (m); an even multiple of ``horizontal_scale`` (the centre is a vertex)."""
    num_levels: int = 10
    """Rows of tiles (along +x): difficulty levels, ``d = level / num_levels``."""
    num_cols: int = 12
    """Columns of tiles (along +y), split among ``types`` by ``proportions``."""
    border: float = 5.0
    """Flat border at height 0 around the grid (m); a multiple of ``horizontal_scale``."""
    horizontal_scale: float = 0.05
    """Heightfield cell size (m). A riser becomes a one-cell ramp: 73 deg for a 0.16 m step at 0.05 m."""
    vertical_scale: float = 0.005
    """Quantization of the rough-ground noise (m); 0: none. Other types are exact (MuJoCo hfields are float)."""
    types: list[str] = field(default_factory=lambda: list(DEFAULT_TYPES))
    """Terrain type of each group of columns: names in ``TERRAIN_TYPES``."""
    proportions: list[float] = field(default_factory=lambda: [1.0] * len(DEFAULT_TYPES))
    """Share of the columns of each type (normalized); columns are grouped by type in this order."""
    seed: int = 0
    """Tile (level, col) draws from ``np.random.default_rng([seed, level, col])``."""
    max_geom_size: float = 8.0
    """Widest MuJoCo geom of the map (m): cuts fall on tile and border edges. MuJoCo Warp's float32 hfield
    collider degrades far from an hfield's centre (docs/terrain.md); 0: one hfield for the whole map."""

    platform_size: float = 3.0
    """Flat square at the centre of pyramid (slope, stairs) and obstacle tiles, where robots spawn (m)."""
    slope: tuple[float, float] = (0.0, 0.4)
    """slope_*: grade (rise / run) of the pyramid faces, ``base + gain * d`` = 0.4 d."""
    stair_height: tuple[float, float] = (0.05, 0.18)
    """stairs_*: riser height (m), ``base + gain * d`` = 0.05 + 0.18 d (0.158 m at level 6)."""
    stair_tread: float = 0.30
    """stairs_*: tread depth (m), a multiple of ``horizontal_scale``."""
    rough_amplitude: tuple[float, float] = (0.01, 0.07)
    """rough: noise uniform in [-a, a] (m), a = ``base + gain * d`` = 0.01 + 0.07 d."""
    rough_cell: float = 0.25
    """rough: spacing of the coarse noise grid, bilinearly interpolated to the cells (m)."""
    rough_platform_size: float = 2.0
    """rough: flat square at the centre (m)."""
    rough_taper: float = 0.5
    """rough: distance over which the noise ramps from 0 at the platform to full amplitude (m)."""
    obstacle_height: tuple[float, float] = (0.03, 0.15)
    """obstacles: block height H (m), ``base + gain * d`` = 0.03 + 0.15 d; each block is +-H or +-H/2."""
    obstacle_size: tuple[float, float] = (0.5, 1.5)
    """obstacles: range of the blocks' side lengths (m), uniform."""
    obstacle_count: int = 30
    """obstacles: blocks per tile (later ones overwrite earlier ones where they overlap)."""

    def __post_init__(self) -> None:
        if self.type not in ("plane", "heightfield"):
            raise ConfigError(f"TerrainCfg.type must be 'plane' or 'heightfield', got {self.type!r}")
        if len(self.types) != len(self.proportions):
            raise ConfigError("TerrainCfg.types and TerrainCfg.proportions must have the same length")
        if any(p < 0 for p in self.proportions) or sum(self.proportions) <= 0:
            raise ConfigError("TerrainCfg.proportions must be non-negative and not all zero")
        if self.num_levels < 1 or self.num_cols < 1:
            raise ConfigError("num_levels and num_cols must be >= 1")
        h = self.horizontal_scale
        n = _cells(self.tile_size, h, "tile_size")
        if n % 2:
            raise ConfigError("tile_size / horizontal_scale must be even (the tile centre must be a vertex)")
        _cells(self.border, h, "border")
        _cells(self.stair_tread, h, "stair_tread")

    def difficulty(self, level: int) -> float:
        """d = level / num_levels (legged_gym's curriculum difficulty)."""
        return level / self.num_levels

    @property
    def cells_per_tile(self) -> int:
        return _cells(self.tile_size, self.horizontal_scale, "tile_size")


def _cells(length: float, h: float, what: str) -> int:
    n = round(length / h)
    if abs(n * h - length) > 1e-6 * max(1.0, length):
        raise ConfigError(f"{what} ({length}) must be a multiple of horizontal_scale ({h})")
    return n


def _lin(pair: tuple[float, float], d: float) -> float:
    return pair[0] + pair[1] * d


# --------------------------------------------------------------------------------------------------
# Terrain types
# --------------------------------------------------------------------------------------------------
TerrainFn = Callable[[np.ndarray, float, np.random.Generator, TerrainCfg], None]
TERRAIN_TYPES: dict[str, TerrainFn] = {}


def register_terrain_type(name: str, *, overwrite: bool = False) -> Callable[[TerrainFn], TerrainFn]:
    """Decorator: ``@register_terrain_type("gaps")`` adds ``fn(tile, difficulty, rng, cfg)`` to the registry."""

    def deco(fn: TerrainFn) -> TerrainFn:
        if name in TERRAIN_TYPES and not overwrite:
            raise KeyError(f"terrain type {name!r} is already registered (pass overwrite=True)")
        TERRAIN_TYPES[name] = fn
        return fn

    return deco


def tile_grid(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integer cell offsets of a tile's vertices from its centre: ``(di, dj, r)``, each ``[n, n]``.

    ``di[i, j] = i - n/2``, ``dj[i, j] = j - n/2``; ``r = max(|di|, |dj|)`` is the Chebyshev ring radius
    (0 at the spawn vertex, n/2 on the tile's first row/column). Multiply by the cell size for metres.
    """
    k = np.arange(n) - n // 2
    di, dj = np.meshgrid(k, k, indexing="ij")
    return di, dj, np.maximum(np.abs(di), np.abs(dj))


@register_terrain_type("flat")
def flat_terrain(tile: np.ndarray, difficulty: float, rng: np.random.Generator, cfg: TerrainCfg) -> None:
    """Flat ground at height 0 (nothing to add)."""


def _pyramid_slope(tile: np.ndarray, difficulty: float, cfg: TerrainCfg, sign: float) -> None:
    # height = sign * slope * (distance from the tile edge), capped at the platform: a square pyramid
    # with grade `slope` on its four faces, 0 on the tile edge.
    n = tile.shape[0]
    _, _, r = tile_grid(n)
    h = cfg.horizontal_scale
    half, plat = n // 2, round(cfg.platform_size / (2 * h))
    tile += sign * _lin(cfg.slope, difficulty) * h * np.minimum(half - r, max(half - plat, 0))


def _pyramid_stairs(tile: np.ndarray, difficulty: float, cfg: TerrainCfg, sign: float) -> None:
    # ring k (k = 0 on the tile edge) of depth `stair_tread` sits at sign * k * riser; the innermost ring
    # is the platform (at least `platform_size` wide). Risers fall between two vertices: a 1-cell ramp.
    n = tile.shape[0]
    _, _, r = tile_grid(n)
    h = cfg.horizontal_scale
    half, plat, tread = n // 2, round(cfg.platform_size / (2 * h)), round(cfg.stair_tread / h)
    num_steps = max(half - plat, 0) // tread
    ring = np.minimum((half - r) // tread, num_steps)
    tile += sign * _lin(cfg.stair_height, difficulty) * ring


@register_terrain_type("slope_up")
def slope_up_terrain(tile: np.ndarray, difficulty: float, rng: np.random.Generator, cfg: TerrainCfg) -> None:
    """Inverted pyramid: the platform is the bottom, walking outwards climbs at grade ``cfg.slope`` (0.4 d)."""
    _pyramid_slope(tile, difficulty, cfg, -1.0)


@register_terrain_type("slope_down")
def slope_down_terrain(tile: np.ndarray, difficulty: float, rng: np.random.Generator, cfg: TerrainCfg) -> None:
    """Pyramid: the platform is the top, walking outwards descends at grade ``cfg.slope`` (0.4 d)."""
    _pyramid_slope(tile, difficulty, cfg, 1.0)


@register_terrain_type("stairs_up")
def stairs_up_terrain(tile: np.ndarray, difficulty: float, rng: np.random.Generator, cfg: TerrainCfg) -> None:
    """Pit of square stairs: the platform is the bottom, walking outwards climbs ``cfg.stair_height`` risers."""
    _pyramid_stairs(tile, difficulty, cfg, -1.0)


@register_terrain_type("stairs_down")
def stairs_down_terrain(tile: np.ndarray, difficulty: float, rng: np.random.Generator, cfg: TerrainCfg) -> None:
    """Pyramid of square stairs: the platform is the top, walking outwards descends."""
    _pyramid_stairs(tile, difficulty, cfg, 1.0)


@register_terrain_type("rough")
def rough_terrain(tile: np.ndarray, difficulty: float, rng: np.random.Generator, cfg: TerrainCfg) -> None:
    """Uniform noise in [-a, a] on a `rough_cell` grid, bilinearly interpolated, flat at the centre."""
    n = tile.shape[0]
    h = cfg.horizontal_scale
    amp = _lin(cfg.rough_amplitude, difficulty)
    m = int(math.ceil(n * h / cfg.rough_cell)) + 1  # coarse grid covering the tile
    coarse = rng.uniform(-amp, amp, size=(m, m))
    # bilinear interpolation at the vertices (coarse point 0 at the tile's first vertex)
    u = np.arange(n) * (h / cfg.rough_cell)
    i0 = np.minimum(np.floor(u).astype(np.int64), m - 2)
    f = u - i0
    ci = coarse[i0] * (1 - f)[:, None] + coarse[i0 + 1] * f[:, None]  # [n, m]: along x
    noise = ci[:, i0] * (1 - f)[None, :] + ci[:, i0 + 1] * f[None, :]  # [n, n]
    # flat platform, then a linear ramp of the amplitude over `rough_taper`
    _, _, r = tile_grid(n)
    w = np.clip((r * h - cfg.rough_platform_size / 2) / max(cfg.rough_taper, 1e-9), 0.0, 1.0)
    noise *= w
    if cfg.vertical_scale > 0:
        noise = np.round(noise / cfg.vertical_scale) * cfg.vertical_scale
    tile += noise


@register_terrain_type("obstacles")
def obstacles_terrain(tile: np.ndarray, difficulty: float, rng: np.random.Generator, cfg: TerrainCfg) -> None:
    """Random axis-aligned blocks of height +-H or +-H/2 (H = ``cfg.obstacle_height``), clear of the platform."""
    n = tile.shape[0]
    h = cfg.horizontal_scale
    k = cfg.obstacle_count
    if k <= 0:
        return
    top = _lin(cfg.obstacle_height, difficulty)
    lo, hi = (max(1, round(s / h)) for s in cfg.obstacle_size)
    sx, sy = rng.integers(lo, hi + 1, size=(2, k))
    x0 = rng.integers(0, np.maximum(n - sx, 0) + 1)
    y0 = rng.integers(0, np.maximum(n - sy, 0) + 1)
    z = rng.choice(np.array([-top, -top / 2, top / 2, top]), size=k)
    idx = np.arange(n)
    inx = (idx[None, :] >= x0[:, None]) & (idx[None, :] < (x0 + sx)[:, None])  # [k, n]
    iny = (idx[None, :] >= y0[:, None]) & (idx[None, :] < (y0 + sy)[:, None])
    cover = inx[:, :, None] & iny[:, None, :]  # [k, n, n]
    last = k - 1 - np.argmax(cover[::-1], axis=0)  # the last block covering each vertex wins
    layer = np.where(cover.any(axis=0), z[last], 0.0)
    _, _, r = tile_grid(n)
    layer[r <= round(cfg.platform_size / (2 * h))] = 0.0
    tile += layer


# --------------------------------------------------------------------------------------------------
# Torch height lookup
# --------------------------------------------------------------------------------------------------
def sample_heights(
    heights: torch.Tensor,
    origin_xy: tuple[float, float],
    cell_size: float,
    points_xy: torch.Tensor,
    outside: float = 0.0,
) -> torch.Tensor:
    """Height of MuJoCo's triangulated heightfield at world points ``points_xy[..., 2]`` -> ``[...]``.

    ``heights[i, j]`` is the vertex at ``origin_xy + (i, j) * cell_size``. Each cell is split along the
    diagonal (i, j)-(i+1, j+1), as in MuJoCo; with fractional offsets ``(fx, fy)`` in the cell:
    ``fx >= fy``: ``z = h00 + fx (h10 - h00) + fy (h11 - h10)``, else ``z = h00 + fy (h01 - h00) + fx (h11 - h01)``.
    Points outside the grid get ``outside``. Computed in the dtype of ``points_xy`` (float32 is exact to
    ~1e-5 m on a 100 m map); no Python loops, any device.
    """
    nx, ny = heights.shape
    dtype = points_xy.dtype if points_xy.is_floating_point() else torch.get_default_dtype()
    u = (points_xy[..., 0].to(dtype) - origin_xy[0]) / cell_size
    v = (points_xy[..., 1].to(dtype) - origin_xy[1]) / cell_size
    inside = (u >= 0) & (u <= nx - 1) & (v >= 0) & (v <= ny - 1)
    i = torch.floor(u).clamp_(0, nx - 2)
    j = torch.floor(v).clamp_(0, ny - 2)
    fx = (u - i).clamp_(0.0, 1.0)
    fy = (v - j).clamp_(0.0, 1.0)
    flat = heights.reshape(-1)
    k = i.long() * ny + j.long()
    h00 = flat[k].to(dtype)
    h01 = flat[k + 1].to(dtype)
    h10 = flat[k + ny].to(dtype)
    h11 = flat[k + ny + 1].to(dtype)
    z = torch.where(fx >= fy, h00 + fx * (h10 - h00) + fy * (h11 - h10), h00 + fy * (h01 - h00) + fx * (h11 - h01))
    return torch.where(inside, z, torch.full_like(z, outside))


class HeightSampler:
    """Terrain heights on a torch device: ``sampler.sample(points_xy) -> heights`` (see :func:`sample_heights`)."""

    def __init__(self, heights: np.ndarray, origin_xy: tuple[float, float], cell_size: float, device, outside=0.0):
        self.device = torch.device(device)
        self.heights = torch.as_tensor(np.ascontiguousarray(heights), dtype=torch.float32, device=self.device)
        self.origin_xy = (float(origin_xy[0]), float(origin_xy[1]))
        self.cell_size = float(cell_size)
        self.outside = float(outside)

    def sample(self, points_xy: torch.Tensor) -> torch.Tensor:
        """Ground height ``[...]`` under world points ``points_xy[..., 2]`` (same device)."""
        return sample_heights(self.heights, self.origin_xy, self.cell_size, points_xy, self.outside)

    sample_heights = sample
    __call__ = sample


# --------------------------------------------------------------------------------------------------
# The terrain
# --------------------------------------------------------------------------------------------------
class Terrain:
    """Generates the tile grid (numpy) and exposes it to MuJoCo (:meth:`add_to_spec`) and torch (:meth:`sampler`).

    Attributes:
        cfg: the configuration.
        heights: ``[nx, ny]`` float32 vertex heights (m); vertex (i, j) at ``origin_xy + (i, j) * cell_size``.
            A plane has a single flat 2x2 grid spanning the tile grid.
        origin_xy: world (x, y) of vertex (0, 0): ``(-border, -border)``.
        cell_size: vertex spacing (``horizontal_scale``).
        env_origins: ``[num_levels, num_cols, 3]`` float32: tile centre (x, y) and ground height there.
        tile_types: terrain type name of each column ("plane" for a plane); ``col_type_ids``: index in ``cfg.types``.
        difficulties: ``[num_levels]`` difficulty d of each level.
        platform_radius: ``[num_levels, num_cols]``: half side of the flat square around each origin
            (measured on the heights: the surface is exactly ``env_origins[..., 2]`` for
            ``max(|x - x0|, |y - y0|) <= platform_radius``).
    """

    def __init__(self, cfg: TerrainCfg):
        self.cfg = cfg
        L, C, T = cfg.num_levels, cfg.num_cols, cfg.tile_size
        if cfg.type == "plane":
            self.tile_types, self.col_type_ids = ["plane"] * C, np.zeros(C, dtype=np.int64)
        else:
            self.tile_types, self.col_type_ids = self._column_types(cfg)
        self.difficulties = np.array([cfg.difficulty(l) for l in range(L)])
        centres = (np.arange(L)[:, None] + 0.5) * T, (np.arange(C)[None, :] + 0.5) * T
        self.env_origins = np.zeros((L, C, 3), dtype=np.float32)
        self.env_origins[..., 0], self.env_origins[..., 1] = centres
        self.origin_xy = (-cfg.border, -cfg.border)

        if cfg.type == "plane":
            self.cell_size = max(L, C) * T + 2 * cfg.border
            self.heights = np.zeros((2, 2), dtype=np.float32)
            self.platform_radius = np.full((L, C), T / 2, dtype=np.float32)
            return

        h, n = cfg.horizontal_scale, cfg.cells_per_tile
        b = round(cfg.border / h)
        self.cell_size = h
        heights = np.zeros((2 * b + L * n + 1, 2 * b + C * n + 1), dtype=np.float64)
        self.platform_radius = np.zeros((L, C), dtype=np.float32)
        _, _, ring = tile_grid(n)
        for col, name in enumerate(self.tile_types):
            fn = TERRAIN_TYPES[name]
            for level in range(L):
                tile = np.zeros((n, n), dtype=np.float64)
                rng = np.random.default_rng([cfg.seed, level, col])
                fn(tile, float(self.difficulties[level]), rng, cfg)
                heights[b + level * n : b + (level + 1) * n, b + col * n : b + (col + 1) * n] = tile
                centre = tile[n // 2, n // 2]
                self.env_origins[level, col, 2] = centre
                bumpy = ring[np.abs(tile - centre) > 1e-9]
                self.platform_radius[level, col] = ((bumpy.min() - 1) * h) if bumpy.size else n // 2 * h
        self.heights = heights.astype(np.float32)

    @staticmethod
    def _column_types(cfg: TerrainCfg) -> tuple[list[str], np.ndarray]:
        """Column c gets the type whose cumulative-proportion interval holds (c + 0.5) / num_cols."""
        unknown = [t for t in cfg.types if t not in TERRAIN_TYPES]
        if unknown:
            raise KeyError(f"unregistered terrain types {unknown}; known: {sorted(TERRAIN_TYPES)}")
        p = np.asarray(cfg.proportions, dtype=np.float64)
        cum = np.cumsum(p / p.sum())
        ids = np.searchsorted(cum, (np.arange(cfg.num_cols) + 0.5) / cfg.num_cols, side="right")
        ids = np.minimum(ids, len(p) - 1)
        missing = [t for t, pi, k in zip(cfg.types, p, range(len(p))) if pi > 0 and k not in ids]
        if missing:
            warnings.warn(f"terrain types {missing} got no column: raise num_cols or their proportions")
        return [cfg.types[k] for k in ids], ids

    # ---- grid helpers -------------------------------------------------------------------------------
    def tile(self, level: int, col: int) -> np.ndarray:
        """View of the heights of tile (level, col): ``[n, n]``, vertex (n/2, n/2) is its origin."""
        if self.cfg.type == "plane":
            raise ValueError("a plane terrain has no tiles")
        n, b = self.cfg.cells_per_tile, round(self.cfg.border / self.cell_size)
        return self.heights[b + level * n : b + (level + 1) * n, b + col * n : b + (col + 1) * n]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the map, border included."""
        c = self.cfg
        return (-c.border, c.num_levels * c.tile_size + c.border, -c.border, c.num_cols * c.tile_size + c.border)

    # ---- MuJoCo -------------------------------------------------------------------------------------
    def chunks(self) -> list[tuple[int, int, int, int]]:
        """Vertex ranges ``(i0, i1, j0, j1)`` (inclusive) of the geoms that make up the ground.

        Boundaries fall on the tile edges and the border edges, and no chunk is wider than
        ``cfg.max_geom_size``; neighbouring chunks share their edge vertices, so together they are exactly
        the triangulated surface of the whole grid. ``max_geom_size = 0`` gives one chunk (one hfield).
        """
        if self.cfg.type == "plane":
            return []
        nx, ny = self.heights.shape
        if self.cfg.max_geom_size <= 0:
            return [(0, nx - 1, 0, ny - 1)]
        h, n, b = self.cell_size, self.cfg.cells_per_tile, round(self.cfg.border / self.cell_size)
        cap = max(1, int(math.floor(self.cfg.max_geom_size / h + 1e-9)))

        def cuts(num_tiles: int, last: int) -> list[int]:
            edges = sorted({0, b, *(b + k * n for k in range(num_tiles + 1)), last})
            out = [0]
            for lo, hi in zip(edges[:-1], edges[1:]):
                pieces = -(-(hi - lo) // cap)
                out += [lo + round((hi - lo) * (k + 1) / pieces) for k in range(pieces)]
            return out

        xs, ys = cuts(self.cfg.num_levels, nx - 1), cuts(self.cfg.num_cols, ny - 1)
        return [(x0, x1, y0, y1) for x0, x1 in zip(xs[:-1], xs[1:]) for y0, y1 in zip(ys[:-1], ys[1:])]

    def add_to_spec(
        self,
        spec: mujoco.MjSpec,
        name: str = "terrain",
        friction: Sequence[float] = (1.0, 0.005, 0.0001),
        condim: int = 3,
        base: float = 1.0,
        rgba: Sequence[float] = (0.55, 0.55, 0.5, 1.0),
    ) -> list[mujoco.MjsGeom]:
        """Add the ground to ``spec.worldbody`` (contype 0, conaffinity 1) and return its geoms.

        A plane terrain is one plane geom ``name``. A heightfield terrain is one geom per :meth:`chunks`
        entry, named ``f"{name}_{k}"``: an hfield asset + geom, or a box when the chunk is flat (same
        surface, cheaper analytic collisions). MuJoCo rescales hfield data to [0, 1] at compile time and
        puts vertex (c, r) (column c along x, row r along y) at
        ``geom_pos + (-sx + c dx, -sy + r dy, data * size[2])``; we pass ``(heights - min) / (max - min)``
        transposed to row-major [y, x], ``size = (sx, sy, max - min, base)`` and
        ``pos = (centre_x, centre_y, min)``, so world heights equal ``heights`` (negative ones too).
        ``base`` is the depth of the solid below the chunk's lowest point.
        """
        common = dict(contype=0, conaffinity=1, condim=condim, friction=list(friction), rgba=list(rgba))
        if self.cfg.type == "plane":
            return [spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], **common)]
        geoms = []
        h, (x_org, y_org) = self.cell_size, self.origin_xy
        for k, (i0, i1, j0, j1) in enumerate(self.chunks()):
            sub = self.heights[i0 : i1 + 1, j0 : j1 + 1].astype(np.float64)
            lo, hi = float(sub.min()), float(sub.max())
            sx, sy = 0.5 * (i1 - i0) * h, 0.5 * (j1 - j0) * h
            cx, cy = x_org + i0 * h + sx, y_org + j0 * h + sy
            gname = f"{name}_{k}"
            if hi == lo:
                geom = spec.worldbody.add_geom(
                    name=gname, type=mujoco.mjtGeom.mjGEOM_BOX, size=[sx, sy, base / 2], pos=[cx, cy, lo - base / 2],
                    **common,
                )
            else:
                spec.add_hfield(
                    name=gname,
                    nrow=j1 - j0 + 1,
                    ncol=i1 - i0 + 1,
                    size=[sx, sy, hi - lo, base],
                    userdata=np.ascontiguousarray(((sub - lo) / (hi - lo)).T, dtype=np.float32).ravel(),
                )
                geom = spec.worldbody.add_geom(
                    name=gname, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=gname, pos=[cx, cy, lo], **common
                )
            geoms.append(geom)
        return geoms

    # ---- torch --------------------------------------------------------------------------------------
    def sampler(self, device: torch.device | str = "cpu") -> HeightSampler:
        """Exact height lookup on ``device`` (outside the map: 0, the border height)."""
        return HeightSampler(self.heights, self.origin_xy, self.cell_size, device, outside=0.0)

    def origins_tensor(self, device: torch.device | str = "cpu") -> torch.Tensor:
        """``env_origins`` as a float32 tensor ``[num_levels, num_cols, 3]`` on ``device``."""
        return torch.as_tensor(self.env_origins, device=device)


# --------------------------------------------------------------------------------------------------
# Curriculum helpers (torch, batched over environments)
# --------------------------------------------------------------------------------------------------
def assign_tiles(
    num_envs: int,
    num_levels: int,
    num_cols: int,
    max_init_level: int = 0,
    device: torch.device | str = "cpu",
    generator: torch.Generator | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """legged_gym's initial assignment: level uniform in [0, max_init_level], columns spread evenly.

    Returns ``(levels, cols)``, int64 ``[num_envs]``; env i gets column ``floor(i * num_cols / num_envs)``.
    """
    top = min(max_init_level, num_levels - 1) + 1
    levels = torch.randint(0, top, (num_envs,), device=device, generator=generator)
    cols = torch.div(torch.arange(num_envs, device=device) * num_cols, num_envs, rounding_mode="floor")
    return levels, cols


def curriculum_moves(
    distance: torch.Tensor, command_speed: torch.Tensor, episode_length_s: float, tile_size: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """legged_gym's rule at the end of an episode: ``distance`` walked from the origin (xy, m).

    Move up if it walked past the tile edge (``distance > tile_size / 2``); move down if it walked less
    than half of what its command asked for (``distance < |command| * episode_length_s / 2``).
    """
    up = distance > tile_size / 2
    down = (distance < command_speed.abs() * episode_length_s * 0.5) & ~up
    return up, down


def commanded_progress(displacement: torch.Tensor, commanded: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``([N] progress, [N] commanded length)`` (m): ``displacement`` [N, 2] along the commanded one ``commanded``
    [N, 2], and the latter's length (the reading of :func:`commanded_distance_moves`)."""
    expected = commanded.norm(dim=1)
    return (displacement * commanded).sum(dim=1) / expected.clamp(min=1e-6), expected


def commanded_distance_moves(
    displacement: torch.Tensor,
    commanded: torch.Tensor,
    fell: torch.Tensor,
    tile_size: float,
    min_distance: float = 2.0,
    up_fraction: float = 0.6,
    down_fraction: float = 0.5,
    fall_moves_down: bool = True,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The rule measured against the episode's own commands, at the end of an episode.

    ``displacement`` [N, 2] is where the robot ended minus where it started (xy, m); ``commanded`` [N, 2] is where
    a perfect tracker would have ended, the commanded body velocity integrated in the world frame with the robot's
    own heading (``sum of R(yaw_t) v_cmd_t dt``); ``fell`` [N] marks episodes that ended in a fall. The progress is
    the displacement along the commanded one. Up: progress past the tile edge (legged_gym's rule), or a time-out
    after at least ``min_distance`` commanded with at least ``up_fraction`` of it walked. Down: a fall (unless
    ``fall_moves_down`` is off), or less than ``down_fraction`` of at least ``min_distance`` commanded walked.
    Otherwise the robot stays: episodes that asked for less than ``min_distance`` (standing, turning on the spot) say
    nothing about the terrain.
    Non-finite inputs (a blown-up env) move neither way.
    """
    progress, expected = commanded_progress(displacement, commanded)
    finite = torch.isfinite(progress)
    judged = expected >= min_distance
    up = finite & ((progress > tile_size / 2) | (~fell & judged & (progress >= up_fraction * expected)))
    down = finite & ~up & ((fell & fall_moves_down) | (judged & (progress < down_fraction * expected)))
    return up, down


def update_levels(
    levels: torch.Tensor,
    move_up: torch.Tensor,
    move_down: torch.Tensor,
    num_levels: int,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """``levels + up - down``, floored at 0; robots that pass the last level restart at a random level."""
    new = levels + move_up.long() - move_down.long()
    rand = torch.randint(0, num_levels, new.shape, device=new.device, generator=generator)
    return torch.where(new >= num_levels, rand, new.clamp(min=0))


def spawn_positions(
    origins: torch.Tensor,
    levels: torch.Tensor,
    cols: torch.Tensor,
    xy_range: float = 1.0,
    platform_radius: torch.Tensor | None = None,
    margin: float = 0.3,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Ground point under each robot's spawn: ``origins[levels, cols]`` + a uniform xy offset, ``[N, 3]``.

    The offset is uniform in ``+-xy_range``, limited to ``platform_radius[level, col] - margin`` (``margin``:
    robot footprint half size) when ``platform_radius`` is given, so z stays the platform height. Add the
    base height above ground to z.
    """
    pos = origins[levels, cols].clone()
    lim = torch.full_like(pos[:, 0], xy_range)
    if platform_radius is not None:
        lim = torch.minimum(lim, (platform_radius.to(pos)[levels, cols] - margin).clamp(min=0.0))
    u = torch.rand(pos.shape[0], 2, device=pos.device, generator=generator, dtype=pos.dtype)
    pos[:, :2] += (2.0 * u - 1.0) * lim[:, None]
    return pos


# --------------------------------------------------------------------------------------------------
# Table of physical values per level
# --------------------------------------------------------------------------------------------------
def level_table(cfg: TerrainCfg | None = None) -> str:
    """Markdown table of the built-in types' parameters per level, measured on generated tiles."""
    cfg = cfg or TerrainCfg(type="heightfield")
    n, h = cfg.cells_per_tile, cfg.horizontal_scale
    rows = [
        "| level | d | stair riser (m) | steps x tread (m), total rise (m) | slope grade (deg) | slope rise (m) "
        "| rough max abs height (m) (amplitude a) | obstacle height H (m) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    half, plat, tread = n // 2, round(cfg.platform_size / (2 * h)), round(cfg.stair_tread / h)
    num_steps = max(half - plat, 0) // tread
    for level in range(cfg.num_levels):
        d = cfg.difficulty(level)
        measured = {}
        for name in ("stairs_up", "slope_up", "rough", "obstacles"):
            tile = np.zeros((n, n))
            TERRAIN_TYPES[name](tile, d, np.random.default_rng([cfg.seed, level, 0]), cfg)
            measured[name] = tile
        st = measured["stairs_up"]
        riser = np.abs(np.diff(st, axis=0)).max()
        sl = measured["slope_up"]
        grade = np.abs(np.diff(sl, axis=0)).max() / h
        rough = np.abs(measured["rough"]).max()
        obst = np.abs(measured["obstacles"]).max()
        rows.append(
            f"| {level} | {d:.1f} | {riser:.3f} | {num_steps} x {cfg.stair_tread:.2f}, {st.max() - st.min():.2f} "
            f"| {grade:.2f} ({math.degrees(math.atan(grade)):.1f}) | {sl.max() - sl.min():.2f} "
            f"| {rough:.3f} ({_lin(cfg.rough_amplitude, d):.3f}) | {obst:.3f} |"
        )
    return "\n".join(rows)


def _main() -> None:
    parser = argparse.ArgumentParser(description="TRON1 terrain generator")
    parser.add_argument("--table", action="store_true", help="print the per-level table (markdown)")
    parser.add_argument("--stats", action="store_true", help="build the default terrain and print its size")
    args = parser.parse_args()
    if args.table:
        print(level_table())
    if args.stats:
        import time

        t0 = time.perf_counter()
        terrain = Terrain(TerrainCfg(type="heightfield"))
        t1 = time.perf_counter()
        spec = mujoco.MjSpec()
        terrain.add_to_spec(spec)
        model = spec.compile()
        t2 = time.perf_counter()
        nx, ny = terrain.heights.shape
        print(f"grid {nx} x {ny} = {nx * ny:,} vertices ({terrain.heights.nbytes / 2**20:.1f} MiB float32), "
              f"cell {terrain.cell_size} m, heights [{terrain.heights.min():.3f}, {terrain.heights.max():.3f}] m")
        print(f"columns: {terrain.tile_types}")
        print(f"generate {t1 - t0:.2f} s, add_to_spec + compile {t2 - t1:.2f} s, ngeom {model.ngeom} "
              f"({model.nhfield} hfields, {model.ngeom - model.nhfield} flat boxes), "
              f"largest hfield {model.hfield_nrow.max()} x {model.hfield_ncol.max()}")


if __name__ == "__main__":
    _main()
