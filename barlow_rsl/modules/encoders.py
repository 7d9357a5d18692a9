"""History encoder (MLP encoder + latent encoder), Barlow projector and SLR transition model.

BarlowWalk (Table II): MLP encoder ``175 -> 128 -> 64``, latent encoder ``64 -> 32 -> 16`` giving ``z_t``, Barlow
projector ``16 -> 16 -> 64``. SLR: ``350 -> 256 -> 128 -> 64 -> 20`` and transition ``20 + 8 -> 32 -> 20``.
"""

from __future__ import annotations

import torch
import torch.nn as nn

from rsl_rl.modules import MLP
from rsl_rl.utils import resolve_nn_activation


def build_mlp(
    input_dim: int, layer_dims: tuple[int, ...] | list[int], activation: str = "elu", last_activation: str | None = None
) -> nn.Module:
    """MLP given the output size of every linear layer (the last entry is the output size).

    ``build_mlp(175, (128, 64), "elu", "elu")`` is ``Linear(175, 128), ELU, Linear(128, 64), ELU``. Uses rsl-rl's
    :class:`~rsl_rl.modules.MLP` (which needs at least one hidden layer); a single layer is a ``Sequential``.

    Args:
        input_dim: Input size.
        layer_dims: Output size of each linear layer, at least one entry.
        activation: Activation between layers (rsl-rl name, e.g. ``"elu"``).
        last_activation: Activation after the last layer, ``None`` for a linear output.
    """
    layer_dims = list(layer_dims)
    if len(layer_dims) == 0:
        raise ValueError("An MLP needs at least one layer.")
    if len(layer_dims) > 1:
        return MLP(input_dim, layer_dims[-1], layer_dims[:-1], activation, last_activation)
    layers: list[nn.Module] = [nn.Linear(input_dim, layer_dims[0])]
    if last_activation is not None:
        layers.append(resolve_nn_activation(last_activation))
    return nn.Sequential(*layers)


class HistoryEncoder(nn.Module):
    """Encoder of a flattened observation window into a latent.

    ``z = latent_encoder(mlp_encoder(history))``: the MLP encoder ends with the activation (its output ``l_t`` feeds
    another network), the latent encoder ends linearly (``z_t`` is unconstrained, as in the paper).
    """

    def __init__(
        self,
        input_dim: int,
        mlp_encoder_dims: tuple[int, ...] | list[int] = (128, 64),
        latent_encoder_dims: tuple[int, ...] | list[int] = (32, 16),
        activation: str = "elu",
    ) -> None:
        """Build the encoder.

        Args:
            input_dim: Size of the flattened window, e.g. ``5 * 35 = 175``.
            mlp_encoder_dims: Layer sizes of the MLP encoder, e.g. ``(128, 64)``.
            latent_encoder_dims: Layer sizes of the latent encoder, e.g. ``(32, 16)``; the last one is the latent size.
            activation: Activation function (rsl-rl name).
        """
        super().__init__()
        self.input_dim = int(input_dim)
        self.latent_dim = int(latent_encoder_dims[-1])
        self.mlp_encoder = build_mlp(input_dim, mlp_encoder_dims, activation, last_activation=activation)
        self.latent_encoder = build_mlp(mlp_encoder_dims[-1], latent_encoder_dims, activation)

    def forward(self, history: torch.Tensor) -> torch.Tensor:
        """Encode a window. Shape: ``[..., input_dim] -> [..., latent_dim]``."""
        return self.latent_encoder(self.mlp_encoder(history))
