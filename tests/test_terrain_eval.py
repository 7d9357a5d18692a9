"""Fixed-level terrain evaluation: envs on chosen tiles, the success rule, the grid table and heatmap, the CLI.

A small terrain (4 m tiles, 3 levels, two columns per type), a handful of envs and 2 s episodes, on the CPU.
"""

from __future__ import annotations

import json

import pytest
import torch

import tron1_env
from tron1_env.terrain import Terrain, TerrainCfg
from tron1_env.utils.config import ConfigError

from barlowwalk.terrain_eval import TileExits, assign_cells, format_tables, main, passed_levels
from eval_fixtures import SMALL_TERRAIN, SMALL_TERRAIN_SETS, TRAINED_FLAT, save_untrained_checkpoint

EVAL_FLAGS = ["--episode_s", "2", "--no_domain_rand", "--no_push", "--device", "cpu"]


@pytest.fixture(scope="module")
def small_terrain():
    return Terrain(TerrainCfg(type="heightfield", tile_size=4.0, num_levels=3, num_cols=12, border=2.0,
                              platform_size=2.0))


@pytest.fixture(scope="module")
def rough_env():
    return tron1_env.make("tron1_rough", num_envs=6, device="cpu", **SMALL_TERRAIN,
                          **{"curriculum.terrain.enabled": False})


def test_envs_are_split_evenly_over_the_cells_and_the_columns_of_each_type(small_terrain):
    a = assign_cells(small_terrain, ["stairs_up", "rough"], [2, 0], 10, "cpu")
    assert a.cells == [("stairs_up", 2), ("stairs_up", 0), ("rough", 2), ("rough", 0)]
    assert torch.bincount(a.cell_ids).tolist() == [3, 2, 3, 2]
    types = [small_terrain.tile_types[c] for c in a.cols.tolist()]
    for i, cell in enumerate(a.cell_ids.tolist()):
        assert (types[i], int(a.levels[i])) == a.cells[cell]
    for cell in range(4):  # each type has two columns: a cell's envs use both
        assert len(set(a.cols[a.cell_ids == cell].tolist())) == 2


@pytest.mark.parametrize(("types", "levels", "num_envs", "message"), [
    (["stairz"], [0], 4, "--types stairz: not on this terrain. Choose from: rough, slope_up"),
    (["rough"], [3], 4, "--levels 3: the terrain has levels 0 to 2"),
    (["rough", "obstacles"], [0, 1], 3, "--num_envs 3: the grid has 4 cells"),
])
def test_bad_grids_are_named(small_terrain, types, levels, num_envs, message):
    with pytest.raises(ConfigError, match=message):
        assign_cells(small_terrain, types, levels, num_envs, "cpu")


def test_placed_envs_start_and_respawn_on_their_tile(rough_env):
    env, curriculum = rough_env, rough_env.terrain_curriculum
    levels, cols = torch.tensor([0, 1, 2, 2, 1, 0]), torch.tensor([0, 3, 5, 7, 9, 11])
    env.place_on_tiles(levels, cols)
    assert torch.equal(curriculum.levels, levels) and torch.equal(curriculum.cols, cols)
    assert set(curriculum.type_names) == {"rough", "slope_up", "slope_down", "stairs_up", "stairs_down", "obstacles"}
    radius = curriculum.platform_radius[levels, cols]

    def on_platform() -> torch.Tensor:
        offset = (env.sim.qpos[:, 0:2] - curriculum.origins[levels, cols, 0:2]).abs().amax(dim=1)
        return offset <= radius

    assert bool(on_platform().all()) and int(env.episode_length_buf.max()) == 0
    generator = torch.Generator().manual_seed(0)
    respawned = torch.zeros(env.num_envs, dtype=torch.bool)
    for _ in range(80):  # violent random actions: every robot falls within a second or so
        _, _, dones, _ = env.step(torch.randn(env.num_envs, env.num_actions, generator=generator) * 3.0)
        assert bool(on_platform()[dones].all())
        respawned |= dones
    assert bool(respawned.all())
    assert torch.equal(curriculum.levels, levels) and torch.equal(curriculum.cols, cols)  # the curriculum is off


def test_tile_exits_count_only_the_first_episode(rough_env):
    env = rough_env
    assignment = assign_cells(env.terrain, ["rough", "stairs_up"], [1], env.num_envs, "cpu")
    env.place_on_tiles(assignment.levels, assignment.cols)
    exits = TileExits(env)
    env.step(torch.zeros(env.num_envs, env.num_actions))
    exits(env)
    assert not bool(exits.exited.any())  # one step from the spawn point
    env.sim.qpos[0:2, 0] += env.cfg.terrain.tile_size  # two robots over the tile's edge...
    env.episode_length_buf[1] = 0  # ...the second one in a later episode
    env.step(torch.zeros(env.num_envs, env.num_actions))
    exits(env)
    assert exits.exited.tolist() == [True] + [False] * (env.num_envs - 1)


def test_placing_needs_the_terrain_curriculum_off():
    env = tron1_env.make("tron1_rough", num_envs=2, device="cpu", **SMALL_TERRAIN)
    with pytest.raises(ConfigError, match="curriculum.terrain.enabled"):
        env.place_on_tiles(torch.zeros(2, dtype=torch.long), torch.zeros(2, dtype=torch.long))


def test_passed_level_is_the_highest_level_passed_at_and_below():
    cells = [("rough", 0, 1.0), ("rough", 1, 0.9), ("rough", 2, 0.5), ("rough", 3, 1.0),
             ("stairs_up", 0, 0.25), ("stairs_up", 1, 1.0)]
    results = [{"type": t, "level": l, "envs": 4, "success_rate": s, "fall_rate": 1.0 - s, "exit_rate": 0.0,
                "lin_vel_error": 0.1, "required_distance": 5.0} for t, l, s in cells]
    assert passed_levels(results, 0.8) == {"rough": 1, "stairs_up": None}
    assert passed_levels(results, 0.5) == {"rough": 3, "stairs_up": None}
    table = format_tables(results, 0.8)
    assert "| rough | 100% | 90% | 50% | 100% | 1 |" in table and "| stairs_up | 25% | 100% |  |  | - |" in table
    fell = table.split("Fell in the first episode")[1].split("Reached the edge")[0]
    assert "| rough | 0% | 10% | 50% | 0% |" in fell and "| stairs_up | 75% | 0% |  |  |" in fell


def test_a_walking_policy_passes_where_an_untrained_one_fails(tmp_path, capsys):
    """The shipped flat-ground policy walks on the flat level-0 slope tiles (grade 0): 2 s at 0.5 m/s and no fall;
    an untrained policy does not get 0.5 m far anywhere. One CLI call each, on a 2 x 2 grid."""
    grid = ["--types", "slope_up", "stairs_up", "--levels", "0", "2", "--num_envs", "8"]
    sets = [a for s in SMALL_TERRAIN_SETS for a in ("--set", s)]
    main([str(TRAINED_FLAT), *grid, *EVAL_FLAGS, *sets, "--out", str(tmp_path / "trained")])
    printed = capsys.readouterr().out
    trained = json.loads((tmp_path / "trained" / "terrain_eval.json").read_text())
    cells = {(c["type"], c["level"]): c for c in trained["cells"]}
    assert set(cells) == {("slope_up", 0), ("slope_up", 2), ("stairs_up", 0), ("stairs_up", 2)}
    assert all(c["envs"] == 2 and c["required_distance"] == pytest.approx(0.5) for c in cells.values())
    flat = cells["slope_up", 0]
    assert flat["success_rate"] == 1.0 and flat["fall_rate"] == 0.0 and flat["distance"] > 0.5
    assert flat["lin_vel_error"] < 0.3
    for c in cells.values():  # success needs no fall
        assert c["success_rate"] <= 1.0 - c["fall_rate"] + 1e-9
    assert trained["meta"]["task"] == "tron1_rough" and trained["meta"]["episode_s"] == pytest.approx(2.0)
    assert "| slope_up | 100% |" in printed and (tmp_path / "trained" / "terrain_eval.png").read_bytes()[:4] == \
        b"\x89PNG"
    assert (tmp_path / "trained" / "terrain_eval.csv").read_text().count("\n") == 5

    untrained = save_untrained_checkpoint(tmp_path / "untrained.pt")
    main([str(untrained), *grid, *EVAL_FLAGS, *sets, "--out", str(tmp_path / "untrained")])
    result = json.loads((tmp_path / "untrained" / "terrain_eval.json").read_text())
    assert all(c["success_rate"] == 0.0 for c in result["cells"])


def test_too_few_envs_fail_before_the_env_is_built(capsys):
    with pytest.raises(SystemExit):
        main([str(TRAINED_FLAT), "--levels", "0", "1", "--num_envs", "3", "--device", "cpu"])
    assert "--num_envs 3: the grid has 12 cells (6 types x 2 levels)" in capsys.readouterr().err
