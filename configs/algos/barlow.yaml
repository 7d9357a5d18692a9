# BarlowWalk (the method): PPO + Barlow Twins loss, GRU actor over [policy, z_t], GRU critic over privileged obs.
#
# Format: rsl-rl-lib 5.5.1's train-config dict, passed as is to rsl_rl.runners.OnPolicyRunner(env, cfg, log_dir,
# device). Top-level keys the runner reads: num_steps_per_env, save_interval, obs_groups, algorithm, actor, critic
# (and the optional check_for_nan, torch_compile_mode, logger, run_name). Run-level keys for the workflow (the runner
# ignores them): experiment_name, seed, max_iterations, env_overrides (dotted env-config key -> value, applied to the
# env config before building the env).
# Each of algorithm/actor/critic names its class as "package.module:Class" (rsl-rl's class_name resolution); the
# other keys of the section are that class's keyword arguments. obs_groups maps observation sets to env observation
# groups (docs/architecture.md); every model sees the whole TensorDict and picks its sets by name.
# Floats with an exponent need a dot (1.0e-3): YAML 1.1 reads 1e-3 as a string (barlow_rsl.config refuses it).
# Load with barlow_rsl.config.load_algo_config("barlow", overrides={"algorithm.num_mini_batches": 2, ...}).
#
# Table III: 4096 envs x 24 steps (num_envs comes from the task config), 4 mini-batches (4096 x 6), 5 epochs,
# clip 0.2, entropy 0.01, gamma 0.99, GAE lambda 0.95, adaptive learning rate with desired KL 0.01, Barlow lambda 5e-3.

experiment_name: barlowwalk
run_name: barlow
seed: 1
max_iterations: 10000
env_overrides: {}

num_steps_per_env: 24
save_interval: 200
check_for_nan: false       # true makes the runner sync GPU -> host every step; turn on to debug an env
torch_compile_mode: null
logger: tensorboard

obs_groups:
  actor: [policy]            # GRU input, with z_t
  critic: [critic]           # 38-d noise-free frame + 187 terrain heights
  history: [history]         # encoder input: 5 policy frames ending at t
  history_prev: [history_prev]  # Barlow's second view: 5 frames ending at t-1

algorithm:
  class_name: barlow_rsl.algorithms:BarlowPPO
  num_learning_epochs: 5
  num_mini_batches: 4
  clip_param: 0.2
  gamma: 0.99
  lam: 0.95
  value_loss_coef: 1.0
  entropy_coef: 0.01
  learning_rate: 1.0e-3      # initial value; adapted from the KL
  max_grad_norm: 1.0
  optimizer: adam
  use_clipped_value_loss: true
  schedule: adaptive
  desired_kl: 0.01
  normalize_advantage_per_mini_batch: false
  use_mixed_precision: false
  update_mode: auto  # auto: graph on one GPU, rollout on CPU, trajectories on several GPUs | trajectories (rsl-rl's
                     # update) | rollout (same update, static shapes, no host sync) | graph (rollout, replayed from
                     # CUDA graphs: one GPU); docs/benchmarks.md
  barlow_coef: 1.0           # L_total = L_PPO + barlow_coef * L_BT (paper: 1)
  barlow_lambda: 5.0e-3
  barlow_normalization: standard   # standard (Barlow Twins) | paper (BarlowWalk's formula, no centring)

actor:
  class_name: barlow_rsl.models:BarlowActor
  history_obs_set: history
  history_prev_obs_set: history_prev
  mlp_encoder_dims: [128, 64]      # 175 -> 128 -> 64
  latent_encoder_dims: [32, 16]    # 64 -> 32 -> 16 (z_t)
  projector_dims: [16, 64]         # 16 -> 16 -> 64 (u)
  rnn_type: gru
  rnn_hidden_dim: 64
  rnn_num_layers: 1
  hidden_dims: [32]                # GRU(51 -> 64) -> 32 -> 8
  activation: elu
  obs_normalization: false         # the env already scales the observations; true adds rsl-rl's empirical normalizers
  distribution_cfg:
    class_name: barlow_rsl.modules:SyncFreeGaussianDistribution  # rsl-rl's, sampled without a host sync
    init_std: 1.0
    std_type: scalar

critic:
  class_name: rsl_rl.models:RNNModel
  rnn_type: gru
  rnn_hidden_dim: 64
  rnn_num_layers: 1
  hidden_dims: [32]                # GRU(225 -> 64) -> 32 -> 1
  activation: elu
  obs_normalization: false
