"""CUDA checks of the env (skipped without a GPU): the captured-graph physics agrees with the CPU, and the
rollout loop (policy, env step, storage, logger) makes no host synchronisation."""

from __future__ import annotations

import pytest
import torch
from torch.utils.tensorboard import SummaryWriter

import tron1_env
from barlowwalk.run_config import resolve
from barlowwalk.runner import BarlowRunner
from warp_state import warp_arrays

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


def leaves(tree, prefix: str = "out") -> dict[str, torch.Tensor]:
    """The tensors of a nest of tuples, dicts and TensorDicts, by path."""
    if isinstance(tree, torch.Tensor):
        return {prefix: tree}
    items = enumerate(tree) if isinstance(tree, (tuple, list)) else tree.items()
    return {path: leaf for key, value in items for path, leaf in leaves(value, f"{prefix}.{key}").items()}


class EagerCheckedGraph:
    """One of an env's CUDA graphs (``graph_name``) that, at every replay, runs its eager code on the same state as
    well, random generator included, and compares the two: the outputs, every tensor of the env and of its parts
    (curricula, randomizer, simulation) and every array of the simulation's data. The physics is shared, so only
    the captured code can differ (two envs stepped side by side would also differ by MuJoCo Warp's float atomics,
    and chaotic random-action rollouts amplify those). ``rtol`` is for compiled code, whose fused kernels reorder
    float sums (``tests/test_env.py::test_compiled_step_matches_eager`` allows the same)."""

    def __init__(self, env, graph_name: str, eager, rtol: float = 1e-6):
        self.env, self.eager, self.compared, self.rtol = env, eager, 0, rtol
        self.graphed = getattr(env, graph_name)
        self.warp = warp_arrays(env.sim.data)
        setattr(env, graph_name, self)

    @property
    def captured(self) -> bool:
        return self.graphed.captured

    def containers(self) -> dict[str, object]:
        env = self.env
        found = {"env": env, "episode_sums": env.episode_sums, "last_episode_sums": env.last_episode_sums,
                 "sim": env.sim, "model_views": env.sim.model_views}
        for name in ("terrain_curriculum", "command_curriculum", "domain_rand", "pusher"):
            if getattr(env, name, None) is not None:
                found[name] = getattr(env, name)
        return found

    def tensors(self) -> dict[tuple[str, str], torch.Tensor]:
        found = {("warp", name): view for name, view in self.warp.items()}
        for label, container in self.containers().items():
            items = container.items() if isinstance(container, dict) else vars(container).items()
            found.update({(label, name): v for name, v in items if isinstance(v, torch.Tensor)})
        return found

    def bind(self, key: tuple[str, str], tensor: torch.Tensor) -> None:
        label, name = key
        if label != "warp":
            container = self.containers()[label]
            if isinstance(container, dict):
                container[name] = tensor
            else:
                setattr(container, name, tensor)

    def assert_same(self, graph: dict, eager: dict) -> None:
        """Every tensor of ``graph`` close to ``eager``'s; the failure names each one that is not (all of them, so
        that one run on a GPU tells the whole story), with its worst elements, graph against eager."""
        mismatches = []
        for k, value in eager.items():
            try:
                torch.testing.assert_close(graph[k], value, atol=1e-6, rtol=self.rtol, equal_nan=True)
            except AssertionError as error:
                g, e = graph[k].double().flatten(), value.double().flatten()
                worst = (g - e).abs().nan_to_num(float("inf")).topk(min(4, g.numel())).indices
                pairs = ", ".join(f"[{i}] {g[i].item():.7g} vs {e[i].item():.7g}" for i in worst.tolist())
                mismatches.append(f"{k} at replay {self.compared}: {error}\n    worst, graph vs eager: {pairs}")
        assert not mismatches, "\n".join(mismatches)

    def __call__(self):
        env = self.env
        before = self.tensors()
        saved = {k: v.clone() for k, v in before.items()}
        rng = env.generator.get_state()
        out = self.graphed()
        if not self.graphed.captured:
            return out
        out_graph = {k: v.clone() for k, v in leaves(out).items()}
        graph_refs = self.tensors()
        graph_values = {k: v.clone() for k, v in graph_refs.items()}
        for k, v in before.items():  # undo the replay's in-place updates, then run the eager code on that state
            if graph_refs.get(k) is v and not torch.equal(v, saved[k]):
                v.copy_(saved[k])
        env.generator.set_state(rng)
        out_eager = leaves(self.eager())
        assert out_graph.keys() == out_eager.keys()
        self.assert_same(out_graph, out_eager)
        eager = self.tensors()
        assert graph_values.keys() == eager.keys()
        self.assert_same(graph_values, eager)
        for k, ref in graph_refs.items():  # the env reads the graph's tensors again, holding these values
            if not torch.equal(ref, graph_values[k]):
                ref.copy_(graph_values[k])
            self.bind(k, ref)
        self.compared += 1
        return out


@pytest.mark.parametrize(
    "task, resets, compiled",
    [("tron1_flat", False, False), ("tron1_flat", True, False), ("tron1_flat", False, True), ("tron1_flat", True, True),
     ("tron1_rough", True, False), ("tron1_rough", False, False), ("tron1_rough", True, True)],
    ids=["post_physics-tron1_flat", "whole_step-tron1_flat", "compiled_post_physics-tron1_flat",
         "compiled_whole_step-tron1_flat", "whole_step-tron1_rough", "post_physics-tron1_rough",
         "compiled_whole_step-tron1_rough"],
)
def test_captured_step_matches_eager(task, resets, compiled):
    """The torch code after the physics replayed as a CUDA graph gives what the eager code gives on the same state,
    over steps with falls and resets (large random actions), and with pushes, domain randomization and the curricula
    on tron1_rough. With ``sim.capture_resets`` (the default) the graph holds the state, rewards, terminations,
    logging, the resets with Warp's reset kernels, the commands and the observations; without it, the post-physics
    part only, whose attributes the env must read again after each replay (``GraphedCall``'s ``owner``). With
    ``sim.compile_torch`` that graph holds inductor's kernels of the post-physics part, checked against the eager code
    (post-physics) or against the uncaptured step with the same compiled part (whole step, the default on CUDA)."""
    env = tron1_env.make(task, num_envs=64, device="cuda",
                         **{"sim.capture_resets": resets, "sim.compile_torch": compiled})
    name, eager = ("_after_physics_graph", env._after_physics) if resets else ("_post_physics_graph", env._post_physics)
    checked = EagerCheckedGraph(env, name, eager, rtol=1e-5 if compiled else 1e-6)
    actions = torch.randn(40, 64, 8, device="cuda", generator=torch.Generator("cuda").manual_seed(0))
    with torch.inference_mode():
        for step_actions in actions:
            obs, rewards, dones, extras = env.step(2.0 * step_actions)
            assert torch.isfinite(rewards).all() and obs["policy"].shape[0] == 64
    assert checked.graphed.captured, "no CUDA graph was captured (a warning says why)"
    assert checked.compared == 40 - checked.graphed.eager_calls
    assert int(env.episode_length_buf.min()) < 30, "no env was reset: the reset path was not exercised"


def test_ground_touch_probes_on_cuda():
    """``termination.body_contact: probes`` on CUDA: the probes agree with MuJoCo C's collisions of random low poses
    (as the CPU test), and inside the captured step they end episodes."""
    from test_ground_touch import mujoco_c_touch, random_low_poses

    env = tron1_env.make("tron1_rough", num_envs=96, device="cuda", seed=1, **{"termination.body_contact": "probes"})
    qpos = random_low_poses(env, torch.Generator().manual_seed(0)).cuda()
    env.sim.qpos.copy_(qpos)
    env.sim.kinematics()
    env.sim.update_ground_touch()
    probes = env.sim.ground_touch.cpu().numpy() > 0
    reference, _ = mujoco_c_touch(env.sim.mjm, env._termination_geoms(env.sim.mjm), qpos.double().cpu().numpy())
    assert (probes == reference).mean() >= 0.95
    env.reset()
    touched = 0
    with torch.inference_mode():
        for _ in range(40):
            env.step(3.0 * torch.randn(96, 8, device="cuda"))
            touched += int((env.sim.ground_touch > 0).sum())
    assert env.sim._graph is not None and touched > 0
