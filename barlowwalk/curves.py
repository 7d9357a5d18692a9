"""Training curves of a run, also one resumed across several run directories, or of several runs compared.

    python -m barlowwalk.curves logs/tron1_flat/<run> [<resumed run> ...] --out curves.png
    python -m barlowwalk.curves --run barlow=<run>[,<resumed run>...] --run barlow=<seed 2 run> \
        --run ppo_no_barlow=<run> [--smooth 20] --out compare.png

Reads the TensorBoard scalars rsl-rl writes every iteration. Runs are merged by iteration (a later run wins where
two overlap, as a resumed run continues the numbering). Wall-clock time is the sum of the iterations' collection
and learning times, so the pauses between resumed runs do not count. A run with a terrain curriculum gets a panel
of its mean terrain level and a table of the training minutes and env steps it took to reach each level.

With ``--run LABEL=DIRS`` (repeatable; DIRS a comma-separated chain of resumed run directories) the runs are
compared on one figure: mean reward, episode length, the two tracking errors and, where logged, the mean terrain
level (``Curriculum/terrain_level``), one line per label. A label given several times is several seeds: the line is
their mean over the iterations all of them reached, the band spans their lowest and highest value.
"""

from __future__ import annotations

import argparse
from pathlib import Path

TAGS = {
    "reward": "Train/mean_reward",
    "episode_length": "Train/mean_episode_length",
    "lin_vel_error": "Metrics/lin_vel_error",
    "ang_vel_error": "Metrics/ang_vel_error",
    "terrain_level": "Curriculum/terrain_level",
    "collection_time": "Perf/collection_time",
    "learning_time": "Perf/learning_time",
    "fps": "Perf/total_fps",
}


def read_curves(run_dirs: list[str | Path]) -> dict[str, dict[int, float]]:
    """``{name: {iteration: value}}`` for each entry of :data:`TAGS` found in the runs' event files."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    curves: dict[str, dict[int, float]] = {name: {} for name in TAGS}
    for run_dir in run_dirs:
        events = sorted(Path(run_dir).glob("events.out.tfevents.*"))
        if not events:
            raise FileNotFoundError(f"no TensorBoard event file in {run_dir}")
        for path in events:
            accumulator = EventAccumulator(str(path), size_guidance={"scalars": 0})
            accumulator.Reload()
            available = set(accumulator.Tags()["scalars"])
            for name, tag in TAGS.items():
                if tag in available:
                    curves[name].update({event.step: event.value for event in accumulator.Scalars(tag)})
    return curves


def wall_clock_minutes(curves: dict[str, dict[int, float]]) -> dict[int, float]:
    """{iteration: training minutes up to the end of that iteration}."""
    total, minutes = 0.0, {}
    for it in sorted(curves["collection_time"]):
        total += curves["collection_time"][it] + curves["learning_time"].get(it, 0.0)
        minutes[it] = total / 60.0
    return minutes


def env_steps(curves: dict[str, dict[int, float]]) -> dict[int, float]:
    """{iteration: env steps up to the end of that iteration} (rsl-rl's ``Perf/total_fps`` is the iteration's steps
    over its collection and learning time)."""
    total, steps = 0.0, {}
    for it in sorted(curves["fps"]):
        total += curves["fps"][it] * (curves["collection_time"].get(it, 0.0) + curves["learning_time"].get(it, 0.0))
        steps[it] = total
    return steps


def level_milestones(curves: dict[str, dict[int, float]]) -> list[tuple[int, int, float, float]]:
    """``(level, iteration, training minutes, env steps)`` for each whole level from 1 up: the first iteration from
    which the mean terrain level stayed at or above it to the end of the run. (A first crossing would count the
    random start levels, which an untrained policy loses in its first iterations.)"""
    minutes, steps = wall_clock_minutes(curves), env_steps(curves)
    points = sorted(curves["terrain_level"].items())
    held_from, low = [], float("inf")  # held_from[i]: the lowest level from points[i] to the end
    for _, value in reversed(points):
        low = min(low, value)
        held_from.append(low)
    found, level = [], 1
    for (it, _), held in zip(points, reversed(held_from)):
        while held >= level:
            found.append((level, it, minutes.get(it, float("nan")), steps.get(it, float("nan"))))
            level += 1
    return found


def format_milestones(curves: dict[str, dict[int, float]]) -> str:
    """Markdown table of :func:`level_milestones`, with the highest mean level reached."""
    levels = curves["terrain_level"]
    best = max(levels, key=levels.get)
    lines = [f"Mean terrain level: {levels[max(levels)]:.2f} at the last iteration, highest {levels[best]:.2f} "
             f"(iteration {best}).", "", "| mean level held from | iteration | training minutes | env steps |",
             "|---|---|---|---|"]
    for level, it, minutes, steps in level_milestones(curves):
        lines.append(f"| {level} | {it} | {minutes:.1f} | {steps / 1e6:.1f} M |")
    return "\n".join(lines)


def plot(curves: dict[str, dict[int, float]], out: str | Path, title: str = "") -> None:
    """Reward, episode length, tracking errors and (where logged) the mean terrain level against the iteration, with
    training minutes on top."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    minutes = wall_clock_minutes(curves)
    panels = [("reward", "mean episode return"), ("episode_length", "mean episode length (steps)"),
              (("lin_vel_error", "ang_vel_error"), "tracking error")]
    if curves["terrain_level"]:
        panels.append(("terrain_level", "mean terrain level"))
    figure, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 3.6), constrained_layout=True)
    for axis, (names, label) in zip(axes, panels):
        for name in (names,) if isinstance(names, str) else names:
            points = sorted(curves[name].items())
            if points:
                axis.plot(*zip(*points), label=name.replace("_", " "))
        axis.set_xlabel("iteration")
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
        if not isinstance(names, str) and axis.lines:
            axis.legend()
        if minutes:
            top = axis.secondary_xaxis("top", functions=(_interpolator(minutes), _interpolator(minutes, inverse=True)))
            top.set_xlabel("training minutes")
    if title:
        figure.suptitle(title)
    figure.savefig(out, dpi=110)
    plt.close(figure)


def _interpolator(minutes: dict[int, float], inverse: bool = False):
    import numpy as np

    iterations = np.array(sorted(minutes), dtype=float)
    elapsed = np.array([minutes[int(it)] for it in iterations])
    source, target = (elapsed, iterations) if inverse else (iterations, elapsed)
    return lambda x: np.interp(x, source, target)


COMPARE_PANELS = [
    ("reward", "mean episode return"),
    ("episode_length", "mean episode length (steps)"),
    ("lin_vel_error", "lin vel error (m/s)"),
    ("ang_vel_error", "yaw rate error (rad/s)"),
    ("terrain_level", "mean terrain level"),
]
"""Panels of :func:`plot_compare`: a curve name of :data:`TAGS` and its axis label (absent curves are left out)."""


def parse_runs(specs: list[str]) -> dict[str, list[list[Path]]]:
    """``["barlow=a,b", "barlow=c", "ppo=d"]`` -> ``{"barlow": [[a, b], [c]], "ppo": [[d]]}``: per label, its seeds,
    each a chain of resumed run directories."""
    from tron1_env.utils.config import ConfigError

    runs: dict[str, list[list[Path]]] = {}
    for spec in specs:
        label, sep, dirs = spec.partition("=")
        chain = [Path(d) for d in dirs.split(",") if d]
        if not sep or not label or not chain:
            raise ConfigError(f"--run {spec}: give LABEL=RUN_DIR[,RESUMED_RUN_DIR...], e.g. "
                              f"barlow=logs/tron1_rough/<run>.")
        runs.setdefault(label, []).append(chain)
    return runs


def smoothed(points: dict[int, float], window: int) -> dict[int, float]:
    """Trailing mean over ``window`` logged iterations (1: unchanged)."""
    import numpy as np

    if window <= 1 or not points:
        return dict(points)
    iterations = sorted(points)
    values = np.cumsum([0.0] + [points[it] for it in iterations])
    lo = np.maximum(np.arange(1, len(iterations) + 1) - window, 0)
    means = (values[1:] - values[lo]) / (np.arange(1, len(iterations) + 1) - lo)
    return dict(zip(iterations, means.tolist()))


def seed_band(seeds: list[dict[int, float]]):
    """``(iterations, mean, low, high)`` over the iterations every seed logged (numpy arrays; all empty if none)."""
    import numpy as np

    common = sorted(set.intersection(*(set(s) for s in seeds))) if seeds else []
    if not common:
        return np.array([]), np.array([]), np.array([]), np.array([])
    values = np.array([[s[it] for it in common] for s in seeds])  # [seeds, iterations]
    return np.array(common), values.mean(axis=0), values.min(axis=0), values.max(axis=0)


def compare_curves(runs: dict[str, list[list[Path]]], smooth: int = 1) -> dict[str, dict[str, tuple]]:
    """``{label: {curve name: seed_band(...)}}`` of the runs of :func:`parse_runs`, each seed smoothed first."""
    out: dict[str, dict[str, tuple]] = {}
    for label, chains in runs.items():
        seeds = [read_curves(chain) for chain in chains]
        out[label] = {name: seed_band([smoothed(s[name], smooth) for s in seeds]) for name, _ in COMPARE_PANELS}
    return out


def plot_compare(bands: dict[str, dict[str, tuple]], out: str | Path, title: str = "") -> list[str]:
    """One panel per curve of :data:`COMPARE_PANELS` that some label has; one line (and seed band) per label.
    Returns the names of the panels drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(name, label) for name, label in COMPARE_PANELS if any(len(b[name][0]) for b in bands.values())]
    columns = min(3, len(panels))
    rows = -(-len(panels) // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(5 * columns, 3.4 * rows), constrained_layout=True,
                                squeeze=False)
    for axis, (name, ylabel) in zip(axes.flat, panels):
        for label, curves in bands.items():
            iterations, mean, low, high = curves[name]
            if not len(iterations):
                continue
            (line,) = axis.plot(iterations, mean, label=label)
            if (high > low).any():
                axis.fill_between(iterations, low, high, color=line.get_color(), alpha=0.2, linewidth=0)
        axis.set_xlabel("iteration")
        axis.set_ylabel(ylabel)
        axis.grid(alpha=0.3)
        axis.legend()
    for axis in list(axes.flat)[len(panels):]:
        axis.set_visible(False)
    if title:
        figure.suptitle(title)
    figure.savefig(out, dpi=110)
    plt.close(figure)
    return [name for name, _ in panels]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dirs", nargs="*", help="run directories of one run, in the order they were trained")
    parser.add_argument("--run", action="append", default=[], metavar="LABEL=DIR[,DIR...]",
                        help="compare runs: a label and its chain of resumed run directories (repeat a label for "
                        "several seeds)")
    parser.add_argument("--smooth", type=int, default=1, help="with --run: trailing mean over N iterations")
    parser.add_argument("--out", default="curves.png", help="PNG to write (default: curves.png)")
    parser.add_argument("--title", default="")
    args = parser.parse_args(argv)
    if bool(args.run_dirs) == bool(args.run):
        parser.error("give the run directories of one run, or --run LABEL=DIRS to compare runs (not both)")
    if args.run:
        from barlowwalk.cli import exit_on_config_error

        with exit_on_config_error():
            runs = parse_runs(args.run)
        bands = compare_curves(runs, args.smooth)
        plot_compare(bands, args.out, args.title)
        print(format_comparison(bands, {label: len(chains) for label, chains in runs.items()}))
        print(f"Wrote {args.out}")
        return
    curves = read_curves(args.run_dirs)
    plot(curves, args.out, args.title)
    minutes = wall_clock_minutes(curves)
    last = max(curves["reward"], default=None)
    if last is not None:
        print(f"{len(minutes)} iterations, last {last}: reward {curves['reward'][last]:.2f}, "
              f"episode length {curves['episode_length'].get(last, float('nan')):.1f}, "
              f"{minutes.get(last, float('nan')):.1f} training minutes. Wrote {args.out}")
    if curves["terrain_level"]:
        print(format_milestones(curves))


def format_comparison(bands: dict[str, dict[str, tuple]], seeds: dict[str, int]) -> str:
    """Markdown: per label, its seeds, the last common iteration and the curves' (seed-mean) values there."""
    names = [name for name, _ in COMPARE_PANELS]
    lines = ["| label | seeds | last iteration | " + " | ".join(n.replace("_", " ") for n in names) + " |",
             "|---" * (3 + len(names)) + "|"]
    for label, curves in bands.items():
        iterations = curves["reward"][0]
        values = [f"{curves[n][1][-1]:.3g}" if len(curves[n][0]) else "" for n in names]
        last = str(int(iterations[-1])) if len(iterations) else ""
        lines.append(f"| {label} | {seeds[label]} | {last} | " + " | ".join(values) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
