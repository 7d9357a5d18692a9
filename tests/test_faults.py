"""Faults and bad input (issue 16): each gives a one-line error naming the value or file and the fix, checked before
anything is built or written, or a safe recovery. One test (or parametrised case) per row of the issue's table.

In process wherever that is enough (train.py's and play.py's ``main()`` themselves); two subprocesses, for a real
file-size limit (a full disk) and a process killed while saving. One small env and runner are shared.
"""

from __future__ import annotations

import contextlib
import os
import re
import resource
import signal
import stat
import subprocess
import sys
import threading
import time

import pytest
import torch

from barlowwalk import run_config
from barlowwalk.checkpoint import atomic_save, read_checkpoint
from barlowwalk.run_dir import find_run, new_run_dir
from barlowwalk.runner import BarlowRunner
from barlowwalk.train_config import train_dict
from barlowwalk.validate import check_writable_dir
from tron1_env.utils.config import ConfigError, load_yaml, save_yaml
from tron1_env.utils.files import remove_stale_temp_files
from repo_scripts import REPO, load_script

SMALL = ["--num_envs", "4", "--set", "train.num_steps_per_env=4"]
NOBODY = 65534


def script(name: str):
    """``train.py`` or ``play.py`` as a module, to call its ``main(argv)`` in process."""
    return load_script(f"{name}.py")


def fails_with(main, argv: list[str], capsys) -> str:
    """Run ``main(argv)``, which must exit with status 2 and one ``error:`` line: returns that line."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    err = capsys.readouterr().err
    assert exit_info.value.code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def no_env_build(monkeypatch):
    """A tripwire: the checks under test must fail before any env is built."""
    def build(*args, **kwargs):
        raise AssertionError("an env was built before the error")

    monkeypatch.setattr(BarlowRunner, "build", build)


@pytest.fixture(scope="module")
def barlow_run(tmp_path_factory):
    """A run directory with model_0.pt and model_1.pt of a 4-env barlow runner: ``(log_root, run_dir, runner)``."""
    log_root = tmp_path_factory.mktemp("logs")
    run = run_config.resolve(task="tron1_flat", algo="barlow",
                             sets=["train.num_steps_per_env=4"], flags={"env.num_envs": 4})
    runner = BarlowRunner.build(run, "cpu")
    run_dir = log_root / "tron1_flat" / "2026-01-01_00-00-00_barlow"
    run_dir.mkdir(parents=True)
    run.save(run_dir / "config.yaml")
    for it in (0, 1):
        runner.current_learning_iteration = it
        runner.save(str(run_dir / f"model_{it}.pt"))
    return log_root, run_dir, runner


# ------------------------------------------------------------------------------------------------------------
# A NaN action (one env, one step): reset and counted like a blow-up; nothing non-finite reaches the learner.
# ------------------------------------------------------------------------------------------------------------
def test_non_finite_actions_end_the_env_like_a_blow_up(barlow_run):
    env = barlow_run[2].env
    zeros = torch.zeros(env.num_envs, env.num_actions)
    for _ in range(3):
        env.step(zeros)
    actions = zeros.clone()
    actions[1, 2] = float("nan")
    actions[2, 0] = float("inf")
    obs, rewards, dones, extras = env.step(actions)
    assert dones.tolist() == [False, True, True, False]
    assert extras["episode"]["Sim/bad_actions"] == 2 and extras["episode"]["Sim/blowups"] == 2
    assert rewards[1] == 0 and rewards[2] == 0 and env.episode_length_buf[1] == 0
    for _ in range(6):  # longer than the 5-frame history
        assert torch.isfinite(env.sim.ctrl).all() and torch.isfinite(rewards).all()
        assert all(torch.isfinite(v).all() for v in obs.values())
        obs, rewards, dones, extras = env.step(zeros)
    assert extras["episode"]["Sim/bad_actions"] == 0


def test_a_nan_action_does_not_reach_the_learner(barlow_run, monkeypatch):
    runner = barlow_run[2]
    env, step = runner.env, runner.env.step
    calls = []

    def step_with_one_nan_action(actions):
        calls.append(1)
        if len(calls) == 2:
            actions = actions.clone()
            actions[0, 3] = float("nan")
        return step(actions)

    monkeypatch.setattr(env, "step", step_with_one_nan_action)
    runner.current_learning_iteration = 0
    runner.learn(2)  # the update after the NaN action, and one more rollout with the updated policy
    assert len(calls) == 8
    weights = runner.alg.save()
    assert all(torch.isfinite(v).all() for key in ("actor_state_dict", "critic_state_dict")
               for v in weights[key].values())


# ------------------------------------------------------------------------------------------------------------
# Values that cannot work: one line naming the key, the value and a valid setting, before anything is built.
# ------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("task", "sets", "flags", "message"),
    [
        ("tron1_flat", ["train.save_interval=0"], {}, "'train.save_interval' = 0 must be an integer >= 1"),
        ("tron1_flat", ["train.num_steps_per_env=0"], {}, "'train.num_steps_per_env' = 0 must be"),
        ("tron1_flat", [], {"env.num_envs": 0}, "'env.num_envs' = 0 must be an integer >= 1: e.g. --num_envs"),
        ("tron1_flat", [], {"env.num_envs": -1}, "'env.num_envs' = -1 must be"),
        ("tron1_flat", ["env.sim.dt=0"], {}, "'env.sim.dt' = 0.0 must be a finite number > 0"),
        ("tron1_flat", ["env.sim.decimation=0"], {}, "'env.sim.decimation' = 0 must be an integer >= 1"),
        ("tron1_flat", ["env.episode_length_s=-5"], {}, "'env.episode_length_s' = -5.0 must be"),
        ("tron1_flat", ["train.algorithm.learning_rate=.nan"], {}, "'train.algorithm.learning_rate' = nan must"),
        ("tron1_flat", ["train.algorithm.learning_rate=-1"], {}, "'train.algorithm.learning_rate' = -1.0 must"),
        ("tron1_flat", ["train.algorithm.learning_rate=.inf"], {}, "'train.algorithm.learning_rate' = inf must"),
        ("tron1_flat", [], {"train.max_iterations": 0}, "'train.max_iterations' = 0 must be an integer >= 1"),
        ("tron1_flat", ["env.rewards.weights.torques=.nan"], {}, "'env.rewards.weights.torques' is NaN"),
        ("tron1_rough", ["env.curriculum.terrain.max_init_level=-3"], {},
         "'env.curriculum.terrain.max_init_level' = -3 is not a level of the terrain: it must be within [0, 9]"),
        ("tron1_rough", ["env.curriculum.terrain.max_init_level=99"], {},  # was silently clamped
         "= 99 is not a level of the terrain: it must be within [0, 9] (env.terrain.num_levels = 10), "
         "e.g. --set env.curriculum.terrain.max_init_level=9."),
    ],
)
def test_values_that_cannot_work_are_named(task, sets, flags, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        run_config.resolve(task=task, sets=sets, flags=flags)


def test_every_rule_names_a_key_of_the_configs():
    """A misspelt key in validate.RULES would silently check nothing."""
    from barlowwalk.validate import RULES, _lookup, _MISSING

    trees = [run_config.resolve(task="tron1_rough", algo=algo).to_dict() for algo in ("barlow", "slr")]
    for key, _, _ in RULES:
        assert any(_lookup(tree, key) is not _MISSING for tree in trees), key


def test_training_refuses_empty_mini_batches():
    """Found on the way: with fewer envs than mini-batches a GRU model's update changed nothing (CPU, 2 envs)."""
    from barlowwalk.validate import check_training

    for algo, num_envs, steps, message in (
            ("barlow", 2, 24, "'train.algorithm.num_mini_batches' = 4 is more than the 2 envs (a recurrent model's"),
            ("mlp_history", 1, 2, "= 4 is more than the 2 env steps per iteration")):
        tree = run_config.resolve(algo=algo, sets=[f"train.num_steps_per_env={steps}"],
                                  flags={"env.num_envs": num_envs}).to_dict()
        with pytest.raises(ConfigError, match=re.escape(message)):
            check_training(tree)
    check_training(run_config.resolve(algo="mlp_history", flags={"env.num_envs": 1}).to_dict())  # 24 steps: enough
    check_training(run_config.resolve(algo="barlow", flags={"env.num_envs": 4}).to_dict())


def test_the_last_valid_values_pass():
    run = run_config.resolve(task="tron1_rough", sets=["env.curriculum.terrain.max_init_level=9",
                                                       "train.save_interval=1", "env.sim.decimation=1"])
    assert run.env.curriculum.terrain.max_init_level == 9


def test_train_refuses_a_bad_value_before_building_or_writing(tmp_path, capsys, no_env_build):
    log_root = tmp_path / "logs"
    line = fails_with(script("train").main, ["--log_root", str(log_root), *SMALL, "--set", "train.save_interval=0"],
                      capsys)
    assert "'train.save_interval' = 0" in line and "--set train.save_interval=50" in line
    assert not log_root.exists()


# ------------------------------------------------------------------------------------------------------------
# Config files: no train.algorithm, YAML syntax errors, a missing --config.
# ------------------------------------------------------------------------------------------------------------
def test_config_without_train_algorithm_is_refused(barlow_run, tmp_path):
    tree = load_yaml(barlow_run[1] / "config.yaml")
    del tree["train"]["algorithm"]
    path = tmp_path / "config.yaml"
    save_yaml(tree, path)
    with pytest.raises(ConfigError, match=re.escape(f"{path} has no train.algorithm (algo 'barlow'): copy the "
                                                    "section(s) from configs/algos/barlow.yaml")):
        run_config.resolve(config=path)


def test_yaml_syntax_error_names_the_file_and_line(tmp_path, capsys, no_env_build):
    path = tmp_path / "config.yaml"
    path.write_text("task: tron1_flat\nalgo: barlow\nenv:\n  num_envs: [8\ntrain: {}\n")
    line = fails_with(script("train").main, ["--config", str(path), "--log_root", str(tmp_path / "logs")], capsys)
    assert line.startswith(f"error: {path}, line 5: YAML syntax error (")


def test_missing_config_file_is_named(barlow_run, tmp_path, capsys, no_env_build):
    missing = tmp_path / "nowhere" / "config.yaml"
    for main, extra in ((script("train").main, ["--log_root", str(tmp_path / "logs")]),
                        (script("play").main, ["--policy", str(barlow_run[1] / "model_1.pt")])):
        line = fails_with(main, ["--config", str(missing), *extra], capsys)
        assert line == f"error: --config {missing}: no such file; give a run's config.yaml " \
                       "(logs/<task>/<run>/config.yaml)."


# ------------------------------------------------------------------------------------------------------------
# Checkpoints: truncated or garbage, another model class, --algo contradicting a checkpoint.
# ------------------------------------------------------------------------------------------------------------
@pytest.fixture
def broken_latest(barlow_run):
    """model_2.pt, a cut-off copy of model_1.pt, as the run's latest checkpoint (removed afterwards)."""
    run_dir = barlow_run[1]
    data = (run_dir / "model_1.pt").read_bytes()
    (run_dir / "model_2.pt").write_bytes(data[: len(data) // 2])
    yield run_dir / "model_2.pt"
    (run_dir / "model_2.pt").unlink()


def test_truncated_or_garbage_checkpoint_is_named_with_the_newest_that_loads(broken_latest, tmp_path):
    with pytest.raises(ConfigError) as err:
        read_checkpoint(broken_latest)
    message = str(err.value)
    assert message.startswith(f"{broken_latest} is not a readable checkpoint (")
    assert message.endswith(f"The newest checkpoint there that loads: {broken_latest.parent / 'model_1.pt'} "
                            "(--checkpoint 1).")
    assert "\n" not in message
    garbage = tmp_path / "model_7.pt"
    garbage.write_bytes(os.urandom(4096))
    with pytest.raises(ConfigError, match=re.escape(f"{garbage} is not a readable checkpoint (")):
        read_checkpoint(garbage)
    not_a_checkpoint = tmp_path / "policy.pt"
    torch.save({"weights": torch.zeros(2)}, not_a_checkpoint)
    with pytest.raises(ConfigError, match="no actor_state_dict: not a training checkpoint"):
        read_checkpoint(not_a_checkpoint)


def test_resume_and_play_name_a_broken_checkpoint(barlow_run, broken_latest, capsys, no_env_build):
    log_root, run_dir, _ = barlow_run
    common = ["--log_root", str(log_root), "--load_run", run_dir.name]
    for main, argv in ((script("train").main, ["--resume", *common]), (script("play").main, common)):
        line = fails_with(main, argv, capsys)
        assert f"{broken_latest} is not a readable checkpoint" in line and "(--checkpoint 1)" in line


def test_checkpoint_of_another_model_class_names_both_classes(barlow_run, tmp_path, capsys, no_env_build):
    log_root, run_dir, _ = barlow_run
    other = run_config.resolve(task="tron1_flat", algo="mlp_history", flags={"env.num_envs": 4})
    other.save(tmp_path / "mlp.yaml")
    checkpoint = run_dir / "model_1.pt"
    expected = (f"{checkpoint} holds a BarlowPPO algorithm, but the config builds a PPO: drop --config and --algo "
                "to use the checkpoint's own config")
    play = fails_with(script("play").main, ["--policy", str(checkpoint), "--config", str(tmp_path / "mlp.yaml")],
                      capsys)
    train = fails_with(script("train").main, ["--resume", "--log_root", str(log_root), "--load_run", run_dir.name,
                                              "--config", str(tmp_path / "mlp.yaml")], capsys)
    assert expected in play and expected in train


def test_weights_of_other_sizes_are_one_line(barlow_run):
    _, run_dir, runner = barlow_run
    smaller = run_config.resolve(task="tron1_flat", algo="barlow", sets=["train.actor.hidden_dims=[16]"],
                                 flags={"env.num_envs": 4})
    other = BarlowRunner(runner.env, train_dict(smaller.train), None, "cpu", smaller.to_dict())
    with pytest.raises(ConfigError) as err:
        other.load(str(run_dir / "model_1.pt"), load_cfg={"actor": True})
    assert str(err.value).startswith(f"{run_dir / 'model_1.pt'} does not fit the configured models (Error(s) in "
                                     "loading state_dict for BarlowActor:")
    assert "size mismatch" in str(err.value) and "\n" not in str(err.value)


def test_play_algo_mismatch_names_the_run_not_its_config_dict(barlow_run, capsys, no_env_build):
    line = fails_with(script("play").main, ["--policy", str(barlow_run[1] / "model_1.pt"), "--algo", "mlp_history"],
                      capsys)
    assert line == ("error: --algo mlp_history contradicts the checkpoint's config, which is a 'barlow' run: "
                    "drop --algo.")


# ------------------------------------------------------------------------------------------------------------
# Where a run writes: a full disk, a read-only or file-as-directory --log_root, export into a read-only run.
# ------------------------------------------------------------------------------------------------------------
def file_size_limit(limit: int):
    """For a child process: a file-size limit of ``limit`` bytes, a write past it fails (EFBIG) like a full disk."""
    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))
    return apply


@contextlib.contextmanager
def file_size_limit_here(limit: int):
    """The same limit in this process, for the duration of the block (then lifted again)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, handler)


def test_a_full_disk_keeps_the_previous_files_whole(tmp_path):
    """A real failing write (past a file-size limit) while overwriting a checkpoint and a config: both keep their
    previous content, the error names the file, and no temporary file is left."""
    torch.save({"w": torch.ones(10)}, tmp_path / "model_5.pt")
    save_yaml({"task": "tron1_flat"}, tmp_path / "config.yaml")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    for name, write in (("model_5.pt", lambda path: atomic_save({"w": torch.zeros(100_000)}, path)),
                        ("config.yaml", lambda path: save_yaml({"task": "x" * 100_000}, path))):
        with file_size_limit_here(50_000), pytest.raises(OSError) as err:
            write(tmp_path / name)
        assert str(err.value) == f"[Errno 27] File too large: '{tmp_path / name}'"
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_training_on_a_full_disk_stops_with_one_message(tmp_path):
    """train.py under a file-size limit that config.yaml fits and a checkpoint does not."""
    log_root = tmp_path / "logs"
    proc = subprocess.run([sys.executable, str(REPO / "train.py"), "--log_root", str(log_root), *SMALL,
                           "--max_iterations", "1"], cwd=REPO, capture_output=True, text=True, timeout=900,
                          preexec_fn=file_size_limit(500_000))  # a checkpoint: 1.4 MB
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    assert "Training stopped at iteration 0 by OSError: [Errno 27] File too large:" in proc.stderr
    assert "holds no checkpoint with finite weights: nothing to resume." in proc.stderr
    (run_dir,) = (log_root / "tron1_flat").iterdir()
    assert load_yaml(run_dir / "config.yaml")["env"]["num_envs"] == 4  # whole
    assert not list(run_dir.glob(".*.tmp")) and not list(run_dir.glob("model_*.pt"))


@contextlib.contextmanager
def unprivileged():
    """Act as an ordinary user (root writes into read-only directories): the effective uid of ``nobody``."""
    if os.geteuid() != 0:
        yield
        return
    groups, gid = os.getgroups(), os.getegid()
    os.setgroups([])
    os.setegid(NOBODY)
    os.seteuid(NOBODY)
    try:
        yield
    finally:
        os.seteuid(0)
        os.setegid(gid)
        os.setgroups(groups)


@pytest.fixture
def read_only_dir(tmp_path_factory):
    """A directory nobody (and, as ``nobody``, root) may write into, inside one everybody may enter."""
    base = tmp_path_factory.mktemp("ro")
    if os.geteuid() == 0:  # let nobody in: pytest's temporary directories are 0700
        base.chmod(0o777)
        for parent in base.parents:
            if parent.stat().st_mode & 0o005 != 0o005:
                parent.chmod(stat.S_IMODE(parent.stat().st_mode) | 0o005)
    (base / "run").mkdir()
    (base / "run").chmod(0o555)
    yield base / "run"
    (base / "run").chmod(0o755)


def test_unwritable_places_are_named_before_any_work(read_only_dir, tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    with pytest.raises(ConfigError, match=re.escape(f"--log_root {a_file}/logs: {a_file} is a file, not a directory; "
                                                    "choose another --log_root.")):
        check_writable_dir(a_file / "logs", "--log_root")
    with unprivileged():
        with pytest.raises(ConfigError, match=re.escape(f"--export_dir {read_only_dir}/exported: cannot write in "
                                                        f"{read_only_dir} (Permission denied)")):
            check_writable_dir(read_only_dir / "exported", "--export_dir")
        check_writable_dir(read_only_dir.parent / "new" / "logs", "--log_root")  # its parent is writable
    assert list(read_only_dir.iterdir()) == [] and not (read_only_dir.parent / "new").exists()


def test_train_and_play_refuse_unwritable_places_before_building(barlow_run, tmp_path, capsys, no_env_build):
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    line = fails_with(script("train").main, ["--log_root", str(a_file), *SMALL], capsys)
    assert line == f"error: --log_root {a_file}/tron1_flat: {a_file} is a file, not a directory; choose another " \
                   "--log_root."
    line = fails_with(script("play").main, ["--policy", str(barlow_run[1] / "model_1.pt"),
                                            "--export_dir", str(a_file / "exported")], capsys)
    assert f"--export_dir {a_file}/exported: {a_file} is a file" in line


# ------------------------------------------------------------------------------------------------------------
# Killed while saving: stale temporary files; many runs started at once.
# ------------------------------------------------------------------------------------------------------------
def test_temp_files_of_killed_writers_are_removed_and_live_ones_kept(tmp_path):
    run_dir = tmp_path / "tron1_flat" / "run"
    run_dir.mkdir(parents=True)
    killed = subprocess.run(  # a writer killed by SIGKILL in the middle of its temporary file
        [sys.executable, "-c", "import os, signal\nf = open(f'.model_3.pt.{os.getpid()}.tmp', 'wb')\n"
         "f.write(b'half a checkpoint')\nf.flush()\nos.kill(os.getpid(), signal.SIGKILL)"], cwd=run_dir)
    assert killed.returncode == -signal.SIGKILL
    (dead,) = run_dir.glob(".model_3.pt.*.tmp")
    live = run_dir / f".model_4.pt.{os.getpid()}.tmp"  # this process is writing it now
    live.write_bytes(b"")
    reused = run_dir / f".config.yaml.{os.getpid()}.tmp"  # this pid's earlier owner, before this process started
    reused.write_bytes(b"")
    os.utime(reused, (time.time() - 86400 * 365, time.time() - 86400 * 365))
    other = run_dir / ".notes.tmp"
    other.write_text("not ours")
    assert sorted(remove_stale_temp_files(tmp_path / "tron1_flat")) == sorted([dead, reused])
    assert sorted(p.name for p in run_dir.iterdir()) == sorted([live.name, other.name])


def test_run_directories_stay_unique_under_many_concurrent_starts(tmp_path):
    starts = 24
    barrier = threading.Barrier(starts)
    made = []

    def start():
        barrier.wait()
        made.append(new_run_dir(tmp_path, "tron1_flat", "same"))

    threads = [threading.Thread(target=start) for _ in range(starts)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(made) == starts and len(set(made)) == starts and all(p.is_dir() for p in made)
    assert all(p.name.endswith("_same") for p in made)
    (made[0] / "model_0.pt").touch()
    assert find_run(tmp_path, "tron1_flat", "same") == made[0]


# ------------------------------------------------------------------------------------------------------------
# An exception during training: the last finite weights are saved and the --resume command printed.
# ------------------------------------------------------------------------------------------------------------
FAULTY_TASKS = '''
import torch

import tron1_env
from tron1_env import EnvCfg, LeggedRobot


class FailingTask(LeggedRobot):
    """Raises at its fail_at-th step."""

    fail_at = None
    steps = 0

    def step(self, actions):
        FailingTask.steps += 1
        if FailingTask.steps == FailingTask.fail_at:
            raise RuntimeError("a fault in the task")
        return super().step(actions)


class NaNTask(LeggedRobot):
    """A buggy task: from its nan_from-th step on, env 0 observes NaN."""

    nan_from = 6
    steps = 0

    def _compute_observations(self, reset):
        obs = super()._compute_observations(reset)
        NaNTask.steps += 1
        if NaNTask.steps > NaNTask.nan_from:
            obs["policy"][0] = float("nan")
        return obs


tron1_env.register("tron1_failing", FailingTask, EnvCfg, tron1_env.TASKS["tron1_flat"].config_file)
tron1_env.register("tron1_nan", NaNTask, EnvCfg, tron1_env.TASKS["tron1_flat"].config_file)
'''


@pytest.fixture
def faulty_tasks(tmp_path, monkeypatch):
    import tron1_env

    (tmp_path / "faulty_tasks.py").write_text(FAULTY_TASKS)
    monkeypatch.syspath_prepend(str(tmp_path))
    import faulty_tasks

    yield faulty_tasks
    for name in ("tron1_failing", "tron1_nan"):
        tron1_env.TASKS.pop(name, None)
    sys.modules.pop("faulty_tasks", None)


def test_an_exception_during_training_saves_the_last_iteration_and_resume_continues(
        faulty_tasks, tmp_path, capsys):
    log_root = tmp_path / "logs"
    faulty_tasks.FailingTask.fail_at = 10  # in iteration 2 (4 steps each)
    train = script("train").main
    with pytest.raises(RuntimeError, match="a fault in the task"):
        train(["--task", "tron1_failing", "--import", "faulty_tasks", "--log_root", str(log_root), *SMALL,
               "--max_iterations", "3", "--set", "train.save_interval=100"])
    (run_dir,) = (log_root / "tron1_failing").iterdir()
    err = capsys.readouterr().err
    assert "Training stopped at iteration 1 by RuntimeError: a fault in the task" in err
    assert f"Saved {run_dir / 'model_1.pt'}." in err
    assert f"Continue with: python train.py --resume --load_run {run_dir} --checkpoint 1" in err

    (run_dir / f".model_9.pt.{2**22 + 1}.tmp").write_bytes(b"")  # left by a killed run (no such pid)
    faulty_tasks.FailingTask.fail_at = None
    train(["--resume", "--load_run", str(run_dir), "--log_root", str(log_root), "--max_iterations", "1"])
    out = capsys.readouterr().out
    assert f"Removed {run_dir}/.model_9.pt.{2**22 + 1}.tmp" in out
    assert "at iteration 2," in out and "[2/2]" in out  # console iterations are numbered like checkpoints


def test_an_exception_with_non_finite_weights_saves_nothing_and_names_the_last_checkpoint(
        faulty_tasks, tmp_path, capsys):
    log_root = tmp_path / "logs"
    with pytest.raises(Exception):
        script("train").main(["--task", "tron1_nan", "--import", "faulty_tasks", "--log_root", str(log_root),
                              *SMALL, "--max_iterations", "6", "--set", "train.save_interval=1"])
    (run_dir,) = (log_root / "tron1_nan").iterdir()
    err = capsys.readouterr().err
    assert "The weights hold NaN/inf: not saved." in err
    assert f"Continue with: python train.py --resume --load_run {run_dir} --checkpoint 0" in err
    assert sorted(p.name for p in run_dir.glob("model_*.pt")) == ["model_0.pt"]
