"""Mixin for rsl-rl models that also read a flattened observation window (``history``) through an encoder."""

from __future__ import annotations

import torch
import torch.nn as nn
from tensordict import TensorDict

from rsl_rl.modules import EmpiricalNormalization

from barlow_rsl.modules import HistoryEncoder


class HistoryEncodingMixin:
    """History handling shared by the BarlowWalk, MLP-history and SLR models.

    The model's own observation set (``obs_groups[obs_set]``, e.g. ``policy``) is handled by rsl-rl's
    :class:`~rsl_rl.models.MLPModel`. The history window comes from another observation set of ``obs_groups``
    (``history_obs_set``, e.g. ``"history": ["history"]``), optionally with a "previous" window of the same layout
    (``history_prev_obs_set``, the window ending one step earlier). When ``obs_normalization`` is on, the window has its
    own :class:`~rsl_rl.modules.EmpiricalNormalization` (per observation set, like rsl-rl); the previous window goes
    through the same normalizer so that both views of the self-supervised losses are encoded identically.

    Call :meth:`_init_history` at the end of ``__init__`` (after the rsl-rl parent constructor), and set
    :attr:`export_class` to the stateless graph that :meth:`as_jit` / :meth:`as_onnx` return.
    """

    export_class: type[nn.Module]
    """A class of :mod:`barlow_rsl.models.exportable`, built from the model for TorchScript and ONNX."""

    history_obs_groups: list[str]
    history_prev_obs_groups: list[str] | None
    history_dim: int
    history_normalizer: nn.Module
    history_encoder: HistoryEncoder

    def _init_history(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        history_obs_set: str,
        history_prev_obs_set: str | None,
        obs_normalization: bool,
        encoder: HistoryEncoder,
    ) -> None:
        """Resolve the window groups and register the normalizer and the encoder."""
        self.history_obs_groups, self.history_dim = self._get_obs_dim(obs, obs_groups, history_obs_set)  # type: ignore
        self.history_prev_obs_groups = None
        if history_prev_obs_set is not None:
            prev_groups, prev_dim = self._get_obs_dim(obs, obs_groups, history_prev_obs_set)  # type: ignore
            if prev_dim != self.history_dim:
                raise ValueError(
                    f"'{history_prev_obs_set}' has {prev_dim} features, '{history_obs_set}' has {self.history_dim}."
                )
            self.history_prev_obs_groups = prev_groups
        if encoder.input_dim != self.history_dim:
            raise ValueError(f"The encoder expects {encoder.input_dim} features, the history has {self.history_dim}.")
        self.history_normalizer = EmpiricalNormalization(self.history_dim) if obs_normalization else nn.Identity()
        self.history_encoder = encoder

    @property
    def latent_z_dim(self) -> int:
        """Size of the encoded window ``z``."""
        return self.history_encoder.latent_dim

    def get_history(self, obs: TensorDict, prev: bool = False) -> torch.Tensor:
        """Concatenate the (raw) history window, or the previous window if ``prev``. Shape: ``[..., history_dim]``."""
        groups = self.history_prev_obs_groups if prev else self.history_obs_groups
        if groups is None:
            raise ValueError("This model was built without a previous-history observation set.")
        return torch.cat([obs[group] for group in groups], dim=-1)

    def encode(self, history: torch.Tensor) -> torch.Tensor:
        """Normalize (if enabled) and encode a raw window. Shape: ``[..., history_dim] -> [..., latent_z_dim]``."""
        return self.history_encoder(self.history_normalizer(history))

    def update_normalization(self, obs: TensorDict) -> None:
        """Update the model's own and the history normalizers (``obs`` flat, batch ``[B]``)."""
        super().update_normalization(obs)  # type: ignore[misc]
        self.update_history_normalization(obs)

    def as_jit(self) -> nn.Module:
        """Stateless TorchScript-able graph, see :mod:`barlow_rsl.models.exportable`."""
        return self.export_class(self)

    def as_onnx(self, verbose: bool = False) -> nn.Module:
        """Same graph as :meth:`as_jit`."""
        return self.export_class(self)

    def update_history_normalization(self, obs: TensorDict) -> None:
        """Update the window normalizer from a flat batch of observations (``obs`` with batch ``[B]``)."""
        if isinstance(self.history_normalizer, EmpiricalNormalization):
            self.history_normalizer.update(self.get_history(obs))
