"""Two fixed-level evaluations compared by the commit rule: the noise against simulated draws, the verdicts, the CLI
on files that ``barlowwalk.terrain_eval`` writes."""

from __future__ import annotations

import numpy as np
import pytest

from barlowwalk.terrain_compare import compare, main, summaries, verdict
from barlowwalk.terrain_eval import METRICS, write_outputs

TYPES = ("rough", "slope_up", "slope_down", "stairs_up", "stairs_down", "obstacles")
ENVS = 256


def grid(rates: dict[str, list[float]], envs: int = ENVS) -> dict[tuple[str, int], tuple[float, int]]:
    """Cells ``(type, level) -> (success rate, envs)`` from each type's rates at levels 0, 1, ..."""
    return {(t, level): (p, envs) for t, ps in rates.items() for level, p in enumerate(ps)}


def baseline_rates() -> dict[str, list[float]]:
    """A grid like the committed policy's: flat types near 100%, the stairs falling from 95% to 10%."""
    easy = [1.0, 1.0, 0.99, 0.99, 0.98, 0.96, 0.92, 0.88, 0.82, 0.78]
    stairs = [0.99, 0.98, 0.96, 0.93, 0.75, 0.55, 0.40, 0.28, 0.15, 0.10]
    return {t: list(stairs if t.startswith("stairs") else easy) for t in TYPES}


def with_change(rates: dict[str, list[float]], change: dict[tuple[str, int], float]) -> dict[str, list[float]]:
    out = {t: list(ps) for t, ps in rates.items()}
    for (t, level), delta in change.items():
        out[t][level] += delta
    return out


def test_the_noise_is_the_spread_of_simulated_draws():
    """Evaluations of one policy drawn many times: each summary's difference spreads by its standard error."""
    true = grid(baseline_rates())
    rng = np.random.default_rng(0)
    keys = list(true)
    p = np.array([true[k][0] for k in keys])

    def draw() -> dict[tuple[str, int], tuple[float, int]]:
        return {k: (s / ENVS, ENVS) for k, s in zip(keys, rng.binomial(ENVS, p))}

    deltas, errors = {}, {}
    for _ in range(2000):
        for name, d in summaries(draw(), draw()).items():
            deltas.setdefault(name, []).append(d.delta)
            errors.setdefault(name, []).append(d.std_error)
    for name in deltas:
        assert abs(np.mean(deltas[name])) < 0.15 * np.std(deltas[name])
        assert np.mean(errors[name]) == pytest.approx(np.std(deltas[name]), rel=0.08), name
    # at 256 envs per cell the stairs mean's noise is the "about 3 points" of two standard errors
    assert 2 * np.mean(errors["stairs L3-6"]) == pytest.approx(3.0, abs=0.5)


def test_the_rule():
    base = grid(baseline_rates())
    stairs_up = {("stairs_up", level): 0.08 for level in (3, 4, 5, 6)}
    cases = [
        # stairs ahead by 4 points (beyond 2 SE), nothing else moves
        (stairs_up, True, "stairs L3-6"),
        # stairs ahead as much, but the flat types lose 10 points at levels 7-9: all cells behind
        ({**stairs_up, **{(t, level): -0.10 for t in TYPES[:3] for level in (7, 8, 9)}}, False, "all cells"),
        # ahead by 1 point: within the noise
        ({("stairs_up", 4): 0.08}, False, "neither"),
        # stairs ahead, level 6 behind beyond its noise
        ({**stairs_up, ("obstacles", 6): -0.25, ("slope_down", 6): -0.25}, False, "level 6"),
    ]
    for change, better, why in cases:
        candidate = grid(with_change(baseline_rates(), change))
        got, text = verdict(summaries(candidate, base))
        assert got is better and why in text, (change, text)


def test_a_stairs_only_evaluation_compares_its_cells_and_a_missing_summary_gives_no_verdict():
    stairs = {t: ps for t, ps in baseline_rates().items() if t.startswith("stairs")}
    base = {k: v for k, v in grid(stairs).items() if k[1] in (3, 4, 5, 6)}
    candidate = {k: (p + 0.08, n) if k[0] == "stairs_up" else (p, n) for k, (p, n) in base.items()}
    text = compare(candidate, base, names=("new", "old"))
    assert "| stairs_up, levels 3-6 | 4 | 73.8 | 65.8 | +8.0 |" in text and "| ahead |" in text
    assert "new is **better** than old" in text
    assert "new: level 6 at >= 80%: 0 of 2 types; below: stairs_up 48%, stairs_down 40%" in text
    rough_only = {k: v for k, v in grid(baseline_rates()).items() if k[0] == "rough"}
    got, why = verdict(summaries(rough_only, rough_only))
    assert got is None and "stairs L3-6" in why


def write_eval(directory, rates: dict[str, list[float]]) -> None:
    cells = [{"type": t, "level": level, "envs": ENVS, "success_rate": p, "required_distance": 5.0,
              **{m: 1.0 - p if m == "fall_rate" else 0.1 for m in METRICS if m != "success_rate"}}
             for t, ps in rates.items() for level, p in enumerate(ps)]
    write_outputs(cells, {"checkpoint": "model_1.pt", "iteration": 1, "speed": 0.5, "episode_s": 20.0}, directory)


def test_cli_compares_terrain_eval_outputs_and_names_a_bad_path(tmp_path, capsys):
    write_eval(tmp_path / "new", with_change(baseline_rates(), {("stairs_down", 6): 0.5}))
    write_eval(tmp_path / "committed", baseline_rates())
    main([str(tmp_path / "new"), str(tmp_path / "committed" / "terrain_eval.json"), "--out", str(tmp_path / "c.md")])
    out = capsys.readouterr().out
    assert "| level 6 | 6 | 83.0 | 74.7 | +8.3 |" in out
    assert "new is **better** than committed (ahead by more than 2 standard errors: level 6, stairs L3-6" in out
    assert "new: level 6 at >= 80%: 5 of 6 types; below: stairs_up 40%" in out
    assert (tmp_path / "c.md").read_text() == out
    with pytest.raises(SystemExit) as exit_info:
        main([str(tmp_path / "missing"), str(tmp_path / "committed")])
    assert exit_info.value.code == 2 and "no terrain_eval.json at" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([str(tmp_path / "new"), str(tmp_path / "committed"), "--z", "0"])
    assert "--z must be above 0, got 0.0" in capsys.readouterr().err
