"""Export a played policy with everything a robot-side controller needs, and check the ONNX file against torch.

``<out_dir>/policy.onnx``, ``policy.pt`` (TorchScript) and ``policy.json`` come from the learning engineer's
:func:`barlow_rsl.export.export_policy`; this module supplies the deployment contract (:func:`policy_metadata`, schema
:data:`SCHEMA_VERSION`, documented in docs/deploy.md) from the env's config, model and observation code, so that a
controller can run the policy from the exported files alone (``python -m barlowwalk.sim2sim`` does, in plain MuJoCo).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from tron1_env.utils.config import to_dict

SCHEMA = "barlowwalk.policy"
SCHEMA_VERSION = 1
"""Version of the metadata layout below; bumped whenever a key changes meaning or goes away."""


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


TERM_DEFINITIONS = {
    "ang_vel": ("rad/s", "base angular velocity in the base frame (x forward, y left, z up), as a gyroscope fixed to "
                "the base reads it (MuJoCo: the free joint's qvel[3:6], or a gyro sensor at the base's imu site)"),
    "projected_gravity": ("1", "R^T (0, 0, -1), the unit gravity direction in the base frame, R the base-to-world "
                          "rotation (from the IMU orientation quaternion); upright reads (0, 0, -1), nose down "
                          "(pitch > 0) gives x > 0, left side down (roll < 0) gives y > 0"),
    "commands": ("m/s, m/s, rad/s", "the velocity command (vx forward, vy left, yaw rate counter-clockwise seen from "
                 "above), in the base frame; see 'commands'"),
    "joint_pos": ("rad", "q - default_joint_pos, joint encoders, in joint_names order"),
    "joint_vel": ("rad/s", "qd, joint encoder velocities, in joint_names order"),
    "last_action": ("1", "the previous control step's actions output after clipping to +-action.clip (the value "
                    "that set q_target), zeros at the first step of an episode"),
    "phase_sin_cos": ("1", "sin(2 pi phi), cos(2 pi phi) of the gait clock phi; see 'gait'"),
}
"""Unit and meaning of every term of the policy frame, by the names of :func:`policy_frame_layout`."""


def _decimal(values: torch.Tensor) -> list[float]:
    """A float32 tensor as the shortest decimals that read back to the same float32 (0.05, not 0.0500000007)."""
    return [float(str(v)) for v in values.detach().cpu().numpy().astype(np.float32)]


def _torque_limits(mjm, num_actions: int) -> list[float | None]:
    """Symmetric torque limit (N m) of each actuator, None where the model sets none."""
    limits = []
    for a in range(num_actions):
        low, high = (float(x) for x in mjm.actuator_forcerange[a])
        limited = bool(mjm.actuator_forcelimited[a]) and high > low
        limits.append(max(-low, high) if limited else None)
    return limits


def policy_metadata(actor, env, run, source: str, iteration: int | None) -> dict:
    """The deployment contract of ``actor`` on ``env`` (docs/deploy.md): joints, PD law and rate, action mapping,
    observation terms (order, scales, frames, signs), commands, gait clock, history window, recurrent state rule
    (recurrent actors), and provenance. ``io`` and ``recurrent`` are added by :func:`barlow_rsl.export.export_policy`.
    """
    cfg, mjm = env.cfg, env.sim.mjm
    obs_cfg, a = cfg.observations, env.num_actions
    layout = policy_frame_layout(a)
    frame_size = layout["phase_sin_cos"][1]
    scale = _decimal(env.frame_scales[3:])  # the env's own per-entry scales of the policy frame
    noise = _decimal(env.frame_noise[3:])
    sim_hz, control_hz = 1.0 / cfg.sim.dt, 1.0 / env.dt
    terms = [
        {"name": name, "slice": [start, stop], "unit": TERM_DEFINITIONS[name][0],
         "scale": scale[start:stop], "definition": TERM_DEFINITIONS[name][1]}
        for name, (start, stop) in layout.items()
    ]
    metadata = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "task": run.task,
        "algo": run.algo,
        "source_checkpoint": source,
        "iteration": iteration,
        "robot_model": cfg.robot.mjcf,
        "joint_names": list(env.joint_names),
        "default_joint_pos": list(cfg.robot.default_joint_pos),
        "kp": list(cfg.robot.kp),
        "kd": list(cfg.robot.kd),
        "torque_limits": _torque_limits(mjm, a),
        "joint_pos_limits": [[float(lo), float(hi)] for lo, hi in mjm.jnt_range[env.joint_ids]],
        "timing": {
            "sim_dt": cfg.sim.dt,
            "decimation": cfg.sim.decimation,
            "control_dt": env.dt,
            "policy_rate_hz": control_hz,
            "pd_rate_hz": sim_hz,
            "step": "every control_dt: read the sensors, build the observation, run the policy, set q_target; then "
                    f"hold q_target for {cfg.sim.decimation} PD updates of sim_dt each (no added latency in training)",
        },
        "action": {
            "output": "actions",
            "clip": obs_cfg.clip,
            "scale": cfg.robot.action_scale,
            "q_target": "default_joint_pos + scale * clip(actions, -clip, clip)",
        },
        "pd": {
            "law": "tau = clip(kp * (q_target - q) - kd * qd, -torque_limits, torque_limits)",
            "rate_hz": sim_hz,
            "units": "kp N m/rad, kd N m s/rad, tau N m",
            "training_sim": "MuJoCo position actuators (this law, force-limited) integrated with implicitfast at "
                            "sim_dt; the robot model adds joint damping, armature and ankle friction loss",
        },
        "observation": {
            "input": "policy",
            "frame_size": frame_size,
            "terms": terms,
            "scale": scale,
            "clip": obs_cfg.clip,
            "frame": "clip(concat(terms in order) * scale, -clip, clip), every term in SI units before scaling",
            "base_lin_vel": "not observed (no estimator needed)",
            "training_noise": {"half_width": noise, "note": "uniform noise of this half-width (already scaled) was "
                               "added to the frame in training; add none at deployment"},
        },
        "commands": {
            "order": ["lin_vel_x", "lin_vel_y", "ang_vel_yaw"],
            "units": ["m/s", "m/s", "rad/s"],
            "frame": "base: x forward, y left, yaw rate about z, counter-clockwise positive",
            "scale": scale[layout["commands"][0]:layout["commands"][1]],
        },
        "gait": {
            **to_dict(cfg.gait),
            "phase": "phi = (k * control_dt * frequency) mod 1, k = control steps since the episode start (k = 0 in "
                     "the first observation after a reset: sin 0, cos 1); the clock runs also when the command is 0",
            "feet": "foot phase = (phi + offsets[foot]) mod 1 for (left, right), stance while below stance_ratio: "
                    "the rewards' clock; the policy observes phi only",
        },
        "history": {
            "input": "history",
            "frames": int(actor.history_dim) // frame_size,
            "frame_size": frame_size,
            "order": "oldest first: history[i * frame_size:(i + 1) * frame_size] is the policy frame of control "
                     "step t - (frames - 1 - i); the last frame is the current policy input itself",
            "after_reset": "every frame is the episode's first policy frame, repeated",
        },
        "termination": {
            "max_tilt": cfg.termination.max_tilt,
            "min_base_height": cfg.termination.min_base_height,
            "rule": "training ended an episode as a fall when the base tilted more than max_tilt (rad) from upright "
                    "or came lower than min_base_height (m) above the ground; for evaluations, not for the controller",
        },
    }
    if actor.is_recurrent:
        metadata["recurrent_state"] = {
            "input": "h_in",
            "output": "h_out",
            "rule": "h_in = zeros at the first step of every episode; afterwards h_in = the previous step's h_out",
        }
    return metadata


def export(actor, env, run, out_dir: str | Path, source: str, iteration: int | None) -> tuple[str, str]:
    """Export ``actor`` to ``out_dir``; returns ``(torchscript_path, onnx_path)``."""
    from barlow_rsl.export import export_policy

    return export_policy(actor, out_dir, policy_metadata(actor, env, run, source, iteration))


def onnx_max_abs_diff(actor, obs, onnx_path: str | Path) -> float:
    """Largest |ONNX Runtime - torch| action difference on the observations ``obs`` (zero recurrent state).

    Resets ``actor``'s recurrent state.
    """
    import onnxruntime

    from barlow_rsl.export import read_metadata

    meta = read_metadata(onnx_path)
    session = onnxruntime.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    feeds = {}
    for spec in meta["io"]["inputs"]:
        if spec["name"] == "h_in":
            shape = [obs.batch_size[0] if d == -1 else d for d in spec["shape"]]
            feeds["h_in"] = np.zeros(shape, dtype=np.float32)
        else:
            feeds[spec["name"]] = torch.cat([obs[g] for g in spec["obs_groups"]], dim=-1).cpu().numpy().astype(np.float32)
    onnx_actions = session.run(["actions"], feeds)[0]
    with torch.inference_mode():
        actor.reset()
        torch_actions = actor(obs).cpu().numpy()
    return float(np.abs(onnx_actions - torch_actions).max())
