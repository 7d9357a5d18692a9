"""TrajectoryRolloutStorage yields exactly rsl-rl's recurrent mini-batches."""

from __future__ import annotations

import pytest
import torch
from rsl_rl.storage import RolloutStorage
from tensordict import TensorDict

from barlow_rsl.storage import TrajectoryRolloutStorage

T, A = 7, 3


def filled_storage(num_envs: int, layers: int, lstm: bool, done_rate: float, seed: int) -> RolloutStorage:
    """An rsl-rl storage after one random rollout with episode ends, recurrent hidden states and computed returns."""
    generator = torch.Generator().manual_seed(seed)

    def rand(*shape):
        return torch.randn(*shape, generator=generator)

    obs = TensorDict({"policy": rand(num_envs, 5), "history": rand(num_envs, 2, 4)}, batch_size=[num_envs])
    storage = RolloutStorage("rl", num_envs, T, obs, [A], "cpu")
    for _ in range(T):
        t = RolloutStorage.Transition()
        t.observations = TensorDict({"policy": rand(num_envs, 5), "history": rand(num_envs, 2, 4)}, batch_size=[num_envs])
        t.actions, t.rewards = rand(num_envs, A), rand(num_envs)
        t.dones = torch.rand(num_envs, generator=generator) < done_rate
        t.values, t.actions_log_prob = rand(num_envs, 1), rand(num_envs, 1)
        t.distribution_params = (rand(num_envs, A), rand(num_envs, A).abs())
        state = (rand(layers, num_envs, 6), rand(layers, num_envs, 6)) if lstm else rand(layers, num_envs, 6)
        t.hidden_states = (state, state)
        storage.add_transition(t)
    storage.returns, storage.advantages = rand(T, num_envs, 1), rand(T, num_envs, 1)
    return storage


def assert_same(ours, theirs):
    if isinstance(theirs, (tuple, list)):
        assert type(ours) is type(theirs) and len(ours) == len(theirs)
        for a, b in zip(ours, theirs):
            assert_same(a, b)
    elif isinstance(theirs, TensorDict):
        assert ours.batch_size == theirs.batch_size and set(ours.keys()) == set(theirs.keys())
        for key in theirs.keys():
            assert torch.equal(ours[key], theirs[key]), key
    elif theirs is None:
        assert ours is None
    else:
        assert ours.dtype == theirs.dtype and torch.equal(ours, theirs)


@pytest.mark.parametrize("num_envs, mini_batches, layers, lstm, done_rate", [
    (12, 4, 1, False, 0.2),   # GRU
    (10, 3, 2, True, 0.35),   # LSTM pair, 2 layers, envs left over after the last chunk
    (8, 2, 1, False, 0.0),    # no episode ends: one trajectory per env
    (8, 1, 1, False, 1.0),    # every step ends an episode
])
def test_batches_equal_rsl_rls(num_envs, mini_batches, layers, lstm, done_rate):
    reference = filled_storage(num_envs, layers, lstm, done_rate, seed=3)
    ours = filled_storage(num_envs, layers, lstm, done_rate, seed=3)
    ours.__class__ = TrajectoryRolloutStorage
    expected = list(reference.recurrent_mini_batch_generator(mini_batches, num_epochs=2))
    batches = list(ours.recurrent_mini_batch_generator(mini_batches, num_epochs=2))
    assert len(batches) == len(expected) == 2 * mini_batches
    fields = ("observations", "actions", "values", "advantages", "returns", "old_actions_log_prob",
              "old_distribution_params", "hidden_states", "masks")
    for got, want in zip(batches, expected):
        for name in fields:
            assert_same(getattr(got, name), getattr(want, name))


def test_algorithms_use_it():
    from barlow_synthetic_env import make_runner

    assert type(make_runner("barlow", num_envs=4).alg.storage) is TrajectoryRolloutStorage
