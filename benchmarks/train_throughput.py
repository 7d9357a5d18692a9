"""End-to-end training throughput next to physics-only throughput, in one process.

    python benchmarks/train_throughput.py --task tron1_flat --algo barlow --num_envs 4096 --iterations 20
    python benchmarks/train_throughput.py ... --set env.sim.capture_resets=true   # any config override

Prints one JSON line per measurement:
- ``env``: policy steps per second of the env alone with random actions (``env_throughput.measure``);
- ``train``: env steps per second of rsl-rl's learning loop (rollout with the policy + PPO update), timed
  over ``--iterations`` after ``--warmup`` iterations, with the split between collection and learning;
and their ratio. ``--profile`` also prints torch profiler totals of two more training iterations.
"""

from __future__ import annotations

import argparse
import json
import time

import torch
import tron1_env
from barlowwalk.cli import SET_HELP
from barlowwalk.run_config import parse_set, resolve
from barlowwalk.runner import BarlowRunner
from env_throughput import measure  # this folder is on sys.path when run as a script


class _TimedRunner(BarlowRunner):
    """rsl-rl's runner with its per-iteration collection and learning times recorded."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.times: list[tuple[float, float]] = []
        log = self.logger.log

        def timed_log(*, collect_time, learn_time, **rest):
            self.times.append((collect_time, learn_time))
            return log(collect_time=collect_time, learn_time=learn_time, **rest)

        self.logger.log = timed_log


def train_throughput(task: str, algo: str, num_envs: int, iterations: int, warmup: int, device: str,
                     profile: bool = False, sets: list[str] | None = None) -> dict:
    run = resolve(task=task, algo=algo, sets=sets, flags={"env.num_envs": num_envs})
    runner = _TimedRunner.build(run, device)  # no log dir: nothing is written
    env, cfg = runner.env, runner.cfg
    runner.learn(warmup)
    if env.device.type == "cuda":
        torch.cuda.synchronize(env.device)
    start = time.perf_counter()
    runner.learn(iterations)
    if env.device.type == "cuda":
        torch.cuda.synchronize(env.device)
    elapsed = time.perf_counter() - start
    collect = sum(c for c, _ in runner.times[-iterations:])
    learn = sum(t for _, t in runner.times[-iterations:])
    steps = num_envs * cfg["num_steps_per_env"] * iterations
    if profile:
        with torch.profiler.profile(
            activities=[torch.profiler.ProfilerActivity.CPU, torch.profiler.ProfilerActivity.CUDA]
        ) as prof:
            runner.learn(2)
        print(prof.key_averages().table(sort_by="cuda_time_total" if env.device.type == "cuda" else "cpu_time_total",
                                        row_limit=25))
    return {
        "task": task,
        "algo": algo,
        "num_envs": num_envs,
        "device": str(env.device),
        "iterations": iterations,
        "env_steps_per_s": steps / elapsed,
        "collection_s_per_it": collect / iterations,
        "learning_s_per_it": learn / iterations,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="tron1_flat")
    parser.add_argument("--algo", default="barlow")
    parser.add_argument("--num_envs", type=int, default=4096)
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--env_steps", type=int, default=200)
    parser.add_argument("--device", default=tron1_env.registry.default_device())
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help=SET_HELP)
    args = parser.parse_args()
    physics = measure(args.task, args.num_envs, args.env_steps, args.device, **parse_set(args.set)["env"])
    print(json.dumps({"env": physics}))
    train = train_throughput(args.task, args.algo, args.num_envs, args.iterations, args.warmup, args.device,
                             args.profile, args.set)
    print(json.dumps({"train": train}))
    print(json.dumps({"train_over_env": train["env_steps_per_s"] / physics["policy_steps_per_s"]}))


if __name__ == "__main__":
    main()
