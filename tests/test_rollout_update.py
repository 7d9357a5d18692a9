"""The rollout form of the recurrent PPO update (``algorithm.update_mode: rollout``) is rsl-rl's update."""

from barlow_synthetic_env import collect_rollout, make_runner, single_thread_torch  # noqa: F401

import re

import pytest
import torch
from rsl_rl.modules import RNN
from rsl_rl.utils import split_and_pad_trajectories

from barlow_rsl.modules.rollout_rnn import RolloutHidden, RolloutRNN


@pytest.mark.parametrize("rnn_type, layers, done_rate", [("gru", 1, 0.15), ("lstm", 2, 0.3), ("gru", 2, 1.0)])
def test_rnn_over_the_rollout_is_rsl_rls_rnn_over_padded_trajectories(rnn_type, layers, done_rate):
    """Outputs and weight gradients, with recorded states that are not zero at trajectory starts."""
    T, B, D, H = 9, 6, 5, 4
    g = torch.Generator().manual_seed(0)
    torch.manual_seed(0)
    rnn = RNN(D, H, layers, rnn_type)
    x = torch.randn(T, B, D, generator=g)
    dones = torch.rand(T, B, 1, generator=g) < done_rate
    dones[:, 0] = False  # one env without an episode end
    saved = [torch.randn(T, layers, B, H, generator=g) for _ in range(2 if rnn_type == "lstm" else 1)]
    starts = torch.ones(T, B, dtype=torch.bool)
    starts[1:] = dones[:-1, :, 0]

    padded, masks = split_and_pad_trajectories(x, dones)
    first = [s.permute(2, 0, 1, 3)[starts.T].transpose(1, 0).contiguous() for s in saved]  # rsl-rl's generator
    expected = rnn(padded, masks, first[0] if len(first) == 1 else tuple(first))
    expected_grads = torch.autograd.grad(expected.square().sum(), list(rnn.parameters()))

    rnn.__class__ = RolloutRNN
    out = rnn(x, starts, RolloutHidden(starts, tuple(saved)))
    grads = torch.autograd.grad(out.square().sum(), list(rnn.parameters()))
    torch.testing.assert_close(out, expected, rtol=1e-5, atol=1e-6)
    for got, want in zip(grads, expected_grads):
        torch.testing.assert_close(got, want, rtol=1e-4, atol=1e-5)
    assert out.shape == (T, B, H)


def short_episode_runner(algo: str, mode: str):
    """A runner whose 18 envs (2 left over by the 4 chunks) end episodes of 11 steps at staggered times, so that
    every rollout has trajectories starting inside it."""
    runner = make_runner(algo, num_envs=18, overrides={"algorithm.update_mode": mode})
    runner.env.max_episode_length = 11
    runner.env.episode_length_buf = torch.arange(18) % 11
    return runner


def run_updates(algo: str, mode: str, updates: int = 2):
    runner = short_episode_runner(algo, mode)
    losses = []
    for _ in range(updates):
        collect_rollout(runner)
        losses.append(runner.alg.update())
    return runner, losses


@pytest.mark.parametrize("algo", ["ppo_no_barlow", "barlow"])
def test_rollout_update_is_rsl_rls_update(algo):
    """Two whole updates (5 epochs x 4 mini-batches, trajectories starting inside both rollouts) from the same seed:
    the same losses, learning rate, parameters and optimizer state. The projector of ``barlow`` is left out: the
    Barlow loss standardises u over the batch, so the gradient of its last bias is rounding noise, which Adam
    (dividing by the root of the second moment) turns into steps of the learning rate in either direction. That noise
    reaches the history encoder through the Barlow gradient, so ``barlow``'s other parameters agree to a twentieth of
    an Adam step (5e-5 at the initial learning rate 1e-3; on an AMD EPYC they differ by up to 3e-5, on the Intel
    Xeons of earlier runs within the former 1e-5); ``ppo_no_barlow``'s parameters agree to 1e-5."""
    reference, expected = run_updates(algo, "trajectories")
    runner, losses = run_updates(algo, "rollout")
    assert reference.alg.storage.dones[:-1].sum() > 10  # trajectories start inside the rollout
    for got, want in zip(losses, expected):
        assert got.keys() == want.keys()
        for key in want:
            assert got[key] == pytest.approx(want[key], rel=1e-5, abs=1e-6), key
    assert runner.alg.learning_rate == pytest.approx(reference.alg.learning_rate, rel=1e-6)
    assert runner.alg.learning_rate != 1e-3  # the KL adapted it
    for model, ref in ((runner.alg.actor, reference.alg.actor), (runner.alg.critic, reference.alg.critic)):
        for (name, got), want in zip(model.state_dict().items(), ref.state_dict().values()):
            if algo == "barlow" and name.startswith("projector."):
                continue
            torch.testing.assert_close(got, want, rtol=1e-4, atol=5e-5 if algo == "barlow" else 1e-5, msg=name)
    got_state, want_state = runner.alg.optimizer.state_dict(), reference.alg.optimizer.state_dict()
    (got_group,), (want_group,) = got_state["param_groups"], want_state["param_groups"]
    assert isinstance(got_group["lr"], float)  # a float again: rsl-rl's checkpoint format
    assert got_group.pop("lr") == pytest.approx(want_group.pop("lr"), rel=1e-6) and got_group == want_group
    if algo == "ppo_no_barlow":
        for index, state in want_state["state"].items():
            for key, value in state.items():
                torch.testing.assert_close(got_state["state"][index][key].cpu(), value.cpu(), rtol=1e-4, atol=1e-6)


def test_rollout_update_trains_on_from_a_checkpoint(tmp_path):
    runner, _ = run_updates("barlow", "rollout", updates=1)
    runner.save(str(tmp_path / "model.pt"))
    for mode in ("trajectories", "rollout"):
        resumed = make_runner("barlow", num_envs=18, overrides={"algorithm.update_mode": mode})
        resumed.load(str(tmp_path / "model.pt"))
        assert resumed.alg.learning_rate == pytest.approx(runner.alg.learning_rate)
        collect_rollout(resumed)
        assert set(resumed.alg.update()) == {"value", "surrogate", "entropy", "barlow", "barlow_on_diag",
                                             "barlow_off_diag"}


@pytest.mark.parametrize("algo, mode, message", [
    ("barlow", "rolout", "must be one of ('auto', 'trajectories', 'rollout', 'graph')"),
    ("barlow", "graph", "'graph' needs one CUDA device, got cpu"),
    ("slr", "rollout", "is for recurrent models"),
])
def test_update_mode_is_checked(algo, mode, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        make_runner(algo, num_envs=4, overrides={"algorithm.update_mode": mode})


@pytest.mark.parametrize("algo, compile_mode, expected", [
    ("barlow", None, "rollout"),  # the configs' default on the CPU
    ("ppo_no_barlow", None, "rollout"),
    ("barlow", "default", "trajectories"),
    ("slr", None, "trajectories"),  # not recurrent
])
def test_auto_update_mode(algo, compile_mode, expected):
    runner = make_runner(algo, num_envs=4, overrides={"algorithm.update_mode": "auto",
                                                      "torch_compile_mode": compile_mode})
    assert runner.alg.update_mode == expected
    assert (runner.alg.rollout_update is None) == (expected == "trajectories")


def test_graph_mode_on_a_cpu_run_is_a_config_error():
    from tron1_env.utils.config import ConfigError

    from barlowwalk import run_config
    from barlowwalk.runner import BarlowRunner

    run = run_config.resolve(task="tron1_flat", sets=["train.algorithm.update_mode=graph"])
    with pytest.raises(ConfigError, match="'train.algorithm.update_mode' = 'graph' needs a CUDA device, got cpu"):
        BarlowRunner.build(run, "cpu")  # before any env is built


def test_a_rollout_step_never_reads_the_device():
    """What a CUDA graph cannot hold: an op that copies a value to the host or whose output shape depends on
    data (``item``, ``nonzero``, boolean-mask indexing). Recorded on every aten op of one mini-batch's forward,
    losses, backward and gradient clipping (Adam is rsl-rl's optimizer, capturable on CUDA: not checked here)."""
    from torch.utils._python_dispatch import TorchDispatchMode

    host_reads = {"_local_scalar_dense", "nonzero", "is_nonzero", "masked_select", "equal", "unique", "allclose"}

    class Recorder(TorchDispatchMode):
        def __init__(self):
            super().__init__()
            self.ops = set()

        def __torch_dispatch__(self, func, types, args=(), kwargs=None):
            self.ops.add(func.overloadpacket.__name__)
            return func(*args, **(kwargs or {}))

    runner = short_episode_runner("barlow", "rollout")
    alg = runner.alg
    collect_rollout(runner)
    alg.update()  # buffers and statistics allocated, as before a capture
    collect_rollout(runner)
    update = alg.rollout_update
    update._load_rollout()  # as update() does before its steps
    assert update.starts[1:, : update.chunk].any()  # trajectories start inside the chunk
    with Recorder() as recorder:
        loss, _ = update._losses(0)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(alg.actor.parameters(), alg.max_grad_norm)
    assert {"gru_cell", "where", "addmm"} <= recorder.ops or {"where", "addmm"} <= recorder.ops
    assert not recorder.ops & host_reads, recorder.ops & host_reads

    with Recorder() as reference:  # rsl-rl's update: the trajectories' masks are boolean indices
        next(iter(alg.storage.recurrent_mini_batch_generator(4, 1)))
    assert reference.ops & host_reads
