"""Feed-forward model over ``[policy, encoder(history)]``: the paper's Baseline 2 actor and critic, base of SLR."""

from __future__ import annotations

import torch
from tensordict import TensorDict

from rsl_rl.models import MLPModel
from rsl_rl.modules import HiddenState

from barlow_rsl.models.exportable import ExportableFeedForwardPolicy
from barlow_rsl.models.history import HistoryEncodingMixin
from barlow_rsl.modules import HistoryEncoder


class HistoryMLPModel(HistoryEncodingMixin, MLPModel):
    """MLP over ``[normalized obs_set, z]`` with ``z = encoder(history)``.

    Baseline 2 of the paper ("a 5-step observation window fed into an MLP encoder, for both policy and critic, without
    terrain perception"): used as the actor (with a distribution) and as the critic (``output_dim`` 1, no
    distribution), each with its own encoder. The default encoder is BarlowWalk's (``175 -> 128 -> 64 -> 32 -> 16``).

    Shapes: ``obs[obs_set]`` ``[N, P]`` and ``obs[history_obs_set]`` ``[N, H]`` -> output ``[N, output_dim]``.
    """

    export_class = ExportableFeedForwardPolicy
    """Export graph (inputs ``policy, history``; output ``actions``)."""

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        hidden_dims: tuple[int, ...] | list[int] = (256, 128, 64),
        activation: str = "elu",
        obs_normalization: bool = False,
        distribution_cfg: dict | None = None,
        history_obs_set: str = "history",
        history_prev_obs_set: str | None = None,
        mlp_encoder_dims: tuple[int, ...] | list[int] = (128, 64),
        latent_encoder_dims: tuple[int, ...] | list[int] = (32, 16),
        detach_latent: bool = False,
    ) -> None:
        """Build the model.

        Args:
            obs, obs_groups, obs_set, output_dim, hidden_dims, activation, obs_normalization, distribution_cfg: As for
                :class:`rsl_rl.models.MLPModel` (``hidden_dims`` is the head after the concatenation).
            history_obs_set: Observation set of the encoder's window.
            history_prev_obs_set: Observation set of the window one step earlier (only for auxiliary losses).
            mlp_encoder_dims: Layer sizes of the MLP encoder.
            latent_encoder_dims: Layer sizes of the latent encoder (last = size of ``z``).
            detach_latent: Stop the head's gradient at ``z`` (SLR's actor), so the encoder learns from other losses.
        """
        # MLPModel sizes its head with _get_latent_dim(), which needs the latent size before the encoder exists.
        self._pending_latent_dim = int(latent_encoder_dims[-1])
        super().__init__(
            obs, obs_groups, obs_set, output_dim, hidden_dims, activation, obs_normalization, distribution_cfg
        )
        encoder = HistoryEncoder(
            self._get_obs_dim(obs, obs_groups, history_obs_set)[1], mlp_encoder_dims, latent_encoder_dims, activation
        )
        self._init_history(obs, obs_groups, history_obs_set, history_prev_obs_set, obs_normalization, encoder)
        self.detach_latent = detach_latent

    def get_latent(
        self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: HiddenState = None
    ) -> torch.Tensor:
        """``[normalized obs_set, z]``. Shape: ``[N, P + Z]``."""
        z = self.encode(self.get_history(obs))
        if self.detach_latent:
            z = z.detach()
        return torch.cat([super().get_latent(obs), z], dim=-1)

    def _get_latent_dim(self) -> int:
        """Input size of the head: observation set plus ``z``."""
        return self.obs_dim + self._pending_latent_dim
