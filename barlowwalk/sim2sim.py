"""Sim-to-sim check of an exported policy: run it in plain MuJoCo (the C library, CPU) from the exported files alone.

    python -m barlowwalk.sim2sim EXPORT_DIR [--seconds 20] [--command VX VY YAW] [--video out.mp4]

``EXPORT_DIR`` holds ``policy.onnx`` and ``policy.json`` (``play.py`` writes them; docs/deploy.md is the contract).
The robot is the metadata's ``robot_model`` MJCF with a floor plane, its position actuators replaced by torque motors
and an IMU (gyro + orientation at the ``imu`` site) and joint encoders added as sensors, all with ``mujoco.MjSpec``.
Like a robot's controller, every ``sim_dt`` it reads the sensors and computes the PD torque
``tau = clip(kp (q_target - q) - kd qd, -limit, limit)`` itself; every ``decimation`` physics steps it builds the
observation from the sensors (gyro, projected gravity from the orientation, encoders, command, last action, gait
clock), keeps the history window and the GRU state as the metadata says, and runs ONNX Runtime.

On purpose this file imports nothing of ``tron1_env`` or ``barlow_rsl`` (only numpy, mujoco, onnxruntime, and
for ``--video`` imageio-ffmpeg and the OpenGL choice of :mod:`barlowwalk.video`): whatever the policy needs and the metadata does not say, it cannot know. It prints
whether the robot fell, the distance walked, the mean base velocity and yaw rate and the tracking errors, and exits
with status 1 on a fall.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SUPPORTED_SCHEMA = ("barlowwalk.policy", 1)
REPO_ROOT = Path(__file__).resolve().parents[1]
TRACKING_WINDOW = 50
"""Control steps at the start over which the first tracking errors are averaged (as play.py's)."""
FALL_DEFAULTS = {"max_tilt": 1.0, "min_base_height": 0.3}
"""The fall rule of exports older than the metadata's ``termination`` (the training env's defaults then)."""


def fail(message: str) -> None:
    """Bad input: ``error: <message>`` on stderr and exit status 2 (a fall is status 1)."""
    print(f"error: {message}", file=sys.stderr)
    sys.exit(2)


def projected_gravity(quat: np.ndarray) -> np.ndarray:
    """``R^T (0, 0, -1)`` for the orientation ``quat`` (w, x, y, z) of the base in the world: minus the third row of
    the base-to-world rotation matrix R. Shape ``[4] -> [3]``; upright gives ``(0, 0, -1)``."""
    w, x, y, z = quat
    return -np.array([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])


def load_contract(export_dir: str | Path) -> tuple[dict, object]:
    """``(metadata, onnxruntime session)`` of ``EXPORT_DIR/policy.json`` and ``policy.onnx``, checked to agree."""
    import onnxruntime

    export_dir = Path(export_dir)
    for name in ("policy.onnx", "policy.json"):
        if not (export_dir / name).is_file():
            fail(f"{export_dir / name}: no such file (play.py exports it)")
    meta = json.loads((export_dir / "policy.json").read_text())
    schema = (meta.get("schema"), meta.get("schema_version"))
    if schema != SUPPORTED_SCHEMA:
        fail(f"policy.json has schema {schema}; this script reads {SUPPORTED_SCHEMA}")
    session = onnxruntime.InferenceSession(str(export_dir / "policy.onnx"), providers=["CPUExecutionProvider"])
    props = session.get_modelmeta().custom_metadata_map
    embedded = {key: json.loads(value) for key, value in props.items()}
    if embedded != meta:
        differ = sorted(k for k in set(embedded) | set(meta) if embedded.get(k) != meta.get(k))
        fail(f"policy.json and the metadata inside policy.onnx differ in {differ}")
    graph_inputs = [i.name for i in session.get_inputs()]
    if graph_inputs != [i["name"] for i in meta["io"]["inputs"]]:
        fail(f"policy.onnx takes {graph_inputs}, policy.json lists {meta['io']['inputs']}")
    return meta, session


def build_model(meta: dict, mjcf: str | Path, sim_dt: float):
    """The plain MuJoCo model: the MJCF plus a floor, torque motors in ``joint_names`` order and the sensors a
    robot has (``imu_gyro``, ``imu_quat``, ``enc_pos_<joint>``, ``enc_vel_<joint>``)."""
    import mujoco

    spec = mujoco.MjSpec.from_file(str(mjcf))
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], contype=0, conaffinity=1)
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for joint in meta["joint_names"]:
        motor = spec.add_actuator(name=f"motor_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        motor.set_to_motor()  # ctrl is the joint torque; the PD loop below clips it to the torque limits
    site = mujoco.mjtObj.mjOBJ_SITE
    spec.add_sensor(name="imu_gyro", type=mujoco.mjtSensor.mjSENS_GYRO, objtype=site, objname="imu")
    spec.add_sensor(name="imu_quat", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT, objtype=site, objname="imu")
    joint = mujoco.mjtObj.mjOBJ_JOINT
    for name in meta["joint_names"]:
        spec.add_sensor(name=f"enc_pos_{name}", type=mujoco.mjtSensor.mjSENS_JOINTPOS, objtype=joint, objname=name)
        spec.add_sensor(name=f"enc_vel_{name}", type=mujoco.mjtSensor.mjSENS_JOINTVEL, objtype=joint, objname=name)
    model = spec.compile()
    model.opt.timestep = sim_dt
    return model


class Sensors:
    """Named views of ``data.sensordata``: what the robot's IMU and encoders report."""

    def __init__(self, model, joint_names: list[str]) -> None:
        def columns(name: str):
            sensor = model.sensor(name)
            return slice(int(sensor.adr[0]), int(sensor.adr[0] + sensor.dim[0]))

        self.gyro, self.quat = columns("imu_gyro"), columns("imu_quat")
        self.pos = np.array([columns(f"enc_pos_{j}").start for j in joint_names])
        self.vel = np.array([columns(f"enc_vel_{j}").start for j in joint_names])

    def read(self, data) -> dict[str, np.ndarray]:
        s = data.sensordata
        return {"ang_vel": s[self.gyro].copy(), "projected_gravity": projected_gravity(s[self.quat]),
                "q": s[self.pos].copy(), "qd": s[self.vel].copy()}


@dataclass
class Controller:
    """The robot-side controller of the contract: observation, history, GRU state, action mapping, PD law."""

    meta: dict
    session: object
    command: np.ndarray
    step: int = 0
    frames: list[np.ndarray] = field(default_factory=list)
    hidden: np.ndarray | None = None

    def __post_init__(self) -> None:
        m = self.meta
        self.kp, self.kd = np.array(m["kp"]), np.array(m["kd"])
        self.limits = np.array([np.inf if t is None else t for t in m["torque_limits"]])
        self.default = np.array(m["default_joint_pos"])
        self.scale = np.array(m["observation"]["scale"], dtype=np.float32)
        self.last_action = np.zeros(len(m["joint_names"]))
        self.q_target = self.default.copy()
        inputs = {i["name"]: i for i in m["io"]["inputs"]}
        known = {m["observation"]["input"], m["history"]["input"]}
        if m.get("recurrent"):
            known.add(m["recurrent_state"]["input"])
            shape = [1 if d == -1 else d for d in inputs[m["recurrent_state"]["input"]]["shape"]]
            self.hidden = np.zeros(shape, dtype=np.float32)  # zeros at the episode start
        if set(inputs) != known:
            fail(f"policy.onnx takes {sorted(inputs)}; this script feeds {sorted(known)}")
        self.output_names = [o.name for o in self.session.get_outputs()]
        joints = len(m["joint_names"])
        sizes = {"ang_vel": 3, "projected_gravity": 3, "commands": 3, "joint_pos": joints, "joint_vel": joints,
                 "last_action": joints, "phase_sin_cos": 2}
        offset = 0
        for term in m["observation"]["terms"]:
            if term["name"] not in sizes:
                fail(f"observation term '{term['name']}' is not one this script knows: {sorted(sizes)}")
            start, stop = term["slice"]
            if stop - start != sizes[term["name"]] or start != offset:
                fail(f"observation term '{term['name']}' has slice {term['slice']}")
            offset = stop
        self.terms = [term["name"] for term in m["observation"]["terms"]]

    def observation(self, sensors: dict[str, np.ndarray]) -> np.ndarray:
        """The policy frame [frame_size] of the current control step, in the metadata's term order."""
        m = self.meta
        phase = (self.step * m["timing"]["control_dt"] * m["gait"]["frequency"]) % 1.0
        values = {
            "ang_vel": sensors["ang_vel"],
            "projected_gravity": sensors["projected_gravity"],
            "commands": self.command,
            "joint_pos": sensors["q"] - self.default,
            "joint_vel": sensors["qd"],
            "last_action": self.last_action,
            "phase_sin_cos": np.array([np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)]),
        }
        clip = m["observation"]["clip"]  # the terms and their slices were checked in __post_init__
        frame = np.concatenate([values[name] for name in self.terms]).astype(np.float32)
        return np.clip(frame * self.scale, -clip, clip)

    def act(self, sensors: dict[str, np.ndarray]) -> None:
        """One control step: observe, update the history, run the policy, set the joint targets."""
        m = self.meta
        frame = self.observation(sensors)
        count = m["history"]["frames"]
        self.frames = [frame] * count if self.step == 0 else self.frames[1:] + [frame]  # oldest first
        feeds = {m["observation"]["input"]: frame[None], m["history"]["input"]: np.concatenate(self.frames)[None]}
        if self.hidden is not None:
            feeds[m["recurrent_state"]["input"]] = self.hidden
        outputs = dict(zip(self.output_names, self.session.run(None, feeds)))
        if self.hidden is not None:
            self.hidden = outputs[m["recurrent_state"]["output"]]
        clip = m["action"]["clip"]
        action = np.clip(outputs[m["action"]["output"]][0].astype(np.float64), -clip, clip)
        self.q_target = self.default + m["action"]["scale"] * action
        self.last_action = action
        self.step += 1

    def torque(self, sensors: dict[str, np.ndarray]) -> np.ndarray:
        """The PD law of the contract on the current encoder readings."""
        tau = self.kp * (self.q_target - sensors["q"]) - self.kd * sensors["qd"]
        return np.clip(tau, -self.limits, self.limits)


class Video:
    """MP4 of the robot from a camera tracking the base, one frame per control step."""

    def __init__(self, path: str | Path, model, fps: int, width: int = 640, height: int = 480) -> None:
        import imageio_ffmpeg
        import mujoco

        self.mujoco = mujoco
        model.vis.headlight.ambient[:] = 0.4
        model.vis.headlight.diffuse[:] = 0.7
        self.renderer = mujoco.Renderer(model, height, width)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = int(model.jnt_bodyid[0])
        self.camera.distance, self.camera.elevation, self.camera.azimuth = 2.5, -15.0, 135.0
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self.writer = imageio_ffmpeg.write_frames(str(path), (width, height), fps=fps, macro_block_size=16)
        self.writer.send(None)
        self.frames = 0

    def __call__(self, data) -> None:
        self.renderer.update_scene(data, camera=self.camera)
        self.writer.send(self.renderer.render())
        self.frames += 1

    def close(self) -> None:
        self.writer.close()
        self.renderer.close()


def run(export_dir: str | Path, seconds: float = 20.0, command=(0.5, 0.0, 0.0), video: str | None = None,
        mjcf: str | Path | None = None, sim_dt: float | None = None) -> dict:
    """Run the exported policy for ``seconds`` from the MJCF's ``home`` pose; returns the metrics (see main).

    ``sim_dt`` (default: the metadata's) is the physics and PD step; the policy runs every ``control_dt``.
    """
    import mujoco

    meta, session = load_contract(export_dir)
    timing = meta["timing"]
    sim_dt = sim_dt or timing["sim_dt"]
    substeps = round(timing["control_dt"] / sim_dt)
    if abs(substeps * sim_dt - timing["control_dt"]) > 1e-9:
        fail(f"--sim_dt {sim_dt} does not divide the control step {timing['control_dt']}")
    mjcf = Path(mjcf or meta["robot_model"])
    model = build_model(meta, mjcf if mjcf.is_absolute() else REPO_ROOT / mjcf, sim_dt)
    data = mujoco.MjData(model)
    home = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")  # -1 if there is none
    if home >= 0:
        mujoco.mj_resetDataKeyframe(model, data, home)
    data.ctrl[:] = 0.0
    sensors = Sensors(model, meta["joint_names"])
    controller = Controller(meta, session, np.asarray(command, dtype=np.float64))
    recorder = Video(video, model, round(1.0 / timing["control_dt"])) if video else None

    fall = {**FALL_DEFAULTS, **meta.get("termination", {})}  # the training env's termination
    start = data.qpos[0:2].copy()
    velocities, yaw_rates, fell = [], [], False
    steps = round(seconds / timing["control_dt"])
    try:
        for _ in range(steps):
            for substep in range(substeps):
                mujoco.mj_step1(model, data)  # positions, velocities and sensors of the current state
                reading = sensors.read(data)
                if substep == 0:
                    controller.act(reading)
                data.ctrl[:] = controller.torque(reading)
                mujoco.mj_step2(model, data)
            mujoco.mj_forward(model, data)  # measure the state the step ended in (not part of the controller)
            base_to_world = data.xmat[model.jnt_bodyid[0]].reshape(3, 3)
            velocities.append((base_to_world.T @ data.qvel[0:3])[:2])
            yaw_rates.append(data.qvel[5])  # the free joint's angular velocity is in the base frame
            if recorder is not None:
                recorder(data)
            upright = base_to_world[2, 2]  # cosine of the base's tilt
            too_low = data.qpos[2] < fall["min_base_height"]
            if not np.isfinite(data.qpos).all() or upright < np.cos(fall["max_tilt"]) or too_low:
                fell = True
                break
    finally:
        if recorder is not None:
            recorder.close()

    velocities, yaw_rates = np.array(velocities), np.array(yaw_rates)
    cmd = np.asarray(command, dtype=np.float64)
    lin_error = np.linalg.norm(velocities - cmd[:2], axis=1)
    yaw_error = np.abs(yaw_rates - cmd[2])
    return {
        "fell": fell,
        "seconds": len(velocities) * timing["control_dt"],
        "distance": float(np.linalg.norm(data.qpos[0:2] - start)),
        "mean_velocity": velocities.mean(axis=0).tolist(),
        "mean_yaw_rate": float(yaw_rates.mean()),
        "lin_vel_error": float(lin_error[:TRACKING_WINDOW].mean()),
        "yaw_rate_error": float(yaw_error[:TRACKING_WINDOW].mean()),
        "lin_vel_error_all": float(lin_error.mean()),
        "yaw_rate_error_all": float(yaw_error.mean()),
        "sim_dt": sim_dt,
        "video_frames": recorder.frames if recorder is not None else 0,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m barlowwalk.sim2sim", description=__doc__.split("\n\n")[0])
    parser.add_argument("export_dir", help="folder with policy.onnx and policy.json (play.py's exported/)")
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated time (default: 20)")
    parser.add_argument("--command", type=float, nargs=3, default=[0.5, 0.0, 0.0], metavar=("VX", "VY", "YAW"),
                        help="velocity command: m/s forward, m/s left, rad/s (default: 0.5 0 0)")
    parser.add_argument("--video", metavar="OUT.mp4", help="film the robot (offscreen; needs imageio-ffmpeg)")
    parser.add_argument("--mjcf", help="robot MJCF (default: the metadata's robot_model, from the repository root)")
    parser.add_argument("--sim_dt", type=float, help="physics and PD step in s (default: the metadata's sim_dt)")
    args = parser.parse_args(argv)
    if args.video:
        from barlowwalk.video import configure_gl  # the OpenGL choice of play.py --video (imports no mujoco)

        configure_gl()
    m = run(args.export_dir, args.seconds, args.command, args.video, args.mjcf, args.sim_dt)
    print(f"sim2sim: {args.export_dir}, plain MuJoCo, PD and physics at {1 / m['sim_dt']:.0f} Hz, "
          f"command {args.command}")
    print(f"  fell               {'yes' if m['fell'] else 'no'} (after {m['seconds']:.2f} s)")
    print(f"  distance           {m['distance']:.2f} m")
    print(f"  mean velocity      {m['mean_velocity'][0]:.3f} m/s forward, {m['mean_velocity'][1]:.3f} m/s left")
    print(f"  mean yaw rate      {m['mean_yaw_rate']:.3f} rad/s")
    print(f"  lin vel error      {m['lin_vel_error']:.3f} m/s (first {TRACKING_WINDOW} steps), "
          f"{m['lin_vel_error_all']:.3f} m/s (all steps)")
    print(f"  yaw rate error     {m['yaw_rate_error']:.3f} rad/s (first {TRACKING_WINDOW} steps), "
          f"{m['yaw_rate_error_all']:.3f} rad/s (all steps)")
    if args.video:
        print(f"Video: {args.video} ({m['video_frames']} frames)")
    sys.exit(1 if m["fell"] else 0)


if __name__ == "__main__":
    main()
