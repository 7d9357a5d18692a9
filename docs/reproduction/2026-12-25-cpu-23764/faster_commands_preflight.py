"""The commands a resumed run draws, by terrain type: the checkpoint resumed as ``train.py --resume`` resumes it (its
saved config, then the ``--set`` values given here), 256 envs on the CPU, one draw of new commands in every env.

    PYTHONPATH=. python docs/reproduction/2026-12-25-cpu-23764/faster_commands_preflight.py CHECKPOINT [KEY=VALUE ...]

e.g. the faster-commands arm's ``env.curriculum.commands.enabled=false "env.commands.lin_vel_x=[-0.8,0.8]"``. The
checkpoint's config is the ``.yaml`` beside it (``resources/policies/``). A throwaway probe (thirty-fourth session),
not a test.
"""

from __future__ import annotations

import sys

import torch

from barlowwalk.run_config import resolve
from barlowwalk.runner import BarlowRunner


def main() -> None:
    checkpoint, sets = sys.argv[1], sys.argv[2:]
    run = resolve(config=checkpoint.removesuffix(".pt") + ".yaml", sets=["env.num_envs=256", *sets])
    runner = BarlowRunner.build(run, "cpu")
    runner.load(checkpoint, map_location="cpu")  # the curricula's saved state too, as a resume does
    env = runner.env
    lows, highs = env._command_ranges()
    print(f"command curriculum: {'on' if env.command_curriculum is not None else 'off'}; "
          f"ranges (vx, vy, yaw rate): low {lows.tolist()}, high {highs.tolist()}")
    env._resample_commands(torch.ones(env.num_envs, dtype=torch.bool, device=env.device))
    types = [env.terrain_curriculum.column_types[c] for c in env.terrain_curriculum.cols.tolist()]
    print("| type | envs | vx min | vx max | mean abs(vx) |\n|---|---|---|---|---|")
    for name in sorted(set(types)):
        vx = env.commands[[i for i, t in enumerate(types) if t == name], 0]
        print(f"| {name} | {len(vx)} | {vx.min():+.2f} | {vx.max():+.2f} | {vx.abs().mean():.2f} |")
    print(f"mean terrain level of the restored envs: {env.terrain_curriculum.levels.float().mean():.2f}")


if __name__ == "__main__":
    main()
