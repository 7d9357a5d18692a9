"""BarlowWalk's workflow: what ``train.py`` and ``play.py`` are made of.

- :mod:`barlowwalk.train_config`: the typed train config of an algo YAML (``configs/algos/<algo>.yaml``)
- :mod:`barlowwalk.run_config`: a run's whole config (task, algo, env, train), ``--set`` overrides, YAML round trip
- :mod:`barlowwalk.run_dir`: run directories, finding runs and checkpoints
- :mod:`barlowwalk.runner`: ``BarlowRunner``, rsl-rl's ``OnPolicyRunner`` with atomic checkpoints and a one-line log
- :mod:`barlowwalk.checkpoint`: atomic checkpoint writes, reading a checkpoint and the run config it carries
- :mod:`barlowwalk.logger`: rsl-rl's logger with one console line per iteration and no host sync per env step
- :mod:`barlowwalk.distributed`: ``torchrun`` training on several GPUs (rsl-rl's): per-rank device and seed, rank 0 writes
- :mod:`barlowwalk.evaluate`: ``evaluate(env, policy, num_steps, command)``, the play metrics (``rollout``: per env)
- :mod:`barlowwalk.loading`: a checkpoint's policy and an env for it, with evaluation overrides
- :mod:`barlowwalk.terrain_eval`, :mod:`barlowwalk.tracking`, :mod:`barlowwalk.latent`, :mod:`barlowwalk.reproduce`:
  the paper's evaluation figures (success per terrain type and level, tracking after a command, latent t-SNE; all
  at once), see ``docs/reproduction.md``
- :mod:`barlowwalk.terrain_compare`: two fixed-level evaluations by the rule that decides a rough policy's commit
- :mod:`barlowwalk.exporting`: export metadata (joint order, gains, scales, ...) and the ONNX-vs-torch check
- :mod:`barlowwalk.video`: offscreen MuJoCo video of one robot
- :mod:`barlowwalk.sim2sim`: an exported policy in plain MuJoCo from the exported files alone (docs/deploy.md)
- :mod:`barlowwalk.curves`: training curves of a run, or of several runs compared (seeds as a band)
- :mod:`barlowwalk.cli`: the command-line flags shared by ``train.py`` and ``play.py``

Submodules are imported on use: ``import barlowwalk`` imports neither torch nor MuJoCo.
"""
