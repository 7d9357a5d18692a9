"""Training curves of a run resumed across two run directories: merged by iteration, pauses not counted."""

from __future__ import annotations

import pytest
from torch.utils.tensorboard import SummaryWriter

from barlowwalk.curves import main, read_curves, wall_clock_minutes


def _write_run(path, iterations, seconds_per_iteration):
    writer = SummaryWriter(str(path))
    for it in iterations:
        writer.add_scalar("Train/mean_reward", float(it), it)
        writer.add_scalar("Train/mean_episode_length", 10.0 * it, it)
        writer.add_scalar("Perf/collection_time", seconds_per_iteration / 2, it)
        writer.add_scalar("Perf/learning_time", seconds_per_iteration / 2, it)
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
