"""Barlow Twins and SLR triplet losses against independent float64 references."""

from barlow_synthetic_env import single_thread_torch  # noqa: F401  (also puts the repo root on sys.path)

import numpy as np
import pytest
import torch

from barlow_rsl.losses import barlow_twins_loss, cross_correlation, slr_triplet_loss


def reference_barlow(u1: np.ndarray, u2: np.ndarray, lambd: float, normalization: str, eps: float = 1e-5) -> float:
    """Element-by-element float64 Barlow Twins loss."""
    u1, u2 = u1.astype(np.float64), u2.astype(np.float64)
    n, d = u1.shape
    if normalization == "standard":
        z1 = (u1 - u1.mean(0)) / np.sqrt(u1.var(0) + eps)
        z2 = (u2 - u2.mean(0)) / np.sqrt(u2.var(0) + eps)
        c = np.array([[np.sum(z1[:, i] * z2[:, j]) / n for j in range(d)] for i in range(d)])
    else:  # the paper's formula
        norm1 = [np.sqrt(np.sum(u1[:, i] ** 2)) for i in range(d)]
        norm2 = [np.sqrt(np.sum(u2[:, j] ** 2)) for j in range(d)]
        c = np.array([[np.sum(u1[:, i] * u2[:, j]) / (norm1[i] * norm2[j]) for j in range(d)] for i in range(d)])
    loss = 0.0
    for i in range(d):
        for j in range(d):
            loss += (1.0 - c[i, i]) ** 2 if i == j else lambd * c[i, j] ** 2
    return loss


@pytest.mark.parametrize("normalization", ["standard", "paper"])
@pytest.mark.parametrize("lambd", [5e-3, 0.1])
def test_barlow_loss_matches_float64_reference(normalization, lambd):
    gen = torch.Generator().manual_seed(0)
    base = torch.randn(300, 64, generator=gen)
    u1 = base + 0.5 * torch.randn(300, 64, generator=gen) + 0.3  # correlated views with a non-zero mean
    u2 = base @ torch.randn(64, 64, generator=gen) * 0.2 + torch.randn(300, 64, generator=gen)
    loss = barlow_twins_loss(u1, u2, lambd=lambd, normalization=normalization)
    expected = reference_barlow(u1.numpy(), u2.numpy(), lambd, normalization)
    assert loss.dtype == torch.float32
    assert loss.item() == pytest.approx(expected, rel=1e-4)


def _decorrelated(n: int, d: int) -> torch.Tensor:
    """Columns with mean 0, unit variance, exactly uncorrelated (whitened Gaussian)."""
    x = torch.randn(n, d, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    x = x - x.mean(0)
    q, _ = torch.linalg.qr(x)
    return (q * np.sqrt(n)).float()


@pytest.mark.parametrize("normalization", ["standard", "paper"])
def test_barlow_loss_near_zero_for_identical_decorrelated_views(normalization):
    u = _decorrelated(512, 64)
    c = cross_correlation(u, u.clone(), normalization)
    assert torch.allclose(c, torch.eye(64), atol=1e-4)
    assert barlow_twins_loss(u, u.clone(), normalization=normalization).item() < 1e-4


def test_barlow_loss_large_for_collapsed_representations():
    d, lambd = 64, 5e-3
    constant = torch.ones(256, d) * 0.7  # complete collapse: the same output for every sample
    assert barlow_twins_loss(constant, constant, lambd).item() == pytest.approx(d, rel=1e-5)
    # The paper's uncentred formula sees C = 1 everywhere: only the redundancy term is left (see the docstring).
    assert barlow_twins_loss(constant, constant, lambd, normalization="paper").item() == pytest.approx(
        lambd * d * (d - 1), rel=1e-5
    )
    # Dimensional collapse: every feature is the same function of the input.
    one_feature = torch.randn(256, 1, generator=torch.Generator().manual_seed(2)).expand(256, d)
    for normalization in ("standard", "paper"):
        loss = barlow_twins_loss(one_feature, one_feature, lambd, normalization=normalization).item()
        assert loss == pytest.approx(lambd * d * (d - 1), rel=1e-3)
    # Both are far above identical decorrelated views (~0) and than random independent views' redundancy.
    u = _decorrelated(256, d)
    assert barlow_twins_loss(u, u, lambd).item() < 1e-3 * lambd * d * (d - 1)


def test_barlow_loss_is_float32_under_autocast():
    gen = torch.Generator().manual_seed(3)
    u1 = torch.randn(128, 64, generator=gen).bfloat16()
    u2 = (u1.float() + 0.1 * torch.randn(128, 64, generator=gen)).bfloat16()
    with torch.autocast(device_type="cpu", dtype=torch.bfloat16):
        loss, c = barlow_twins_loss(u1, u2, return_cross_correlation=True)
    assert loss.dtype == torch.float32 and c.dtype == torch.float32
    expected = reference_barlow(u1.float().numpy(), u2.float().numpy(), 5e-3, "standard")
    assert loss.item() == pytest.approx(expected, rel=1e-4)


def test_barlow_loss_rejects_bad_inputs():
    with pytest.raises(ValueError):
        barlow_twins_loss(torch.randn(8, 4), torch.randn(8, 5))
    with pytest.raises(ValueError):
        barlow_twins_loss(torch.randn(8, 4), torch.randn(8, 4), normalization="cosine")


def reference_triplet(pred: np.ndarray, pos: np.ndarray, neg: np.ndarray, margin: float, form: str):
    """Sample-by-sample float64 triplet losses."""
    pred, pos, neg = (x.astype(np.float64) for x in (pred, pos, neg))
    terms_a, terms_b, losses = [], [], []
    for p, q, r in zip(pred, pos, neg):
        if form == "slr":
            a = sum((qi - pi) ** 2 for pi, qi in zip(p, q))
            b = max(0.0, margin - sum((qi - ri) ** 2 for qi, ri in zip(q, r)))
            losses.append(a + b)
        else:
            a = np.sqrt(sum((pi - qi) ** 2 for pi, qi in zip(p, q)))
            b = np.sqrt(sum((pi - ri) ** 2 for pi, ri in zip(p, r)))
            losses.append(max(0.0, a - b + margin))
        terms_a.append(a)
        terms_b.append(b)
    return np.mean(losses), np.mean(terms_a), np.mean(terms_b)


@pytest.mark.parametrize("form", ["slr", "standard"])
def test_slr_triplet_loss_matches_reference(form):
    gen = torch.Generator().manual_seed(4)
    pos = 0.3 * torch.randn(200, 20, generator=gen)
    pred = pos + 0.1 * torch.randn(200, 20, generator=gen)
    neg = pos[torch.randperm(200, generator=gen)]
    loss, term_a, term_b = slr_triplet_loss(pred, pos, neg, margin=1.0, form=form)
    ref = reference_triplet(pred.numpy(), pos.numpy(), neg.numpy(), 1.0, form)
    assert 0.0 < ref[0]  # the hinge is active for part of the batch
    for value, expected in zip((loss, term_a, term_b), ref):
        assert value.dtype == torch.float32
        assert value.item() == pytest.approx(expected, rel=1e-5)
