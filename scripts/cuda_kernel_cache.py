"""Build Warp's CUDA kernel cache of the tasks on a machine without a GPU, to stage onto a GPU machine.

    python scripts/cuda_kernel_cache.py --tar warpcache.tgz [--tasks tron1_flat tron1_rough] [--arch 90] \
        [--set env.sim.njmax=128 ...]

and on the GPU machine:  tar xzf warpcache.tgz -C /tmp && export WARP_CACHE_PATH=/tmp/warpcache

A GPU machine that finds a module's binary in ``WARP_CACHE_PATH`` loads it instead of compiling it: the first
step of ``tron1_rough`` on a cold cache spends minutes of GPU time in NVRTC. Warp's wheel carries NVRTC, so the
binaries can be built here. Each task runs a few CPU steps while every kernel launch is recorded with the block
size a CUDA launch would use (a module's hash and binary depend on it; Warp forces it to 1 on the CPU); then each
recorded (module, block size) is compiled for ``--arch`` (sm_90: H100 and H200) into Warp's cache, and ``--tar``
archives those binaries alone (not the CPU objects of the same cache: Warp builds them for this CPU). A binary is
found on the GPU only if its module hashes alike there: same Warp, MuJoCo Warp and task config, and the same
kernels launched. A kernel that the GPU takes and the CPU does not (a CUDA-only branch, a graph-conditional
solver) still compiles there.
"""

from __future__ import annotations

import argparse
import tarfile
import time
from pathlib import Path

import torch
import warp as wp
from warp._src import context as warp_context

from barlowwalk.run_config import parse_set

CUDA_DEFAULT_BLOCK_DIM = 256  # what wp.launch uses on CUDA when no block_dim is passed


def record_launches() -> set[tuple[object, int]]:
    """Wrap ``wp.launch`` and ``wp.launch_tiled``: every launch adds (module, block size of a CUDA launch).
    ``launch_tiled`` resolves its block size for the CPU (1) before it calls ``launch``, so it records its own.
    ``wp.get_suggested_block_size`` loads a module at its default block size on CUDA (MuJoCo Warp asks it before
    some launches), so it records that variant too."""
    launched: set[tuple[object, int]] = set()
    launch, launch_tiled = warp_context.launch, warp_context.launch_tiled
    suggested_block_size = warp_context.get_suggested_block_size
    in_tiled = False

    def record(kernel, block_dim: int | None) -> None:
        launched.add((kernel.module, block_dim if block_dim and block_dim > 0 else CUDA_DEFAULT_BLOCK_DIM))

    def recording_launch(kernel, *args, block_dim=None, **kwargs):
        if not in_tiled:
            record(kernel, block_dim)
        return launch(kernel, *args, block_dim=block_dim, **kwargs)

    def recording_launch_tiled(kernel, *args, **kwargs):
        nonlocal in_tiled
        record(kernel, kwargs.get("block_dim"))
        in_tiled = True
        try:
            return launch_tiled(kernel, *args, **kwargs)
        finally:
            in_tiled = False

    def recording_suggested_block_size(kernel, *args, **kwargs):
        record(kernel, kernel.module.options["block_dim"])
        return suggested_block_size(kernel, *args, **kwargs)

    warp_context.launch = wp.launch = recording_launch
    warp_context.get_suggested_block_size = wp.get_suggested_block_size = recording_suggested_block_size
    warp_context.launch_tiled = wp.launch_tiled = recording_launch_tiled
    return launched


def run_task(task: str, steps: int, **overrides) -> None:
    """A few CPU steps of ``task`` with its own config and ``overrides`` (resets included), so that every kernel of
    a step launches."""
    import tron1_env

    env = tron1_env.make(task, num_envs=4, device="cpu", **overrides)
    env.reset()
    for _ in range(steps):
        env.step(torch.zeros(env.num_envs, env.num_actions))


def compile_for_cuda(launched: set[tuple[object, int]], arch: int) -> list[str]:
    """Compile every recorded (module, block size) for ``arch`` into Warp's cache; returns the ones that failed
    (they compile on the GPU machine as without this cache)."""
    failed = []
    for module, block_dim in sorted(launched, key=lambda x: (x[0].name, x[1])):
        options = module.resolve_options(wp.config, block_dim=block_dim)
        try:
            module._compile(None, output_arch=arch, use_ptx=False, options=options)
        except RuntimeError as error:
            failed.append(f"{module.name} (block_dim {block_dim}): {str(error).splitlines()[-1]}")
    return failed


def archive(launched: set[tuple[object, int]], arch: int, path: str) -> int:
    """Write the compiled binaries (and their metadata) of ``launched`` to the tarball ``path`` as
    ``warpcache/<warp version>/<module>/...``; returns how many binaries."""
    cache = Path(wp.config.kernel_cache_dir)
    count = 0
    with tarfile.open(path, "w:gz") as tar:
        for module, block_dim in launched:
            name = module.get_module_identifier(block_dim=block_dim)
            for file in (f"{name}.sm{arch}.cubin", f"{name}.meta"):
                if (cache / name / file).exists():
                    tar.add(cache / name / file, arcname=f"warpcache/{cache.name}/{name}/{file}")
                    count += file.endswith(".cubin")
    return count


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", nargs="+", default=["tron1_flat", "tron1_rough"])
    parser.add_argument("--arch", type=int, default=90, help="CUDA compute capability x 10 (90: H100, H200)")
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--tar", metavar="FILE.tgz", help="also archive the binaries into this tarball")
    parser.add_argument("--set", action="append", default=[], metavar="env.KEY=VALUE",
                        help="a task config value whose kernels differ (e.g. env.sim.njmax=128: some MuJoCo Warp "
                             "kernels are built for the buffer sizes); repeatable, applied to every task")
    args = parser.parse_args(argv)
    overrides = parse_set(args.set)["env"]
    wp.init()
    launched = record_launches()
    for task in args.tasks:
        run_task(task, args.steps, **overrides)
    start = time.perf_counter()
    failed = compile_for_cuda(launched, args.arch)
    print(f"compiled {len(launched) - len(failed)} of {len(launched)} modules for sm_{args.arch} into "
          f"{wp.config.kernel_cache_dir} in {time.perf_counter() - start:.0f} s")
    for line in failed:
        print("  not compiled here:", line)
    if args.tar:
        print(f"archived {archive(launched, args.arch, args.tar)} binaries into {args.tar}")


if __name__ == "__main__":
    main()
