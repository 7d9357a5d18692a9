"""Play a trained policy: ``python play.py --task tron1_flat [--load_run RUN] [--checkpoint N]``.

Runs the deterministic policy on ``--num_envs`` envs (default 64) under one velocity command (``--command``,
default 0.5 m/s forward), prints the metrics of :func:`barlowwalk.evaluate.evaluate`, and exports the policy
(ONNX + TorchScript + JSON metadata) to ``exported/`` beside the checkpoint (``exported_<name>/`` where ``exported/``
holds another checkpoint's export). ``--policy FILE.pt`` plays a checkpoint
file outside any run directory; ``--video out.mp4`` films env 0 offscreen, ``--viewer`` shows it in MuJoCo's viewer.
``python play.py --help`` lists the flags.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from barlowwalk.cli import exit_on_config_error, play_parser


def locate_checkpoint(args) -> tuple[Path, Path | None]:
    """``(checkpoint file, its run directory or None)`` from ``--policy`` or ``--task/--load_run/--checkpoint``."""
    from tron1_env.utils.config import ConfigError

    from barlowwalk.run_config import DEFAULT_TASK
    from barlowwalk.run_dir import find_checkpoint, find_run

    if args.policy:
        if args.load_run is not None or args.checkpoint is not None:
            raise ConfigError("--policy plays a checkpoint file: it takes no --load_run or --checkpoint.")
        if not Path(args.policy).is_file():
            raise ConfigError(f"--policy {args.policy}: no such file.")
        return Path(args.policy), None
    run_dir = find_run(args.log_root, args.task or DEFAULT_TASK, args.load_run)
    return find_checkpoint(run_dir, args.checkpoint), run_dir


def default_export_dir(checkpoint_path: Path) -> Path:
    """``exported/`` beside the checkpoint, unless it holds the export of another checkpoint file (the shipped flat
    policy's, beside which other policies are kept, or another iteration's of a run): then ``exported_<name>/``, so
    that playing one policy never replaces the export of another."""
    out = checkpoint_path.parent / "exported"
    try:
        source = json.loads((out / "policy.json").read_text()).get("source_checkpoint")
    except (OSError, ValueError):  # no export there yet, or an unreadable one: write (over) it
        return out
    if source and Path(source).name != checkpoint_path.name:
        return checkpoint_path.parent / f"exported_{checkpoint_path.stem}"
    return out


def play_config(args, checkpoint: dict, run_dir: Path | None):
    """The run config that trained ``checkpoint`` (``--config``, else the one stored in it, else its run's
    ``config.yaml``, else the YAMLs), with play's envs and fixed command; ``--task`` naming another task swaps in
    that task's env config."""
    from tron1_env.utils.config import dotted_to_nested, merge

    from barlowwalk import cli, run_config
    from barlowwalk.checkpoint import saved_run_config
    from barlowwalk.evaluate import command_overrides
    from barlowwalk.run_dir import CONFIG_FILE

    saved = Path(args.config) if args.config else saved_run_config(checkpoint)
    if saved is None and run_dir is not None and (run_dir / CONFIG_FILE).is_file():
        saved = run_dir / CONFIG_FILE
    other_task = args.task is not None and saved is not None and run_config.task_of(saved) != args.task
    num_envs = args.num_envs
    if num_envs is None and not cli.sets_key(args.set, "env.num_envs"):
        num_envs = 1 if args.viewer else cli.PLAY_NUM_ENVS  # the viewer shows one robot, in real time
    run = run_config.resolve(
        task=None if other_task else args.task,
        algo=args.algo,
        config=saved,
        sets=args.set,
        flags={"env.num_envs": num_envs, "env.seed": args.seed},
        imports=args.imports,
        env_from_task=args.task if other_task else None,
    )
    run.env = merge(run.env, dotted_to_nested(command_overrides(args.command, run.env)), "env")
    return run


def main(argv: list[str] | None = None) -> None:
    args = play_parser().parse_args(argv)
    if args.video and not args.viewer:  # the viewer's window renders through GLFW, which the video then shares
        from barlowwalk.video import configure_gl

        configure_gl()  # before anything imports mujoco
    with exit_on_config_error():
        from barlowwalk.quiet import silence_known_warnings

        silence_known_warnings()
        from barlowwalk import cli, run_config, validate
        from barlowwalk.checkpoint import check_models_match, read_checkpoint
        from barlowwalk.evaluate import evaluate, format_metrics
        from barlowwalk.exporting import export, onnx_max_abs_diff
        from barlowwalk.runner import BarlowRunner

        if args.video:
            from barlowwalk.video import check_encoder

            check_encoder()  # fail before the work, not after
        if args.viewer:
            from barlowwalk.viewer import check_display

            check_display()
        device = cli.setup_device(args.device)
        run_config.import_modules(args.imports)
        checkpoint_path, run_dir = locate_checkpoint(args)
        checkpoint = read_checkpoint(checkpoint_path)
        run = play_config(args, checkpoint, run_dir)
        check_models_match(checkpoint, run.to_dict()["train"], checkpoint_path)
        out_dir = Path(args.export_dir) if args.export_dir else default_export_dir(checkpoint_path)
        if not args.no_export:
            validate.check_writable_dir(out_dir, "--export_dir")
        runner = BarlowRunner.build(run, device)
        runner.load(str(checkpoint_path), load_cfg={"actor": True}, map_location=device)
        policy = runner.get_inference_policy(device)
        env = runner.env
        recorder = None
        if args.video:
            from barlowwalk.video import VideoRecorder

            recorder = VideoRecorder(args.video, env)
        viewer = None
        if args.viewer:
            from barlowwalk.viewer import LiveViewer

            viewer = LiveViewer(env)

    num_steps = args.num_steps or int(env.max_episode_length)
    iteration = checkpoint.get("iter")
    print(f"Playing {checkpoint_path} (iteration {iteration}, {run.algo}) on {run.task}, {device}: "
          f"command {args.command}", flush=True)
    try:
        from barlowwalk.viewer import each_step

        metrics = evaluate(env, policy, num_steps, args.command, on_step=each_step(recorder, viewer))
    finally:
        for watcher in (recorder, viewer):
            if watcher is not None:
                watcher.close()
    print(format_metrics(metrics))
    if recorder is not None:
        print(f"Video: {args.video} ({recorder.frames} frames)")

    if not args.no_export:
        jit_path, onnx_path = export(policy, env, run, out_dir, str(checkpoint_path), iteration)
        diff = onnx_max_abs_diff(policy, env.get_observations(), onnx_path)
        print(f"Exported {onnx_path} and {jit_path} (ONNX vs torch: max |diff| {diff:.2e})")


if __name__ == "__main__":
    sys.exit(main())
