"""Two fixed-level evaluations compared by the rule that decides whether a rough checkpoint replaces the committed one.

    python -m barlowwalk.terrain_compare CANDIDATE BASELINE [--z 2] [--out FILE.md]

``CANDIDATE`` and ``BASELINE`` are ``barlowwalk.terrain_eval`` outputs (a ``terrain_eval.json`` or its directory),
best from one device and one call at the same envs per cell: on the GPU the same seed does not replay the same
rollouts, so every evaluation is its own draw. Over the cells both hold, three summaries of the success rate (%),
each the plain mean of its cells:

- ``level 6``: every type at the bar's level;
- ``stairs L3-6``: the stairs types at levels 3-6, where the committed policies still differ;
- ``all cells``: every cell.

Each difference comes with its noise, the binomial standard error of a difference of two such means: with ``k``
cells, ``sqrt(sum_c p_c (1 - p_c) (1/n_c + 1/m_c)) / k``, ``p_c`` the two evaluations' pooled success rate in cell
``c`` and ``n_c``, ``m_c`` their envs there. At 256 envs per cell that is about 1.3 points for ``stairs L3-6``, so
``--z 2`` is the "about 3 points" of docs/rough_curriculum.md.

**The rule** (docs/rough_curriculum.md, "Recommended GPU runs"): the candidate is better when the level-6 or the stairs
mean is ahead by more than ``z`` standard errors, neither of the two is behind by more, and the all-cells mean is not
behind by more. The per-type rows (each type's mean over its levels) show where a difference comes from. Last, the
bar's level-6 check for each evaluation: the types that succeed in at least 80% of their level-6 episodes.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path

from barlowwalk.terrain_eval import PASS_RATE

BAR_LEVEL = 6
"""The bar's level: 80% success there on every type."""
STAIRS_LEVELS = (3, 4, 5, 6)
"""Levels of the ``stairs L3-6`` summary."""
Z = 2.0
"""Standard errors a difference must exceed to count as ahead or behind."""

Cells = dict[tuple[str, int], tuple[float, int]]
"""``(type, level) -> (success rate, envs)``."""


@dataclass
class Difference:
    """One summary of two evaluations: the means (%), their difference and its standard error (points)."""

    name: str
    cells: int
    candidate: float
    baseline: float
    std_error: float

    @property
    def delta(self) -> float:
        return self.candidate - self.baseline

    def call(self, z: float) -> str:
        """``ahead``, ``behind`` or ``level``: the difference against ``z`` standard errors."""
        if self.delta > z * self.std_error:
            return "ahead"
        return "behind" if self.delta < -z * self.std_error else "level"


def load_cells(path: str | Path) -> Cells:
    """The cells of a ``terrain_eval.json`` (or of the directory that holds one)."""
    path = Path(path)
    if path.is_dir():
        path = path / "terrain_eval.json"
    if not path.is_file():
        raise FileNotFoundError(f"no terrain_eval.json at {path} (give barlowwalk.terrain_eval's --out directory)")
    cells = json.loads(path.read_text())["cells"]
    return {(c["type"], c["level"]): (c["success_rate"], c["envs"]) for c in cells}


def difference(name: str, candidate: Cells, baseline: Cells, keys: list[tuple[str, int]]) -> Difference | None:
    """The summary ``name`` over ``keys`` (cells both evaluations hold); None when there are none."""
    if not keys:
        return None
    variance = 0.0
    for key in keys:
        (p, n), (q, m) = candidate[key], baseline[key]
        pooled = (p * n + q * m) / (n + m)
        variance += pooled * (1.0 - pooled) * (1.0 / n + 1.0 / m)
    k = len(keys)
    return Difference(name, k, 100.0 * sum(candidate[c][0] for c in keys) / k,
                      100.0 * sum(baseline[c][0] for c in keys) / k, 100.0 * math.sqrt(variance) / k)


def summaries(candidate: Cells, baseline: Cells) -> dict[str, Difference | None]:
    """``level 6``, ``stairs L3-6`` and ``all cells`` over the cells both evaluations hold."""
    shared = sorted(set(candidate) & set(baseline))
    pick = {
        f"level {BAR_LEVEL}": [c for c in shared if c[1] == BAR_LEVEL],
        f"stairs L{STAIRS_LEVELS[0]}-{STAIRS_LEVELS[-1]}": [
            c for c in shared if c[0].startswith("stairs") and c[1] in STAIRS_LEVELS],
        "all cells": shared,
    }
    return {name: difference(name, candidate, baseline, keys) for name, keys in pick.items()}


def per_type(candidate: Cells, baseline: Cells) -> list[Difference]:
    """Each type's mean over the levels both evaluations hold, in the candidate's order of types."""
    shared = set(candidate) & set(baseline)
    rows = []
    for name in dict.fromkeys(t for t, _ in candidate):
        levels = sorted(level for t, level in shared if t == name)
        if levels:
            keys = [(name, level) for level in levels]
            rows.append(difference(f"{name}, levels {levels[0]}-{levels[-1]}", candidate, baseline, keys))
    return rows


def verdict(sums: dict[str, Difference | None], z: float = Z) -> tuple[bool | None, str]:
    """The rule: ``(better, why)``; ``better`` is None when a summary has no cells in both evaluations."""
    level, stairs, every = sums.values()
    if level is None or stairs is None or every is None:
        missing = [name for name, d in sums.items() if d is None]
        return None, f"the two evaluations share no cells of {', '.join(missing)}"
    calls = {d.name: d.call(z) for d in (level, stairs, every)}
    if "ahead" not in (calls[level.name], calls[stairs.name]):
        return False, f"neither {level.name} nor {stairs.name} is ahead by more than {z:g} standard errors"
    behind = [name for name, call in calls.items() if call == "behind"]
    if behind:
        return False, f"behind by more than {z:g} standard errors: {', '.join(behind)}"
    ahead = [name for name in (level.name, stairs.name) if calls[name] == "ahead"]
    return True, f"ahead by more than {z:g} standard errors: {', '.join(ahead)}; nothing behind"


def bar_check(cells: Cells, pass_rate: float = PASS_RATE) -> str:
    """Which types pass the bar's level (``pass_rate`` of its episodes succeed) and which do not."""
    at_bar = {t: p for (t, level), (p, _) in cells.items() if level == BAR_LEVEL}
    if not at_bar:
        return f"no level-{BAR_LEVEL} cells"
    passed = [t for t, p in at_bar.items() if p >= pass_rate]
    failed = [f"{t} {100 * p:.0f}%" for t, p in at_bar.items() if p < pass_rate]
    return (f"level {BAR_LEVEL} at >= {100 * pass_rate:.0f}%: {len(passed)} of {len(at_bar)} types"
            + (f"; below: {', '.join(failed)}" if failed else ""))


def compare(candidate: Cells, baseline: Cells, z: float = Z, names: tuple[str, str] = ("candidate", "baseline")) -> str:
    """The comparison as markdown: the summaries, the per-type rows, the verdict and both bar checks."""
    def rows(diffs: list[Difference | None]) -> list[str]:
        return [f"| {d.name} | {d.cells} | {d.candidate:.1f} | {d.baseline:.1f} | {d.delta:+.1f} | {d.std_error:.1f} | "
                f"{d.call(z)} |" for d in diffs if d is not None]

    sums = summaries(candidate, baseline)
    better, why = verdict(sums, z)
    header = [f"| success (%) | cells | {names[0]} | {names[1]} | difference | noise (1 SE) | beyond {z:g} SE |",
              "|---|---|---|---|---|---|---|"]
    decision = {True: "better", False: "not better", None: "undecided"}[better]
    return "\n".join([
        *header, *rows(list(sums.values())), "", *header, *rows(per_type(candidate, baseline)), "",
        f"Verdict over the {len(set(candidate) & set(baseline))} cells both hold: {names[0]} is **{decision}** than "
        f"{names[1]} ({why}).", "",
        f"- {names[0]}: {bar_check(candidate)}", f"- {names[1]}: {bar_check(baseline)}",
    ])


def label(path: str) -> str:
    """An evaluation's name in the tables: its directory's."""
    path = Path(path)
    return path.parent.name if path.suffix == ".json" else path.name


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("candidate", help="terrain_eval.json of the candidate, or its directory")
    parser.add_argument("baseline", help="terrain_eval.json of the committed checkpoint, or its directory")
    parser.add_argument("--z", type=float, default=Z, help="standard errors that make a difference (default 2)")
    parser.add_argument("--out", help="also write the comparison to this markdown file")
    args = parser.parse_args(argv)
    if args.z <= 0:
        parser.error(f"--z must be above 0, got {args.z}")
    try:
        candidate, baseline = load_cells(args.candidate), load_cells(args.baseline)
    except (FileNotFoundError, KeyError, json.JSONDecodeError) as error:
        parser.error(f"not a terrain_eval output: {error}")
    text = compare(candidate, baseline, args.z, (label(args.candidate), label(args.baseline)))
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
