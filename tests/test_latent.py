"""Latent space per terrain type: the separation scores, the samples' labels, the t-SNE figure."""

from __future__ import annotations

import json

import pytest
import torch

from barlowwalk.latent import balanced_sample, collect_latents, knn_accuracy, main, silhouette
from barlowwalk.loading import load_policy
from barlowwalk.terrain_eval import assign_cells, eval_overrides
from eval_fixtures import SMALL_TERRAIN_SETS, TRAINED_FLAT


def blobs(centres: list[list[float]], per_group: int, groups_per_label: int, spread: float, seed: int = 0):
    """Samples around ``centres`` (one label each), split into ``groups_per_label`` envs per label."""
    generator = torch.Generator().manual_seed(seed)
    z, labels, groups = [], [], []
    for label, centre in enumerate(centres):
        for g in range(groups_per_label):
            z.append(torch.tensor(centre) + spread * torch.randn(per_group, len(centre), generator=generator))
            labels += [label] * per_group
            groups += [label * groups_per_label + g] * per_group
    return torch.cat(z), torch.tensor(labels), torch.tensor(groups)


def test_scores_separate_distinct_types_and_not_identical_ones():
    z, labels, groups = blobs([[0.0, 0.0], [5.0, 5.0]], 40, 3, 0.5)
    assert knn_accuracy(z, labels, groups) == 1.0 and silhouette(z, labels) > 0.8
    z, labels, groups = blobs([[0.0, 0.0], [0.0, 0.0]], 40, 3, 1.0)
    assert abs(knn_accuracy(z, labels, groups) - 0.5) < 0.15 and abs(silhouette(z, labels)) < 0.1


def test_knn_ignores_neighbours_from_the_same_env():
    """Each env is its own tight cluster and the labels have nothing to do with where the clusters are: counting an
    env's own samples as neighbours would score 1.0; leaving them out scores about chance."""
    generator = torch.Generator().manual_seed(1)
    centres = torch.randn(40, 4, generator=generator) * 3.0
    groups = torch.arange(40).repeat_interleave(10)
    z = centres[groups] + 0.01 * torch.randn(400, 4, generator=generator)
    labels = (torch.arange(40) % 2)[groups]
    assert knn_accuracy(z, labels, groups) < 0.75
    assert knn_accuracy(z, labels, torch.arange(400)) == 1.0  # the naive score: every sample its own group


def test_silhouette_matches_scikit_learn():
    metrics = pytest.importorskip("sklearn.metrics", reason="scikit-learn is the 'eval' extra")
    z, labels, _ = blobs([[0.0, 0.0, 0.0], [1.0, 2.0, 0.0], [0.0, 1.0, 3.0]], 30, 1, 1.0)
    assert silhouette(z, labels) == pytest.approx(metrics.silhouette_score(z.numpy(), labels.numpy()), abs=1e-5)


def test_balanced_sample_caps_each_label():
    labels = torch.tensor([0] * 10 + [1] * 3 + [2] * 7)
    index = balanced_sample(labels, 5, torch.Generator().manual_seed(0))
    assert torch.bincount(labels[index]).tolist() == [5, 3, 5] and index.unique().numel() == index.numel()


@pytest.fixture(scope="module")
def flat_policy_on_two_types():
    loaded = load_policy(TRAINED_FLAT, "cpu", 6, task="tron1_rough", sets=SMALL_TERRAIN_SETS,
                         overrides=eval_overrides(0.5, domain_rand=False, push=False))
    assignment = assign_cells(loaded.env.terrain, ["slope_up", "stairs_down"], [1], 6, "cpu")
    return loaded, assignment


def test_latents_are_kept_only_on_the_terrain_of_the_own_tile(flat_policy_on_two_types):
    loaded, assignment = flat_policy_on_two_types
    samples = collect_latents(loaded.env, loaded.policy, assignment, num_steps=150, stride=5)
    z, cells, envs = samples["z"], samples["cell"], samples["env"]
    assert z.shape[1] == 16 and z.shape[0] == cells.shape[0] == envs.shape[0] > 0
    assert torch.equal(cells, assignment.cell_ids[envs])  # each sample is labelled with its env's cell
    assert set(cells.tolist()) == {0, 1}  # the robots walked off the platform on both types
    assert z.shape[0] < 6 * 30  # not every step of every env: those on the platform are left out


def test_cli_writes_scores_and_the_embedding(tmp_path, capsys):
    pytest.importorskip("sklearn", reason="scikit-learn is the 'eval' extra")
    sets = [a for s in SMALL_TERRAIN_SETS for a in ("--set", s)]
    main([str(TRAINED_FLAT), "--types", "slope_up", "stairs_down", "--level", "1", "--num_envs", "4", "--steps",
          "150", "--stride", "2", "--no_domain_rand", "--no_push", "--device", "cpu", *sets, "--out", str(tmp_path)])
    result = json.loads((tmp_path / "latent.json").read_text())
    assert 0.0 <= result["knn_accuracy"] <= 1.0 and -1.0 <= result["silhouette"] <= 1.0 and result["chance"] == 0.5
    assert result["z_dim"] == 16 and set(result["samples"]) == {"slope_up", "stairs_down"}
    saved = torch.load(tmp_path / "latent.pt")
    assert saved["z"].shape == (sum(result["samples"].values()), 16)
    assert (tmp_path / "latent.png").read_bytes()[:4] == b"\x89PNG"
    assert "k-NN accuracy" in capsys.readouterr().out
