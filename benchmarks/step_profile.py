"""Where the time of one env step goes on a GPU, and what the physics solver's iterations buy.

    python benchmarks/step_profile.py --task tron1_flat --num_envs 4096     # JSON lines; also $OUT/step_profile_*.json
    python benchmarks/step_profile.py --sections split profile --set env.sim.capture_resets=true

Sections (each one JSON line):
- ``split``: milliseconds per policy step of ``env.step`` (random actions) and of the physics inside it
  (``sim.step``: the captured graph of the substeps, timed with CUDA events within the same stepping, resets
  included, so that its state is that of real stepping: the physics stepped alone lets the robots fall, and on the
  rough terrain a fallen robot's contacts cost more than a whole env step); the difference is the torch side
  (observations, rewards, terminations, resets) and the launch overhead between them.
- ``profile``: torch profiler over 10 env steps: CUDA kernels and aten ops per step, GPU-busy time per step (sum
  of kernel times: far below the wall time means the GPU waits for the CPU to launch work), and the top kernels
  and CPU ops.
- ``solver``: for (iterations, ls_iterations) pairs, physics time per policy step, the Newton iterations the
  worlds actually used, and the error of one policy step against a converged solve (50, 50) from the same 4096
  states of a random rollout (qvel error: 99th percentile and max over worlds).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import time
from collections import defaultdict

import torch
import warp as wp
from torch.autograd import DeviceType
from torch.profiler import ProfilerActivity, profile

import tron1_env
from barlowwalk.cli import SET_HELP
from barlowwalk.run_config import parse_set
from env_throughput import time_steps  # this folder is on sys.path when run as a script

OUT = os.environ.get("OUT", "/tmp")


def ms_per_call(fn, calls: int, warm: int = 3) -> float:
    """Milliseconds per call of ``fn`` (the GPU synchronised before and after)."""
    sync = torch.cuda.synchronize if torch.cuda.is_available() else (lambda: None)
    for _ in range(warm):
        fn()
    sync()
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    sync()
    return 1e3 * (time.perf_counter() - start) / calls


def physics_ms_in_env_steps(env, steps: int) -> float:
    """Milliseconds per policy step of ``env.sim.step`` within ``steps`` calls of ``env.step``."""
    step, samples = env.sim.step, []
    on_cuda = env.device.type == "cuda"

    def timed_step() -> None:
        if not on_cuda:
            start = time.perf_counter()
            step()
            samples.append(1e3 * (time.perf_counter() - start))
            return
        start, end = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
        start.record()
        step()
        end.record()
        samples.append((start, end))

    env.sim.step = timed_step  # an instance attribute shadows the method for these steps
    try:
        time_steps(env, steps, warmup=0)
    finally:
        del env.sim.step
    if on_cuda:
        samples = [start.elapsed_time(end) for start, end in samples]
    return sum(samples) / len(samples)


def split(env, steps: int) -> dict:
    step_ms = 1e3 * time_steps(env, steps) / steps
    physics_ms = physics_ms_in_env_steps(env, steps)
    return {"env_step_ms": step_ms, "physics_ms": physics_ms, "torch_side_ms": step_ms - physics_ms}


def hfield_kernel_labels() -> dict[str, str]:
    """Profiler-name prefix -> label of each heightfield collision kernel built so far, e.g. ``hfield-sphere``.

    MuJoCo Warp launches one ``ccd_hfield_kernel`` per pair of geom types (sphere, capsule, box against the
    heightfield), each its own kernel whose name differs only by a hash; the labels say which is which.
    Read from MuJoCo Warp's kernel cache (a private dict: empty if a later version renames it).
    """
    from mujoco_warp._src import warp_util
    from mujoco_warp._src.types import GeomType

    labels = {}
    for key, kernel in getattr(warp_util, "_KERNEL_CACHE", {}).items():
        if key[-1] == "ccd_hfield_kernel_builder":
            other = key[1] if key[0] == GeomType.HFIELD.value else key[0]
            labels[kernel.get_mangled_name()] = f"hfield-{GeomType(other).name.lower()}"
    return labels


def labelled(name: str, labels: dict[str, str]) -> str:
    """``name`` with a known kernel's label in front: ``[hfield-box] ccd_hfield_kernel_..._cuda_kernel_forward``."""
    for prefix, label in labels.items():
        if name.startswith(prefix):
            return f"[{label}] {name}"
    return name


def kernel_profile(env, steps: int = 10, top: int = 25) -> dict:
    actions = torch.zeros(env.num_envs, env.num_actions, device=env.device)
    with torch.inference_mode():
        for _ in range(3):
            env.step(actions.uniform_(-1, 1))
        if env.device.type == "cuda":
            torch.cuda.synchronize()
        with profile(activities=[ProfilerActivity.CPU, ProfilerActivity.CUDA]) as prof:
            for _ in range(steps):
                env.step(actions.uniform_(-1, 1))
            if env.device.type == "cuda":
                torch.cuda.synchronize()
    labels = hfield_kernel_labels()
    kernels: dict[str, list[float]] = defaultdict(lambda: [0, 0.0])
    cpu_ops: dict[str, list[float]] = defaultdict(lambda: [0, 0.0])
    for event in prof.events():
        if event.device_type == DeviceType.CUDA:
            entry = kernels[labelled(event.name, labels)[:90]]
            entry[0] += 1
            entry[1] += event.device_time
        elif event.name.startswith("aten::"):
            entry = cpu_ops[event.name]
            entry[0] += 1
            entry[1] += event.self_cpu_time_total
    busy_us = sum(t for _, t in kernels.values())

    def table(entries):
        rows = sorted(entries.items(), key=lambda kv: -kv[1][1])[:top]
        return [[name, round(count / steps, 1), round(us / steps, 1)] for name, (count, us) in rows]

    return {
        "cuda_kernels_per_step": sum(c for c, _ in kernels.values()) / steps,
        "aten_ops_per_step": sum(c for c, _ in cpu_ops.values()) / steps,
        "gpu_busy_ms_per_step": busy_us / steps / 1e3,
        "aten_self_cpu_ms_per_step": sum(t for _, t in cpu_ops.values()) / steps / 1e3,
        "top_kernels [name, per step, us per step]": table(kernels),
        "top_aten_ops [name, per step, self cpu us per step]": table(cpu_ops),
    }


def solver_sweep(env, settings, reference=(50, 50), steps: int = 50) -> dict:
    sim = env.sim
    actions = torch.zeros(env.num_envs, env.num_actions, device=env.device)
    with torch.inference_mode():
        for _ in range(60):  # diverse states: walking-ish random actions, falls and resets
            env.step(actions.uniform_(-1, 1))
    saved = {name: getattr(sim.data, name) for name in ("qpos", "qvel", "ctrl", "qacc_warmstart", "xfrc_applied")}
    state = {name: wp.to_torch(array).clone() for name, array in saved.items()}

    def restore() -> None:
        for name, array in saved.items():
            wp.to_torch(array).copy_(state[name])

    def configure(iterations: int, ls_iterations: int) -> None:
        sim.model.opt.iterations = iterations
        sim.model.opt.ls_iterations = ls_iterations
        sim._graph = None  # options are baked into the captured graph: capture again

    def one_step() -> tuple[torch.Tensor, torch.Tensor]:
        restore()
        sim.step()
        niter = wp.to_torch(sim.data.solver_niter).float()
        return sim.qvel.clone(), niter

    configure(*reference)
    sim.step()
    reference_qvel, _ = one_step()
    results = []
    for iterations, ls_iterations in settings:
        configure(iterations, ls_iterations)
        sim.step()  # capture
        qvel, niter = one_step()
        error = (qvel - reference_qvel).abs().amax(dim=1)
        physics_ms = ms_per_call(sim.step, steps)
        results.append({
            "iterations": iterations, "ls_iterations": ls_iterations, "physics_ms": round(physics_ms, 3),
            "niter_mean_last_substep": round(float(niter.mean()), 2), "niter_max": int(niter.max()),
            "qvel_err_p99": float(error.quantile(0.99)), "qvel_err_max": float(error.max()),
        })
        print(json.dumps(results[-1]), flush=True)
    configure(env.cfg.sim.iterations, env.cfg.sim.ls_iterations)
    return {"reference": list(reference), "settings": results}


def file_tag(setting: str) -> str:
    """The part of the output file's name for one ``--set``: ``env.sim.capture_resets=true`` -> ``capture_resets-true``,
    ``env.robot.mjcf=/tmp/r2/tron1.xml`` -> ``mjcf-tron1-xml``."""
    key, _, value = setting.partition("=")
    return re.sub(r"[^\w-]+", "-", f"{key.rsplit('.', 1)[-1]}-{value.rsplit('/', 1)[-1]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="tron1_flat")
    parser.add_argument("--num_envs", type=int, default=4096)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--device", default="cuda:0")
    parser.add_argument("--sections", nargs="+", default=["split", "profile", "solver"])
    parser.add_argument("--set", action="append", default=[], metavar="env.KEY=VALUE", help=SET_HELP)
    args = parser.parse_args()
    overrides = parse_set(args.set)["env"]
    env = tron1_env.make(args.task, num_envs=args.num_envs, device=args.device, **overrides)
    result = {"task": args.task, "num_envs": args.num_envs, "device": str(env.device), "sets": args.set,
              "gpu": torch.cuda.get_device_name() if env.device.type == "cuda" else None}
    sections = {
        "split": lambda: split(env, args.steps),
        "profile": lambda: kernel_profile(env),
        "solver": lambda: solver_sweep(env, [(10, 20), (6, 12), (4, 8), (3, 6), (2, 4), (1, 4)]),
    }
    for name in args.sections:
        start = time.time()
        try:
            result[name] = sections[name]()
        except Exception as error:  # noqa: BLE001 - one failing section leaves the others
            result[name] = f"ERROR {type(error).__name__}: {error}"
        result[f"{name}_wall_s"] = round(time.time() - start, 1)
        print(json.dumps({name: result[name]}), flush=True)
    tag = "".join(f"_{file_tag(text)}" for text in args.set)
    os.makedirs(OUT, exist_ok=True)
    with open(f"{OUT}/step_profile_{args.task}{tag}.json", "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
