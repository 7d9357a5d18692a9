"""Physics-only throughput: policy steps per second of a task with random actions.

    python benchmarks/env_throughput.py --task tron1_flat --num_envs 4096 --steps 500 --device cuda:0

Each policy step is ``decimation`` physics substeps plus the env's observation, reward and reset code.
The first steps (kernel compilation, graph capture) are excluded by ``--warmup``.
"""

from __future__ import annotations

import argparse
import json
import time

import torch

import tron1_env


def time_steps(env, steps: int, warmup: int = 20) -> float:
    """Seconds that ``steps`` policy steps of ``env`` take with uniform random actions in [-1, 1], after ``warmup``
    untimed steps."""
    actions = torch.empty(env.num_envs, env.num_actions, device=env.device)

    def run(count: int) -> None:
        for _ in range(count):
            env.step(actions.uniform_(-1.0, 1.0))

    with torch.inference_mode():
        run(warmup)
        if env.device.type == "cuda":
            torch.cuda.synchronize(env.device)
        start = time.perf_counter()
        run(steps)
        if env.device.type == "cuda":
            torch.cuda.synchronize(env.device)
        return time.perf_counter() - start


def measure(task: str, num_envs: int, steps: int, device: str, warmup: int = 20, **overrides) -> dict:
    """Build ``task`` and time ``steps`` policy steps with uniform random actions in [-1, 1]."""
    env = tron1_env.make(task, num_envs=num_envs, device=device, **overrides)
    elapsed = time_steps(env, steps, warmup)
    return {
        "task": task,
        "num_envs": num_envs,
        "steps": steps,
        "device": str(env.device),
        "seconds": elapsed,
        "policy_steps_per_s": num_envs * steps / elapsed,
        "physics_steps_per_s": num_envs * steps * env.cfg.sim.decimation / elapsed,
        "overflow_worlds": int(env.sim.physics_overflow().sum()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="tron1_flat")
    parser.add_argument("--num_envs", type=int, nargs="+", default=[1024])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--device", default=tron1_env.registry.default_device())
    args = parser.parse_args()
    for num_envs in args.num_envs:
        result = measure(args.task, num_envs, args.steps, args.device, args.warmup)
        print(json.dumps(result))


if __name__ == "__main__":
    main()
