"""Why a policy falls on tron1_rough: one fixed terrain level, one command, per terrain type and per cause.

    python scripts/rough_probe.py --policy model.pt --level 0 --num_envs 60 --num_steps 300 \
        [--set env.domain_rand.enabled=false ...] [--label no-DR] [--out probes.jsonl]

Every env starts on ``--level`` of its column's terrain type (the curriculum is frozen, promotions are ignored) under
``--command``; over the first episode of each env it measures: fall fraction, episode length (s), planar distance from
the start (m), mean forward speed in the base frame (m/s), mean absolute yaw rate (rad/s), and of the falls, what
ended them (which termination contact sensor, tilt, base too low, blow-up).
Options are play.py's (``--task`` defaults to tron1_rough; ``--set env.terrain.type=plane`` for a plane with the
same randomization). Prints a table and appends one JSON line per run to ``--out``.
"""

from __future__ import annotations

import json
import math
import sys
import time

import torch


def start_all_on(env, level: int) -> None:
    """Reset every env onto ``level`` of its column (a plane has no levels)."""
    if env.terrain_curriculum is not None:
        env.terrain_curriculum.levels.fill_(level)
        env.env_origins.copy_(env.terrain_curriculum.env_origins())
    env.reset()


def append_record(path: str | None, record: dict) -> None:
    """Append ``record`` with the date as one JSON line to ``path`` (nothing if None)."""
    if path:
        with open(path, "a") as f:
            f.write(json.dumps({**record, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}) + "\n")


def probe(env, policy, num_steps: int, level: int) -> dict:
    """Run ``policy`` for ``num_steps`` from a fresh reset of every env on ``level``; per-env first-episode results."""
    n, dev = env.num_envs, env.device
    if env.terrain_curriculum is not None:
        env.terrain_curriculum.cfg.enabled = False  # frozen: update() is a no-op
    start_all_on(env, level)

    term, sensors = env.cfg.termination, env.cfg.robot.termination_contact_sensors
    if env.sim.ground_touch is not None:  # termination.body_contact: probes tell a touch, not which body's
        sensors = ["body_contact"]
    causes = {name: torch.zeros(n, dtype=torch.bool, device=dev) for name in [*sensors, "tilt", "low", "blowup"]}
    check = env._check_termination

    def check_and_record() -> None:  # the causes of this step's falls, read before the reset overwrites the state
        check()
        contact = env._body_contacts()
        now = {name: contact[:, k] for k, name in enumerate(sensors)}
        now["tilt"] = -env.projected_gravity[:, 2] < math.cos(term.max_tilt)
        now["low"] = env.base_height < term.min_base_height
        now["blowup"] = env.blowup_buf
        for name, value in now.items():
            causes[name] |= value & alive & env.fall_buf & ~env.time_out_buf

    env._check_termination = check_and_record
    alive = torch.ones(n, dtype=torch.bool, device=dev)
    fell = torch.zeros(n, dtype=torch.bool, device=dev)
    length = torch.zeros(n, device=dev)
    forward = torch.zeros(n, device=dev)  # sums over the alive steps: base-frame forward speed, |yaw rate|
    yaw_rate = torch.zeros(n, device=dev)
    start = env.sim.qpos[:, 0:2].clone()
    end = start.clone()
    if hasattr(policy, "reset"):
        policy.reset()
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(num_steps):
            end = torch.where(alive.unsqueeze(1), env.sim.qpos[:, 0:2], end)
            obs, _, dones, extras = env.step(policy(obs))
            if hasattr(policy, "reset"):
                policy.reset(dones)
            dones = dones.bool()
            fell |= alive & dones & ~extras["time_outs"].bool()
            length += alive.float()
            forward += torch.where(alive, env.base_lin_vel[:, 0], 0.0)
            yaw_rate += torch.where(alive, env.base_ang_vel[:, 2].abs(), 0.0)
            alive &= ~dones
    end = torch.where(alive.unsqueeze(1), env.sim.qpos[:, 0:2], end)
    env._check_termination = check
    steps = length.clamp(min=1.0)
    return {"fell": fell, "length_s": length * env.dt, "distance": (end - start).norm(dim=1), "causes": causes,
            "forward_speed": forward / steps, "yaw_rate": yaw_rate / steps}


def climb(env, policy, num_steps: int, level: int, report_every: int) -> list[dict]:
    """Run ``policy`` with the terrain curriculum on (the task's own commands) from ``level`` for every env; every
    ``report_every`` steps: the mean level per terrain type and the level changes so far (up, down)."""
    dev, curriculum = env.device, env.terrain_curriculum
    start_all_on(env, level)
    types = torch.as_tensor(env.terrain.col_type_ids, device=dev)[curriculum.cols]
    ups = downs = falls = episodes = 0
    rows = []
    if hasattr(policy, "reset"):
        policy.reset()
    obs = env.get_observations()
    with torch.inference_mode():
        for step in range(1, num_steps + 1):
            before = curriculum.levels.clone()
            obs, _, dones, extras = env.step(policy(obs))
            if hasattr(policy, "reset"):
                policy.reset(dones)
            change = curriculum.levels - before
            ups += int((change > 0).sum())
            downs += int((change < 0).sum())
            falls += int((dones.bool() & ~extras["time_outs"].bool()).sum())
            episodes += int(dones.sum())
            if step % report_every == 0:
                levels = curriculum.levels.float()
                row = {"step": step, "mean_level": float(levels.mean()), "ups": ups, "downs": downs,
                       "falls": falls, "episodes": episodes}
                for k, name in enumerate(env.terrain.cfg.types):
                    if (types == k).any():
                        row[name] = float(levels[types == k].mean())
                rows.append(row)
                print("   ", row, flush=True)
    return rows


def summarize(result: dict, groups: dict[str, torch.Tensor]) -> dict[str, dict]:
    """Means per group (``name -> [N] bool mask``): fall fraction, episode length, distance, cause shares of falls."""
    out = {}
    for name, mask in groups.items():
        falls = result["fell"] & mask
        k = max(int(falls.sum()), 1)
        out[name] = {
            "envs": int(mask.sum()),
            "fall": float(falls.sum() / mask.sum()),
            "length_s": float(result["length_s"][mask].mean()),
            "distance": float(result["distance"][mask].mean()),
            "forward_speed": float(result["forward_speed"][mask].mean()),
            "yaw_rate": float(result["yaw_rate"][mask].mean()),
            "causes": {c: round(float((v & falls).sum()) / k, 3)
                       for c, v in result["causes"].items() if (v & falls).any()},
        }
    return out


def main(argv: list[str] | None = None) -> None:
    sys.path.insert(0, ".")
    from play import locate_checkpoint, play_config

    from barlowwalk import cli
    from barlowwalk.checkpoint import read_checkpoint
    from barlowwalk.runner import BarlowRunner

    parser = cli.play_parser()
    parser.prog = "scripts/rough_probe.py"
    parser.add_argument("--level", type=int, default=0, help="terrain level of every env (default 0)")
    parser.add_argument("--label", default="", help="name of this run in the table and the JSON line")
    parser.add_argument("--out", help="append the results as one JSON line to this file")
    parser.add_argument("--climb", type=int, metavar="EPISODES", help="instead: run this many episode lengths with "
                        "the terrain curriculum on and the task's own commands, and report the levels")
    args = parser.parse_args(argv)
    args.task = args.task or "tron1_rough"
    with cli.exit_on_config_error():
        device = cli.setup_device(args.device)
        path, run_dir = locate_checkpoint(args)
        checkpoint = read_checkpoint(path)
        if args.climb:
            from barlowwalk import run_config
            from barlowwalk.checkpoint import saved_run_config

            run = run_config.resolve(config=saved_run_config(checkpoint), sets=args.set, env_from_task=args.task,
                                     flags={"env.num_envs": args.num_envs or 60, "env.seed": args.seed})
        else:
            run = play_config(args, checkpoint, run_dir)
        runner = BarlowRunner.build(run, device)
        runner.load(str(path), load_cfg={"actor": True}, map_location=device)
    env, policy = runner.env, runner.get_inference_policy(device)
    num_steps = args.num_steps or int(env.max_episode_length)
    t0 = time.perf_counter()
    if args.climb:
        print(f"{args.label or '-'}: climbing from level {args.level}, rule {env.cfg.curriculum.terrain.rule}, "
              f"{env.num_envs} envs, sets {args.set}", flush=True)
        episode = int(env.max_episode_length)
        rows = climb(env, policy, args.climb * episode, args.level, episode // 2)
        print(f"  {time.perf_counter() - t0:.0f} s")
        append_record(args.out, {"label": args.label, "policy": path.name, "climb_from": args.level, "sets": args.set,
                                 "num_envs": env.num_envs, "rows": rows})
        return
    result = probe(env, policy, num_steps, args.level)
    groups = {"all": torch.ones(env.num_envs, dtype=torch.bool, device=env.device)}
    if env.terrain_curriculum is not None:
        types = torch.as_tensor(env.terrain.col_type_ids, device=env.device)[env.terrain_curriculum.cols]
        for k, name in enumerate(env.terrain.cfg.types):
            if (types == k).any():
                groups[name] = types == k
    table = summarize(result, groups)
    print(f"{args.label or '-'}: {path.name}, level {args.level}, command {args.command}, {env.num_envs} envs x "
          f"{num_steps} steps ({num_steps * env.dt:.0f} s), sets {args.set}, {time.perf_counter() - t0:.0f} s")
    for name, row in table.items():
        print(f"  {name:12s} fall {row['fall']:5.1%}  length {row['length_s']:5.1f} s  "
              f"distance {row['distance']:5.2f} m  forward {row['forward_speed']:5.2f} m/s  "
              f"|yaw rate| {row['yaw_rate']:4.2f} rad/s  causes {row['causes']}")
    append_record(args.out, {"label": args.label, "policy": path.name, "level": args.level, "command": args.command,
                             "num_envs": env.num_envs, "num_steps": num_steps, "sets": args.set, "seed": run.env.seed,
                             "results": table})


if __name__ == "__main__":
    main()
