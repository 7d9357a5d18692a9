"""Training curves of a run resumed across two run directories: merged by iteration, pauses not counted."""

from __future__ import annotations

import pytest
from torch.utils.tensorboard import SummaryWriter

from barlowwalk.curves import level_milestones, main, read_curves, wall_clock_minutes


def _write_run(path, iterations, seconds_per_iteration, levels=None, fps=1000.0):
    writer = SummaryWriter(str(path))
    for it in iterations:
        writer.add_scalar("Train/mean_reward", float(it), it)
        writer.add_scalar("Train/mean_episode_length", 10.0 * it, it)
        writer.add_scalar("Perf/collection_time", seconds_per_iteration / 2, it)
        writer.add_scalar("Perf/learning_time", seconds_per_iteration / 2, it)
        writer.add_scalar("Perf/total_fps", fps, it)
        if levels is not None:
            writer.add_scalar("Curriculum/terrain_level", levels(it), it)
    writer.close()


def test_resumed_runs_merge_into_one_curve(tmp_path, capsys):
    _write_run(tmp_path / "first", range(0, 6), 6.0)  # iteration 5 was saved, then the job ended
    _write_run(tmp_path / "resumed", range(6, 10), 12.0)
    curves = read_curves([tmp_path / "first", tmp_path / "resumed"])
    assert sorted(curves["reward"]) == list(range(10))
    assert curves["episode_length"][9] == 90.0
    assert wall_clock_minutes(curves)[9] == pytest.approx((6 * 6.0 + 4 * 12.0) / 60)

    out = tmp_path / "curves.png"
    main([str(tmp_path / "first"), str(tmp_path / "resumed"), "--out", str(out)])
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "10 iterations, last 9" in capsys.readouterr().out


def test_a_directory_without_events_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match=str(tmp_path)):
        read_curves([tmp_path])


def test_minutes_and_env_steps_to_each_terrain_level(tmp_path, capsys):
    """A rough run's curriculum across a resume: the iteration from which the mean level held each level, with the
    training minutes and env steps up to it; the random start levels, lost at once, count for nothing."""
    start = {0: 2.4, 1: 0.5, 2: 1.0, 3: 0.9, 4: 2.0, 5: 2.5}
    _write_run(tmp_path / "first", range(0, 6), 6.0, levels=start.get)
    _write_run(tmp_path / "resumed", range(6, 10), 12.0, levels=lambda it: 1.5 + 0.2 * it, fps=500.0)
    curves = read_curves([tmp_path / "first", tmp_path / "resumed"])
    # levels: 2.4, .5, 1, .9, 2, 2.5, then 2.7, 2.9, 3.1, 3.3
    assert [(level, it) for level, it, _, _ in level_milestones(curves)] == [(1, 4), (2, 4), (3, 8)]
    level, it, minutes, steps = level_milestones(curves)[2]
    assert minutes == pytest.approx((6 * 6.0 + 3 * 12.0) / 60)
    assert steps == pytest.approx(6 * 6.0 * 1000.0 + 3 * 12.0 * 500.0)
    main([str(tmp_path / "first"), str(tmp_path / "resumed"), "--out", str(tmp_path / "curves.png")])
    out = capsys.readouterr().out
    assert "| 3 | 8 | 1.2 | 0.1 M |" in out and "highest 3.30 (iteration 9)" in out
