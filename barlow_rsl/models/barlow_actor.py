"""BarlowWalk actor: history encoder + GRU policy, with the Barlow projector kept alongside for the SSL loss."""

from __future__ import annotations

import torch
from tensordict import TensorDict

from rsl_rl.models import MLPModel, RNNModel
from rsl_rl.modules import RNN, HiddenState

from barlow_rsl.models.exportable import ExportableRecurrentPolicy
from barlow_rsl.models.history import HistoryEncodingMixin
from barlow_rsl.modules import HistoryEncoder, build_mlp


class BarlowActor(HistoryEncodingMixin, RNNModel):
    """Recurrent actor of BarlowWalk (Table II).

    ``z_t = latent_encoder(mlp_encoder(history))`` (``[N, 175] -> [N, 64] -> [N, 16]``), then a one-layer GRU (hidden
    64) over ``[policy, z_t]`` (``35 + 16 = 51`` inputs), an MLP of 32 and the 8 action means of rsl-rl's Gaussian
    distribution (learned std). The Barlow projector (``16 -> 16 -> 64``) is part of the actor, so checkpoints and
    the optimizer cover it, but it is only used by the self-supervised loss (:meth:`project`), never for acting.

    Observation sets (``obs_groups``): ``obs_set`` (``"actor"``, e.g. ``["policy"]``) feeds the GRU together with
    ``z_t``; ``history_obs_set`` (``"history"``) is the window ending at ``t``; ``history_prev_obs_set``
    (``"history_prev"``) the window ending at ``t-1``, used only by the Barlow loss.

    The encoder is trained end to end by the PPO loss (through ``z_t``) and by the Barlow loss.
    """

    export_class = ExportableRecurrentPolicy
    """Export graph (inputs ``policy, history, h_in``; outputs ``actions, h_out``)."""

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        hidden_dims: tuple[int, ...] | list[int] = (32,),
        activation: str = "elu",
        obs_normalization: bool = False,
        distribution_cfg: dict | None = None,
        rnn_type: str = "gru",
        rnn_hidden_dim: int = 64,
        rnn_num_layers: int = 1,
        history_obs_set: str = "history",
        history_prev_obs_set: str | None = "history_prev",
        mlp_encoder_dims: tuple[int, ...] | list[int] = (128, 64),
        latent_encoder_dims: tuple[int, ...] | list[int] = (32, 16),
        projector_dims: tuple[int, ...] | list[int] = (16, 64),
    ) -> None:
        """Build the actor.

        Args:
            obs, obs_groups, obs_set, output_dim, hidden_dims, activation, obs_normalization, distribution_cfg,
                rnn_type, rnn_hidden_dim, rnn_num_layers: As for :class:`rsl_rl.models.RNNModel` (``hidden_dims`` is
                the MLP after the GRU).
            history_obs_set: Observation set of the window ending at ``t``.
            history_prev_obs_set: Observation set of the window ending at ``t-1`` (``None``: no Barlow loss possible).
            mlp_encoder_dims: Layer sizes of the MLP encoder.
            latent_encoder_dims: Layer sizes of the latent encoder (last = size of ``z_t``).
            projector_dims: Layer sizes of the Barlow projector (last = size of ``u``).
        """
        super().__init__(
            obs, obs_groups, obs_set, output_dim, hidden_dims, activation, obs_normalization, distribution_cfg,
            rnn_type, rnn_hidden_dim, rnn_num_layers,
        )  # fmt: skip
        encoder = HistoryEncoder(
            self._get_obs_dim(obs, obs_groups, history_obs_set)[1], mlp_encoder_dims, latent_encoder_dims, activation
        )
        self._init_history(obs, obs_groups, history_obs_set, history_prev_obs_set, obs_normalization, encoder)
        self.projector = build_mlp(self.latent_z_dim, projector_dims, activation)
        # The GRU reads [policy, z_t]: replace the parent's GRU, which was sized for the policy observations only.
        self.rnn = RNN(self.obs_dim + self.latent_z_dim, rnn_hidden_dim, rnn_num_layers, rnn_type)

    def get_latent(
        self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: HiddenState = None
    ) -> torch.Tensor:
        """GRU output over ``[normalized policy, z_t]``.

        Rollout: ``obs`` batch ``[N]`` -> ``[N, R]`` (the GRU keeps its hidden state). Update: ``obs`` padded
        ``[T, n_traj]`` with ``masks`` and ``hidden_state`` -> ``[T, N_mb, R]`` (unpadded by rsl-rl's RNN).
        """
        policy = MLPModel.get_latent(self, obs)  # concatenate + normalize the policy set, without the parent's RNN
        z = self.encode(self.get_history(obs))
        return self.rnn(torch.cat([policy, z], dim=-1), masks, hidden_state).squeeze(0)

    def project(self, z: torch.Tensor) -> torch.Tensor:
        """Barlow projector. Shape: ``[..., 16] -> [..., 64]``."""
        return self.projector(z)
