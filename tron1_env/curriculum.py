"""Curricula: the terrain level of every robot (legged_gym's rule) and velocity-command ranges that widen.

Both keep their state in device tensors and are updated with masks, so they add no host synchronisation to a
step. The rules (docs/domain_randomization.md):

- Terrain (``rule: commanded_distance``, the default): when an episode ends, the robot's displacement from its
  spawn point is compared with the displacement its commands asked for (the commanded body velocity integrated
  with the robot's own heading). It moves up a level if it walked past the tile edge, or if it timed out having
  walked at least ``up_fraction`` of at least ``min_distance`` commanded; down if it fell, or walked less than
  ``down_fraction`` of at least ``min_distance`` commanded (:func:`tron1_env.terrain.commanded_distance_moves`).
  ``rule: legged_gym`` is legged_gym's: up past the tile edge (measured from the tile centre), down below
  ``|v_cmd| * T / 2`` of the last command (:func:`tron1_env.terrain.curriculum_moves`); with commands resampled
  every 5 s in new directions a perfect tracker is demoted in half of its episodes (docs/rough_curriculum.md).
  Levels never go below 0; one that moves up from the top level restarts at a random level (``update_levels``).
  A robot's column (terrain type) never changes.
- Commands: every ``update_interval_s``, if the mean tracking reward of the envs' last finished episodes
  exceeds ``threshold`` of its maximum, the command range widens by ``step`` on both sides, up to the limits
  (vx and vy follow ``tracking_lin_vel``, the yaw rate ``tracking_ang_vel``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import torch

from tron1_env.config import CommandsCfg
from tron1_env.terrain import (
    Terrain,
    assign_tiles,
    commanded_distance_moves,
    curriculum_moves,
    spawn_positions,
    update_levels,
)
from tron1_env.utils.config import ConfigError


@dataclass
class TerrainCurriculumCfg:
    enabled: bool = True
    """Move robots between levels; off: each robot keeps a random level of the whole grid."""
    max_init_level: int = 5
    """Robots start at a level uniform in [0, max_init_level] (legged_gym's max_init_terrain_level)."""
    spawn_xy_range: float = 1.0
    """Robots spawn uniformly within +-this (m) of their tile's centre, limited to the tile's flat platform."""
    spawn_margin: float = 0.3
    """Half size of the robot's footprint (m): the spawn range stays this far inside the platform."""
    rule: Literal["commanded_distance", "legged_gym"] = "commanded_distance"
    """How a finished episode moves its robot (module docstring)."""
    min_distance: float = 2.0
    """commanded_distance: episodes that commanded a displacement shorter than this (m) move only by a fall (down)
    or by walking past the tile edge (up); 2 m leaves the 3 m spawn platform."""
    up_fraction: float = 0.6
    """commanded_distance: share of the commanded displacement a timed-out episode must walk to move up. 0.6 since
    the eighteenth session (0.8 before): the policy walks a median 0.6-0.8 of what its commands ask, and at 0.6 the
    stairs envs reach taller risers sooner and learn them at least as well (docs/rough_curriculum.md, sections 18
    and 19); the fixed-level evaluation counts half the commanded distance a success."""
    down_fraction: float = 0.5
    """commanded_distance: an episode that walks less than this share of it moves down."""
    fall_moves_down: bool = True
    """commanded_distance: a fall moves the robot down whatever it walked; off, a fall counts only by the distance
    walked (down below ``down_fraction``, else it stays), as in legged_gym's rule."""

    def __post_init__(self) -> None:
        if self.rule not in ("commanded_distance", "legged_gym"):
            raise ConfigError("'curriculum.terrain.rule' must be 'commanded_distance' or 'legged_gym', "
                              f"got {self.rule!r}.")
        if not 0.0 <= self.down_fraction <= self.up_fraction:
            raise ConfigError("'curriculum.terrain.down_fraction' and 'up_fraction' need 0 <= down_fraction <= "
                              f"up_fraction, got {self.down_fraction} and {self.up_fraction}.")


@dataclass
class CommandCurriculumCfg:
    enabled: bool = True
    """Widen the command ranges from ``commands.*`` (the start) towards the limits below."""
    lin_vel_x: list[float] = field(default_factory=lambda: [-0.8, 1.0])
    """Widest forward-velocity range (m/s)."""
    lin_vel_y: list[float] = field(default_factory=lambda: [-0.5, 0.5])
    """Widest lateral-velocity range (m/s)."""
    ang_vel_yaw: list[float] = field(default_factory=lambda: [-1.0, 1.0])
    """Widest yaw-rate range (rad/s)."""
    step: list[float] = field(default_factory=lambda: [0.1, 0.1, 0.1])
    """Widening of (vx, vy, yaw rate) on each side per update."""
    threshold: float = 0.8
    """Widen when the mean tracking reward per second exceeds this fraction of its weight (legged_gym's 0.8)."""
    update_interval_s: float | None = None
    """Seconds between updates (None: one episode length)."""


@dataclass
class CurriculumCfg:
    terrain: TerrainCurriculumCfg = field(default_factory=TerrainCurriculumCfg)
    commands: CommandCurriculumCfg = field(default_factory=CommandCurriculumCfg)


class TerrainCurriculum:
    """The tile (level, column) of every env on the terrain grid, and where it spawns.

    Envs are spread evenly over the columns (``assign_tiles``) and keep their column; levels follow the rule
    of the module docstring when ``cfg.enabled``.

    Attributes:
        levels, cols: [N] int64 tile of each env.
        start_xy: [N, 2] where each env's episode started (world xy).
        commanded_xy: [N, 2] the displacement its commands asked for so far in the episode (:meth:`accumulate`).
        origins: [num_levels, num_cols, 3] tile centres (x, y, ground height).
        type_names: terrain types that have envs, in ``terrain.cfg.types`` order.
        column_types: terrain type of each column of the grid (``terrain.tile_types``).
    """

    def __init__(
        self,
        terrain: Terrain,
        cfg: TerrainCurriculumCfg,
        num_envs: int,
        episode_length_s: float,
        device: torch.device,
        generator: torch.Generator,
    ) -> None:
        self.cfg = cfg
        self.num_levels, num_cols = terrain.cfg.num_levels, terrain.cfg.num_cols
        self.tile_size = terrain.cfg.tile_size
        self.episode_length_s = episode_length_s
        self.generator = generator
        self.origins = terrain.origins_tensor(device)
        self.platform_radius = torch.as_tensor(terrain.platform_radius, device=device)
        max_init = cfg.max_init_level if cfg.enabled else self.num_levels - 1
        self.col_type_ids = torch.as_tensor(terrain.col_type_ids, device=device)
        self.all_type_names = list(terrain.cfg.types)
        self.column_types = list(terrain.tile_types)
        self.levels, self.cols = assign_tiles(num_envs, self.num_levels, num_cols, max_init, device, generator)
        self.start_xy = torch.zeros(num_envs, 2, device=device)
        self.commanded_xy = torch.zeros(num_envs, 2, device=device)
        self._index_types()

    def _index_types(self) -> None:
        """``type_names`` and the weights of the per-type mean levels, from ``cols`` (one host sync)."""
        env_types = self.col_type_ids[self.cols]  # [N]
        counts = torch.bincount(env_types, minlength=len(self.all_type_names)).cpu()
        present = [k for k in range(len(self.all_type_names)) if counts[k] > 0]
        self.type_names = [self.all_type_names[k] for k in present]
        # [N, T]: env i has terrain type type_names[t]; per-type mean levels are one matrix product.
        one_hot = env_types.unsqueeze(1) == torch.tensor(present, device=env_types.device).unsqueeze(0)
        self._type_weights = one_hot.float() / one_hot.sum(dim=0, keepdim=True)

    def place(self, levels: torch.Tensor, cols: torch.Tensor) -> None:
        """Put env i on tile (``levels[i]``, ``cols[i]``) (both [N] int); it spawns there from its next reset.
        With ``cfg.enabled`` false the envs stay there (an evaluation at fixed levels)."""
        n = self.levels.shape[0]
        if levels.shape != (n,) or cols.shape != (n,):
            raise ValueError(f"place: levels and cols must have shape [{n}], got {tuple(levels.shape)}, "
                             f"{tuple(cols.shape)}")
        num_cols = self.origins.shape[1]
        if bool((levels < 0).any() | (levels >= self.num_levels).any() | (cols < 0).any() | (cols >= num_cols).any()):
            raise ValueError(f"place: levels must be in [0, {self.num_levels - 1}] and cols in [0, {num_cols - 1}]")
        self.levels.copy_(levels)
        self.cols.copy_(cols)
        self._index_types()

    def env_origins(self) -> torch.Tensor:
        """[N, 3] centre of each env's tile (x, y, ground height)."""
        return self.origins[self.levels, self.cols]

    def tile_offset(self, base_xy: torch.Tensor) -> torch.Tensor:
        """[N] how far each env's ``base_xy`` [N, 2] is from its own tile's centre along the farther axis (m): past
        half a tile it has left the tile, within ``platform_radius`` it is on the flat platform."""
        return (base_xy - self.env_origins()[:, :2]).abs().amax(dim=1)

    def spawn_xy(self) -> torch.Tensor:
        """[N, 2] a random spawn point on each env's tile platform (every env; the caller masks)."""
        points = spawn_positions(
            self.origins, self.levels, self.cols, self.cfg.spawn_xy_range, self.platform_radius,
            self.cfg.spawn_margin, self.generator,
        )
        return points[:, :2]

    def begin(self, mask: torch.Tensor, base_xy: torch.Tensor) -> None:
        """The envs in ``mask`` [N] start an episode at ``base_xy`` [N, 2]: nothing commanded yet."""
        self.start_xy.copy_(torch.where(mask.unsqueeze(1), base_xy, self.start_xy))
        self.commanded_xy.masked_fill_(mask.unsqueeze(1), 0.0)

    def accumulate(self, base_yaw: torch.Tensor, command_xy: torch.Tensor, dt: float) -> None:
        """One policy step of ``dt`` s under the body-frame planar commands ``command_xy`` [N, 2] at heading
        ``base_yaw`` [N] (rad): add the world-frame displacement a perfect tracker would make."""
        cos, sin = torch.cos(base_yaw), torch.sin(base_yaw)
        vx, vy = command_xy.unbind(1)
        self.commanded_xy += dt * torch.stack([cos * vx - sin * vy, sin * vx + cos * vy], dim=1)

    def update(self, mask: torch.Tensor, base_xy: torch.Tensor, command_xy: torch.Tensor, fell: torch.Tensor) -> None:
        """Move the envs in ``mask`` [N] (whose episodes just ended) by the rule; ``base_xy`` [N, 2] is where
        they ended, ``command_xy`` [N, 2] their last planar velocity command (the legged_gym rule reads it),
        ``fell`` [N] whether the episode ended in a fall. A non-finite position (a blown-up env) moves neither way."""
        if not self.cfg.enabled:
            return
        up, down = self.moves(base_xy, command_xy, fell)
        levels = update_levels(self.levels, up & mask, down & mask, self.num_levels, self.generator)
        self.levels.copy_(levels)

    def moves(self, base_xy: torch.Tensor, command_xy: torch.Tensor, fell: torch.Tensor):
        """``([N] up, [N] down)``: what the rule says of every env if its episode ended now (arguments as
        :meth:`update`)."""
        cfg = self.cfg
        if cfg.rule == "legged_gym":
            distance = (base_xy - self.env_origins()[:, :2]).norm(dim=1)
            return curriculum_moves(distance, command_xy.norm(dim=1), self.episode_length_s, self.tile_size)
        return commanded_distance_moves(
            base_xy - self.start_xy, self.commanded_xy, fell, self.tile_size, cfg.min_distance,
            cfg.up_fraction, cfg.down_fraction, cfg.fall_moves_down,
        )

    def state_dict(self) -> dict[str, torch.Tensor | list[str]]:
        """What a resumed run needs to continue the curriculum: every env's tile (CPU tensors) and the terrain type
        of every column, which the levels are only valid for."""
        return {"levels": self.levels.cpu(), "cols": self.cols.cpu(), "column_types": list(self.column_types)}

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        """Continue the curriculum of :meth:`state_dict`: each env takes the level of the saved env with its index
        when the saved run had the same envs on the same columns, else that of a random saved env of its column
        (another ``num_envs``: the levels per terrain column keep their distribution). A state saved on columns of
        other terrain types (another ``terrain.types``, ``proportions`` or ``num_cols``) gives each env the level of a
        random saved env on a column of its own column's type (the levels per terrain type keep their distribution);
        a type that the saved run had no column of is refused (start such a run with ``--init_from`` instead). The
        envs move at their next reset."""
        saved_types = state.get("column_types")  # older checkpoints lack it
        levels, cols = state["levels"].to(self.levels.device), state["cols"].to(self.cols.device)
        same_grid = saved_types is None or list(saved_types) == self.column_types
        if same_grid and levels.shape == self.levels.shape and torch.equal(cols, self.cols):
            self.levels.copy_(levels.clamp(0, self.num_levels - 1))
            return
        if same_grid:  # levels by column
            saved_group, my_group = cols, self.cols
            labels = [f"column {col}" for col in range(len(self.column_types))]
        else:  # levels by terrain type
            names = sorted(set(saved_types) | set(self.column_types))
            saved_group = torch.tensor([names.index(t) for t in saved_types], device=cols.device)[cols]
            my_group = torch.tensor([names.index(t) for t in self.column_types], device=cols.device)[self.cols]
            labels = [f"a column of type {name!r}" for name in names]
        new = torch.zeros_like(self.levels)
        for group in my_group.unique().tolist():
            saved = levels[saved_group == group]
            mine = my_group == group
            if saved.numel() == 0:
                raise ConfigError(f"The saved terrain curriculum has no env on {labels[group]} (saved columns: "
                                  f"{list(saved_types) if saved_types is not None else 'not recorded'}): start the "
                                  "run with --init_from instead.")
            pick = torch.randint(0, saved.numel(), (int(mine.sum()),), device=saved.device, generator=self.generator)
            new[mine] = saved[pick]
        self.levels.copy_(new.clamp(0, self.num_levels - 1))

    def log(self) -> dict[str, torch.Tensor]:
        """TensorBoard scalars: the mean level, and the mean level per terrain type (0-dim tensors)."""
        levels = self.levels.float()
        per_type = levels @ self._type_weights  # [T]
        log = {"Curriculum/terrain_level": levels.mean()}
        for k, name in enumerate(self.type_names):
            log[f"Curriculum/terrain_level/{name}"] = per_type[k]
        return log


class CommandCurriculum:
    """Ranges of (vx, vy, yaw rate) that new commands are drawn from, widened as tracking improves.

    Attributes:
        lows, highs: [3] current ranges (device tensors, updated in place).
    """

    def __init__(self, cfg: CommandCurriculumCfg, commands: CommandsCfg, device: torch.device) -> None:
        self.cfg = cfg
        start = [commands.lin_vel_x, commands.lin_vel_y, commands.ang_vel_yaw]
        limits = [cfg.lin_vel_x, cfg.lin_vel_y, cfg.ang_vel_yaw]
        if len(cfg.step) != 3:
            raise ConfigError("'curriculum.commands.step' needs three values: vx, vy, yaw rate.")
        self.lows = torch.tensor([r[0] for r in start], device=device)
        self.highs = torch.tensor([r[1] for r in start], device=device)
        self.limit_lows = torch.tensor([r[0] for r in limits], device=device)
        self.limit_highs = torch.tensor([r[1] for r in limits], device=device)
        self.step = torch.tensor(cfg.step, device=device)

    def update(self, tracking: torch.Tensor, when: torch.Tensor | None = None) -> None:
        """Widen the range of each command whose ``tracking`` [3] (mean tracking reward per second over its
        weight, for vx, vy, yaw rate) exceeds the threshold; with ``when`` [] (bool), only if it holds (a device-side
        condition, for CUDA graphs). Ranges never narrow."""
        good = tracking > self.cfg.threshold
        if when is not None:
            good &= when
        lows = torch.minimum(self.lows, torch.maximum(self.lows - self.step, self.limit_lows))
        highs = torch.maximum(self.highs, torch.minimum(self.highs + self.step, self.limit_highs))
        self.lows.copy_(torch.where(good, lows, self.lows))
        self.highs.copy_(torch.where(good, highs, self.highs))

    def state_dict(self) -> dict[str, torch.Tensor]:
        """The current ranges (CPU tensors), for a resumed run."""
        return {"lows": self.lows.cpu(), "highs": self.highs.cpu()}

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        """Continue from the ranges of :meth:`state_dict`, kept within this config's limits."""
        self.lows.copy_(torch.maximum(state["lows"].to(self.lows), self.limit_lows))
        self.highs.copy_(torch.minimum(state["highs"].to(self.highs), self.limit_highs))

    def log(self) -> dict[str, torch.Tensor]:
        """TensorBoard scalars: the upper end of each range (0-dim tensors)."""
        return {
            "Curriculum/lin_vel_x_max": self.highs[0].clone(),
            "Curriculum/lin_vel_x_min": self.lows[0].clone(),
            "Curriculum/lin_vel_y_max": self.highs[1].clone(),
            "Curriculum/ang_vel_yaw_max": self.highs[2].clone(),
        }
