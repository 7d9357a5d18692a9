"""The fixed-level terrain evaluation with MuJoCo C as the physics instead of MuJoCo Warp: is a policy's success on
a terrain the simulator's doing?

    python scripts/mujoco_c_terrain_eval.py CHECKPOINT --out DIR [--physics c|warp] [barlowwalk.terrain_eval options]

Runs ``barlowwalk.terrain_eval`` (the same cells, policy, observations, terminations and resets) with every world
stepped by MuJoCo C (``mujoco.mj_step``, on the env's own compiled model with its solver options) in place of MuJoCo
Warp's substeps; after each policy step MuJoCo Warp's ``forward`` recomputes the derived quantities of C's state
(poses, contacts, sensors), so the env code reads what it always reads. ``--physics warp`` runs the unchanged
evaluation with the same options, for the comparison. CPU only, no domain randomization or pushes (C steps one model:
the per-world fields must equal the host model's; checked). Results: docs/terrain.md, "MuJoCo C as the judge".
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import mujoco
import mujoco_warp as mjw
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from barlowwalk.terrain_eval import run_terrain_eval  # noqa: E402
from tron1_env.sim import Simulation  # noqa: E402


def mujoco_c_substeps(sim: Simulation) -> None:
    """One policy step of every world in MuJoCo C (a drop-in for ``Simulation._substeps``)."""
    mjm, d = sim.mjm, sim.data
    if not hasattr(sim, "c_datas"):
        for name, view in sim.model_views.items():
            if not np.allclose(view.cpu().numpy(), getattr(mjm, name)[None], atol=1e-6):
                raise SystemExit(f"per-world model field {name} differs between worlds: run with --no_domain_rand")
        sim.c_datas = [mujoco.MjData(mjm) for _ in range(sim.num_envs)]
    if d.xfrc_applied.numpy().any():
        raise SystemExit("external forces (pushes) are not carried over to MuJoCo C: run with --no_push")
    qpos, qvel, ctrl, warm = (getattr(d, f).numpy() for f in ("qpos", "qvel", "ctrl", "qacc_warmstart"))
    for i, c in enumerate(sim.c_datas):
        c.qpos[:], c.qvel[:], c.ctrl[:], c.qacc_warmstart[:] = qpos[i], qvel[i], ctrl[i], warm[i]
        for _ in range(sim.cfg.decimation):
            mujoco.mj_step(mjm, c)
        qpos[i], qvel[i], warm[i] = c.qpos, c.qvel, c.qacc_warmstart
    for name, values in (("qpos", qpos), ("qvel", qvel), ("qacc_warmstart", warm)):
        getattr(d, name).assign(values)
    mjw.forward(sim.model, d)
    sim.update_ground_touch()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint")
    parser.add_argument("--out", required=True)
    parser.add_argument("--physics", choices=["c", "warp"], default="c")
    parser.add_argument("--types", nargs="+", default=["rough", "stairs_up", "stairs_down"])
    parser.add_argument("--levels", nargs="+", type=int, default=[2, 3, 4])
    parser.add_argument("--num_envs", type=int, default=288)
    parser.add_argument("--episode_s", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args(argv)
    if args.physics == "c":
        Simulation._substeps = mujoco_c_substeps
    _, tables = run_terrain_eval(args.checkpoint, args.out, "cpu", types=args.types, levels=args.levels,
                                 num_envs=args.num_envs, episode_s=args.episode_s, domain_rand=False, push=False,
                                 sets=["env.observations.noise.enabled=false", *args.set], seed=args.seed)
    print(f"physics: MuJoCo {'C' if args.physics == 'c' else 'Warp'}\n{tables}")


if __name__ == "__main__":
    main()
