"""Offscreen MP4 video of one robot (env 0) with a camera that follows its base.

Headless rendering needs an OpenGL backend chosen before MuJoCo is imported (:func:`configure_gl`): ``egl`` on a
machine with an NVIDIA GPU (the driver's libEGL), ``osmesa`` otherwise, which needs the system library
``libOSMesa`` (Debian/Ubuntu: ``apt-get install libosmesa6``). An explicit ``MUJOCO_GL`` is respected.
This module imports MuJoCo (and ``tron1_env``) only inside its functions, so that :func:`configure_gl` can run first.
Encoding needs ``imageio-ffmpeg`` (``pip install -e '.[video]'``), which ships its own ffmpeg binary.
"""

from __future__ import annotations

import copy
import os
import shutil
import sys
from pathlib import Path

INSTALL_ENCODER = "Writing mp4 needs imageio-ffmpeg (it bundles ffmpeg): pip install -e '.[video]'."
INSTALL_GL = {
    "osmesa": "MUJOCO_GL=osmesa needs the OSMesa library: apt-get install libosmesa6 (Debian/Ubuntu).",
    "egl": "MUJOCO_GL=egl needs the GPU driver's libEGL (or apt-get install libegl1); try MUJOCO_GL=osmesa.",
}


def configure_gl() -> str:
    """Set ``MUJOCO_GL`` (unless set) to ``egl`` where an NVIDIA GPU is visible, else ``osmesa``; returns it."""
    if "MUJOCO_GL" not in os.environ:
        if "mujoco" in sys.modules:
            raise RuntimeError("configure_gl() must run before mujoco is imported.")
        gpu = Path("/dev/nvidia0").exists() or shutil.which("nvidia-smi") is not None
        os.environ["MUJOCO_GL"] = "egl" if gpu else "osmesa"
    return os.environ["MUJOCO_GL"]


def check_encoder() -> None:
    """Raise a ``ConfigError`` with the install command if the mp4 encoder is missing."""
    from tron1_env.utils.config import ConfigError

    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as err:
        raise ConfigError(f"{INSTALL_ENCODER} ({err})") from None


class VideoRecorder:
    """``recorder(env)`` after each env step renders env 0 into ``path``; call :meth:`close` at the end.

    Env 0's ``qpos`` is copied from ``env.sim.qpos`` into a plain ``mujoco.MjData`` of ``env.sim.mjm`` (the
    compiled model, ground included), forwarded, and rendered by ``mujoco.Renderer`` from a tracking camera.
    """

    def __init__(self, path: str | Path, env, width: int = 640, height: int = 480, distance: float = 2.5):
        check_encoder()
        import imageio_ffmpeg
        import mujoco
        from tron1_env.utils.config import ConfigError

        self.path = Path(path)
        self.mujoco = mujoco
        self.model = copy.copy(env.sim.mjm)  # a copy whose lighting may change without touching the env's
        self.model.vis.headlight.ambient[:] = 0.4
        self.model.vis.headlight.diffuse[:] = 0.7
        self.data = mujoco.MjData(self.model)
        try:
            self.renderer = mujoco.Renderer(self.model, height, width)
        except Exception as err:  # the GL backend failed to load or to create a context
            backend = os.environ.get("MUJOCO_GL", "")
            raise ConfigError(f"Offscreen rendering failed ({err}). {INSTALL_GL.get(backend, '')}") from None
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = int(self.model.jnt_bodyid[0])  # the body of the free joint: the base
        self.camera.distance, self.camera.elevation, self.camera.azimuth = distance, -15.0, 135.0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fps = round(1.0 / env.dt)
        self.writer = imageio_ffmpeg.write_frames(str(self.path), (width, height), fps=fps, macro_block_size=16)
        self.writer.send(None)  # start the ffmpeg process
        self.frames = 0

    def __call__(self, env) -> None:
        self.data.qpos[:] = env.sim.qpos[0].detach().cpu().numpy()
        self.mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, camera=self.camera)
        self.writer.send(self.renderer.render())
        self.frames += 1

    def close(self) -> None:
        """Finish the file and free the GL context."""
        self.writer.close()
        self.renderer.close()
