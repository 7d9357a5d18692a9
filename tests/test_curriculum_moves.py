"""scripts/curriculum_moves.py: the terrain curriculum's decisions of a walking policy are recorded for every episode
that ends, by the env's own rule, and none is applied (the levels stay frozen)."""

from __future__ import annotations

import pytest
import torch

from eval_fixtures import SMALL_TERRAIN_SETS, TRAINED_FLAT
from repo_scripts import load_script

SHORT_EPISODES = ["env.episode_length_s=2.0", "env.curriculum.terrain.min_distance=0.3",
                  "env.curriculum.terrain.max_init_level=2", "env.commands.resampling_time=1.0",
                  "env.commands.forward_only_types=[]"]  # backward stairs walks too: some end short of the rule


@pytest.fixture(scope="module")
def walked():
    tool = load_script("scripts/curriculum_moves.py")
    episodes, cells, env = tool.walk_frozen(TRAINED_FLAT, ["slope_up", "stairs_up"], [0, 2], 2, 230,
                                            task="tron1_rough", sets=SMALL_TERRAIN_SETS + SHORT_EPISODES, seed=0)
    return tool, episodes, cells, env


def test_levels_stay_frozen_and_every_episode_is_read(walked):
    tool, episodes, cells, env = walked
    assert torch.equal(env.terrain_curriculum.levels, cells.levels)
    assert torch.equal(env.terrain_curriculum.cols, cells.cols)
    per_env = torch.bincount(episodes.env_ids, minlength=env.num_envs)
    assert (per_env >= 2).all()  # 230 steps of 100-step episodes: at least two ended in every env
    cfg = env.terrain_curriculum.cfg
    assert not (episodes.up & episodes.down).any()
    assert episodes.down[episodes.fell].all()  # a fall always moves down
    assert (episodes.commanded <= 2.0 * (1.0**2 + 0.5**2) ** 0.5 + 1e-3).all()  # 2 s of the widest planar command
    judged = ~episodes.fell & (episodes.commanded >= cfg.min_distance)
    promoted = judged & (episodes.walked >= cfg.up_fraction * episodes.commanded)
    assert torch.equal(episodes.up & judged, promoted)
    assert promoted.any() and (judged & ~promoted).any()  # both happen on these cells


def test_cell_rows_add_up(walked):
    tool, episodes, cells, env = walked
    rows = tool.cell_rows(episodes, cells, env.terrain_curriculum.cfg.min_distance)
    assert [(r["type"], r["level"]) for r in rows] == cells.cells
    assert sum(r["episodes"] for r in rows) == len(episodes.env_ids)
    for r in rows:
        assert r["up"] + r["stay"] + r["down_fall"] + r["down_slow"] == pytest.approx(1.0)
        assert r["walked_0.6"] >= r["walked_0.7"]
