"""Offscreen MP4 video of one robot (env 0) in :mod:`barlowwalk.scene`'s scene, from a camera that follows it.

Headless rendering needs an OpenGL backend chosen before MuJoCo is imported (:func:`configure_gl`): ``egl`` on a
machine with an NVIDIA GPU (the driver's libEGL); without one ``osmesa`` where the system library ``libOSMesa`` is
installed (Debian/Ubuntu: ``apt-get install libosmesa6``), else ``egl`` where Mesa's EGL is (``apt-get install
libegl1 libegl-mesa0``; software rendering). An explicit ``MUJOCO_GL`` is respected.
This module imports MuJoCo (and ``tron1_env``) only inside its functions, so that :func:`configure_gl` can run first.
Encoding needs ``imageio-ffmpeg`` (``pip install -e '.[video]'``), which ships its own ffmpeg binary.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

INSTALL_ENCODER = "Writing mp4 needs imageio-ffmpeg (it bundles ffmpeg): pip install -e '.[video]'."
INSTALL_GL = {
    "osmesa": "MUJOCO_GL=osmesa needs the OSMesa library: apt-get install libosmesa6 (Debian/Ubuntu); or use EGL: "
              "apt-get install libegl1 libegl-mesa0 and set MUJOCO_GL=egl.",
    "egl": "MUJOCO_GL=egl needs libEGL: the NVIDIA driver's, or Mesa's (apt-get install libegl1 libegl-mesa0 on "
           "Debian/Ubuntu); or use OSMesa: apt-get install libosmesa6 and set MUJOCO_GL=osmesa.",
}


def offscreen_backend() -> str | None:
    """The headless OpenGL backend this machine can use: ``egl`` with an NVIDIA GPU and a libEGL, else ``osmesa``
    where libOSMesa is installed, else ``egl`` where a libEGL is (Mesa's renders in software); ``None`` if neither.
    A GPU without libEGL (a bare CUDA container) is not enough: ``MUJOCO_GL=egl`` would make ``import mujoco`` fail."""
    import ctypes.util

    has_egl = ctypes.util.find_library("EGL") is not None
    if has_egl and (Path("/dev/nvidia0").exists() or shutil.which("nvidia-smi") is not None):
        return "egl"
    if ctypes.util.find_library("OSMesa"):
        return "osmesa"
    return "egl" if has_egl else None


def configure_gl() -> str:
    """Set ``MUJOCO_GL`` (unless set) to :func:`offscreen_backend`'s choice (``osmesa`` if none, whose error
    message says what to install); returns it."""
    if "MUJOCO_GL" not in os.environ:
        if "mujoco" in sys.modules:
            raise RuntimeError("configure_gl() must run before mujoco is imported.")
        os.environ["MUJOCO_GL"] = offscreen_backend() or "osmesa"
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

    Env 0's ``qpos`` is copied from ``env.sim.qpos`` into a plain ``mujoco.MjData`` of
    :func:`barlowwalk.scene.render_model` (the env's ground and robot with its visual meshes), forwarded, and rendered
    by ``mujoco.Renderer`` from :func:`barlowwalk.scene.tracking_camera`.
    """

    def __init__(self, path: str | Path, env, width: int = 640, height: int = 480):
        check_encoder()
        import imageio_ffmpeg
        import mujoco
        from tron1_env.utils.config import ConfigError

        from barlowwalk import scene

        self.path = Path(path)
        self.scene = scene
        self.model = scene.render_model(env)
        self.data = mujoco.MjData(self.model)
        try:
            self.renderer = mujoco.Renderer(self.model, height, width)
        except Exception as err:  # the GL backend failed to load or to create a context
            backend = os.environ.get("MUJOCO_GL", "")
            raise ConfigError(f"Offscreen rendering failed ({err}). {INSTALL_GL.get(backend, '')}") from None
        self.camera = scene.tracking_camera(self.model)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fps = round(1.0 / env.dt)
        self.writer = imageio_ffmpeg.write_frames(str(self.path), (width, height), fps=fps, macro_block_size=16)
        self.writer.send(None)  # start the ffmpeg process
        self.frames = 0

    def __call__(self, env) -> None:
        self.writer.send(self.render(env))
        self.frames += 1

    def render(self, env):
        """Env 0 now, as an ``[height, width, 3]`` uint8 image."""
        self.scene.show_env(env, self.model, self.data)
        self.renderer.update_scene(self.data, camera=self.camera)
        return self.renderer.render()

    def close(self) -> None:
        """Finish the file and free the GL context."""
        self.writer.close()
        self.renderer.close()


def frame_strip(video: str | Path, out: str | Path, count: int = 5, width: int = 320) -> Path:
    """Save ``count`` evenly spaced frames of ``video`` side by side as one PNG, each scaled to ``width`` pixels."""
    import imageio_ffmpeg
    import numpy as np

    reader = imageio_ffmpeg.read_frames(str(video))
    w, h = next(reader)["size"]
    frames = np.stack([np.frombuffer(raw, np.uint8).reshape(h, w, 3) for raw in reader])
    picks = frames[np.linspace(0, len(frames) - 1, count).round().astype(int)]
    step = max(1, picks.shape[2] // width)
    strip = np.concatenate([f[::step, ::step] for f in picks], axis=1)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    from PIL import Image  # matplotlib's dependency

    Image.fromarray(strip).quantize(256).save(out, optimize=True)  # a 256-colour PNG: small enough for a README
    return out


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description="A PNG strip of evenly spaced frames of a play.py --video file.",
                                     allow_abbrev=False)
    parser.add_argument("video")
    parser.add_argument("--out", required=True)
    parser.add_argument("--frames", type=int, default=5)
    parser.add_argument("--width", type=int, default=320, help="approximate width of each frame (pixels)")
    cli_args = parser.parse_args()
    print(frame_strip(cli_args.video, cli_args.out, cli_args.frames, cli_args.width))
