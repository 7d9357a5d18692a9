# tron1_flat: TRON1 walking on flat ground with BarlowWalk's observations and rewards.
# Every key not given here keeps the default of tron1_env/config.py (EnvCfg), which is this task's.
num_envs: 4096
episode_length_s: 20.0
terrain:
  type: plane
sim:
  iterations: 5              # Newton iterations per substep, 10 by default. On a GPU the solver loop runs until the
                             # slowest of the 4096 worlds converges (6-7 iterations), so the cap sets its cost: 5 makes
                             # the step 3.88 instead of 4.27 ms on an H100. On a plane it buys nearly the same
                             # velocities (p99 error 0.0011 m/s after a policy step, against 0.5 m/s on tron1_rough's
                             # heightfield, which keeps 10). docs/benchmarks.md, twenty-sixth session
