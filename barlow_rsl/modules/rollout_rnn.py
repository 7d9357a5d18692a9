"""rsl-rl's recurrent module, able to also run a whole rollout at once: the hidden state is reset where a trajectory
starts, instead of the rollout being cut into padded trajectories."""

from __future__ import annotations

from typing import NamedTuple

import torch
import torch.nn as nn
from rsl_rl.modules import RNN


class RolloutHidden(NamedTuple):
    """What a rollout's recurrent pass starts from.

    Attributes:
        starts: ``[T, B]`` bool, true where a trajectory starts (``t = 0`` and after every episode end).
        states: The hidden states the rollout recorded before each step, as rsl-rl's storage keeps them: one
            ``[T, L, B, H]`` tensor per state tensor (one for a GRU, ``(h, c)`` for an LSTM).
    """

    starts: torch.Tensor
    states: tuple[torch.Tensor, ...]


def run_with_resets(rnn: nn.GRU | nn.LSTM, x: torch.Tensor, hidden: RolloutHidden) -> torch.Tensor:
    """Output of ``rnn`` over a rollout whose trajectories restart where ``hidden.starts`` says.

    At a trajectory start each layer takes the recorded state of that step, elsewhere it carries its own: the same as
    running ``rnn`` over every trajectory apart from its recorded first state, which is what rsl-rl's update does on
    padded trajectories. All shapes are static (no padding, no masks), so the pass can be captured in a CUDA graph.

    Args:
        rnn: A unidirectional, sequence-first GRU or LSTM without dropout (rsl-rl's).
        x: ``[T, B, input_size]`` inputs.
        hidden: Trajectory starts and recorded states, see :class:`RolloutHidden`.

    Returns:
        ``[T, B, hidden_size]`` outputs of the last layer.
    """
    if rnn.bidirectional or rnn.batch_first or rnn.dropout or getattr(rnn, "proj_size", 0):
        raise ValueError("run_with_resets needs a unidirectional, sequence-first RNN without dropout or projection.")
    is_lstm = isinstance(rnn, nn.LSTM)
    cell = torch.lstm_cell if is_lstm else torch.gru_cell
    restart = hidden.starts.unsqueeze(-1)  # [T, B, 1]
    for layer in range(rnn.num_layers):
        weights = [getattr(rnn, f"{name}_l{layer}") for name in ("weight_ih", "weight_hh")]
        biases = [getattr(rnn, f"{name}_l{layer}") for name in ("bias_ih", "bias_hh")] if rnn.bias else [None, None]
        recorded = [state[:, layer] for state in hidden.states]  # [T, B, H] each
        state = [r[0] for r in recorded]
        outputs = []
        for t in range(x.shape[0]):
            if t > 0:
                state = [torch.where(restart[t], r[t], s) for r, s in zip(recorded, state)]
            if is_lstm:
                state = list(cell(x[t], tuple(state), *weights, *biases))
            else:
                state = [cell(x[t], state[0], *weights, *biases)]
            outputs.append(state[0])
        x = torch.stack(outputs)
    return x


class RolloutRNN(RNN):
    """:class:`rsl_rl.modules.RNN` that runs a whole rollout when its hidden state is a :class:`RolloutHidden`
    (``[T, B, D] -> [T, B, H]``, see :func:`run_with_resets`); otherwise exactly rsl-rl's. It adds no state, so an
    rsl-rl model's ``rnn`` can take this class in place."""

    def forward(self, input: torch.Tensor, masks: torch.Tensor | None = None, hidden_state=None) -> torch.Tensor:
        if isinstance(hidden_state, RolloutHidden):
            return run_with_resets(self.rnn, input, hidden_state)
        return super().forward(input, masks, hidden_state)
