"""Small synthetic, partially observable rsl-rl VecEnv with BarlowWalk's observation contract (tests only).

Task: each env has a hidden sign ``g`` in {-1, +1} (drawn per episode) and a command ``c`` in [-1, 1]^3. The "joint
positions" ``s`` (8) follow ``s' = 0.5 s + 0.5 g clip(a, -3, 3)`` and the reward is
``exp(-||s' - s*||^2 / 0.5)`` with ``s* = [c, 0, 0, 0, 0, 0]``. One frame shows ``s``, ``c`` and the last action but
not ``g`` (the joint-velocity slot is noise), so acting well needs two consecutive frames: the history window (or
memory). ``g`` is the privileged part: it is the frame's "base linear velocity" (critic only) and fills the
"terrain heights".

Groups (docs/architecture.md): ``policy`` [N, 35], ``history``/``history_prev`` [N, 175], ``critic`` [N, 225] and,
with ``slr_history=True``, ``slr_history``/``slr_history_prev`` [N, 350]. Every step returns fresh tensors (no
aliasing with the env's buffers), and state updates are out of place (safe under ``torch.inference_mode``).

Importing this module also puts the repository root on ``sys.path`` (so ``barlow_rsl`` imports under plain
``pytest`` without a package install).
"""

from __future__ import annotations

import sys
import torch
from pathlib import Path
from tensordict import TensorDict

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from rsl_rl.env import VecEnv  # noqa: E402

FRAME_DIM = 38
POLICY_DIM = 35
NUM_HEIGHTS = 187
NUM_ACTIONS = 8


class SyntheticHistoryEnv(VecEnv):
    """Partially observable toy task, see the module docstring."""

    def __init__(
        self,
        num_envs: int = 64,
        max_episode_length: int = 48,
        slr_history: bool = False,
        device: str = "cpu",
        seed: int = 0,
        obs_noise: float = 0.01,
    ) -> None:
        self.num_envs = num_envs
        self.num_actions = NUM_ACTIONS
        self.max_episode_length = max_episode_length
        self.device = device
        self.slr_history = slr_history
        self.obs_noise = obs_noise
        self.cfg = {"num_envs": num_envs, "observations": {"slr_history": slr_history}}
        self.window = 10 if slr_history else 5
        self.generator = torch.Generator(device=device).manual_seed(seed)
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long, device=device)
        self.gain = torch.ones(num_envs, device=device)
        self.command = torch.zeros(num_envs, 3, device=device)
        self.state = torch.zeros(num_envs, NUM_ACTIONS, device=device)
        self.last_action = torch.zeros(num_envs, NUM_ACTIONS, device=device)
        self.frames = torch.zeros(num_envs, self.window + 1, POLICY_DIM, device=device)  # oldest first
        all_envs = torch.ones(num_envs, dtype=torch.bool, device=device)
        self._reset(all_envs)
        self._push_frame(all_envs)

    # -- helpers ---------------------------------------------------------------------------------------------------
    def _rand(self, *shape: int) -> torch.Tensor:
        return torch.rand(*shape, generator=self.generator, device=self.device)

    def _frame(self) -> torch.Tensor:
        """Noise-free 38-d frame ``[N, 38]``."""
        n = self.num_envs
        phase = 2 * torch.pi * self.episode_length_buf.float() / 24.0
        return torch.cat(
            [
                self.gain[:, None].expand(n, 3),  # "base lin vel": the hidden sign (privileged)
                torch.zeros(n, 3, device=self.device),  # ang vel
                torch.tensor([0.0, 0.0, -1.0], device=self.device).expand(n, 3),  # gravity
                self.command,
                self.state,  # joint pos
                torch.zeros(n, NUM_ACTIONS, device=self.device),  # joint vel (noise only)
                self.last_action,
                torch.stack([torch.sin(phase), torch.cos(phase)], dim=-1),
            ],
            dim=-1,
        )

    def _policy_frame(self, frame: torch.Tensor) -> torch.Tensor:
        noise = self.obs_noise * (2 * self._rand(self.num_envs, POLICY_DIM) - 1)
        return frame[:, 3:] + noise

    def _reset(self, done: torch.Tensor) -> None:
        """Out-of-place reset of the rows in ``done`` (bool ``[N]``)."""
        d = done[:, None]
        sign = torch.where(self._rand(self.num_envs) < 0.5, -1.0, 1.0)
        self.gain = torch.where(done, sign, self.gain)
        self.command = torch.where(d, 2 * self._rand(self.num_envs, 3) - 1, self.command)
        self.state = torch.where(d, torch.zeros_like(self.state), self.state)
        self.last_action = torch.where(d, torch.zeros_like(self.last_action), self.last_action)
        self.episode_length_buf = torch.where(done, torch.zeros_like(self.episode_length_buf), self.episode_length_buf)

    def _observations(self, frame: torch.Tensor) -> TensorDict:
        flat = lambda frames: frames.reshape(self.num_envs, -1).clone()  # noqa: E731
        heights = self.gain[:, None].expand(self.num_envs, NUM_HEIGHTS) * 0.1
        obs = {
            "policy": self.frames[:, -1].clone(),
            "history": flat(self.frames[:, -5:]),
            "history_prev": flat(self.frames[:, -6:-1]),
            "critic": torch.cat([frame, heights], dim=-1),
        }
        if self.slr_history:
            obs["slr_history"] = flat(self.frames[:, -10:])
            obs["slr_history_prev"] = flat(self.frames[:, -11:-1])
        return TensorDict(obs, batch_size=[self.num_envs], device=self.device)

    # -- VecEnv ----------------------------------------------------------------------------------------------------
    def _push_frame(self, done: torch.Tensor) -> torch.Tensor:
        """Append the current frame; rows in ``done`` restart with the first frame repeated."""
        frame = self._frame()
        pframe = self._policy_frame(frame)
        shifted = torch.cat([self.frames[:, 1:], pframe[:, None]], dim=1)
        repeated = pframe[:, None].expand_as(self.frames)
        self.frames = torch.where(done[:, None, None], repeated, shifted)
        return frame

    def get_observations(self) -> TensorDict:
        return self._observations(self._frame())

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        actions = actions.to(self.device).clamp(-3.0, 3.0)
        self.state = 0.5 * self.state + 0.5 * self.gain[:, None] * actions
        self.last_action = actions
        rewards = torch.exp(-(self.state[:, :3] - self.command).pow(2).sum(-1) / 0.5)
        self.episode_length_buf = self.episode_length_buf + 1
        dones = self.episode_length_buf >= self.max_episode_length
        self._reset(dones)
        frame = self._push_frame(dones)
        extras = {"time_outs": dones.clone(), "log": {"/synthetic/abs_state": self.state.abs().mean()}}
        return self._observations(frame), rewards, dones.long(), extras


# -- helpers shared by the barlow tests -----------------------------------------------------------------------------
def make_runner(
    algo: str,
    num_envs: int = 16,
    overrides: dict | None = None,
    log_dir: str | None = None,
    seed: int = 0,
    device: str = "cpu",
):
    """``OnPolicyRunner`` for an algo YAML of ``configs/algos`` on a :class:`SyntheticHistoryEnv`."""
    from rsl_rl.runners import OnPolicyRunner

    from barlow_rsl.config import load_algo_config

    torch.manual_seed(seed)
    cfg = load_algo_config(algo, overrides)
    slr = bool(cfg.get("env_overrides", {}).get("observations.slr_history", False))
    env = SyntheticHistoryEnv(num_envs=num_envs, slr_history=slr, seed=seed, device=device)
    return OnPolicyRunner(env, cfg, log_dir=log_dir, device=device)


def collect_rollout(runner) -> None:
    """Fill the algorithm's storage with one rollout and compute the returns, as ``OnPolicyRunner.learn`` does."""
    alg, env = runner.alg, runner.env
    alg.train_mode()
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(runner.cfg["num_steps_per_env"]):
            actions = alg.act(obs)
            obs, rewards, dones, extras = env.step(actions)
            alg.process_env_step(obs, rewards, dones, extras)
        alg.compute_returns(obs)


def evaluate_return(runner, num_envs: int = 256, seed: int = 123) -> float:
    """Mean per-step reward of the deterministic policy over one episode on a fresh env (training state kept)."""
    env = SyntheticHistoryEnv(num_envs=num_envs, slr_history=runner.env.slr_history, seed=seed, device=runner.device)
    policy = runner.alg.get_policy()
    hidden = policy.get_hidden_state()
    policy.eval()
    policy.reset()
    obs, total = env.get_observations(), 0.0
    with torch.inference_mode():
        for _ in range(env.max_episode_length):
            obs, rewards, dones, _ = env.step(policy(obs))
            policy.reset(dones)
            total += rewards.mean().item()
    policy.reset(hidden_state=hidden)
    policy.train()
    return total / env.max_episode_length


def _single_thread():
    """Run a test module with one intra-op thread (tiny networks; avoids OpenMP spinning on a busy 2-core box)."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


try:  # a module-scoped autouse fixture, imported by every test_barlow_*.py module
    import pytest

    single_thread_torch = pytest.fixture(autouse=True, scope="module")(_single_thread)
except ImportError:  # pragma: no cover - pytest is a test dependency
    single_thread_torch = None
