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
