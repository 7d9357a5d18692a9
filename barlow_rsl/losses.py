"""Self-supervised losses of BarlowWalk (Barlow Twins) and of the SLR baseline (transition triplet loss).

Both losses are computed in float32 with autocast disabled, so they stay accurate when PPO runs its forward pass
under ``torch.autocast`` (``use_mixed_precision``): the inputs are cast up and the cross-correlation/distances are
formed in full precision.
"""

from __future__ import annotations

import torch

__all__ = ["barlow_twins_loss", "cross_correlation", "slr_triplet_loss"]

BARLOW_NORMALIZATIONS = ("standard", "paper")


def cross_correlation(
    u1: torch.Tensor, u2: torch.Tensor, normalization: str = "standard", eps: float = 1e-5
) -> torch.Tensor:
    """Cross-correlation matrix of two views over the batch dimension.

    Args:
        u1: First view (e.g. the projection of ``history_prev``). Shape: ``[B, D]``.
        u2: Second view (e.g. the projection of ``history``). Shape: ``[B, D]``.
        normalization: ``"standard"`` or ``"paper"``, see :func:`barlow_twins_loss`.
        eps: Numerical floor of the variance (``"standard"``) or of the column norm (``"paper"``).

    Returns:
        ``C`` in float32. Shape: ``[D, D]``; ``C[i, j]`` correlates feature ``i`` of ``u1`` with feature ``j`` of
        ``u2``.
    """
    if u1.ndim != 2 or u1.shape != u2.shape:
        raise ValueError(f"Expected two [B, D] views of equal shape, got {tuple(u1.shape)} and {tuple(u2.shape)}.")
    with torch.autocast(device_type=u1.device.type, enabled=False):
        u1 = u1.float()
        u2 = u2.float()
        if normalization == "standard":
            # BatchNorm1d(affine=False) of the original Barlow Twins: centre, divide by the biased batch std.
            z1 = (u1 - u1.mean(0)) / torch.sqrt(u1.var(0, unbiased=False) + eps)
            z2 = (u2 - u2.mean(0)) / torch.sqrt(u2.var(0, unbiased=False) + eps)
            return z1.T @ z2 / u1.shape[0]
        if normalization == "paper":
            # BarlowWalk Eq. (C_ij): divide by the root sum of squares of each column, no centring.
            z1 = u1 / torch.linalg.vector_norm(u1, dim=0).clamp_min(eps)
            z2 = u2 / torch.linalg.vector_norm(u2, dim=0).clamp_min(eps)
            return z1.T @ z2
    raise ValueError(f"Unknown normalization '{normalization}', expected one of {BARLOW_NORMALIZATIONS}.")


def barlow_twins_loss(
    u1: torch.Tensor,
    u2: torch.Tensor,
    lambd: float = 5e-3,
    normalization: str = "standard",
    eps: float = 1e-5,
    return_cross_correlation: bool = False,
) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
    r"""Barlow Twins redundancy-reduction loss.

    .. math::

        \mathcal{L}_{BT} = \sum_i (1 - C_{ii})^2 + \lambda \sum_{i \neq j} C_{ij}^2

    The two normalizations of the cross-correlation ``C``:

    - ``"standard"`` (default, Zbontar et al. 2021): every feature is standardized over the batch (mean 0, biased
      std 1) before ``C = z1^T z2 / B``. ``C`` is then a true Pearson correlation: a feature that is constant over the
      batch (collapse) has ``C_ii = 0`` and costs 1, so the diagonal term actively prevents collapse.
    - ``"paper"`` (BarlowWalk's formula): ``C_ij = sum_b u1_bi u2_bj / (||u1_:i|| ||u2_:j||)``, the cosine between
      feature columns, without centring. The feature means then enter ``C``: a collapsed representation whose features
      are constant but non-zero gives ``C_ii = 1`` (no invariance cost) and ``|C_ij| = 1`` off the diagonal, so only
      the (``lambd``-weighted) redundancy term pushes against collapse, and features with a large common offset look
      correlated even when their fluctuations are independent.

    Args:
        u1: First view. Shape: ``[B, D]``.
        u2: Second view. Shape: ``[B, D]``.
        lambd: Weight of the off-diagonal (redundancy) term (Table III: 5e-3).
        normalization: ``"standard"`` or ``"paper"``.
        eps: Numerical floor, see :func:`cross_correlation`.
        return_cross_correlation: Also return ``C`` (still attached to the graph: detach it for statistics).

    Returns:
        The scalar float32 loss, and ``C`` (shape ``[D, D]``) if ``return_cross_correlation``.
    """
    c = cross_correlation(u1, u2, normalization, eps)
    with torch.autocast(device_type=c.device.type, enabled=False):
        on_diag = torch.diagonal(c)
        on_diag_term = (1.0 - on_diag).pow(2).sum()
        off_diag_term = c.pow(2).sum() - on_diag.pow(2).sum()
        loss = on_diag_term + lambd * off_diag_term
    return (loss, c) if return_cross_correlation else loss


def slr_triplet_loss(
    predicted: torch.Tensor,
    positive: torch.Tensor,
    negative: torch.Tensor,
    margin: float = 1.0,
    form: str = "slr",
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    r"""Transition triplet loss of SLR (Chen et al. 2024).

    ``form="slr"`` is the loss of the authors' implementation (SLR-master, ``algorithm/ppo.py``): the positive is
    pulled to the prediction and pushed at least ``margin`` (in squared distance) from the negative,

    .. math::

        \mathcal{L} = \operatorname{mean}_b \|p_b - \hat z_b\|^2 + \operatorname{mean}_b \max(0, m - \|p_b - n_b\|^2).

    ``form="standard"`` is the textbook triplet margin loss anchored at the prediction,
    :math:`\operatorname{mean}_b \max(0, \|\hat z_b - p_b\| - \|\hat z_b - n_b\| + m)` (Euclidean distances),
    whose two parts are reported as ``mean ||z_hat - p||`` and ``mean ||z_hat - n||``.

    The caller chooses what is detached; SLR detaches the negative (a shuffled copy of the positives).

    Args:
        predicted: Transition-model prediction of the next latent. Shape: ``[B, D]``.
        positive: Encoded next observation window. Shape: ``[B, D]``.
        negative: Latents of other samples (e.g. a permutation of ``positive``). Shape: ``[B, D]``.
        margin: Margin ``m`` (SLR: 1).
        form: ``"slr"`` or ``"standard"``.

    Returns:
        ``(loss, positive_term, negative_term)``, float32 scalars.
    """
    with torch.autocast(device_type=predicted.device.type, enabled=False):
        predicted, positive, negative = predicted.float(), positive.float(), negative.float()
        if form == "slr":
            pos_term = (positive - predicted).pow(2).sum(-1).mean()
            neg_term = torch.clamp(margin - (positive - negative).pow(2).sum(-1), min=0.0).mean()
            return pos_term + neg_term, pos_term, neg_term
        if form == "standard":
            d_pos = torch.linalg.vector_norm(predicted - positive, dim=-1)
            d_neg = torch.linalg.vector_norm(predicted - negative, dim=-1)
            loss = torch.clamp(d_pos - d_neg + margin, min=0.0).mean()
            return loss, d_pos.mean(), d_neg.mean()
    raise ValueError(f"Unknown triplet form '{form}', expected 'slr' or 'standard'.")
