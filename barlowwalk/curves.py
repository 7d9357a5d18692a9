"""Training curves of a run, also one resumed across several run directories, as a table and a PNG.

    python -m barlowwalk.curves logs/tron1_flat/<run> [<resumed run> ...] --out curves.png

Reads the TensorBoard scalars rsl-rl writes every iteration. Runs are merged by iteration (a later run wins where
two overlap, as a resumed run continues the numbering). Wall-clock time is the sum of the iterations' collection
and learning times, so the pauses between resumed runs do not count.
"""

from __future__ import annotations

import argparse
from pathlib import Path

TAGS = {
    "reward": "Train/mean_reward",
    "episode_length": "Train/mean_episode_length",
    "lin_vel_error": "Metrics/lin_vel_error",
    "ang_vel_error": "Metrics/ang_vel_error",
    "collection_time": "Perf/collection_time",
    "learning_time": "Perf/learning_time",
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


def plot(curves: dict[str, dict[int, float]], out: str | Path, title: str = "") -> None:
    """Reward, episode length and tracking errors against the iteration, with training minutes on top."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    minutes = wall_clock_minutes(curves)
    panels = [("reward", "mean episode return"), ("episode_length", "mean episode length (steps)"),
              (("lin_vel_error", "ang_vel_error"), "tracking error")]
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


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dirs", nargs="+", help="run directories, in the order they were trained")
    parser.add_argument("--out", default="curves.png", help="PNG to write (default: curves.png)")
    parser.add_argument("--title", default="")
    args = parser.parse_args(argv)
    curves = read_curves(args.run_dirs)
    plot(curves, args.out, args.title)
    minutes = wall_clock_minutes(curves)
    last = max(curves["reward"], default=None)
    if last is not None:
        print(f"{len(minutes)} iterations, last {last}: reward {curves['reward'][last]:.2f}, "
              f"episode length {curves['episode_length'].get(last, float('nan')):.1f}, "
              f"{minutes.get(last, float('nan')):.1f} training minutes. Wrote {args.out}")


if __name__ == "__main__":
    main()
