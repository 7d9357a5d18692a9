"""CUDA checks of the env (skipped without a GPU): the captured-graph physics agrees with the CPU, and the
rollout loop (policy, env step, storage, logger) makes no host synchronisation."""

from __future__ import annotations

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


class EagerCheckedGraph:
    """An env's post-physics CUDA graph that, at every replay, runs the eager code on the same state as well and
    compares the two: every tensor the step leaves, and the rewards. The physics is shared, so only the torch side
    can differ (two envs stepped side by side would also differ by MuJoCo Warp's float atomics, and chaotic
    random-action rollouts amplify those)."""

    def __init__(self, env):
        self.env, self.graphed, self.compared = env, env._post_physics_graph, 0

    def tensors(self) -> dict[str, torch.Tensor]:
        env = self.env
        return {**{k: v for k, v in vars(env).items() if isinstance(v, torch.Tensor)},
                **{f"episode_sums.{k}": v for k, v in env.episode_sums.items()}}

    def __call__(self) -> torch.Tensor:
        env = self.env
        before = self.tensors()
        saved = {k: v.clone() for k, v in before.items()}
        rewards = self.graphed().clone()
        if not self.graphed.captured:
            return rewards
        graph_refs = self.tensors()
        graph_values = {k: v.clone() for k, v in graph_refs.items()}
        for k, v in before.items():  # undo the replay's in-place updates, then run the eager code on that state
            if graph_refs[k] is v and not torch.equal(v, saved[k]):
                v.copy_(saved[k])
        eager_rewards = env._post_physics()
        eager = self.tensors()
        torch.testing.assert_close(rewards, eager_rewards, atol=1e-6, rtol=1e-6)
        assert graph_values.keys() == eager.keys()
        for k, value in eager.items():
            torch.testing.assert_close(graph_values[k], value, atol=1e-6, rtol=1e-6, equal_nan=True, msg=k)
        for k, ref in graph_refs.items():  # the env reads the graph's outputs again, holding these values
            if not torch.equal(ref, graph_values[k]):
                ref.copy_(graph_values[k])
            if k.startswith("episode_sums."):
                env.episode_sums[k.removeprefix("episode_sums.")] = ref
            else:
                setattr(env, k, ref)
        self.compared += 1
        return rewards


@pytest.mark.parametrize("task", ["tron1_flat", "tron1_rough"])
def test_captured_torch_step_matches_eager(task):
    """The post-physics torch code replayed as a CUDA graph gives what the eager code gives on the same state, over
    steps with falls and resets (large random actions), pushes and domain randomization on tron1_rough."""
    env = tron1_env.make(task, num_envs=64, device="cuda")
    checked = env._post_physics_graph = EagerCheckedGraph(env)
    actions = torch.randn(40, 64, 8, device="cuda", generator=torch.Generator("cuda").manual_seed(0))
    with torch.inference_mode():
        for step_actions in actions:
            env.step(2.0 * step_actions)
    assert checked.graphed.captured and checked.compared == 40 - checked.graphed.eager_calls
    assert int(env.episode_length_buf.min()) < 30, "no env was reset: the reset path was not exercised"
