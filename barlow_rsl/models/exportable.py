"""Self-contained, stateless inference graphs of the history-conditioned actors (TorchScript and ONNX friendly).

Inputs and outputs (``B`` is the batch, 1 on the robot):

- feed-forward actors (``mlp_history``, ``slr``): ``(policy [B, P], history [B, H]) -> actions [B, A]``
- recurrent actors (``barlow``):
  ``(policy [B, P], history [B, H], h_in [L, B, R]) -> (actions [B, A], h_out [L, B, R])``

``policy`` is the actor's observation set, ``history`` the encoder's window, both raw (the empirical normalizers are
copied into the graph). The output is the deterministic action (the distribution mean). ``h_in`` is zero at the first
step of an episode and the previous call's ``h_out`` afterwards.
"""

from __future__ import annotations

import copy
import torch
import torch.nn as nn


class _ExportablePolicyBase(nn.Module):
    """Common part: normalizers, encoder, MLP head and deterministic output of a live model."""

    is_recurrent: bool = False
    __jit_unused_properties__ = ["input_names", "output_names"]

    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.policy_normalizer = copy.deepcopy(model.obs_normalizer)
        self.history_normalizer = copy.deepcopy(model.history_normalizer)
        self.history_encoder = copy.deepcopy(model.history_encoder)
        self.mlp = copy.deepcopy(model.mlp)
        if model.distribution is not None:
            self.deterministic_output = model.distribution.as_deterministic_output_module()
        else:
            self.deterministic_output = nn.Identity()
        self.policy_dim = int(model.obs_dim)
        self.history_dim = int(model.history_dim)
        self.policy_obs_groups = list(model.obs_groups)
        self.history_obs_groups = list(model.history_obs_groups)
        dist = model.distribution
        self.action_dim = int(dist.output_dim if dist is not None else model.mlp[-1].out_features)

    @torch.jit.unused
    def get_dummy_inputs(self, batch_size: int = 1) -> tuple[torch.Tensor, ...]:
        """Zero inputs for tracing, batch ``batch_size``."""
        return (torch.zeros(batch_size, self.policy_dim), torch.zeros(batch_size, self.history_dim))

    @property
    def input_names(self) -> list[str]:
        """ONNX input names."""
        return ["policy", "history"]

    @property
    def output_names(self) -> list[str]:
        """ONNX output names."""
        return ["actions"]

    @torch.jit.unused
    def io_spec(self) -> dict:
        """Names, shapes (``-1`` = batch) and source observation groups of every input and output."""
        return {
            "inputs": {
                "policy": {"shape": [-1, self.policy_dim], "obs_groups": self.policy_obs_groups},
                "history": {"shape": [-1, self.history_dim], "obs_groups": self.history_obs_groups},
            },
            "outputs": {"actions": {"shape": [-1, self.action_dim]}},
            "recurrent": False,
        }


class ExportableFeedForwardPolicy(_ExportablePolicyBase):
    """``actions = mlp([norm(policy), encoder(norm(history))])``."""

    def forward(self, policy: torch.Tensor, history: torch.Tensor) -> torch.Tensor:
        """Shapes: ``[B, P], [B, H] -> [B, A]``."""
        z = self.history_encoder(self.history_normalizer(history))
        x = torch.cat([self.policy_normalizer(policy), z], dim=-1)
        return self.deterministic_output(self.mlp(x))

    @torch.jit.export
    def reset(self) -> None:
        """No state (kept for rsl-rl's exporter interface)."""
        pass


class ExportableRecurrentPolicy(_ExportablePolicyBase):
    """``x = [norm(policy), encoder(norm(history))]``, ``y, h_out = GRU(x, h_in)``, ``actions = mlp(y)``."""

    is_recurrent: bool = True

    def __init__(self, model: nn.Module) -> None:
        super().__init__(model)
        rnn = model.rnn.rnn
        if not isinstance(rnn, nn.GRU):
            raise NotImplementedError(f"Export supports GRU actors only, got {type(rnn).__name__}.")
        self.rnn = copy.deepcopy(rnn)
        self.num_layers = int(rnn.num_layers)
        self.hidden_size = int(rnn.hidden_size)

    def forward(
        self, policy: torch.Tensor, history: torch.Tensor, h_in: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Shapes: ``[B, P], [B, H], [L, B, R] -> [B, A], [L, B, R]``."""
        z = self.history_encoder(self.history_normalizer(history))
        x = torch.cat([self.policy_normalizer(policy), z], dim=-1)
        y, h_out = self.rnn(x.unsqueeze(0), h_in)
        return self.deterministic_output(self.mlp(y.squeeze(0))), h_out

    @torch.jit.export
    def reset(self) -> None:
        """No state: the caller owns the hidden state (kept for rsl-rl's exporter interface)."""
        pass

    @torch.jit.unused
    def get_dummy_inputs(self, batch_size: int = 1) -> tuple[torch.Tensor, ...]:
        """Zero inputs for tracing, batch ``batch_size``."""
        return (*super().get_dummy_inputs(batch_size), torch.zeros(self.num_layers, batch_size, self.hidden_size))

    @property
    def input_names(self) -> list[str]:
        """ONNX input names."""
        return ["policy", "history", "h_in"]

    @property
    def output_names(self) -> list[str]:
        """ONNX output names."""
        return ["actions", "h_out"]

    @torch.jit.unused
    def io_spec(self) -> dict:
        """Names, shapes (``-1`` = batch) and source observation groups of every input and output."""
        spec = super().io_spec()
        hidden = {"shape": [self.num_layers, -1, self.hidden_size]}
        spec["inputs"]["h_in"] = hidden
        spec["outputs"]["h_out"] = hidden
        spec["recurrent"] = True
        return spec
