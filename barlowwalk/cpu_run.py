"""The short run ``train.py`` makes on the CPU when the flags do not size it: the task and algo YAMLs are sized for a
GPU (4096 envs, 10,000 iterations: days on a laptop)."""

from __future__ import annotations

from barlowwalk.cli import CPU_NUM_ENVS, sets_key

CPU_MAX_ITERATIONS = 200
"""Iterations on the CPU when ``--max_iterations`` is not given (the algo YAMLs ask for a GPU run's 10,000)."""
CPU_RUN_SUMMARY = (
    "about 6 minutes on an idle 2-core machine (plus 1-2 minutes of kernel compilation the first time): the mean "
    "episode length rises from about 20 to 70 steps of 1000 as it learns to stay up, walking takes a GPU run"
)
"""What the CPU defaults give, measured on the 2-core development machine on 2026-12-16 (1.9 s per iteration; mean
reward 0.13 -> 2.8, episode length 23 -> 67 steps over the 200 iterations)."""
MEASURED_TASK = "tron1_flat"  # the task CPU_RUN_SUMMARY was measured on


def cpu_defaults(args, device: str, config) -> dict[str, int]:
    """The small run that replaces a task's GPU-sized defaults on the CPU: ``env.num_envs`` and
    ``train.max_iterations`` where neither the flag nor a ``--set`` gives them; nothing on a GPU or for a saved
    config (``--config``, ``--resume``), which keeps its own."""
    if device != "cpu" or config is not None:
        return {}
    defaults = {}
    if args.num_envs is None and not sets_key(args.set, "env.num_envs"):
        defaults["env.num_envs"] = CPU_NUM_ENVS
    if args.max_iterations is None and not sets_key(args.set, "train.max_iterations"):
        defaults["train.max_iterations"] = CPU_MAX_ITERATIONS
    return defaults


def cpu_defaults_message(defaults: dict[str, int], task: str) -> str:
    """One line that says what :func:`cpu_defaults` chose and, for the full default run of ``tron1_flat``, how long
    it takes and what it will show."""
    envs, iterations = defaults.get("env.num_envs"), defaults.get("train.max_iterations")
    if envs and iterations:
        summary = f", {CPU_RUN_SUMMARY}" if task == MEASURED_TASK else ""
        return (f"No GPU in use: a short CPU run of {envs} envs x {iterations} iterations{summary} "
                "(--num_envs N, --max_iterations N for others).")
    if envs:
        return f"Running on the CPU with {envs} envs (no GPU in use; --num_envs N for more)."
    return f"Running {iterations} iterations on the CPU (no GPU in use; --max_iterations N for others)."
