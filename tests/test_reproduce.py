"""One call for all the paper's evaluation figures: two methods, every part, tiny settings, one summary."""

from __future__ import annotations

import json

import pytest

from barlowwalk.reproduce import main
from eval_fixtures import SMALL_TERRAIN_SETS, TRAINED_FLAT, save_untrained_checkpoint
from test_compare_curves import _write_run


def test_every_figure_and_table_lands_in_one_folder(tmp_path):
    pytest.importorskip("sklearn", reason="scikit-learn is the 'eval' extra")
    untrained = save_untrained_checkpoint(tmp_path / "untrained.pt", algo="mlp_history")
    _write_run(tmp_path / "run_a", range(0, 6), lambda it: float(it), lambda it: 0.5 * it)
    out = tmp_path / "out"
    sets = [a for s in SMALL_TERRAIN_SETS for a in ("--set", s)]
    main(["--policy", f"barlow={TRAINED_FLAT}", "--policy", f"mlp={untrained}", "--run", f"barlow={tmp_path / 'run_a'}",
          "--device", "cpu", "--types", "slope_up", "--levels", "0", "--terrain_envs", "2", "--episode_s", "1",
          "--tracking_envs", "2", "--latent_types", "slope_up", "stairs_down", "--latent_level", "1",
          "--latent_envs", "4", "--latent_steps", "150", "--no_domain_rand", "--no_push", "--out", str(out), *sets])
    for path in ("terrain/barlow/terrain_eval.png", "terrain/mlp/terrain_eval.json", "tracking/tracking.png",
                 "curves.png", "latent/barlow/latent.json", "latent/mlp/latent.json", "summary.md"):
        assert (out / path).is_file(), path
    summary = (out / "summary.md").read_text()
    barlow = json.loads((out / "terrain" / "barlow" / "terrain_eval.json").read_text())["cells"][0]
    assert f"| slope_up | {barlow['success_rate']:.0%} |" in summary
    assert "| barlow | `" in summary and "| 801 | barlow |" in summary and "| mlp | `" in summary
    assert "![tracking](tracking/tracking.png)" in summary and "| barlow | 1 | 5 |" in summary
    knn = json.loads((out / "latent" / "barlow" / "latent.json").read_text())["knn_accuracy"]
    assert knn is not None and f"| barlow | {knn:.3f} |" in summary
    print(summary)
