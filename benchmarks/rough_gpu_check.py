"""tron1_rough on a GPU: which set_const mode the driver allows, per-world constants against mj_setConst,
the conditional skip, step timings (rough, rough without DR, flat) and buffer use in a random rollout.

    python benchmarks/rough_gpu_check.py      # 4096 envs on cuda:0; writes $OUT/result.json (or /tmp)

Not yet run: no GPU could be had when it was written.
"""

import copy
import json
import os
import sys
import time
import traceback
import warnings

import mujoco
import numpy as np
import torch
import warp as wp

import tron1_env
from env_throughput import time_steps  # this folder is on sys.path when run as a script

res = {}
OUT = os.environ.get("OUT", "/tmp")


def dump():
    with open(f"{OUT}/result.json", "w") as f:
        json.dump(res, f, indent=1)
    print(json.dumps(res), flush=True)


def ms_per_call(fn, calls, warm=0):
    """Milliseconds per call of ``fn`` on the GPU, after ``warm`` untimed calls."""
    for _ in range(warm):
        fn()
    torch.cuda.synchronize()
    t = time.perf_counter()
    for _ in range(calls):
        fn()
    torch.cuda.synchronize()
    return 1e3 * (time.perf_counter() - t) / calls


def timeit(env, steps=100, warm=10):
    return 1e3 * time_steps(env, steps, warm) / steps


def section(name, fn):
    t = time.time()
    try:
        res[name] = fn()
    except Exception:  # noqa: BLE001
        res[name] = "ERROR " + traceback.format_exc()[-1500:]
    res[name + "_wall_s"] = round(time.time() - t, 1)
    dump()


dev = "cuda:0"
state = {}


def build():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = tron1_env.make("tron1_rough", num_envs=4096, device=dev)
    state["env"] = env
    return {"set_const_mode": env.sim.set_const_mode, "warnings": [str(w.message)[:300] for w in caught]}


section("build", build)
env = state.get("env")
if env is None:
    sys.exit(1)


def correctness():
    views, mjm, out = env.sim.model_views, env.sim.mjm, {}
    torch.cuda.synchronize()
    for w in (0, 4095):
        m = copy.deepcopy(mjm)
        m.body_mass[:] = views["body_mass"][w].cpu().numpy()
        m.body_inertia[:] = views["body_inertia"][w].cpu().numpy()
        m.body_ipos[:] = views["body_ipos"][w].cpu().numpy()
        mujoco.mj_setConst(m, mujoco.MjData(m))
        for name in ("body_subtreemass", "dof_invweight0", "body_invweight0", "actuator_acc0"):
            got = views[name][w].cpu().numpy()
            out[f"{name}_{w}_maxrel"] = float(np.max(np.abs(got - getattr(m, name)) / (np.abs(getattr(m, name)) + 1e-6)))
    # conditional: a mass change is picked up only when the flag is true
    sub = views["body_subtreemass"]
    before = float(sub[0, 0])
    views["body_mass"][0, 1] += 5.0
    env.sim.set_const(torch.tensor(False, device=dev))
    torch.cuda.synchronize()
    out["after_false"] = float(sub[0, 0]) - before
    env.sim.set_const(torch.tensor(True, device=dev))
    torch.cuda.synchronize()
    out["after_true"] = float(sub[0, 0]) - before
    views["body_mass"][0, 1] -= 5.0
    env.sim.set_const()
    return out


section("correctness", correctness)


def set_const_timing():
    out = {}
    for flag in (True, False):
        f = torch.tensor(flag, device=dev)
        out[f"{env.sim.set_const_mode}_{flag}_ms"] = ms_per_call(lambda: env.sim.set_const(f), 50, warm=1)

    def eager():
        with env.sim._on_warp():
            import mujoco_warp as mjw
            mjw.set_const(env.sim.model, env.sim.data)

    out["eager_ms"] = ms_per_call(eager, 10)
    out["host_sync_ms"] = ms_per_call(lambda: torch.tensor(True, device=dev).item(), 100)
    return out


section("set_const_timing", set_const_timing)
section("rough_step_ms", lambda: timeit(env))


def rollout():
    d = env.sim.data
    nefc = wp.to_torch(d.nefc)
    max_efc = torch.zeros((), dtype=torch.int32, device=dev)
    max_con = 0
    blowups = torch.zeros((), device=dev)
    overflow = torch.zeros((), device=dev)
    resets = torch.zeros((), device=dev)
    g = torch.Generator(device=dev).manual_seed(0)
    with torch.inference_mode():
        for i in range(300):
            _, rew, dones, ex = env.step(torch.randn(4096, 8, device=dev, generator=g))
            max_efc = torch.maximum(max_efc, nefc.max())
            blowups += ex["episode"]["Sim/blowups"]
            overflow += ex["episode"]["Sim/overflow_worlds"]
            resets += dones.sum()
            if i % 10 == 0:
                nacon = int(d.nacon.numpy()[0])
                worlds = wp.to_torch(d.contact.worldid)[:nacon].long()
                max_con = max(max_con, int(torch.bincount(worlds, minlength=4096).max()))
    log = {k: float(v.float().mean()) for k, v in ex["episode"].items() if k.startswith("Curriculum")}
    return {"max_nefc": int(max_efc), "max_contacts_sampled": max_con, "blowups": float(blowups),
            "overflow_world_steps": float(overflow), "resets": float(resets), "finite_rew": bool(torch.isfinite(rew).all()),
            **log}


section("rollout_random", rollout)


def unconditional():
    env.sim._set_const_graph = None
    env.sim.set_const_mode = env.sim._prepare_set_const("graph")
    f = torch.tensor(True, device=dev)
    return {"graph_ms": ms_per_call(lambda: env.sim.set_const(f), 50, warm=1), "step_ms": timeit(env)}


section("unconditional_graph", unconditional)
del env, state["env"]
torch.cuda.empty_cache()


def others():
    out = {}
    e = tron1_env.make("tron1_rough", num_envs=4096, device=dev, **{"domain_rand.enabled": False})
    out["rough_no_dr_step_ms"] = timeit(e)
    del e
    e = tron1_env.make("tron1_flat", num_envs=4096, device=dev)
    out["flat_step_ms"] = timeit(e)
    return out


section("others", others)
