"""RunLogger keeps the same episode statistics as rsl-rl's Logger, without syncing per step."""

from __future__ import annotations

import torch
from rsl_rl.utils.logger import Logger
from torch.utils.tensorboard import SummaryWriter

from barlowwalk.logger import EPISODE_WINDOW, RunLogger


def _logger(cls, num_envs, log_dir):
    cfg = {"algorithm": {}, "num_steps_per_env": 4}
    logger = cls(None, cfg, {}, num_envs, False, 1, 0, "cpu")
    logger.writer = SummaryWriter(str(log_dir))
    return logger


def test_episode_window_matches_rsl_rl(tmp_path):
    num_envs, generator = 37, torch.Generator().manual_seed(0)
    ours, theirs = _logger(RunLogger, num_envs, tmp_path / "a"), _logger(Logger, num_envs, tmp_path / "b")
    for step in range(300):
        rewards = torch.randn(num_envs, generator=generator)
        dones = (torch.rand(num_envs, generator=generator) < 0.05).float()
        extras = {"log": {"step": torch.tensor(float(step))}}
        ours.process_env_step(rewards, dones, extras)
        theirs.process_env_step(rewards, dones, extras)
        if step in (3, 40, 299):  # before, around and well after the window fills
            ours.log(step, 0, 300, 0.1, 0.1, {}, 1e-3, torch.ones(2), None)
            assert sorted(ours.rewbuffer) == sorted(theirs.rewbuffer)
            assert sorted(ours.lenbuffer) == sorted(theirs.lenbuffer)
    assert len(ours.rewbuffer) == EPISODE_WINDOW
    torch.testing.assert_close(ours.cur_reward_sum, theirs.cur_reward_sum)


def test_partial_episodes_are_not_recorded_and_the_window_travels(tmp_path):
    logger = _logger(RunLogger, 4, tmp_path / "a")
    logger.start_episodes(partial=True)  # the episodes in progress began before learning started
    rewards = torch.ones(4)
    def step(dones, time_outs):
        logger.process_env_step(rewards, torch.tensor(dones), {"time_outs": torch.tensor(time_outs)})

    step([1.0, 1.0, 0, 0], [True, False, False, False])  # first episodes, cut short (0) or not (1): not recorded
    step([0.0, 0, 0, 0], [False] * 4)
    step([1.0, 1.0, 1.0, 0], [True, False, True, False])  # envs 0, 1: whole episodes (2 steps); env 2: first
    logger.log(0, 0, 1, 0.1, 0.1, {}, 1e-3, torch.ones(2), None)
    assert sorted(logger.rewbuffer) == [2.0, 2.0] and sorted(logger.lenbuffer) == [2.0, 2.0]

    resumed = _logger(RunLogger, 8, tmp_path / "b")  # a resumed run, with another number of envs
    resumed.load_episode_window(logger.episode_window())
    resumed.start_episodes(partial=False)
    resumed.process_env_step(2 * torch.ones(8), torch.tensor([1.0] + [0.0] * 7), {})
    resumed.log(1, 1, 2, 0.1, 0.1, {}, 1e-3, torch.ones(2), None)
    assert sorted(resumed.rewbuffer) == [2.0, 2.0, 2.0]


def test_console_line_is_numbered_like_checkpoints_and_eta_skips_the_compile(tmp_path, capsys):
    """Iteration ``it`` prints ``[it/last]`` (``model_<it>.pt``); the ETA is the mean of the iterations after the
    first (which compiles the kernels) times the iterations left."""
    logger = _logger(RunLogger, 4, tmp_path / "a")
    for it, seconds in zip(range(10, 13), (100.0, 2.0, 4.0)):  # a resumed run: iterations 10..19
        logger.log(it, 10, 20, seconds / 2, seconds / 2, {}, 1e-3, torch.ones(2), None)
    lines = capsys.readouterr().out.splitlines()
    assert [line.split("]")[0] for line in lines] == ["[10/19", "[11/19", "[12/19"]
    assert lines[0].endswith("ETA -")
    assert lines[1].endswith("ETA 0:00:16")  # 2 s x 8 iterations left, not (102 / 2) x 8
    assert lines[2].endswith("ETA 0:00:21")  # 3 s x 7
