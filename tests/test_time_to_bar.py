"""barlowwalk.time_to_bar on the CPU: the shipped flat policy under the checkpoint names of its own training run,
whose TensorBoard events (docs/runs/) give the training minutes and env steps. Episodes of 4 s keep it short."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest
import torch

REPO = Path(__file__).resolve().parents[1]
POLICY = REPO / "resources" / "policies" / "tron1_flat_barlow.pt"
EVENTS = REPO / "docs" / "runs" / "2026-12-16_tron1_flat_barlow_events.tgz"
SHORT = ["--num_envs", "4", "--device", "cpu", "--set", "env.episode_length_s=4"]


@pytest.fixture(scope="module")
def run_dirs(tmp_path_factory) -> list[Path]:
    """The two run directories of the shipped policy's training (events only), with that policy saved in the second
    as ``model_465.pt`` and ``model_801.pt`` (the iteration it is)."""
    root = tmp_path_factory.mktemp("runs")
    with tarfile.open(EVENTS) as archive:
        archive.extractall(root, filter="data")
    first, second = sorted((root / "tron1_flat").iterdir())
    for iteration in (465, 801):
        shutil.copy(POLICY, second / f"model_{iteration}.pt")
    return [first, second]


def test_reports_the_first_checkpoint_that_passes_with_its_training_time(run_dirs):
    from barlowwalk.curves import env_steps, read_curves, wall_clock_minutes

    proc = subprocess.run([sys.executable, "-m", "barlowwalk.time_to_bar", *map(str, run_dirs), *SHORT], cwd=REPO,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    curves = read_curves(run_dirs)
    minutes, steps = wall_clock_minutes(curves)[465], env_steps(curves)[465]
    assert proc.stdout.count("iteration ") == 2, proc.stdout  # one row, then the verdict: it stopped at 465
    assert (f"first passed at iteration 465: {minutes:.2f} training minutes, {steps / 1e6:.1f} M env steps"
            in proc.stdout), proc.stdout


def test_evaluates_every_checkpoint_when_none_passes(run_dirs):
    """At 2 m/s forward the policy cannot track: both checkpoints are judged, in order, and neither passes."""
    from barlowwalk.time_to_bar import time_to_bar

    torch.set_num_threads(1)
    rows = time_to_bar(run_dirs, num_envs=4, command=(2.0, 0.0, 0.0), sets=["env.episode_length_s=4"])
    assert [row["iteration"] for row in rows] == [465, 801]
    assert not any(row["passed"] for row in rows)
    assert all(row["lin_vel_error"] >= 0.2 for row in rows)


def test_names_a_missing_run_directory(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "barlowwalk.time_to_bar", str(tmp_path / "nope")], cwd=REPO,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0 and "nope: no such run directory" in proc.stderr + proc.stdout
