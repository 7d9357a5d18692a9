"""Most contacts and constraint rows one world needs: sizes ``sim.nconmax`` / ``sim.njmax`` of a task.

    python benchmarks/contact_budget.py --task tron1_rough --num_envs 240 --steps 300

Builds the task with generous buffers, puts the envs on every tile (each level of each terrain type, the
terrain curriculum off so they stay there), steps random actions (Gaussian, like a fresh policy, with falls
and resets) and records after EVERY physics substep the contacts of each world (``d.contact.worldid``) and
its constraint rows (``d.nefc``). With ``--anywhere`` (the default) every (re)started robot is moved to a
random point of its tile, standing on the features (steps, block edges, slopes) rather than on the flat
platform. Prints the maxima per terrain type as JSON. Runs on any device (CPU is fine: it reads the counts
on the host after each substep).
"""

from __future__ import annotations

import argparse
import json

import mujoco_warp as mjw
import torch

import tron1_env


def place_anywhere(env, mask: torch.Tensor, generator: torch.Generator) -> None:
    """Move the robots in ``mask`` to a random point of their tile, the soles just above the highest ground
    within 0.3 m (the robots keep their reset pose, yaw and velocity)."""
    n, half = env.num_envs, env.cfg.terrain.tile_size / 2 - 0.3
    xy = env.env_origins[:, 0:2] + (torch.rand(n, 2, device=env.device, generator=generator) * 2 - 1) * half
    ring = torch.stack(torch.meshgrid(*[torch.linspace(-0.3, 0.3, 7, device=env.device)] * 2, indexing="ij"), -1)
    ground = env.ground.sample(xy[:, None, None, :] + ring).amax(dim=(1, 2))
    qpos = env.sim.qpos
    qpos[:, 0:2] = torch.where(mask[:, None], xy, qpos[:, 0:2])
    qpos[:, 2] = torch.where(mask, ground + env.cfg.robot.init_base_height, qpos[:, 2])


def measure(
    task: str, num_envs: int, steps: int, device: str, action_std: float = 1.0, anywhere: bool = True, **overrides
) -> dict:
    overrides = {"sim.nconmax": 128, "sim.njmax": 512, "curriculum.terrain.enabled": False, **overrides}
    env = tron1_env.make(task, num_envs=num_envs, device=device, **overrides)
    curriculum = env.terrain_curriculum
    num_levels = env.cfg.terrain.num_levels
    # one env per tile: levels cycle fastest, so every column gets every level
    curriculum.levels.copy_(torch.arange(num_envs, device=env.device) % num_levels)
    env._reset(torch.ones(num_envs, dtype=torch.bool, device=env.device))
    sim, n = env.sim, num_envs
    env_types = [curriculum.type_names.index(env.terrain.tile_types[c]) for c in curriculum.cols.tolist()]
    env_types = torch.tensor(env_types)
    max_con = torch.zeros(n, dtype=torch.long)
    max_efc = torch.zeros(n, dtype=torch.long)

    def substeps() -> None:
        for _ in range(sim.cfg.decimation):
            mjw.step(sim.model, sim.data)
            nacon = int(sim.data.nacon.numpy()[0])
            worlds = torch.as_tensor(sim.data.contact.worldid.numpy()[:nacon]).long()
            max_con.copy_(torch.maximum(max_con, torch.bincount(worlds, minlength=n)))
            max_efc.copy_(torch.maximum(max_efc, torch.as_tensor(sim.data.nefc.numpy()).long()))
        mjw.kinematics(sim.model, sim.data)
        mjw.com_pos(sim.model, sim.data)
        mjw.com_vel(sim.model, sim.data)

    sim._substeps = substeps
    sim.cfg.graph_capture = False
    generator = torch.Generator(device=env.device).manual_seed(0)
    if anywhere:
        place_anywhere(env, torch.ones(n, dtype=torch.bool, device=env.device), generator)
    falls = 0
    overflow = 0
    for _ in range(steps):
        actions = action_std * torch.randn(n, env.num_actions, device=env.device, generator=generator)
        _, _, dones, extras = env.step(actions)
        if anywhere:
            place_anywhere(env, dones, generator)
        falls += int(dones.sum())
        overflow += int(extras["episode"]["Sim/overflow_worlds"])
    per_type = {
        name: {"contacts": int(max_con[env_types == k].max()), "constraints": int(max_efc[env_types == k].max())}
        for k, name in enumerate(curriculum.type_names)
    }
    return {
        "task": task,
        "num_envs": n,
        "steps": steps,
        "action_std": action_std,
        "anywhere": anywhere,
        "resets": falls,
        "overflow_world_steps": overflow,
        "max_contacts_per_world": int(max_con.max()),
        "max_constraints_per_world": int(max_efc.max()),
        "per_type": per_type,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="tron1_rough")
    parser.add_argument("--num_envs", type=int, default=240)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--action_std", type=float, nargs="+", default=[1.0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--platform", action="store_true", help="spawn on the tile platforms (no --anywhere)")
    args = parser.parse_args()
    for std in args.action_std:
        result = measure(args.task, args.num_envs, args.steps, args.device, std, not args.platform)
        print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
