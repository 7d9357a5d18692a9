# mlp_history (the paper's Baseline 2): the 5-step window through an MLP encoder into MLP actor and critic, no
# terrain information (the critic reads the same inputs as the actor, with its own encoder), plain rsl-rl PPO.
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
# Load with barlow_rsl.config.load_algo_config("mlp_history", overrides={"algorithm.num_mini_batches": 2, ...}).
#
# Same PPO settings as barlow.yaml (Table III).

experiment_name: barlowwalk
run_name: mlp_history
seed: 1
max_iterations: 10000
env_overrides: {}

num_steps_per_env: 24
save_interval: 200
check_for_nan: false
torch_compile_mode: null
logger: tensorboard

obs_groups:
  actor: [policy]
  critic: [policy]           # no privileged or terrain inputs
  history: [history]         # 5 policy frames ending at t

algorithm:
  class_name: rsl_rl.algorithms:PPO
  num_learning_epochs: 5
  num_mini_batches: 4
  clip_param: 0.2
  gamma: 0.99
  lam: 0.95
  value_loss_coef: 1.0
  entropy_coef: 0.01
  learning_rate: 1.0e-3
  max_grad_norm: 1.0
  optimizer: adam
  use_clipped_value_loss: true
  schedule: adaptive
  desired_kl: 0.01
  normalize_advantage_per_mini_batch: false
  use_mixed_precision: false

actor:
  class_name: barlow_rsl.models:HistoryMLPModel
  history_obs_set: history
  mlp_encoder_dims: [128, 64]      # same encoder as BarlowWalk: 175 -> 128 -> 64 -> 32 -> 16
  latent_encoder_dims: [32, 16]
  hidden_dims: [256, 128, 64]      # MLP over [policy (35), z (16)] -> 8
  activation: elu
  obs_normalization: false
  distribution_cfg:
    class_name: barlow_rsl.modules:SyncFreeGaussianDistribution  # rsl-rl's, sampled without a host sync
    init_std: 1.0
    std_type: scalar

critic:
  class_name: barlow_rsl.models:HistoryMLPModel
  history_obs_set: history
  mlp_encoder_dims: [128, 64]
  latent_encoder_dims: [32, 16]
  hidden_dims: [256, 128, 64]      # MLP over [policy (35), z (16)] -> 1
  activation: elu
  obs_normalization: false
