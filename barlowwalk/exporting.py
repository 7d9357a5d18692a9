"""Export a played policy with everything a robot-side controller needs, and check the ONNX file against torch.

``<out_dir>/policy.onnx``, ``policy.pt`` (TorchScript) and ``policy.json`` come from the learning engineer's
:func:`barlow_rsl.export.export_policy`; this module supplies the metadata (:func:`policy_metadata`) from the env
config and the env's joint order.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from tron1_env.utils.config import to_dict


def policy_frame_layout(num_actions: int) -> dict[str, list[int]]:
    """``[start, stop)`` of each quantity inside the ``policy`` observation (docs/architecture.md)."""
    a = num_actions
    return {
        "ang_vel": [0, 3],
        "projected_gravity": [3, 6],
        "commands": [6, 9],
        "joint_pos": [9, 9 + a],
        "joint_vel": [9 + a, 9 + 2 * a],
        "last_action": [9 + 2 * a, 9 + 3 * a],
        "phase_sin_cos": [9 + 3 * a, 11 + 3 * a],
    }


def policy_metadata(env, run, source: str, iteration: int | None) -> dict:
    """What the exported files carry besides the graph: joint order, pose, gains, scales, timing, provenance."""
    cfg = env.cfg
    return {
        "task": run.task,
        "algo": run.algo,
        "source_checkpoint": source,
        "iteration": iteration,
        "joint_names": list(env.joint_names),
        "default_joint_pos": list(cfg.robot.default_joint_pos),
        "kp": list(cfg.robot.kp),
        "kd": list(cfg.robot.kd),
        "action_scale": cfg.robot.action_scale,
        "action_clip": cfg.observations.clip,
        "joint_target": "default_joint_pos + action_scale * actions",
        "observation_scales": to_dict(cfg.observations.scales),
        "observation_clip": cfg.observations.clip,
        "policy_frame_layout": policy_frame_layout(env.num_actions),
        "history_length": cfg.observations.history_length,
        "control_dt": env.dt,
        "sim_dt": cfg.sim.dt,
        "decimation": cfg.sim.decimation,
        "gait": to_dict(cfg.gait),
    }


def export(actor, env, run, out_dir: str | Path, source: str, iteration: int | None) -> tuple[str, str]:
    """Export ``actor`` to ``out_dir``; returns ``(torchscript_path, onnx_path)``."""
    from barlow_rsl.export import export_policy

    return export_policy(actor, out_dir, policy_metadata(env, run, source, iteration))


def onnx_max_abs_diff(actor, obs, onnx_path: str | Path) -> float:
    """Largest |ONNX Runtime - torch| action difference on the observations ``obs`` (zero recurrent state).

    Resets ``actor``'s recurrent state.
    """
    import onnxruntime

    from barlow_rsl.export import read_metadata

    meta = read_metadata(onnx_path)
    session = onnxruntime.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    feeds = {}
    for name, spec in meta["io"]["inputs"].items():
        if name == "h_in":
            shape = [obs.batch_size[0] if d == -1 else d for d in spec["shape"]]
            feeds[name] = np.zeros(shape, dtype=np.float32)
        else:
            feeds[name] = torch.cat([obs[g] for g in spec["obs_groups"]], dim=-1).cpu().numpy().astype(np.float32)
    onnx_actions = session.run(["actions"], feeds)[0]
    with torch.inference_mode():
        actor.reset()
        torch_actions = actor(obs).cpu().numpy()
    return float(np.abs(onnx_actions - torch_actions).max())
