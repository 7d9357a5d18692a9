"""SLR baseline (Chen et al. 2024) models: actor with encoder and transition model, critic on the shared latent."""

from __future__ import annotations

import torch
from tensordict import TensorDict

from rsl_rl.models import MLPModel
from rsl_rl.modules import HiddenState

from barlow_rsl.models.history_mlp import HistoryMLPModel
from barlow_rsl.modules import build_mlp


class SLRActor(HistoryMLPModel):
    """SLR actor: ``z_t = encoder(slr_history)`` (``350 -> 256 -> 128 -> 64 -> 20``), ``MLP([policy, sg(z_t)])``.

    The head reads the detached latent (``sg``): the encoder is trained by the critic's value loss (through
    :class:`SLRCritic`) and by the transition triplet loss of :class:`~barlow_rsl.algorithms.SLRPPO`. The transition
    model ``[z_{t-1}, a_{t-1}] -> 32 -> z_t`` lives here so it is saved with the actor.

    ``a_{t-1}`` is read from the observations: ``obs[last_action_obs_group][..., last_action_slice]`` (the raw
    last-action slice ``[25:33]`` of ``policy``).
    """

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        hidden_dims: tuple[int, ...] | list[int] = (512, 256, 128),
        activation: str = "elu",
        obs_normalization: bool = False,
        distribution_cfg: dict | None = None,
        history_obs_set: str = "slr_history",
        history_prev_obs_set: str | None = "slr_history_prev",
        mlp_encoder_dims: tuple[int, ...] | list[int] = (256, 128, 64),
        latent_encoder_dims: tuple[int, ...] | list[int] = (20,),
        transition_dims: tuple[int, ...] | list[int] = (32,),
        last_action_obs_group: str = "policy",
        last_action_slice: tuple[int, int] | list[int] = (25, 33),
    ) -> None:
        """Build the actor.

        Args:
            obs, ..., latent_encoder_dims: As for :class:`HistoryMLPModel` (the latent is always detached here).
            transition_dims: Hidden layer sizes of the transition model (its output is the latent size).
            last_action_obs_group: Observation group holding the previous action.
            last_action_slice: ``[start, stop)`` of the previous action inside that group.
        """
        super().__init__(
            obs, obs_groups, obs_set, output_dim, hidden_dims, activation, obs_normalization, distribution_cfg,
            history_obs_set, history_prev_obs_set, mlp_encoder_dims, latent_encoder_dims, detach_latent=True,
        )  # fmt: skip
        self.last_action_obs_group = last_action_obs_group
        self.last_action_slice = (int(last_action_slice[0]), int(last_action_slice[1]))
        action_dim = self.last_action_slice[1] - self.last_action_slice[0]
        if action_dim != output_dim:
            raise ValueError(f"The last-action slice has {action_dim} entries, the actor outputs {output_dim}.")
        if obs[last_action_obs_group].shape[-1] < self.last_action_slice[1]:
            raise ValueError(f"'{last_action_obs_group}' is too small for the slice {self.last_action_slice}.")
        self.transition_model = build_mlp(
            self.latent_z_dim + action_dim, [*transition_dims, self.latent_z_dim], activation
        )

    def get_last_action(self, obs: TensorDict) -> torch.Tensor:
        """Previous action ``a_{t-1}`` from the observations. Shape: ``[..., A]``."""
        start, stop = self.last_action_slice
        return obs[self.last_action_obs_group][..., start:stop]

    def predict_next_latent(self, z: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Transition model. Shapes: ``[B, Z], [B, A] -> [B, Z]``."""
        return self.transition_model(torch.cat([z, action], dim=-1))


class SLRCritic(MLPModel):
    """SLR critic: ``V = MLP([normalized obs_set, z_t])``, no privileged inputs (``obs_set`` is e.g. ``["policy"]``).

    ``z_t`` comes from the actor's encoder, *not* detached, so the value loss trains the encoder (as in SLR). The
    encoder is referenced, not registered: its parameters stay in the actor only (one copy in checkpoints, one entry in
    the optimizer). :class:`~barlow_rsl.algorithms.SLRPPO` binds it with :meth:`bind_encoder`.
    """

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        hidden_dims: tuple[int, ...] | list[int] = (512, 256, 128),
        activation: str = "elu",
        obs_normalization: bool = False,
        distribution_cfg: dict | None = None,
        latent_dim: int = 20,
    ) -> None:
        """Build the critic head; ``latent_dim`` must equal the actor's latent size."""
        self.latent_dim = int(latent_dim)
        super().__init__(
            obs, obs_groups, obs_set, output_dim, hidden_dims, activation, obs_normalization, distribution_cfg
        )
        self._encoder_owner: tuple[SLRActor, ...] = ()

    def bind_encoder(self, actor: SLRActor) -> None:
        """Read ``z_t`` from ``actor.encode(actor.get_history(obs))`` (stored without registering the actor)."""
        if actor.latent_z_dim != self.latent_dim:
            raise ValueError(f"The critic expects a {self.latent_dim}-d latent, the actor has {actor.latent_z_dim}.")
        self._encoder_owner = (actor,)

    def get_latent(
        self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: HiddenState = None
    ) -> torch.Tensor:
        """``[normalized obs_set, z_t]``. Shape: ``[N, P + Z]``."""
        if not self._encoder_owner:
            raise RuntimeError("SLRCritic has no encoder: use SLRPPO (or call bind_encoder(actor)) first.")
        actor = self._encoder_owner[0]
        return torch.cat([super().get_latent(obs), actor.encode(actor.get_history(obs))], dim=-1)

    def _get_latent_dim(self) -> int:
        """Input size of the head: observation set plus ``z_t``."""
        return self.obs_dim + self.latent_dim
