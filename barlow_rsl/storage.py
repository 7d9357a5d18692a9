"""rsl-rl's rollout storage with recurrent mini-batches built by index arithmetic instead of per-trajectory copies.

rsl-rl's ``split_and_pad_trajectories`` splits the rollout into its ~N + (number of episode ends) trajectories with
``torch.split`` and pads them with ``pad_sequence``: one small copy kernel per trajectory and observation group,
launched from Python (~28k launches per update at 4096 envs), and the recurrent generator redoes its hidden-state
masking for every mini-batch of every epoch. Here each sample's (trajectory, step) slot is computed once per update
with two cumulative sums, every group is scattered into its padded tensor with one indexing kernel, and the
mini-batches are slices. The batches are exactly rsl-rl's (``tests/test_storage.py`` compares them field by field).
"""

from __future__ import annotations

from collections.abc import Generator

import torch
from rsl_rl.storage import RolloutStorage
from tensordict import TensorDict


def trajectory_slots(dones: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Where each sample of a rollout goes when it is cut into trajectories at its episode ends.

    Trajectories are numbered env by env, in time order within an env (rsl-rl's order): a trajectory starts at
    ``t = 0`` and after every done.

    Args:
        dones: ``[T, N]`` or ``[T, N, 1]`` done flags of the rollout.

    Returns:
        ``step`` [T, N] (index within its trajectory), ``trajectory`` [T, N] (trajectory index) and ``starts``
        [T, N] (bool, true where a trajectory starts).
    """
    dones = dones.reshape(dones.shape[0], dones.shape[1]).bool()
    starts = torch.ones_like(dones)
    starts[1:] = dones[:-1]
    time = torch.arange(dones.shape[0], device=dones.device).unsqueeze(1).expand_as(dones)
    step = time - torch.where(starts, time, torch.zeros_like(time)).cummax(dim=0).values
    trajectory = starts.T.reshape(-1).cumsum(0).view(dones.shape[1], dones.shape[0]).T - 1
    return step, trajectory, starts


def pad_trajectories(
    tensor: torch.Tensor | TensorDict, step: torch.Tensor, trajectory: torch.Tensor, num_trajectories: int
) -> torch.Tensor | TensorDict:
    """``[T, N, ...]`` rollout data as ``[T, num_trajectories, ...]`` trajectories padded with zeros (slots from
    :func:`trajectory_slots`); the same as ``rsl_rl.utils.split_and_pad_trajectories``'s first output."""
    if isinstance(tensor, TensorDict):
        padded = {key: pad_trajectories(value, step, trajectory, num_trajectories) for key, value in tensor.items()}
        return TensorDict(padded, batch_size=[tensor.batch_size[0], num_trajectories], device=tensor.device)
    padded = tensor.new_zeros(tensor.shape[0], num_trajectories, *tensor.shape[2:])
    padded[step, trajectory] = tensor
    return padded


class TrajectoryRolloutStorage(RolloutStorage):
    """:class:`rsl_rl.storage.RolloutStorage` whose :meth:`recurrent_mini_batch_generator` pads trajectories with
    one scatter per observation group (see the module docstring). It adds no state, so an existing storage can take
    this class in place."""

    def recurrent_mini_batch_generator(self, num_mini_batches: int, num_epochs: int = 8) -> Generator[RolloutStorage.Batch, None, None]:
        """Trajectory mini-batches with masks and initial hidden states, as rsl-rl's generator yields them: env
        chunk ``i`` of ``num_envs // num_mini_batches`` envs per mini-batch, every epoch in the same order."""
        if self.training_type != "rl":
            raise ValueError("This function is only available for reinforcement learning training.")
        step, trajectory, starts = trajectory_slots(self.dones)
        mini_batch_size = self.num_envs // num_mini_batches
        # Trajectories per env chunk (one host sync per update), then each chunk's range of trajectory indices.
        per_chunk = starts[:, : mini_batch_size * num_mini_batches].sum(0).view(num_mini_batches, -1).sum(1)
        bounds = [0, *torch.cumsum(per_chunk, 0).tolist()]
        num_trajectories = int(starts.sum())  # also counts the envs after the last chunk, like rsl-rl
        observations = pad_trajectories(self.observations, step, trajectory, num_trajectories)
        masks = pad_trajectories(torch.ones_like(starts), step, trajectory, num_trajectories)
        # Hidden state at the start of every trajectory, [num_trajectories, layers, H] per saved state.
        first_states = [
            [saved.permute(2, 0, 1, 3)[starts.T] for saved in states] if states is not None else None
            for states in (self.saved_hidden_state_a, self.saved_hidden_state_c)
        ]

        def hidden(states: list[torch.Tensor] | None, first: int, last: int):
            if states is None:
                return None
            batch = [state[first:last].transpose(1, 0).contiguous() for state in states]
            return batch[0] if len(batch) == 1 else tuple(batch)  # a GRU's state alone, an LSTM's pair as a tuple

        for _ in range(num_epochs):
            for i in range(num_mini_batches):
                start, stop = i * mini_batch_size, (i + 1) * mini_batch_size
                first, last = bounds[i], bounds[i + 1]
                yield RolloutStorage.Batch(
                    observations=observations[:, first:last],  # type: ignore[index]
                    actions=self.actions[:, start:stop],
                    values=self.values[:, start:stop],
                    advantages=self.advantages[:, start:stop],
                    returns=self.returns[:, start:stop],
                    old_actions_log_prob=self.actions_log_prob[:, start:stop],
                    old_distribution_params=tuple(p[:, start:stop] for p in self.distribution_params),  # type: ignore
                    hidden_states=(hidden(first_states[0], first, last), hidden(first_states[1], first, last)),
                    masks=masks[:, first:last],  # type: ignore[index]
                )
