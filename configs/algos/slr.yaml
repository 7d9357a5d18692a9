# slr (the paper's Baseline 1, SLR, Chen et al. 2024): a 10-step window through an MLP 256-128-64 to a 20-d latent,
# a transition model [z_{t-1}, a_{t-1}] -> 32 -> z_t trained with SLR's triplet loss (margin 1, coef 1e-3) against
# z_t = enc(slr_history) and a shuffled negative; the actor reads the detached latent, the critic the latent (with
# gradient, shared encoder) plus proprioception, no privileged inputs. Needs the env's slr_history groups.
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
# Load with barlow_rsl.config.load_algo_config("slr", overrides={"algorithm.num_mini_batches": 2, ...}).
#
# Same PPO settings as barlow.yaml (Table III). Head sizes 512-256-128 as in SLR's Go2 config.

experiment_name: barlowwalk
run_name: slr
seed: 1
max_iterations: 10000
env_overrides:
  observations.slr_history: true   # the env adds slr_history / slr_history_prev [N, 350]

num_steps_per_env: 24
save_interval: 200
check_for_nan: false
torch_compile_mode: null
logger: tensorboard

obs_groups:
  actor: [policy]
  critic: [policy]                 # proprioception only (+ the latent inside SLRCritic)
  slr_history: [slr_history]       # 10 policy frames ending at t
  slr_history_prev: [slr_history_prev]  # 10 frames ending at t-1

algorithm:
  class_name: barlow_rsl.algorithms:SLRPPO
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
  update_mode: trajectories  # rollout / graph need recurrent models (barlow.yaml)
  triplet_coef: 1.0e-3
  triplet_margin: 1.0
  triplet_form: slr                # slr (authors' code: pull + squared-distance hinge) | standard (triplet margin loss)

actor:
  class_name: barlow_rsl.models:SLRActor
  history_obs_set: slr_history
  history_prev_obs_set: slr_history_prev
  mlp_encoder_dims: [256, 128, 64] # 350 -> 256 -> 128 -> 64
  latent_encoder_dims: [20]        # -> 20
  transition_dims: [32]            # [20 + 8] -> 32 -> 20
  last_action_obs_group: policy
  last_action_slice: [25, 33]      # a_{t-1} inside the policy frame
  hidden_dims: [512, 256, 128]     # MLP over [policy (35), sg(z) (20)] -> 8
  activation: elu
  obs_normalization: false
  distribution_cfg:
    class_name: barlow_rsl.modules:SyncFreeGaussianDistribution  # rsl-rl's, sampled without a host sync
    init_std: 1.0
    std_type: scalar

critic:
  class_name: barlow_rsl.models:SLRCritic
  latent_dim: 20
  hidden_dims: [512, 256, 128]     # MLP over [policy (35), z (20)] -> 1
  activation: elu
  obs_normalization: false
