"""One readable console line per training iteration, from rsl-rl's own logger.

:class:`OneLineLogger` is rsl-rl's :class:`~rsl_rl.utils.logger.Logger` (TensorBoard scalars unchanged: rsl-rl's
standard ones, ``Episode_Reward/<term>``, ``Metrics/...``, ``Loss/<key>`` for every key the algorithm's
``update()`` returns, e.g. the Barlow statistics) whose multi-line console report is replaced by::

    [   12/1500] reward   13.52 | ep len  412.3 | 71,234 steps/s | ETA 1:02:11
"""

from __future__ import annotations

import contextlib
import datetime
import io
import statistics

from rsl_rl.utils.logger import Logger


class OneLineLogger(Logger):
    """rsl-rl's Logger with a one-line console report. It adds no state, so an existing ``Logger`` may be
    switched to it in place (``logger.__class__ = OneLineLogger``)."""

    def log(self, it: int, start_it: int, total_it: int, collect_time: float, learn_time: float, *args, **kwargs):
        """Write rsl-rl's scalars (its console block is swallowed), then print one line."""
        with contextlib.redirect_stdout(io.StringIO()):
            super().log(it, start_it, total_it, collect_time, learn_time, *args, **kwargs)
        if self.writer is None:
            return
        print(self.format_line(it, start_it, total_it, collect_time + learn_time), flush=True)

    def format_line(self, it: int, start_it: int, total_it: int, iteration_time: float) -> str:
        steps = self.cfg["num_steps_per_env"] * self.num_envs * self.gpu_world_size
        done = it + 1 - start_it
        eta = datetime.timedelta(seconds=round(self.tot_time / done * (total_it - it - 1)))
        # No episode has ended yet in the first iterations: "-".
        reward = f"{statistics.mean(self.rewbuffer):8.2f}" if self.rewbuffer else f"{'-':>8}"
        length = f"{statistics.mean(self.lenbuffer):6.1f}" if self.lenbuffer else f"{'-':>6}"
        width = len(str(total_it))
        return (
            f"[{it + 1:>{width}}/{total_it}] reward {reward} | ep len {length} | "
            f"{steps / iteration_time:9,.0f} steps/s | ETA {eta}"
        )
