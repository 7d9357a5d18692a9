"""What a person sees: the render model (LimX's meshes on the env's ground), offscreen frames, the live viewer."""

from __future__ import annotations

import os

import numpy as np
import pytest

import tron1_env
from barlowwalk import scene


@pytest.fixture(scope="module")
def env():
    return tron1_env.make("tron1_flat", num_envs=2, device="cpu")


def test_render_model_is_the_env_with_visual_geometry(env):
    model, sim = scene.render_model(env), env.sim.mjm
    assert sim.nmesh == 0 and model.nmesh == 8  # the simulation carries no meshes; the picture does
    assert (model.nq, model.nv, model.nbody, model.nu) == (sim.nq, sim.nv, sim.nbody, sim.nu)
    assert [model.body(b).name for b in range(model.nbody)] == [sim.body(b).name for b in range(sim.nbody)]
    floor = model.geom("floor")
    assert floor.matid[0] == model.material("ground").id and model.ntex >= 2  # checkered floor and sky
    assert model.nlight >= 2 and any(model.light_castshadow)
    visual = [g for g in range(model.ngeom) if model.geom_group[g] == 2]
    assert visual and all(model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in visual)


@pytest.mark.skipif(os.environ.get("MUJOCO_GL") not in ("egl", "osmesa"),
                    reason="no offscreen OpenGL (apt-get install libegl1 libegl-mesa0, or libosmesa6)")
def test_tracking_camera_frames_the_robot(env):
    """The visual meshes fill a good part of the middle of the frame, and the camera moves with the robot."""
    import mujoco

    model = scene.render_model(env)
    data = mujoco.MjData(model)
    scene.show_env(env, model, data)
    camera = scene.tracking_camera(model)
    renderer = mujoco.Renderer(model, 240, 320)
    option = mujoco.MjvOption()

    def frame(robot_visible: bool) -> np.ndarray:
        option.geomgroup[2] = robot_visible
        renderer.update_scene(data, camera=camera, scene_option=option)
        return renderer.render().astype(int)

    with_robot, without = frame(True), frame(False)
    robot = np.abs(with_robot - without).sum(axis=2) > 30
    assert 0.04 < robot.mean() < 0.6, robot.mean()
    rows, cols = np.nonzero(robot)
    assert 60 < rows.mean() < 180 and 80 < cols.mean() < 240  # centred
    lookat = camera.lookat.copy()
    data.qpos[0] += 3.0
    mujoco.mj_forward(model, data)
    renderer.update_scene(data, camera=camera)
    assert camera.lookat[0] == pytest.approx(lookat[0] + 3.0, abs=1e-6)
    renderer.close()


@pytest.mark.skipif(not os.environ.get("DISPLAY"), reason="the viewer needs a display")
def test_live_viewer_shows_world_zero(env):
    from barlowwalk.viewer import LiveViewer

    viewer = LiveViewer(env, realtime=False)
    try:
        for _ in range(3):
            viewer(env)
        np.testing.assert_allclose(viewer.data.qpos, env.sim.qpos[0].numpy(), atol=1e-6)
        assert viewer.frames == 3
    finally:
        viewer.close()


def test_viewer_without_a_display_is_one_clear_error(monkeypatch):
    from tron1_env.utils.config import ConfigError

    from barlowwalk.viewer import check_display

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(ConfigError, match="--video OUT.mp4"):
        check_display()
