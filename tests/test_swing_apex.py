"""scripts/swing_apex.py: the two swing-apex readings of a walking policy (the ground under the sole, the highest
ground near it) agree on flat ground and differ by the riser on stairs."""

from __future__ import annotations

import torch

from eval_fixtures import SMALL_TERRAIN_SETS, TRAINED_FLAT
from repo_scripts import load_script
from tron1_env.legged_robot import ground_probe_offsets


def test_swing_apexes_on_flat_ground_and_stairs():
    tool = load_script("scripts/swing_apex.py")
    loaded, cells = tool.placed_on_cells(TRAINED_FLAT, ["slope_up", "stairs_up"], [0, 2], 1, "cpu",
                                         task="tron1_rough", sets=SMALL_TERRAIN_SETS, seed=0)
    env = loaded.env
    with torch.inference_mode():
        ids, apexes, fell = tool.swing_apexes(env, loaded.policy, ground_probe_offsets(0.15, env.device), 200, 10)
    cell = cells.cell_ids[ids]
    assert len(ids) >= 8 and fell.shape == (4,)
    under, near = apexes[:, 0], apexes[:, 1]
    assert (under > 0.0).all() and (under < 0.3).all()  # a walking gait lifts its feet
    assert (near <= under + 1e-6).all()  # the ground under the sole is one of the probes
    flat = cell == cells.cells.index(("slope_up", 0))  # level 0 of the slopes is exactly flat
    torch.testing.assert_close(near[flat], under[flat])
    stairs = cell == cells.cells.index(("stairs_up", 2))
    assert stairs.any() and (under[stairs] - near[stairs]).max() > 0.03  # the next tread, a riser higher
