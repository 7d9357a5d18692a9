"""What the probes beside this file share: the bar's evaluation env on chosen terrain cells, its robots placed there.

    CHECKPOINT [ENVS_PER_CELL] [TYPE:LEVEL ...] [KEY=VALUE ...]

Cells default to ``defaults``; ``KEY=VALUE`` arguments are the probe's own options, and ``bounce=K`` sets
``env.domain_rand.restitution_bounce_steps`` to K (PhysX's bounce rule, docs/domain_randomization.md). One 20 s episode
per env forward at 0.5 m/s with randomization, pushes and noise on, as in ``barlowwalk.terrain_eval``.
"""

from __future__ import annotations

from dataclasses import dataclass

from barlowwalk.loading import load_policy
from barlowwalk.terrain_eval import DEFAULT_SPEED, assign_cells, eval_overrides


@dataclass
class PlacedCells:
    checkpoint: str
    per_cell: int
    cells: list[tuple[str, int]]
    options: dict[str, str]
    loaded: object  # barlowwalk.loading's policy and env
    assignment: object  # barlowwalk.terrain_eval.assign_cells's

    @property
    def env(self):
        return self.loaded.env

    def in_cells(self):
        """(cell index, terrain type, level) of the asked cells, in the assignment's order."""
        return [(c, t, level) for c, (t, level) in enumerate(self.assignment.cells) if (t, level) in self.cells]


def placed_cells(argv: list[str], defaults: tuple[str, ...]) -> PlacedCells:
    checkpoint = argv[0]
    per_cell = int(argv[1]) if len(argv) > 1 else 128
    options = dict(a.split("=", 1) for a in argv[2:] if "=" in a)
    specs = [a for a in argv[2:] if "=" not in a] or list(defaults)
    cells = [(s.split(":")[0], int(s.split(":")[1])) for s in specs]
    types = list(dict.fromkeys(t for t, _ in cells))
    levels = sorted({level for _, level in cells})
    num_envs = per_cell * len(types) * len(levels)
    sets = [f"env.domain_rand.restitution_bounce_steps={options['bounce']}"] if "bounce" in options else None
    loaded = load_policy(checkpoint, "cpu", num_envs, overrides=eval_overrides(DEFAULT_SPEED), sets=sets)
    assignment = assign_cells(loaded.env.terrain, types, levels, loaded.env.num_envs, loaded.env.device)
    loaded.env.place_on_tiles(assignment.levels, assignment.cols)
    return PlacedCells(checkpoint, per_cell, cells, options, loaded, assignment)
