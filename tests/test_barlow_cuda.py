"""CUDA checks (skipped without a GPU): every algo trains on the GPU, the act path has no host sync, export works."""

from barlow_synthetic_env import collect_rollout, make_runner, single_thread_torch  # noqa: F401

import math
import numpy as np
import onnxruntime
import pytest
import torch

from barlow_rsl import ALGOS
from barlow_rsl.export import export_policy

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")


@pytest.mark.parametrize("algo", ALGOS)
@pytest.mark.parametrize("mixed_precision", [False, True])
def test_algo_learns_on_cuda(algo, mixed_precision):
    overrides = {"algorithm.use_mixed_precision": mixed_precision}
    runner = make_runner(algo, num_envs=256, device="cuda", overrides=overrides)
    assert next(runner.alg.actor.parameters()).is_cuda
    for _ in range(2):  # with update_mode auto (graph here) the second update is the first one replayed from graphs
        collect_rollout(runner)
        loss = runner.alg.update()
        assert all(math.isfinite(v) for v in loss.values()), loss


@pytest.mark.parametrize("algo", ALGOS)
def test_act_path_has_no_host_sync(algo):
    runner = make_runner(algo, num_envs=256, device="cuda")
    obs = runner.env.get_observations()
    with torch.inference_mode():
        runner.alg.act(obs)  # warm-up (lazy initialisations)
        torch.cuda.synchronize()
        torch.cuda.set_sync_debug_mode("error")
        try:
            runner.alg.actor(obs, stochastic_output=True)
            runner.alg.critic(obs)
            runner.alg.actor.get_output_log_prob(runner.alg.transition.actions)
        finally:
            torch.cuda.set_sync_debug_mode("default")


@pytest.mark.parametrize("algo", ["barlow", "mlp_history", "slr"])
def test_export_from_cuda_actor(tmp_path, algo):
    runner = make_runner(algo, num_envs=4, device="cuda", overrides={"actor.obs_normalization": True})
    collect_rollout(runner)
    runner.alg.update()  # moves the normalizers away from identity
    actor = runner.alg.get_policy()
    actor.eval()
    _, onnx_path = export_policy(actor, tmp_path, {"device": "cuda-trained"})
    assert next(actor.parameters()).is_cuda  # the live actor stays where it was
    obs = runner.env.get_observations()
    history = obs["slr_history" if algo == "slr" else "history"]
    feeds = {"policy": obs["policy"].cpu().numpy(), "history": history.cpu().numpy()}
    if actor.is_recurrent:
        feeds["h_in"] = np.zeros((1, 4, 64), np.float32)
    actor.reset()
    with torch.inference_mode():
        expected = actor(obs).cpu().numpy()
    actions = onnxruntime.InferenceSession(onnx_path, providers=["CPUExecutionProvider"]).run(["actions"], feeds)[0]
    np.testing.assert_allclose(actions, expected, atol=1e-3)  # GPU (TF32-capable) vs CPU arithmetic


def copy_rollout(source, target) -> None:
    """Put ``source``'s stored rollout into ``target``'s storage, in place (its graphs read those addresses)."""
    src, dst = source.alg.storage, target.alg.storage
    with torch.inference_mode():  # the rollout allocated some of these in inference mode
        dst.observations.copy_(src.observations)
        for name in ("actions", "rewards", "dones", "values", "actions_log_prob", "returns"):
            getattr(dst, name).copy_(getattr(src, name))
        for mine, theirs in zip((*dst.distribution_params, *dst.saved_hidden_state_a, *dst.saved_hidden_state_c),
                                (*src.distribution_params, *src.saved_hidden_state_a, *src.saved_hidden_state_c)):
            mine.copy_(theirs)
    dst.advantages = src.advantages.clone()


@pytest.mark.parametrize("normalization", [False, True])
def test_graphed_update_is_the_eager_rollout_update(normalization):
    """``update_mode: graph`` (eager first update, then one CUDA graph per mini-batch) against the eager rollout
    form on the same rollouts: the same losses, learning rate and parameters after each of four updates (the
    projector left out, see tests/test_rollout_update.py). With observation normalizers, whose std rsl-rl replaces
    by a new tensor at every update, the graphs are captured again."""
    def runner(mode: str):
        overrides = {"actor.obs_normalization": normalization, "critic.obs_normalization": normalization,
                     "algorithm.update_mode": mode}
        return make_runner("barlow", num_envs=256, device="cuda", overrides=overrides)

    eager, graphed = runner("rollout"), runner("graph")
    graphed.alg.actor.load_state_dict(eager.alg.actor.state_dict())
    graphed.alg.critic.load_state_dict(eager.alg.critic.state_dict())
    eager.env.max_episode_length = 11  # trajectories start inside every rollout
    eager.env.episode_length_buf = torch.arange(256, device="cuda") % 11
    for update in range(4):
        collect_rollout(eager)
        collect_rollout(graphed)
        copy_rollout(eager, graphed)
        want, got = eager.alg.update(), graphed.alg.update()
        for key in want:
            assert got[key] == pytest.approx(want[key], rel=1e-4, abs=1e-6), (update, key)
        assert graphed.alg.learning_rate == pytest.approx(eager.alg.learning_rate, rel=1e-5)
        for model, ref in ((graphed.alg.actor, eager.alg.actor), (graphed.alg.critic, eager.alg.critic)):
            for (name, value), expected in zip(model.state_dict().items(), ref.state_dict().values()):
                if not name.startswith("projector."):
                    torch.testing.assert_close(value, expected, rtol=1e-4, atol=1e-5, msg=f"update {update}: {name}")
    assert graphed.alg.rollout_update.graphs is not None and len(graphed.alg.rollout_update.graphs) == 4
