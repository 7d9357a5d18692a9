"""``RunLogger``: rsl-rl's own logger, with one console line per iteration and no host sync per env step.

rsl-rl's :class:`~rsl_rl.utils.logger.Logger` finds the finished episodes of every env step with ``nonzero()`` and
copies their returns to the host, which stalls the GPU 24 times per iteration. :class:`RunLogger` keeps the last
``EPISODE_WINDOW`` finished episodes in ring buffers on the device and hands them to rsl-rl's ``rewbuffer`` /
``lenbuffer`` once per iteration, in :meth:`log`; what is written to TensorBoard is unchanged (rsl-rl's standard
scalars, ``Episode_Reward/<term>``, ``Metrics/...``, ``Loss/<key>`` for every key the algorithm's ``update()``
returns, e.g. the Barlow statistics). So that a resumed run's curves continue those of the run it resumes, the window
travels in checkpoints (:meth:`episode_window`), and when learning starts with randomized episode lengths (rsl-rl's
``init_at_random_ep_len``) the first episodes are not recorded, however they end.
The multi-line console report is replaced by one line per iteration, numbered like the checkpoints (the line
``[  12/1499]`` is the iteration that ``model_12.pt`` would hold; the last of a 1,500-iteration run is 1499)::

    [  12/1499] reward    13.52 | ep len  412.3 |    71,234 steps/s | ETA 1:02:11

The ETA leaves out the first iteration of each ``learn`` call, which compiles the simulator's kernels (about
100 s on a cold CPU cache; CUDA graph capture on a GPU): ``-`` until a second iteration has run.

Under ``torchrun`` (:mod:`barlowwalk.distributed`) only rank 0 has a writer, so only rank 0 logs, as in rsl-rl: the
episode statistics (reward, episode length, ``Episode_Reward/*``, ``Metrics/*``) and the losses are those of rank 0's
envs and mini-batches, not all-reduced (one rank's ``num_envs`` envs are a large sample of the same distribution), while
steps/s and total steps count every rank's steps (rank 0's times the world size).
"""

from __future__ import annotations

import contextlib
import datetime
import io
import statistics
from collections import deque

import torch
from rsl_rl.utils.logger import Logger

EPISODE_WINDOW = 100  # rsl-rl's: the console and TensorBoard show the mean of the last 100 finished episodes


class RunLogger(Logger):
    """rsl-rl's Logger with device-side episode statistics and a one-line console report. Its extra state is made
    on first use, so an existing ``Logger`` may be switched to it in place (``logger.__class__ = RunLogger``)."""

    _ended: torch.Tensor | None = None  # [] int64: episodes recorded so far (the ring's write position)
    _ended_returns: torch.Tensor  # [EPISODE_WINDOW + 1]; the extra slot absorbs the writes of unrecorded envs
    _ended_lengths: torch.Tensor  # [EPISODE_WINDOW + 1]
    _partial: torch.Tensor | None = None  # [N] bool: the env's current episode is not to be recorded

    def start_episodes(self, partial: bool) -> None:
        """Learning starts: with ``partial`` (episode lengths were randomized), each env's current episode is not
        recorded, however it ends."""
        self._make_buffers()
        self._partial = torch.full((self.num_envs,), partial, dtype=torch.bool, device=self.device)

    def episode_window(self) -> dict[str, torch.Tensor]:
        """The last finished episodes' returns and lengths (CPU tensors), for a checkpoint."""
        self._make_buffers()
        return {"ended": self._ended.cpu(), "returns": self._ended_returns.cpu(), "lengths": self._ended_lengths.cpu()}

    def load_episode_window(self, window: dict[str, torch.Tensor]) -> None:
        """Continue from :meth:`episode_window`'s result."""
        self._make_buffers()
        self._ended.copy_(window["ended"])
        self._ended_returns.copy_(window["returns"])
        self._ended_lengths.copy_(window["lengths"])

    def _make_buffers(self) -> None:
        if self._ended is None:
            self._ended = torch.zeros((), dtype=torch.long, device=self.device)
            self._ended_returns = torch.zeros(EPISODE_WINDOW + 1, device=self.device)
            self._ended_lengths = torch.zeros(EPISODE_WINDOW + 1, device=self.device)

    def process_env_step(self, rewards: torch.Tensor, dones: torch.Tensor, extras: dict,
                         intrinsic_rewards: torch.Tensor | None = None) -> None:
        """Accumulate the step's rewards [N] and record the episodes that ``dones`` [N] ended, on the device."""
        if self.writer is None or intrinsic_rewards is not None:  # RND's extra buffers: rsl-rl's own bookkeeping
            return super().process_env_step(rewards, dones, extras, intrinsic_rewards)
        if "episode" in extras:
            self.ep_extras.append(extras["episode"])
        elif "log" in extras:
            self.ep_extras.append(extras["log"])
        self._make_buffers()
        self.cur_reward_sum += rewards
        self.cur_episode_length += 1
        done = dones > 0
        # First episodes under randomized lengths are not recorded however they end: leaving out only the cut-short
        # time-outs would fill the window with falls for a while, a dip in every resumed curve.
        record = done if self._partial is None else done & ~self._partial
        # The k-th episode recorded goes to slot k mod EPISODE_WINDOW; the other envs write the spare slot.
        order = self._ended + torch.cumsum(record, 0) - 1
        slot = torch.where(record, order % EPISODE_WINDOW, EPISODE_WINDOW)
        self._ended_returns.scatter_(0, slot, self.cur_reward_sum)
        self._ended_lengths.scatter_(0, slot, self.cur_episode_length)
        self._ended += record.sum()
        if self._partial is not None:
            self._partial &= ~done
        self.cur_reward_sum.masked_fill_(done, 0.0)
        self.cur_episode_length.masked_fill_(done, 0.0)

    def log(self, it: int, start_it: int, total_it: int, collect_time: float, learn_time: float, *args, **kwargs):
        """Write rsl-rl's scalars (its console block is swallowed), then print one line."""
        if self.writer is None:  # not rank 0 of a torchrun run: nothing to log
            return
        ended = 0 if self._ended is None else int(self._ended)  # the one host sync per iteration
        if ended > 0:
            count = min(ended, EPISODE_WINDOW)
            self.rewbuffer = deque(self._ended_returns[:count].tolist(), maxlen=EPISODE_WINDOW)
            self.lenbuffer = deque(self._ended_lengths[:count].tolist(), maxlen=EPISODE_WINDOW)
        with contextlib.redirect_stdout(io.StringIO()):
            super().log(it, start_it, total_it, collect_time, learn_time, *args, **kwargs)
        if it == start_it:
            self._first_iteration_time = self.tot_time
        print(self.format_line(it, start_it, total_it, collect_time + learn_time), flush=True)

    _first_iteration_time = 0.0  # seconds of the first iteration of this learn() (kernel compilation)

    def format_line(self, it: int, start_it: int, total_it: int, iteration_time: float) -> str:
        steps = self.cfg["num_steps_per_env"] * self.num_envs * self.gpu_world_size
        timed = it - start_it  # iterations after the first
        if timed > 0:
            per_iteration = (self.tot_time - self._first_iteration_time) / timed
            eta = str(datetime.timedelta(seconds=round(per_iteration * (total_it - it - 1))))
        else:
            eta = "-" if total_it - it - 1 > 0 else "0:00:00"
        # No episode has ended yet in the first iterations: "-".
        reward = f"{statistics.mean(self.rewbuffer):8.2f}" if self.rewbuffer else f"{'-':>8}"
        length = f"{statistics.mean(self.lenbuffer):6.1f}" if self.lenbuffer else f"{'-':>6}"
        width = len(str(total_it - 1))
        return (
            f"[{it:>{width}}/{total_it - 1}] reward {reward} | ep len {length} | "
            f"{steps / iteration_time:9,.0f} steps/s | ETA {eta}"
        )
