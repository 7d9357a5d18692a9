"""Tracking error per step after a new command: the window, the command switch, the statistics, the CLI."""

from __future__ import annotations

import json

import pytest
import torch

from barlowwalk.loading import load_policy
from barlowwalk.tracking import main, step_errors, summarize, tracking_overrides
from eval_fixtures import TRAINED_FLAT, save_untrained_checkpoint


def test_summary_skips_envs_that_have_fallen():
    nan = float("nan")
    errors = {"lin_vel_error": torch.tensor([[1.0, 3.0], [2.0, nan]]),
              "yaw_rate_error": torch.tensor([[0.0, 2.0], [4.0, nan]])}
    s = summarize(errors)
    assert s["envs"] == [2, 1]
    assert s["lin_vel_error_mean"] == [2.0, 2.0] and s["lin_vel_error_std"] == [1.0, 0.0]
    assert s["yaw_rate_error_mean"] == [1.0, 4.0] and s["yaw_rate_error_std"] == [1.0, 0.0]


def test_the_window_starts_at_the_command_switch():
    """Random commands from the training ranges, resampled once at step 50: the 50 recorded steps are all measured
    against the second command, which differs from the first."""
    loaded = load_policy(TRAINED_FLAT, "cpu", 6, overrides=tracking_overrides(random_commands=True, switch_at=50))
    env = loaded.env
    first = env.commands.clone()
    result = step_errors(env, loaded.policy, window=50, start=50)
    commands, lin = result["commands"], result["lin_vel_error"]
    walked = ~lin.isnan().any(dim=0)  # envs whose first episode lasted through the window
    assert bool(walked.any())
    assert torch.equal(commands[0, walked], commands[-1, walked])  # one command over the window
    assert bool((commands[0, walked] != first[walked]).any(dim=1).all())  # a new one
    lows = torch.tensor([r[0] for r in (env.cfg.commands.lin_vel_x, env.cfg.commands.lin_vel_y,
                                         env.cfg.commands.ang_vel_yaw)])
    highs = torch.tensor([r[1] for r in (env.cfg.commands.lin_vel_x, env.cfg.commands.lin_vel_y,
                                          env.cfg.commands.ang_vel_yaw)])
    assert bool(((commands[0, walked] >= lows) & (commands[0, walked] <= highs)).all())


def test_a_walking_policy_tracks_better_than_an_untrained_one(tmp_path, capsys):
    untrained = save_untrained_checkpoint(tmp_path / "untrained.pt")
    main([f"barlow={TRAINED_FLAT}", f"untrained={untrained}", "--num_envs", "4", "--device", "cpu",
          "--out", str(tmp_path / "out")])
    printed = capsys.readouterr().out
    data = json.loads((tmp_path / "out" / "tracking.json").read_text())
    trained, fresh = data["curves"]["barlow"], data["curves"]["untrained"]
    assert len(trained["lin_vel_error_mean"]) == 50 and trained["envs"][-1] == 4  # no fall on flat ground
    mean = lambda values: sum(values) / len(values)  # noqa: E731
    assert mean(trained["lin_vel_error_mean"]) < 0.3 < mean(fresh["lin_vel_error_mean"])
    assert data["methods"]["barlow"]["iteration"] == 801 and data["settings"]["command"] == [0.5, 0.0, 0.0]
    assert "| barlow |" in printed and "| untrained |" in printed
    assert (tmp_path / "out" / "tracking.png").read_bytes()[:4] == b"\x89PNG"


def test_a_switch_needs_random_commands(capsys):
    with pytest.raises(SystemExit):
        main([str(TRAINED_FLAT), "--switch_at", "60", "--device", "cpu"])
    assert "--switch_at changes the command to a new random one: it needs --random_commands" in capsys.readouterr().err
