"""Time rsl-rl's recurrent mini-batch generator against barlow_rsl's ``TrajectoryRolloutStorage`` on one rollout.

    python benchmarks/minibatch_generator.py --num_envs 4096 --device cuda:0

The rollout has BarlowWalk's observation groups (policy 35, history 175, history_prev 175, critic 225), 24 steps,
GRU hidden states of 64 for actor and critic, and episode ends at ``--done_rate`` per env step. One JSON line per
done rate: seconds per update (``num_epochs x num_mini_batches`` batches, Table III: 5 x 4) for both, and their
ratio. The batches themselves are equal (tests/test_storage.py).
"""

from __future__ import annotations

import argparse
import json
import time

import torch
from rsl_rl.storage import RolloutStorage
from tensordict import TensorDict

from barlow_rsl.storage import TrajectoryRolloutStorage

GROUPS = {"policy": 35, "history": 175, "history_prev": 175, "critic": 225}


def rollout_storage(num_envs: int, steps: int, done_rate: float, device: str) -> RolloutStorage:
    def obs():
        return TensorDict({k: torch.randn(num_envs, d, device=device) for k, d in GROUPS.items()}, batch_size=[num_envs])

    storage = RolloutStorage("rl", num_envs, steps, obs(), [8], device)
    for _ in range(steps):
        t = RolloutStorage.Transition()
        t.observations, t.actions, t.rewards = obs(), torch.randn(num_envs, 8, device=device), torch.randn(num_envs, device=device)
        t.dones = torch.rand(num_envs, device=device) < done_rate
        t.values, t.actions_log_prob = torch.randn(num_envs, 1, device=device), torch.randn(num_envs, 1, device=device)
        t.distribution_params = (torch.randn(num_envs, 8, device=device), torch.ones(num_envs, 8, device=device))
        t.hidden_states = (torch.randn(1, num_envs, 64, device=device), torch.randn(1, num_envs, 64, device=device))
        storage.add_transition(t)
    storage.returns = torch.randn(steps, num_envs, 1, device=device)
    storage.advantages = torch.randn(steps, num_envs, 1, device=device)
    return storage


def seconds_per_update(storage: RolloutStorage, mini_batches: int, epochs: int, repeats: int) -> float:
    sync = torch.cuda.synchronize if storage.device != "cpu" and torch.cuda.is_available() else (lambda: None)
    for batch in storage.recurrent_mini_batch_generator(mini_batches, epochs):  # warm-up
        pass
    sync()
    start = time.perf_counter()
    for _ in range(repeats):
        for batch in storage.recurrent_mini_batch_generator(mini_batches, epochs):
            batch.observations["policy"].sum()  # touch the batch, as a forward pass would
    sync()
    return (time.perf_counter() - start) / repeats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--num_envs", type=int, default=4096)
    parser.add_argument("--steps", type=int, default=24)
    parser.add_argument("--done_rate", type=float, nargs="+", default=[0.001, 0.05])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--device", default="cuda:0" if torch.cuda.is_available() else "cpu")
    args = parser.parse_args()
    for done_rate in args.done_rate:
        storage = rollout_storage(args.num_envs, args.steps, done_rate, args.device)
        rsl = seconds_per_update(storage, 4, 5, args.repeats)
        storage.__class__ = TrajectoryRolloutStorage
        ours = seconds_per_update(storage, 4, 5, args.repeats)
        print(json.dumps({"device": args.device, "num_envs": args.num_envs, "done_rate": done_rate,
                          "rsl_rl_s_per_update": round(rsl, 4), "trajectory_storage_s_per_update": round(ours, 4),
                          "speedup": round(rsl / ours, 1)}), flush=True)


if __name__ == "__main__":
    main()
