"""CUDA checks of the env (skipped without a GPU): the captured-graph physics agrees with the CPU, and the
rollout loop (policy, env step, storage, logger) makes no host synchronisation."""

from __future__ import annotations

import mujoco_warp as mjw
import pytest
import torch
from torch.utils.tensorboard import SummaryWriter

import tron1_env
from barlowwalk.run_config import resolve
from barlowwalk.runner import BarlowRunner

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")


def test_graph_physics_matches_cpu():
    """The same state and targets, stepped 10 policy steps by the CPU and by the captured CUDA graph."""
    sims = {device: tron1_env.make("tron1_flat", num_envs=4, device=device).sim for device in ("cpu", "cuda")}
    generator = torch.Generator().manual_seed(0)
    qpos = sims["cpu"].qpos.clone()
    qpos[:, 7:] += 0.1 * torch.randn(4, 8, generator=generator)
    targets = qpos[:, 7:] + 0.2 * torch.randn(10, 4, 8, generator=generator)
    for sim in sims.values():
        sim.reset(torch.ones(4, dtype=torch.bool, device=sim.device))
        sim.qpos.copy_(qpos)
        for step_targets in targets:
            sim.ctrl.copy_(step_targets)
            sim.step()
    assert sims["cuda"]._graph is not None, "the substeps were not captured as a CUDA graph"
    torch.testing.assert_close(sims["cuda"].qpos.cpu(), sims["cpu"].qpos, atol=2e-3, rtol=0)
    torch.testing.assert_close(sims["cuda"].qvel.cpu(), sims["cpu"].qvel, atol=5e-2, rtol=0)


def test_rollout_loop_has_no_host_sync(tmp_path):
    run = resolve(task="tron1_flat", algo="barlow", flags={"env.num_envs": 256})
    runner = BarlowRunner.build(run, "cuda")
    runner.logger.writer = SummaryWriter(str(tmp_path))
    env, alg = runner.env, runner.alg
    obs = env.get_observations()

    def rollout(steps: int):
        nonlocal obs
        for _ in range(steps):  # rsl-rl's OnPolicyRunner.learn, step by step
            actions = alg.act(obs)
            obs, rewards, dones, extras = env.step(actions)
            alg.process_env_step(obs, rewards, dones, extras)
            runner.logger.process_env_step(rewards, dones, extras)

    with torch.inference_mode():
        rollout(3)  # warm-up: kernel loads, graph capture, lazy buffers
        torch.cuda.synchronize()
        torch.cuda.set_sync_debug_mode("error")
        try:
            rollout(20)  # random initial actions: falls and masked resets happen too
        finally:
            torch.cuda.set_sync_debug_mode("default")
    assert int(runner.logger._ended) > 0, "no episode ended: the reset path was not exercised"


@pytest.mark.parametrize("task", ["tron1_flat", "tron1_rough"])
def test_captured_torch_step_matches_eager(task):
    """The post-physics torch code replayed as a CUDA graph gives what the eager code gives, resets included."""
    envs = [tron1_env.make(task, num_envs=64, device="cuda", **{"sim.capture_torch": capture}) for capture in (True, False)]
    for env in envs:  # bitwise reproducible physics (no float atomics), so that only the torch side can differ
        env.sim.model.opt.deterministic = mjw.DeterminismType.ALL
    actions = torch.randn(40, 64, 8, device="cuda", generator=torch.Generator("cuda").manual_seed(0))
    with torch.inference_mode():
        for step_actions in actions:
            results = [env.step(2.0 * step_actions) for env in envs]  # large actions: falls and resets
            (obs_g, rew_g, done_g, extras_g), (obs_e, rew_e, done_e, extras_e) = results
            torch.testing.assert_close(rew_g, rew_e, atol=1e-5, rtol=1e-5)
            assert torch.equal(done_g, done_e) and torch.equal(extras_g["time_outs"], extras_e["time_outs"])
            for key in obs_e.keys():
                torch.testing.assert_close(obs_g[key], obs_e[key], atol=1e-4, rtol=1e-4)
            for key, value in extras_e["episode"].items():
                torch.testing.assert_close(extras_g["episode"][key], value, atol=1e-4, rtol=1e-4, msg=key)
    assert envs[0]._post_physics_graph.captured and not envs[1]._post_physics_graph.captured
    assert int(envs[0].episode_length_buf.min()) < 30, "no env was reset: the reset path was not exercised"
