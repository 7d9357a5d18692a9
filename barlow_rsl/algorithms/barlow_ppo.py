"""BarlowPPO: rsl-rl PPO + Barlow Twins loss between the encodings of two consecutive history windows."""

from __future__ import annotations

import torch
from tensordict import TensorDict

from barlow_rsl.algorithms.aux_loss import AuxLossPPO
from barlow_rsl.losses import BARLOW_NORMALIZATIONS, barlow_twins_loss
from barlow_rsl.models.barlow_actor import BarlowActor


class BarlowPPO(AuxLossPPO):
    """PPO whose loss is ``L_PPO + barlow_coef * L_BT`` (BarlowWalk), one optimizer, trained end to end.

    Per mini-batch (valid samples only), ``u' = projector(latent(MLP(history_prev)))`` and
    ``u'' = projector(latent(MLP(history)))`` with the actor's encoder and projector, and
    ``L_BT = barlow_twins_loss(u', u'', barlow_lambda, barlow_normalization)``. It is added to PPO's loss before PPO's
    single backward pass (see :mod:`barlow_rsl.algorithms.aux_loss`), so the PPO loss trains the encoder through
    ``z_t`` and the Barlow loss trains encoder and projector.

    ``update()`` returns, besides PPO's keys, ``barlow`` (mean ``L_BT``), ``barlow_on_diag`` (mean ``|C_ii|``) and
    ``barlow_off_diag`` (mean ``|C_ij|``, ``i != j``), which the runner logs as ``Loss/<key>``. With
    ``barlow_coef = 0`` (the paper's ablation) they are still computed, without gradient, for comparison.

    The other keyword arguments are PPO's (Table III: ``num_learning_epochs=5``, ``num_mini_batches=4``,
    ``clip_param=0.2``, ``entropy_coef=0.01``, ``gamma=0.99``, ``lam=0.95``, ``schedule="adaptive"``,
    ``desired_kl=0.01``).
    """

    aux_loss_name = "barlow"

    def __init__(
        self,
        actor: BarlowActor,
        *args,
        barlow_coef: float = 1.0,
        barlow_lambda: float = 5e-3,
        barlow_normalization: str = "standard",
        **kwargs,
    ) -> None:
        """Build the algorithm.

        Args:
            actor: A :class:`~barlow_rsl.models.BarlowActor` (``encode``, ``project``, ``get_history``).
            barlow_coef: Weight of the Barlow loss in the total loss (paper: 1; 0: ablation ``ppo_no_barlow``).
            barlow_lambda: Weight of the off-diagonal term (Table III: 5e-3).
            barlow_normalization: ``"standard"`` (Barlow Twins) or ``"paper"`` (BarlowWalk's formula).
            *args, **kwargs: Those of :class:`rsl_rl.algorithms.PPO`.
        """
        for name in ("encode", "project", "get_history"):
            if not hasattr(actor, name):
                raise TypeError(f"BarlowPPO needs an actor with '{name}' (a BarlowActor), got {type(actor).__name__}.")
        if barlow_normalization not in BARLOW_NORMALIZATIONS:
            raise ValueError(f"barlow_normalization must be one of {BARLOW_NORMALIZATIONS}.")
        super().__init__(actor, *args, aux_loss_coef=barlow_coef, **kwargs)
        self.barlow_lambda = float(barlow_lambda)
        self.barlow_normalization = barlow_normalization

    def aux_obs_groups(self) -> list[str]:
        """The window groups at ``t`` and ``t-1``."""
        actor: BarlowActor = self._raw_actor  # type: ignore[assignment]
        return [*actor.history_obs_groups, *actor.history_prev_obs_groups]  # type: ignore[misc]

    def compute_aux_loss(self, obs: TensorDict) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Barlow Twins loss of one mini-batch (``obs`` batch ``[B]``) and the ``|C|`` statistics."""
        actor: BarlowActor = self._raw_actor  # type: ignore[assignment]
        # Both windows through the encoder and projector as one batch: half the kernel launches of two passes.
        windows = torch.cat([actor.get_history(obs, prev=True), actor.get_history(obs)])  # [2B, 175]
        u_prev, u_curr = actor.project(actor.encode(windows)).chunk(2)  # u', u'' [B, 64] each
        loss, c = barlow_twins_loss(
            u_prev, u_curr, self.barlow_lambda, self.barlow_normalization, return_cross_correlation=True
        )
        c = c.detach().abs()
        d = c.shape[0]
        on_diag = torch.diagonal(c).sum()
        stats = {
            "barlow_on_diag": on_diag / d,
            "barlow_off_diag": (c.sum() - on_diag) / (d * (d - 1)),
        }
        return loss, stats
