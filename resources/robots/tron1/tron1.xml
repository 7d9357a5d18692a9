<!--
  LimX Dynamics TRON1, sole-foot variant (SF_TRON1A), for MuJoCo / MuJoCo Warp.

  Written for BarlowWalk from the numbers in LimX's URDF (limxdynamics/robot-description,
  pointfoot/SF_TRON1A/urdf/robot.urdf, commit 469df8dbb568, Apache-2.0). Every collision shape
  is a primitive. Names and joint order follow docs/architecture.md; the joint order is LimX's
  SDK order.

  Visual geometry (class "visual": group 2, contype=conaffinity=0, mass 0; it changes no physics,
  tests/test_robot_model.py checks that trajectories are identical without it): LimX's leg meshes
  from the same commit (meshes/*.STL, Apache-2.0, see meshes/NOTICE), decimated to 1,200
  triangles each by scripts/reduce_meshes.py, in each link's frame as the URDF places them. LimX
  publishes no base mesh: the base is modelled from the URDF's base collision box (0.27 x 0.26 x
  0.19 m at (0.03, 0, -0.072)) plus a plate down to the hip motors. The env removes the visual
  geoms and their meshes from the simulation's model (tron1_env/visual.py); renderers keep them.
  The collision primitives are in group 3 (hidden in the viewer unless that group is switched on).

  Mass properties: mass, CoM and the full inertia tensor of every link are the URDF's, copied
  digit for digit (the right-side links use the URDF's own right-side numbers). MuJoCo's order
  is fullinertia="ixx iyy izz ixy ixz iyz". The 0.01 kg IMU link is kept as its own body
  (limx_imu, welded to base_Link at the origin), so base_Link keeps the URDF mass 9.585 kg;
  the total is 20.81 kg (20.80 kg without the IMU).

  Joints: frames, axes and position limits from the URDF (every URDF rpy is 0, so no frame
  rotations). Effort limits (80 N m legs, 20 N m ankles) are the actuators' forcerange. The
  URDF's velocity limit (15 rad/s) has no MuJoCo equivalent and is left to the env.

  Collisions (robot geoms: contype=1 conaffinity=0; the env's ground: contype=0 conaffinity=1):
    geom            shape    condim  why
    foot_{L,R}_0..3 sphere   3       locomotion: the only geoms that carry friction (four per sole)
    base            box      1       a fall: touching the ground terminates the episode
    thigh_{L,R}     capsule  1       a fall (termination)
    shank_{L,R}     capsule  1       a fall (termination)
  Robot geoms never collide with each other ((1 & 0) | (0 & 1) = 0), only with the ground.
  Condim 1 is enough for the termination geoms: they only have to register a contact.
  The URDF's thigh/shank cylinders become capsules on the same axis with the same radius and
  overall length: capsule-plane and capsule-box are analytic in MuJoCo Warp, and capsules are
  cheaper and smoother than cylinders against heightfields.

  Contact sensors (no second side, so they match contacts with whatever ground the env adds;
  same output in MuJoCo 4.0 and MuJoCo Warp 4.0): found = number of matched contacts (a sole
  flat on a plane gives 4, one per sphere); force = net force in the world frame, as exerted BY the sensor's
  body ON the other side, so a standing foot reads Fz < 0 (about -102 N each).
-->
<mujoco model="tron1_sf">
  <compiler angle="radian" autolimits="true"/>
  <compiler meshdir="meshes"/>
  <option timestep="0.005" integrator="implicitfast" cone="pyramidal"/>

  <asset>
    <mesh name="abad_L" file="abad_L_Link.STL"/>
    <mesh name="hip_L" file="hip_L_Link.STL"/>
    <mesh name="knee_L" file="knee_L_Link.STL"/>
    <mesh name="ankle_L" file="ankle_L_Link.STL"/>
    <mesh name="abad_R" file="abad_R_Link.STL"/>
    <mesh name="hip_R" file="hip_R_Link.STL"/>
    <mesh name="knee_R" file="knee_R_Link.STL"/>
    <mesh name="ankle_R" file="ankle_R_Link.STL"/>
    <material name="limx_light" rgba="0.79 0.82 0.93 1" specular="0.2" shininess="0.2"/>
    <material name="limx_white" rgba="0.95 0.95 0.95 1" specular="0.2" shininess="0.2"/>
    <material name="limx_dark" rgba="0.27 0.27 0.27 1" specular="0.1" shininess="0.1"/>
  </asset>

  <default>
    <default class="tron1">
      <!-- armature 0.01 kg m^2: reflected rotor inertia typical of the ~10:1 geared
           quasi-direct-drive motors on robots of this size (LimX publishes no value).
           damping 0.05 N m s/rad: small motor viscous friction, ~3 % of the PD kv (1.5).
           Both also help the implicit integrator stay stable at 5 ms. -->
      <joint type="hinge" limited="true" armature="0.01" damping="0.05"/>
      <geom contype="1" conaffinity="0" condim="1" group="3" rgba="0.6 0.62 0.7 0.5"/>
      <!-- Feet: priority 1, so their condim and friction win over the ground's; the env
           randomizes friction. Gazebo tags in the URDF use mu 4.0, we keep a plain 1.0. -->
      <default class="foot">
        <geom type="sphere" size="0.02" condim="3" priority="1" friction="1.0 0.005 0.0001" rgba="0.27 0.27 0.27 0.5"/>
      </default>
      <!-- Visual only: no contacts, no mass (the bodies' <inertial> is explicit anyway). URDF colours, from
           the materials: rgba 0.5 0.5 0.5 1 is MuJoCo's default, which lets a material's colour show. -->
      <default class="visual">
        <geom type="mesh" contype="0" conaffinity="0" group="2" mass="0" material="limx_light" rgba="0.5 0.5 0.5 1"/>
        <default class="visual_white">
          <geom material="limx_white"/>
        </default>
        <default class="visual_dark">
          <geom material="limx_dark"/>
        </default>
      </default>
      <!-- Paper gains (BarlowWalk): abad/hip kp 100, knee kp 150, kv 1.5; ankle kp 45, kv 0.8.
           The env overwrites the gains per world. -->
      <default class="abad">
        <position kp="100" kv="1.5" forcelimited="true" forcerange="-80 80" ctrllimited="false"/>
      </default>
      <default class="hip">
        <position kp="100" kv="1.5" forcelimited="true" forcerange="-80 80" ctrllimited="false"/>
      </default>
      <default class="knee">
        <position kp="150" kv="1.5" forcelimited="true" forcerange="-80 80" ctrllimited="false"/>
      </default>
      <default class="ankle">
        <joint frictionloss="0.01"/>  <!-- URDF <dynamics friction="0.01"/> -->
        <position kp="45" kv="0.8" forcelimited="true" forcerange="-20 20" ctrllimited="false"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base_Link" pos="0 0 0.9" childclass="tron1">
      <freejoint name="floating_base"/>
      <inertial pos="45.76e-3 0.14e-3 -163.98e-3" mass="9.585"
                fullinertia="140110.479e-6 110641.449e-6 98944.542e-6 534.939e-6 28184.116e-6 -27.278e-6"/>
      <geom name="base" type="box" pos="0.03 0 -0.072" size="0.135 0.13 0.095"/>
      <!-- Visual base: the collision box's shell, a darker top and a front sensor strip, and a plate down to the
           hip-roll motors (the abad meshes start 0.03 m below the box). -->
      <geom name="base_vis" class="visual" type="box" pos="0.03 0 -0.072" size="0.135 0.13 0.095"/>
      <geom name="base_top_vis" class="visual_dark" type="box" pos="0.03 0 0.024" size="0.12 0.115 0.002"/>
      <geom name="base_front_vis" class="visual_dark" type="box" pos="0.166 0 -0.03" size="0.002 0.09 0.025"/>
      <geom name="base_plate_vis" class="visual_white" type="box" pos="-0.008 0 -0.186" size="0.066 0.1 0.019"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <!-- URDF link limx_imu (fixed joint limx_imu_joint), kept as its own massive body. -->
      <body name="limx_imu" pos="0 0 0">
        <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
      </body>

      <!-- ============================== left leg ============================== -->
      <body name="abad_L_Link" pos="55.56e-3 105e-3 -260.2e-3">
        <joint name="abad_L_Joint" class="abad" axis="1 0 0" range="-0.38397 1.39626"/>
        <inertial pos="-69.77e-3 44.79e-3 0.57e-3" mass="1.469"
                  fullinertia="1555.384e-6 2359.25e-6 2080.92e-6 397.78e-6 -13.10e-6 -0.98e-6"/>
        <geom name="abad_L_vis" class="visual" mesh="abad_L"/>
        <body name="hip_L_Link" pos="-0.077 0.0205 0">
          <joint name="hip_L_Joint" class="hip" axis="0 1 0" range="-1.012291 1.396263"/>
          <inertial pos="-28.69e-3 -47.7e-3 -39.92e-3" mass="2.30"
                    fullinertia="16937.28e-6 22853.28e-6 9334.19e-6 1647.03e-6 -9232.53e-6 2202.40e-6"/>
          <!-- URDF cylinder r 0.035 l 0.15 at (-0.10,-0.03,-0.14) pitched 0.53, as a capsule
               of the same axis, radius and overall length (half-length 0.075 - 0.035) -->
          <geom name="hip_L_vis" class="visual_white" mesh="hip_L"/>
          <geom name="thigh_L" type="capsule" size="0.035 0.04" pos="-0.10 -0.03 -0.14" euler="0 0.53 0"/>
          <body name="knee_L_Link" pos="-0.150 -0.0205 -0.25981">
            <joint name="knee_L_Joint" class="knee" axis="0 -1 0" range="-0.872665 1.361357"/>
            <inertial pos="114.52e-3 1.3e-3 -193.67e-3" mass="1.22"
                      fullinertia="10938.43e-6 14358.12e-6 4087.65e-6 -7.87e-6 5986.5e-6 10.11e-6"/>
            <!-- URDF cylinder r 0.02 l 0.26 at (0.078,0,-0.12) pitched -0.55, as a capsule
                 of the same overall length (half-length 0.13 - 0.02) -->
            <geom name="knee_L_vis" class="visual" mesh="knee_L"/>
            <geom name="shank_L" type="capsule" size="0.02 0.11" pos="0.078 0 -0.12" euler="0 -0.55 0"/>
            <body name="ankle_L_Link" pos="0.150 0 -0.25981">
              <joint name="ankle_L_Joint" class="ankle" axis="0 -1 0" range="-1.151917 1.570796"/>
              <inertial pos="10.74e-3 -0.61e-3 -33.14e-3" mass="0.62"
                        fullinertia="525.46e-6 1812.05e-6 1973.81e-6 -3.51e-6 -51.36e-6 6.54e-6"/>
              <!-- Sole: four 2 cm spheres inside the corners of a box fitted to LimX's foot mesh
                   (ankle frame): bottom at z = -0.060, the mesh's flat contact patch (z -0.0599).
                   x [-0.085, 0.105] covers the heel pad [-0.08,-0.035] and toe pad [0.03,0.095]
                   and stays inside the mesh's bounding box [-0.090, 0.110]; y +-0.04 stays inside
                   the mesh's width (+-0.041). 2 cm, not 1: a landing presses a 1 cm sphere into a
                   heightfield deeper than its radius, where MuJoCo C and MuJoCo Warp give it very
                   different contacts (docs/terrain.md, "MuJoCo C as the judge"). -->
              <geom name="ankle_L_vis" class="visual_dark" mesh="ankle_L"/>
              <geom name="foot_L_0" class="foot" pos="0.085 0.02 -0.04"/>
              <geom name="foot_L_1" class="foot" pos="0.085 -0.02 -0.04"/>
              <geom name="foot_L_2" class="foot" pos="-0.065 0.02 -0.04"/>
              <geom name="foot_L_3" class="foot" pos="-0.065 -0.02 -0.04"/>
            </body>
          </body>
        </body>
      </body>

      <!-- ============================== right leg ============================= -->
      <body name="abad_R_Link" pos="55.56e-3 -105e-3 -260.2e-3">
        <joint name="abad_R_Joint" class="abad" axis="1 0 0" range="-1.39626 0.38397"/>
        <inertial pos="-69.77e-3 -44.79e-3 0.57e-3" mass="1.469"
                  fullinertia="1555.384e-6 2359.25e-6 2080.92e-6 -397.78e-6 -13.10e-6 0.98e-6"/>
        <geom name="abad_R_vis" class="visual" mesh="abad_R"/>
        <body name="hip_R_Link" pos="-0.077 -0.0205 0">
          <joint name="hip_R_Joint" class="hip" axis="0 -1 0" range="-1.396263 1.012291"/>
          <inertial pos="-28.69e-3 47.7e-3 -39.92e-3" mass="2.30"
                    fullinertia="16937.28e-6 22853.28e-6 9334.19e-6 -1647.03e-6 -9232.53e-6 -2202.40e-6"/>
          <geom name="hip_R_vis" class="visual_white" mesh="hip_R"/>
          <geom name="thigh_R" type="capsule" size="0.035 0.04" pos="-0.10 0.03 -0.14" euler="0 0.53 0"/>
          <body name="knee_R_Link" pos="-0.150 0.0205 -0.25981">
            <joint name="knee_R_Joint" class="knee" axis="0 1 0" range="-1.361357 0.872665"/>
            <inertial pos="114.52e-3 -1.3e-3 -193.67e-3" mass="1.22"
                      fullinertia="10938.43e-6 14358.12e-6 4087.65e-6 7.87e-6 5986.5e-6 -10.11e-6"/>
            <geom name="knee_R_vis" class="visual" mesh="knee_R"/>
            <geom name="shank_R" type="capsule" size="0.02 0.11" pos="0.078 0 -0.12" euler="0 -0.55 0"/>
            <body name="ankle_R_Link" pos="0.150 0 -0.25981">
              <joint name="ankle_R_Joint" class="ankle" axis="0 -1 0" range="-1.151917 1.570796"/>
              <inertial pos="10.74e-3 0.61e-3 -33.14e-3" mass="0.62"
                        fullinertia="525.46e-6 1812.05e-6 1973.81e-6 3.51e-6 -51.36e-6 -6.54e-6"/>
              <geom name="ankle_R_vis" class="visual_dark" mesh="ankle_R"/>
              <geom name="foot_R_0" class="foot" pos="0.085 0.02 -0.04"/>
              <geom name="foot_R_1" class="foot" pos="0.085 -0.02 -0.04"/>
              <geom name="foot_R_2" class="foot" pos="-0.065 0.02 -0.04"/>
              <geom name="foot_R_3" class="foot" pos="-0.065 -0.02 -0.04"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="abad_L" joint="abad_L_Joint" class="abad"/>
    <position name="hip_L" joint="hip_L_Joint" class="hip"/>
    <position name="knee_L" joint="knee_L_Joint" class="knee"/>
    <position name="ankle_L" joint="ankle_L_Joint" class="ankle"/>
    <position name="abad_R" joint="abad_R_Joint" class="abad"/>
    <position name="hip_R" joint="hip_R_Joint" class="hip"/>
    <position name="knee_R" joint="knee_R_Joint" class="knee"/>
    <position name="ankle_R" joint="ankle_R_Joint" class="ankle"/>
  </actuator>

  <sensor>
    <!-- No second side: they match a contact of the foot with anything (the env's ground).
         Output per sensor: [found (number of matched contacts), net force xyz (world frame)]. -->
    <contact name="foot_L_contact" subtree1="ankle_L_Link" data="found force" reduce="netforce" num="1"/>
    <contact name="foot_R_contact" subtree1="ankle_R_Link" data="found force" reduce="netforce" num="1"/>
    <!-- Termination: any contact of these bodies' geoms (with the ground, the only partner). -->
    <contact name="base_Link_contact" body1="base_Link" data="found" reduce="netforce" num="1"/>
    <contact name="hip_L_Link_contact" body1="hip_L_Link" data="found" reduce="netforce" num="1"/>
    <contact name="hip_R_Link_contact" body1="hip_R_Link" data="found" reduce="netforce" num="1"/>
    <contact name="knee_L_Link_contact" body1="knee_L_Link" data="found" reduce="netforce" num="1"/>
    <contact name="knee_R_Link_contact" body1="knee_R_Link" data="found" reduce="netforce" num="1"/>
  </sensor>

  <keyframe>
    <!-- home: the default (crouched) joint pose for walking; ctrl = the same joint angles.
         Derivation (plain MuJoCo kinematics of this file, scratch script): thigh and shank are
         both 0.30 m at +-30 deg. Bending by d keeps the pose mirror-symmetric and the foot flat:
         hip = d, knee = 2 d, ankle = -d on the left (right: -d, -2 d, -d, axes as above); the
         foot pitch is hip - knee - ankle = 0 and the ankle stays exactly under the hip pitch
         axis (thigh and shank inclined 30 + d deg, their x offsets cancel). d = 0.2 rad puts
         the sole 0.7699 m below the base origin (0.8398 m at the zero pose), so the base sits
         at z = 0.770 with the soles on z = 0; the CoM is then 0.472 m above the ground, 0.009 m
         ahead of the foot-box centre; the knee joint is 0.4 rad (23 deg) past the zero pose,
         each segment 11.5 deg more inclined. Why crouched: it keeps the leg well away from the
         straight-leg singularity (poor vertical control there), leaves room to extend during
         swing and to absorb touchdown impacts by bending, and the CoM is
         lower (0.472 m instead of 0.529 m) for balance. LimX trains at a base height of ~0.75 m.
         Note: PD alone (ctrl = these angles) does not hold this pose: the knees need ~19 N m
         each (0.13 rad of sag at kp 150), the base pitches forward and the robot falls in ~1 s.
         With the static torques added as target offsets (ctrl = q + tau/kp) it stands for ~5 s,
         then tips forward: two ankles at kp 45 are a slightly too soft spring for the inverted
         pendulum (with ankle kp >= 60 it stands indefinitely). The policy must balance. -->
    <key name="home"
         qpos="0 0 0.770 1 0 0 0  0 0.2 0.4 -0.2  0 -0.2 -0.4 -0.2"
         ctrl="0 0.2 0.4 -0.2  0 -0.2 -0.4 -0.2"/>
  </keyframe>
</mujoco>
