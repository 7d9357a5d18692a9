"""The scene a person looks at: the env's ground and robot with its visual geometry, a checkered floor, a sky,
lights with shadows, and a camera that follows the robot (for :mod:`barlowwalk.video` and :mod:`barlowwalk.viewer`).

:func:`render_model` compiles ``env.build_spec(visual=True)``: the env's bodies, joints and ground (the terrain's
heightfields on ``tron1_rough``) plus LimX's meshes, which the simulation's own model leaves out. Its ``qpos`` layout
is the env's, so :func:`show_env` can copy one world's state into it. Imports MuJoCo inside the functions, so
that :func:`barlowwalk.video.configure_gl` can run before it.
"""

from __future__ import annotations

GROUND_RGB = ((0.30, 0.34, 0.40), (0.40, 0.45, 0.52))  # checker squares of the floor (and of the terrain)
SKY_RGB = ((0.55, 0.70, 0.90), (0.10, 0.15, 0.25))  # horizon, zenith


def decorate(spec) -> None:
    """Add a sky, checkered ground, lights and shadow quality to ``spec`` (its ground: geoms with
    ``conaffinity`` set and ``contype`` 0, the env's convention)."""
    import mujoco

    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=list(SKY_RGB[0]), rgb2=list(SKY_RGB[1]), width=512, height=3072)
    spec.add_texture(name="checker", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=list(GROUND_RGB[0]), rgb2=list(GROUND_RGB[1]), mark=mujoco.mjtMark.mjMARK_EDGE,
                     markrgb=[0.55, 0.6, 0.65], width=300, height=300)
    ground = spec.add_material(name="ground", texrepeat=[2, 2], texuniform=True, reflectance=0.05)
    ground.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "checker"
    for geom in spec.geoms:
        if geom.contype == 0 and geom.conaffinity != 0:
            geom.material = "ground"
            geom.rgba = [1, 1, 1, 1]

    base = spec.body("base_Link")
    # A spotlight that follows the base from above casts sharp shadows on a ground of any size; the directional
    # fill light and the headlight keep the shaded side readable.
    base.add_light(name="key", type=mujoco.mjtLightType.mjLIGHT_SPOT, mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
                   pos=[1.5, -2.0, 3.0], dir=[-1.5, 2.0, -3.0], cutoff=40, exponent=1, castshadow=True,
                   diffuse=[0.8, 0.8, 0.8], specular=[0.2, 0.2, 0.2])
    spec.worldbody.add_light(name="fill", type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, pos=[0, 0, 10],
                             dir=[0.3, 0.5, -1.0], castshadow=False, diffuse=[0.35, 0.35, 0.35])
    spec.visual.headlight.ambient = [0.3, 0.3, 0.3]
    spec.visual.headlight.diffuse = [0.3, 0.3, 0.3]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    spec.visual.quality.shadowsize = 4096
    spec.visual.map.znear = 0.01


def render_model(env):
    """``mujoco.MjModel`` of ``env``'s scene for drawing (visual geometry, decorations)."""
    spec = env.build_spec(visual=True)
    decorate(spec)
    return spec.compile()


def tracking_camera(model, distance: float = 1.7, elevation: float = -10.0, azimuth: float = 150.0):
    """A ``mujoco.MjvCamera`` that follows the base (the free joint's body) from front left, framing the robot."""
    import mujoco

    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = int(model.jnt_bodyid[0])
    camera.distance, camera.elevation, camera.azimuth = distance, elevation, azimuth
    return camera


def show_env(env, model, data, world: int = 0) -> None:
    """Copy world ``world``'s ``qpos`` of ``env`` into ``data`` (of :func:`render_model`'s model) and forward it."""
    import mujoco

    data.qpos[:] = env.sim.qpos[world].detach().cpu().numpy()
    mujoco.mj_forward(model, data)
