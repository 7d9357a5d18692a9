"""``play.py --viewer``: MuJoCo's own interactive viewer on one world of the env, in real time.

The env steps as usual (on the CPU or a GPU); after each step :class:`LiveViewer` copies world 0's ``qpos`` into a
plain ``mujoco.MjData`` of :func:`barlowwalk.scene.render_model` (LimX's meshes, the ground, a sky, lights) and
syncs MuJoCo's passive viewer (``mujoco.viewer.launch_passive``), sleeping so that one policy step lasts
``env.dt``. It needs a display (GLFW): on a machine without one, use ``--video``. Closing the window lets the
evaluation finish at full speed. The camera follows the robot; double-click a body to track another, and the
collision shapes are geom group 3 (key ``3``).
"""

from __future__ import annotations

import os
import sys
import time

NO_DISPLAY = "--viewer needs a desktop session (DISPLAY is not set); without one, film the policy: --video OUT.mp4."


def check_display() -> None:
    """Raise a ``ConfigError`` where no window can open (on Linux: neither ``DISPLAY`` nor ``WAYLAND_DISPLAY``);
    GLFW would end the process with a bare "could not initialize GLFW" instead."""
    from tron1_env.utils.config import ConfigError

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError(NO_DISPLAY)


class LiveViewer:
    """``viewer(env)`` after each env step shows world 0 of ``env``; :meth:`close` at the end."""

    def __init__(self, env, realtime: bool = True):
        import mujoco
        import mujoco.viewer
        from tron1_env.utils.config import ConfigError

        from barlowwalk import scene

        check_display()
        self.scene = scene
        self.model = scene.render_model(env)
        self.data = mujoco.MjData(self.model)
        scene.show_env(env, self.model, self.data)
        try:
            self.handle = mujoco.viewer.launch_passive(self.model, self.data)
        except Exception as err:  # no display, no GLFW, or MUJOCO_GL set to an offscreen backend
            raise ConfigError(f"--viewer could not open a window ({err}). It needs a desktop session (DISPLAY); "
                              "without one, film the policy with --video OUT.mp4.") from None
        camera = scene.tracking_camera(self.model)
        with self.handle.lock():
            self.handle.cam.type, self.handle.cam.trackbodyid = camera.type, camera.trackbodyid
            self.handle.cam.distance, self.handle.cam.elevation = camera.distance, camera.elevation
            self.handle.cam.azimuth = camera.azimuth
        self.period = env.dt if realtime else 0.0
        self.deadline = time.perf_counter()
        self.frames = 0

    def __call__(self, env) -> None:
        if not self.handle.is_running():
            return
        with self.handle.lock():
            self.scene.show_env(env, self.model, self.data)
        self.handle.sync()
        self.frames += 1
        self.deadline = max(self.deadline + self.period, time.perf_counter() - self.period)  # no catching up
        time.sleep(max(0.0, self.deadline - time.perf_counter()))

    def close(self) -> None:
        self.handle.close()


def each_step(*watchers):
    """One ``on_step`` callback (for :func:`barlowwalk.evaluate.evaluate`) that calls every watcher that is not
    ``None``; ``None`` if there are none."""
    active = [w for w in watchers if w is not None]
    if not active:
        return None
    return lambda env: [w(env) for w in active]
