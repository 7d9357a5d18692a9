"""Train a TRON1 locomotion policy: ``python train.py --task tron1_flat [--algo barlow] [--set KEY=VALUE ...]``.

Writes ``<log_root>/<task>/<YYYY-mm-dd_HH-MM-SS>[_<run_name>]/``: ``config.yaml`` (the resolved run config;
``python train.py --config <run>/config.yaml`` reproduces the run), TensorBoard events, and ``model_<it>.pt``
every ``train.save_interval`` iterations and at the end. Nothing is written until the config, the env, the models
and (with ``--resume``) the checkpoint have all loaded. ``python train.py --help`` lists the flags.

``torchrun --nproc_per_node N train.py ...`` trains one policy on N GPUs (rsl-rl's multi-GPU training: one process and
``env.num_envs`` envs per GPU, rank 0 writes the run directory; see :mod:`barlowwalk.distributed`).
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

from barlowwalk.cli import exit_on_config_error, train_parser


INIT_FROM_PARTS = {"actor": True, "critic": True, "optimizer": True, "iteration": False}
"""What ``--init_from`` loads of a checkpoint (rsl-rl's ``load_cfg``): the models and the optimizer (with its adapted
learning rate), not the iteration count nor the episode statistics."""


def resume_source(args):
    """``(base config, checkpoint)``: ``--config`` and no checkpoint, or with ``--resume`` the checkpoint to load
    and (unless ``--config`` is given) its run's ``config.yaml``, or the config a checkpoint file holds (``--load_run
    resources/policies/<file>.pt``: a run continued on a machine that kept nothing but that file)."""
    from tron1_env.utils.config import ConfigError

    from barlowwalk.checkpoint import read_checkpoint
    from barlowwalk.loading import saved_config
    from barlowwalk.run_config import DEFAULT_TASK, task_of
    from barlowwalk.run_dir import CONFIG_FILE, find_checkpoint, find_run

    if not args.resume:
        if args.load_run is not None or args.checkpoint is not None:
            raise ConfigError("--load_run and --checkpoint choose what --resume continues from: add --resume.")
        return args.config, None
    if args.load_run is not None and Path(args.load_run).is_file():
        if args.checkpoint is not None:
            raise ConfigError("--checkpoint picks an iteration of a run directory; --load_run already names the "
                              f"checkpoint file {args.load_run}: drop --checkpoint.")
        checkpoint = Path(args.load_run)
        return args.config or saved_config(checkpoint, read_checkpoint(checkpoint)), checkpoint
    task = args.task or (task_of(args.config) if args.config else DEFAULT_TASK)
    run_dir = find_run(args.log_root, task, args.load_run)
    checkpoint = find_checkpoint(run_dir, args.checkpoint)
    if args.config is None and (run_dir / CONFIG_FILE).is_file():
        return run_dir / CONFIG_FILE, checkpoint
    return args.config, checkpoint


def main(argv: list[str] | None = None) -> int | None:
    started = time.monotonic()  # --time_limit counts from here: the env's build and compile are part of a chunk
    args = train_parser().parse_args(argv)
    with exit_on_config_error():
        from tron1_env.utils.config import ConfigError
        from tron1_env.utils.files import remove_stale_temp_files

        from barlowwalk import checkpoint as checkpoints
        from barlowwalk import cli, cpu_run, distributed, recovery, run_config, validate
        from barlowwalk.resume import resume_command
        from barlowwalk.run_dir import CONFIG_FILE, new_run_dir
        from barlowwalk.runner import BarlowRunner, TimeLimitReached

        if args.init_from is not None and args.resume:
            raise ConfigError("--init_from starts a new run from a checkpoint's weights, --resume continues a run:"
                              " use one of them.")
        device = distributed.rank_device(args.device, cli.resolve_device(args.device))
        cli.configure_cpu_threads(device)
        run_config.import_modules(args.imports)
        config, checkpoint = resume_source(args)

        # On the CPU a task YAML's GPU-sized run gives way to a short one; a saved config keeps its own.
        cpu_defaults = cpu_run.cpu_defaults(args, device, config)
        run = run_config.resolve(
            task=args.task,
            algo=args.algo,
            config=config,
            sets=args.set,
            imports=args.imports,
            flags={
                "env.num_envs": args.num_envs,
                "env.seed": args.seed,
                "train.seed": args.seed,
                "train.max_iterations": args.max_iterations,
                "train.run_name": args.run_name,
                **cpu_defaults,
            },
        )
        validate.check_training(run.to_dict())
        validate.check_writable_dir(Path(args.log_root) / run.task, "--log_root")
        for source in (checkpoint, args.init_from):
            if source is not None:
                checkpoints.check_models_match(checkpoints.read_checkpoint(source), run.to_dict()["train"], source)
        for stale in remove_stale_temp_files(Path(args.log_root) / run.task):
            print(f"Removed {stale}, left by a run killed while saving.")
        if cpu_defaults:
            print(cpu_run.cpu_defaults_message(cpu_defaults, run.task))

        cli.seed_everything(distributed.rank_seed(run.train.seed))
        runner = BarlowRunner.build(run, device)
        if args.init_from is not None:
            runner.load(args.init_from, load_cfg=INIT_FROM_PARTS, map_location=device)
            print(f"Initialised from the weights of {args.init_from}.")
        if checkpoint is not None:
            runner.load(str(checkpoint), map_location=device)
            print(f"Resuming {checkpoint} at iteration {runner.current_learning_iteration}, "
                  f"learning rate {runner.alg.learning_rate:.6g}.")

        main_process = distributed.world().is_main  # the only process that writes (under torchrun: rank 0)
        run_dir = None
        if main_process:
            run_dir = new_run_dir(args.log_root, run.task, run.train.run_name)
            run.save(run_dir / CONFIG_FILE)
            print(f"Training {run.task} with {run.algo} on {distributed.describe(device)}: {run.env.num_envs} envs, "
                  f"{run.train.max_iterations} iteration(s). Run directory: {run_dir}", flush=True)
        run_dir = distributed.share_from_main(run_dir)
        runner.set_log_dir(run_dir)
    end = runner.current_learning_iteration + run.train.max_iterations
    if args.time_limit is not None:
        runner.deadline = started + args.time_limit
    # Ctrl-C (or `timeout -s INT`) must reach us even when a shell started us in the background, which ignores SIGINT.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        runner.learn(run.train.max_iterations, init_at_random_ep_len=run.train.init_at_random_ep_len)
    except (KeyboardInterrupt, TimeLimitReached) as stop:  # nothing is lost: keep the last completed iteration
        interrupted = isinstance(stop, KeyboardInterrupt)
        if main_process:
            checkpoint = run_dir / f"model_{runner.current_learning_iteration}.pt"
            runner.save(str(checkpoint))
            left = end - runner.current_learning_iteration - 1
            reason = "Interrupted" if interrupted else f"Time limit of {args.time_limit:g} s reached"
            print(f"\n{reason}: saved {checkpoint}. To continue ({left} iterations left):\n"
                  f"  {resume_command(__file__, args, run.task, run_dir, left)}")
        return 130 if interrupted else 0
    except Exception as err:  # keep the last finite weights and say how to resume
        if not main_process or not recovery.save_after_failure(runner, run_dir, err):
            raise
        return 1
    if main_process:
        print(f"Done. Checkpoints, config and TensorBoard events in {run_dir}")


if __name__ == "__main__":
    sys.exit(main())
