"""The paper's evaluation figures for a set of checkpoints, in one folder with a markdown summary.

    python -m barlowwalk.reproduce --policy barlow=CHECKPOINT_OR_RUN [--policy ppo_no_barlow=...] \\
        [--run barlow=RUN_DIR[,RESUMED...] ...] [--device DEV] [--out reproduction]

For every ``--policy LABEL=...``: the fixed-level terrain evaluation (:mod:`barlowwalk.terrain_eval`, into
``terrain/<label>/``) and the latent space (:mod:`barlowwalk.latent`, into ``latent/<label>/``; skipped, with the
reason in the summary, for an actor without a history encoder); for all of them together the tracking error after a
new command (:mod:`barlowwalk.tracking`, into ``tracking/``, on tron1_flat for every method); and with ``--run`` the
training curves (:mod:`barlowwalk.curves`, ``curves.png``). ``summary.md`` collects every table and figure. The
options of the single tools that matter for cost are here too (``--types``, ``--levels``, ``--terrain_envs``,
``--episode_s``, ``--tracking_envs``, ``--latent_level``, ``--latent_envs``, ``--latent_steps``); ``--skip`` leaves
parts out.
``--set`` goes to every part, so its keys must exist in tron1_flat's env config too (the tracking's).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from tron1_env.utils.config import ConfigError

PARTS = ("terrain", "tracking", "curves", "latent")


def run_all(args) -> str:
    """Run the parts for ``args`` (the parsed flags) and write ``summary.md``; return its text."""
    from barlowwalk import curves, latent, terrain_eval, tracking
    from barlowwalk.loading import parse_methods

    methods = parse_methods(args.policy)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    skip = set(args.skip or [])
    env_flags = dict(domain_rand=not args.no_domain_rand, push=not args.no_push, sets=args.set, seed=args.seed)
    started = time.perf_counter()
    lines = ["# Reproduction summary", "", f"`python -m barlowwalk.reproduce {' '.join(args.argv)}`", "",
             "| method | checkpoint | iteration | algo |", "|---|---|---|---|"]
    rows_at = len(lines)
    info: dict[str, dict] = {}

    if "terrain" not in skip:
        lines += ["", "## Fixed-level terrain evaluation (the paper's simulation figure: \"passes level N\")", "",
                  f"Forward command {args.speed} m/s, one episode per env (`barlowwalk.terrain_eval`).", ""]
        for label, source in methods.items():
            results, tables = terrain_eval.run_terrain_eval(
                source, out / "terrain" / label, args.device, args.types, args.levels, args.terrain_envs, args.speed,
                args.episode_s, **env_flags)
            meta = json.loads((out / "terrain" / label / "terrain_eval.json").read_text())["meta"]
            info[label] = meta
            lines += [f"### {label}", "", tables, "", f"![terrain {label}](terrain/{label}/terrain_eval.png)", ""]

    if "tracking" not in skip:
        _, table = tracking.run_tracking(
            methods, out / "tracking", args.device, args.tracking_envs, sets=args.set, seed=args.seed)
        meta = json.loads((out / "tracking" / "tracking.json").read_text())["methods"]
        for label, m in meta.items():
            info.setdefault(label, m)
        lines += ["", "## Tracking error after a new command (the paper's error figure)", "",
                  f"{args.tracking_envs} envs per method on {tracking.DEFAULT_TASK}, command "
                  f"{list(tracking.DEFAULT_COMMAND)} from the episode start; errors in m/s and rad/s, mean over the "
                  f"envs at step k after the command.", "", table, "", "![tracking](tracking/tracking.png)", ""]

    if "curves" not in skip and args.run:
        runs = curves.parse_runs(args.run)
        bands = curves.compare_curves(runs, args.smooth)
        curves.plot_compare(bands, out / "curves.png")
        lines += ["", "## Training curves (the paper's reward and terrain-level figures)", "",
                  f"Values at the last iteration all seeds reached, trailing mean over {args.smooth} iterations.", "",
                  curves.format_comparison(bands, {label: len(chains) for label, chains in runs.items()}), "",
                  "![curves](curves.png)", ""]

    if "latent" not in skip:
        lines += ["", "## Latent space per terrain type (the paper's t-SNE figure)", "",
                  f"Level {args.latent_level}; k-NN accuracy on z_t (k = {latent.KNN_K}, neighbours from other envs) "
                  "and silhouette of the terrain types.", "",
                  "| method | k-NN accuracy | chance | silhouette | samples per type | figure |",
                  "|---|---|---|---|---|---|"]
        for label, source in methods.items():
            try:
                result = latent.run_latent(
                    source, out / "latent" / label, args.device, args.latent_types, args.latent_level,
                    args.latent_envs, args.latent_steps, speed=args.speed, **env_flags)
            except ConfigError as err:
                lines.append(f"| {label} | not measured: {err} | | | | |")
                continue
            info.setdefault(label, {"checkpoint": result["checkpoint"], "iteration": result["iteration"],
                                    "algo": result["algo"]})
            counts = ", ".join(f"{name} {n}" for name, n in result["samples"].items())
            figure = f"![latent {label}](latent/{label}/latent.png)" if result.get("figure") else ""
            scores = ([f"{result['knn_accuracy']:.3f}", f"{result['chance']:.3f}", f"{result['silhouette']:.3f}"]
                      if result["knn_accuracy"] is not None else ["too few samples", "", ""])
            lines.append(f"| {label} | " + " | ".join([*scores, counts, figure]) + " |")

    rows = [f"| {label} | `{m['checkpoint']}` | {m['iteration']} | {m['algo']} |" for label, m in info.items()]
    lines[rows_at:rows_at] = rows
    lines += ["", f"{time.perf_counter() - started:.0f} s on {args.device}."]
    text = "\n".join(lines) + "\n"
    (out / "summary.md").write_text(text)
    return text


def parser() -> argparse.ArgumentParser:
    from barlowwalk import latent, terrain_eval

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--policy", action="append", required=True, metavar="LABEL=CHECKPOINT_OR_RUN",
                   help="a method and its checkpoint (repeatable)")
    p.add_argument("--run", action="append", default=[], metavar="LABEL=DIR[,DIR...]",
                   help="training runs for the curves (repeat a label for seeds)")
    p.add_argument("--out", default="reproduction", help="output folder (default: reproduction)")
    p.add_argument("--device", help="cuda:0, cpu, ... (default: the first GPU, else the CPU)")
    p.add_argument("--skip", nargs="+", choices=PARTS, help="parts to leave out")
    p.add_argument("--types", nargs="+", help="terrain evaluation: types (default: all)")
    p.add_argument("--levels", nargs="+", type=int, help="terrain evaluation: levels (default: all)")
    p.add_argument("--terrain_envs", type=int, help="terrain evaluation: envs in all (default: 64 per cell on a "
                   "GPU, 2 on the CPU)")
    p.add_argument("--speed", type=float, default=terrain_eval.DEFAULT_SPEED, help="forward command (0.5 m/s)")
    p.add_argument("--episode_s", type=float, help="terrain evaluation: episode length (default: the task's)")
    p.add_argument("--tracking_envs", type=int, default=64, help="tracking: envs per method (default 64)")
    p.add_argument("--latent_types", nargs="+", help=f"latent: types (default: {' '.join(latent.PAPER_TYPES)})")
    p.add_argument("--latent_level", type=int, default=latent.DEFAULT_LEVEL, help="latent: terrain level")
    p.add_argument("--latent_envs", type=int, help="latent: envs in all (default: 64 per type on a GPU, 4 on the CPU)")
    p.add_argument("--latent_steps", type=int, help="latent: steps (default: one episode)")
    p.add_argument("--smooth", type=int, default=10, help="curves: trailing mean over N iterations (default 10)")
    p.add_argument("--no_domain_rand", action="store_true", help="terrain and latent: no domain randomization")
    p.add_argument("--no_push", action="store_true", help="terrain and latent: no pushes")
    p.add_argument("--seed", type=int, help="env seed (default: each checkpoint's)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="env config override, every part")
    return p


def main(argv: list[str] | None = None) -> None:
    import sys

    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    args.argv = argv

    from barlowwalk.cli import exit_on_config_error, setup_device

    with exit_on_config_error():
        args.device = setup_device(args.device)
        run_all(args)
    print(f"Wrote {Path(args.out) / 'summary.md'}")


if __name__ == "__main__":
    main()
