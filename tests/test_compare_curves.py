"""Training curves of several methods on one figure: resumed chains, seeds as a band, the terrain level."""

from __future__ import annotations

import pytest
from torch.utils.tensorboard import SummaryWriter

from barlowwalk.curves import compare_curves, main, parse_runs, smoothed


def _write_run(path, iterations, reward, terrain_level=None):
    writer = SummaryWriter(str(path))
    for it in iterations:
        writer.add_scalar("Train/mean_reward", reward(it), it)
        writer.add_scalar("Train/mean_episode_length", 10.0 * it, it)
        writer.add_scalar("Metrics/lin_vel_error", 1.0 / (1 + it), it)
        if terrain_level is not None:
            writer.add_scalar("Curriculum/terrain_level", terrain_level(it), it)
    writer.close()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    _write_run(root / "a1", range(0, 5), lambda it: float(it), lambda it: 0.1 * it)  # seed 1, then resumed:
    _write_run(root / "a1_resumed", range(5, 10), lambda it: float(it), lambda it: 0.1 * it)
    _write_run(root / "a2", range(0, 8), lambda it: float(it) + 2.0, lambda it: 0.3 * it)  # seed 2, shorter
    _write_run(root / "b", range(0, 10), lambda it: -1.0)  # no terrain curriculum
    return root


def test_seeds_become_a_mean_and_a_band_over_the_common_iterations(runs):
    specs = [f"barlow={runs / 'a1'},{runs / 'a1_resumed'}", f"barlow={runs / 'a2'}", f"ppo={runs / 'b'}"]
    parsed = parse_runs(specs)
    assert [len(chain) for chain in parsed["barlow"]] == [2, 1] and len(parsed["ppo"]) == 1
    bands = compare_curves(parsed)
    iterations, mean, low, high = bands["barlow"]["reward"]
    assert iterations.tolist() == list(range(8))  # seed 2 stopped at 7
    assert mean.tolist() == [it + 1.0 for it in range(8)]
    assert low.tolist() == [float(it) for it in range(8)] and high.tolist() == [it + 2.0 for it in range(8)]
    assert bands["barlow"]["terrain_level"][1][-1] == pytest.approx(0.2 * 7)
    assert len(bands["ppo"]["terrain_level"][0]) == 0 and bands["ppo"]["reward"][1].tolist() == [-1.0] * 10


def test_smoothing_is_a_trailing_mean():
    assert smoothed({0: 0.0, 1: 2.0, 2: 4.0, 3: 6.0}, 2) == {0: 0.0, 1: 1.0, 2: 3.0, 3: 5.0}
    assert smoothed({0: 1.0}, 1) == {0: 1.0}


def test_cli_compares_methods_in_one_png(runs, tmp_path, capsys):
    out = tmp_path / "compare.png"
    main(["--run", f"barlow={runs / 'a1'},{runs / 'a1_resumed'}", "--run", f"barlow={runs / 'a2'}",
          "--run", f"ppo={runs / 'b'}", "--out", str(out)])
    printed = capsys.readouterr().out
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| barlow | 2 | 7 | 8 |" in printed and "| ppo | 1 | 9 | -1 |" in printed
    with pytest.raises(SystemExit):
        main(["--run", "barlow", "--out", str(out)])
    assert "--run barlow: give LABEL=RUN_DIR" in capsys.readouterr().err
