"""SLRPPO: rsl-rl PPO + SLR's transition triplet loss (Chen et al. 2024)."""

from __future__ import annotations

import torch
from tensordict import TensorDict

from barlow_rsl.algorithms.aux_loss import AuxLossPPO
from barlow_rsl.losses import slr_triplet_loss
from barlow_rsl.models.slr import SLRActor, SLRCritic


class SLRPPO(AuxLossPPO):
    """PPO whose loss is ``L_PPO + triplet_coef * L_triplet``, one optimizer (SLR baseline).

    Per mini-batch: ``z_{t-1} = enc(slr_history_prev)``, ``z_hat_t = transition(z_{t-1}, a_{t-1})`` with ``a_{t-1}``
    the last-action slice of ``policy``, positive ``z_t = enc(slr_history)``, negative ``z_t`` of a random permutation
    of the mini-batch (detached, as in SLR), and ``L_triplet = slr_triplet_loss(z_hat_t, z_t, neg, triplet_margin)``.
    The critic (:class:`~barlow_rsl.models.SLRCritic`) is bound to the actor's encoder here, so the value loss also
    trains the encoder; the actor's head reads the detached latent.

    ``update()`` adds the keys ``triplet``, ``triplet_pos`` and ``triplet_neg`` (logged as ``Loss/<key>``).
    """

    aux_loss_name = "triplet"

    def __init__(
        self,
        actor: SLRActor,
        critic: SLRCritic,
        *args,
        triplet_coef: float = 1e-3,
        triplet_margin: float = 1.0,
        triplet_form: str = "slr",
        **kwargs,
    ) -> None:
        """Build the algorithm.

        Args:
            actor: An :class:`~barlow_rsl.models.SLRActor`.
            critic: An :class:`~barlow_rsl.models.SLRCritic` (bound to the actor's encoder here).
            triplet_coef: Weight of the triplet loss (SLR: 1e-3).
            triplet_margin: Margin (SLR: 1).
            triplet_form: ``"slr"`` (the authors' implementation) or ``"standard"``, see
                :func:`~barlow_rsl.losses.slr_triplet_loss`.
            *args, **kwargs: Those of :class:`rsl_rl.algorithms.PPO`.
        """
        if not isinstance(actor, SLRActor):
            raise TypeError(f"SLRPPO needs an SLRActor, got {type(actor).__name__}.")
        if isinstance(critic, SLRCritic):
            critic.bind_encoder(actor)
        super().__init__(actor, critic, *args, aux_loss_coef=triplet_coef, **kwargs)
        self.triplet_margin = float(triplet_margin)
        self.triplet_form = triplet_form

    def aux_obs_groups(self) -> list[str]:
        """The window groups at ``t`` and ``t-1`` and the group holding the last action."""
        actor: SLRActor = self._raw_actor  # type: ignore[assignment]
        prev_groups: list[str] = actor.history_prev_obs_groups  # type: ignore[assignment]
        groups = [*actor.history_obs_groups, *prev_groups, actor.last_action_obs_group]
        return list(dict.fromkeys(groups))

    def compute_aux_loss(self, obs: TensorDict) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Triplet loss of one mini-batch (``obs`` batch ``[B]``) and its two terms."""
        actor: SLRActor = self._raw_actor  # type: ignore[assignment]
        z_prev = actor.encode(actor.get_history(obs, prev=True))  # z_{t-1} [B, 20]
        z_pred = actor.predict_next_latent(z_prev, actor.get_last_action(obs))  # z_hat_t [B, 20]
        z_pos = actor.encode(actor.get_history(obs))  # z_t [B, 20]
        z_neg = z_pos[torch.randperm(z_pos.shape[0], device=z_pos.device)].detach()
        loss, pos_term, neg_term = slr_triplet_loss(z_pred, z_pos, z_neg, self.triplet_margin, self.triplet_form)
        return loss, {"triplet_pos": pos_term, "triplet_neg": neg_term}
