task: tron1_rough
algo: barlow
imports: []
env:
  num_envs: 4096
  episode_length_s: 20.0
  seed: 0
  robot:
    mjcf: resources/robots/tron1/tron1.xml
    default_joint_pos:
    - 0.0
    - 0.2
    - 0.4
    - -0.2
    - 0.0
    - -0.2
    - -0.4
    - -0.2
    init_base_height: 0.772
    spawn_clearance: 0.002
    kp:
    - 100.0
    - 100.0
    - 150.0
    - 45.0
    - 100.0
    - 100.0
    - 150.0
    - 45.0
    kd:
    - 1.5
    - 1.5
    - 1.5
    - 0.8
    - 1.5
    - 1.5
    - 1.5
    - 0.8
    action_scale: 0.25
    sole_offset:
    - 0.01
    - 0.0
    - -0.06
    reset_joint_pos_noise: 0.1
    reset_base_vel_noise: 0.2
    foot_bodies:
    - ankle_L_Link
    - ankle_R_Link
    foot_contact_sensors:
    - foot_L_contact
    - foot_R_contact
    termination_contact_sensors:
    - base_Link_contact
    - hip_L_Link_contact
    - hip_R_Link_contact
    - knee_L_Link_contact
    - knee_R_Link_contact
  sim:
    dt: 0.005
    decimation: 4
    integrator: implicitfast
    cone: pyramidal
    solver: newton
    iterations: 10
    ls_iterations: 20
    nconmax: 48
    njmax: 192
    drop_downward_hfield_contacts: true
    drop_too_deep_hfield_contacts: true
    sphere_hfield_collider: analytic
    graph_capture: true
    capture_torch: true
    capture_resets: true
    compile_torch: cuda
  commands:
    resampling_time: 5.0
    lin_vel_x:
    - -0.8
    - 0.8
    lin_vel_y:
    - -0.3
    - 0.3
    ang_vel_yaw:
    - -0.5
    - 0.5
    standing_fraction: 0.1
    min_norm: 0.1
    forward_only_types:
    - stairs_up
    - stairs_down
  gait:
    frequency: 1.25
    stance_ratio: 0.55
    offsets:
    - 0.0
    - 0.5
  observations:
    history_length: 5
    slr_history: false
    slr_history_length: 10
    clip: 100.0
    scales:
      lin_vel: 2.0
      ang_vel: 0.25
      gravity: 1.0
      commands:
      - 2.0
      - 2.0
      - 0.25
      joint_pos: 1.0
      joint_vel: 0.05
      actions: 1.0
      heights: 5.0
    noise:
      enabled: true
      lin_vel: 0.1
      ang_vel: 0.2
      gravity: 0.05
      joint_pos: 0.01
      joint_vel: 1.5
      actions: 0.01
    height_grid_x:
    - -0.8
    - 0.8
    height_grid_y:
    - -0.5
    - 0.5
    height_grid_resolution: 0.1
  rewards:
    weights:
      tracking_lin_vel: 5.0
      tracking_ang_vel: 2.5
      action_smoothness: -0.01
      ang_vel_xy: -0.05
      base_height: -10.0
      orientation: -1.0
      feet_clearance: -1.0
      torques: -8.0e-05
      power: -0.002
      dof_vel: -0.001
      dof_acc: -2.5e-07
      feet_swing_height: -20.0
      contact: 0.18
      base_acc: 0.2
      feet_contact_forces: -0.002
      feet_air_time: 1.0
      feet_contact_number: 1.2
    tracking_sigma: 0.25
    base_height_target: 0.75
    foot_clearance_target: 0.1
    swing_height_target: 0.1
    foot_height_radius: 0.0
    max_contact_force: 300.0
    feet_air_time_target: 0.5
    base_acc_scale: 3.0
    contact_force_threshold: 1.0
    contact_number_force_threshold: 5.0
    only_positive_rewards: true
  termination:
    max_tilt: 1.0
    min_base_height: 0.3
    max_joint_vel: 100.0
    body_contact: probes
  terrain:
    type: heightfield
    tile_size: 8.0
    num_levels: 10
    num_cols: 10
    border: 5.0
    horizontal_scale: 0.05
    vertical_scale: 0.005
    types:
    - rough
    - slope_up
    - slope_down
    - stairs_up
    - stairs_down
    - obstacles
    proportions:
    - 1.0
    - 1.0
    - 1.0
    - 3.0
    - 3.0
    - 1.0
    seed: 0
    max_geom_size: 8.0
    platform_size: 3.0
    slope:
    - 0.0
    - 0.4
    stair_height:
    - 0.05
    - 0.18
    stair_tread: 0.3
    rough_amplitude:
    - 0.01
    - 0.07
    rough_cell: 0.25
    rough_platform_size: 2.0
    rough_taper: 0.5
    obstacle_height:
    - 0.03
    - 0.15
    obstacle_size:
    - 0.5
    - 1.5
    obstacle_count: 30
  domain_rand:
    enabled: true
    link_mass_scale:
    - 0.8
    - 1.2
    payload_mass:
    - -1.0
    - 3.0
    base_com_offset:
    - - -0.075
      - 0.075
    - - -0.05
      - 0.05
    - - -0.05
      - 0.05
    friction:
    - 0.6
    - 1.125
    restitution:
    - 0.0
    - 0.5
    kp_scale:
    - 0.9
    - 1.1
    kd_scale:
    - 0.9
    - 1.1
    motor_strength:
    - 0.8
    - 1.2
    foot_geoms:
    - foot_L_0
    - foot_L_1
    - foot_L_2
    - foot_L_3
    - foot_R_0
    - foot_R_1
    - foot_R_2
    - foot_R_3
    mass_resampling: startup
    min_dampratio: 0.02
    restitution_bounce_steps: 3
    bounce_threshold: 0.5
  push:
    enabled: true
    interval_s: 8.0
    max_vel_xy: 0.5
  curriculum:
    terrain:
      enabled: true
      max_init_level: 5
      spawn_xy_range: 1.0
      spawn_margin: 0.3
      rule: commanded_distance
      min_distance: 2.0
      up_fraction: 0.6
      down_fraction: 0.5
      fall_moves_down: true
    commands:
      enabled: false
      lin_vel_x:
      - -0.8
      - 1.0
      lin_vel_y:
      - -0.5
      - 0.5
      ang_vel_yaw:
      - -1.0
      - 1.0
      step:
      - 0.1
      - 0.1
      - 0.1
      threshold: 0.8
      update_interval_s: null
train:
  num_steps_per_env: 24
  max_iterations: 6000
  save_interval: 50
  seed: 1
  experiment_name: barlowwalk
  run_name: barlow
  init_at_random_ep_len: true
  check_for_nan: false
  torch_compile_mode: null
  logger: tensorboard
  obs_groups:
    actor:
    - policy
    critic:
    - critic
    history:
    - history
    history_prev:
    - history_prev
  algorithm:
    class_name: barlow_rsl.algorithms:BarlowPPO
    num_learning_epochs: 5
    num_mini_batches: 4
    clip_param: 0.2
    gamma: 0.99
    lam: 0.95
    value_loss_coef: 1.0
    entropy_coef: 0.01
    learning_rate: 0.001
    max_grad_norm: 1.0
    optimizer: adam
    use_clipped_value_loss: true
    schedule: adaptive
    desired_kl: 0.01
    normalize_advantage_per_mini_batch: false
    use_mixed_precision: false
    barlow_coef: 1.0
    barlow_lambda: 0.005
    barlow_normalization: standard
  actor:
    class_name: barlow_rsl.models:BarlowActor
    history_obs_set: history
    history_prev_obs_set: history_prev
    mlp_encoder_dims:
    - 128
    - 64
    latent_encoder_dims:
    - 32
    - 16
    projector_dims:
    - 16
    - 64
    rnn_type: gru
    rnn_hidden_dim: 64
    rnn_num_layers: 1
    hidden_dims:
    - 32
    activation: elu
    obs_normalization: false
    distribution_cfg:
      class_name: barlow_rsl.modules:SyncFreeGaussianDistribution
      init_std: 1.0
      std_type: scalar
  critic:
    class_name: rsl_rl.models:RNNModel
    rnn_type: gru
    rnn_hidden_dim: 64
    rnn_num_layers: 1
    hidden_dims:
    - 32
    activation: elu
    obs_normalization: false
