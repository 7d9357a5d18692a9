# tron1_rough: the paper's full training setup. TRON1 on the curriculum terrain (six types, ten levels),
# with the command curriculum, domain randomization (Table V), pushes and observation noise.
# Every key not given here keeps the default of RoughEnvCfg (tron1_env/tasks/rough.py), i.e. of tron1_flat
# plus the sections below. docs/domain_randomization.md explains each section.
num_envs: 4096
episode_length_s: 20.0

terrain:
  type: heightfield          # the grid of tron1_env/terrain.py with its defaults (8 m tiles, 10 x 12)

sim:
  nconmax: 48                # contacts per world (one pool shared by all worlds); measured max 25 per world with
                             # the sphere soles (12 with the old box soles)
  njmax: 192                 # constraint rows per world, a strict cap; measured max 102 with the sphere soles
                             # (random actions anywhere on every tile, 120 envs x 150 steps:
                             # benchmarks/contact_budget.py, docs/rough_curriculum.md); an overflow is counted in
                             # Sim/overflow_worlds and the world is reset

commands:                    # the starting ranges; the command curriculum widens them
  lin_vel_x: [-0.5, 0.5]
  lin_vel_y: [-0.3, 0.3]
  ang_vel_yaw: [-0.5, 0.5]
  forward_only_types: [stairs_up, stairs_down]  # forward speeds only there ([] for the whole range everywhere):
                             # the robots climb and descend the stairs facing them, as the evaluation's do
                             # (docs/rough_curriculum.md, sections 31 and 33)

curriculum:
  terrain:
    enabled: true
    max_init_level: 5
    spawn_xy_range: 1.0
    rule: commanded_distance # judged against the episode's own commands (docs/rough_curriculum.md);
                             # legged_gym's rule demotes a perfect tracker of these commands in half its episodes
  commands:
    enabled: true
    lin_vel_x: [-0.8, 1.0]   # the widest ranges (those of tron1_flat)
    lin_vel_y: [-0.5, 0.5]
    ang_vel_yaw: [-1.0, 1.0]
    step: [0.1, 0.1, 0.1]
    threshold: 0.8

domain_rand:                 # Table V; a range set to null switches that quantity off
  enabled: true
  link_mass_scale: [0.8, 1.2]
  payload_mass: [-1.0, 3.0]
  base_com_offset: [[-0.075, 0.075], [-0.05, 0.05], [-0.05, 0.05]]
  friction: [0.6, 1.125]     # Table V's [0.2, 1.25] is the foot's in PhysX, which averages it with the ground's 1.0;
                             # MuJoCo takes the foot's alone (priority): docs/domain_randomization.md
  restitution: [0.0, 0.5]    # Table V's [0, 1] is the foot's in PhysX, which averages it with the ground's 0
  restitution_bounce_steps: 3  # PhysX bounces only contacts approaching faster than 0.5 m/s: the drawn restitution
                               # for a fast touchdown's first 3 policy steps, the nominal contact in stance
                               # (docs/domain_randomization.md)
  kp_scale: [0.9, 1.1]
  kd_scale: [0.9, 1.1]
  motor_strength: [0.8, 1.2]

push:
  enabled: true
  interval_s: 8.0
  max_vel_xy: 0.5

observations:
  noise:
    enabled: true
