# tron1_flat: TRON1 walking on flat ground with BarlowWalk's observations and rewards.
# Every key not given here keeps the default of tron1_env/config.py (EnvCfg), which is this task's.
num_envs: 4096
episode_length_s: 20.0
terrain:
  type: plane
sim:
  iterations: 5              # Newton iterations per substep, 10 by default (tron1_rough keeps them). On a GPU the
                             # solver runs until the slowest world converges, and on a plane 5 buy nearly the same
                             # velocities for a faster step (docs/benchmarks.md, twenty-sixth session)
