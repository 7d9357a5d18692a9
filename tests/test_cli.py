"""End to end through the real command line: ``train.py`` and ``play.py`` as subprocesses, on the CPU.

Subprocesses (each pays Python + warp start-up): train, resume, play (+ export, + video when the machine can render),
a bad ``--set``, chunks of scripts/train_in_chunks.sh and a detached one (scripts/train_detached.sh). The rest are
in-process checks of the same config machinery.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from barlowwalk.run_dir import CHECKPOINT, checkpoints
from repo_scripts import REPO, load_script

# 0.4 s episodes: the second episode of every env (the first, cut short at random, is not logged) ends in 2 iterations.
TRAIN_ARGS = ["--task", "tron1_flat", "--num_envs", "8", "--max_iterations", "2", "--set", "train.save_interval=1",
              "--set", "env.episode_length_s=0.4"]


def run_cli(script: str, *args: str, expect_ok: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        [sys.executable, str(REPO / script), *args], cwd=REPO, capture_output=True, text=True, timeout=900
    )
    if expect_ok and proc.returncode != 0:
        pytest.fail(f"{script} {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}")
    return proc


def can_render_video() -> bool:
    from barlowwalk.video import offscreen_backend

    return offscreen_backend() is not None and importlib.util.find_spec("imageio_ffmpeg") is not None


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """One 2-iteration training run: ``(log_root, run_dir, completed process)``."""
    log_root = tmp_path_factory.mktemp("logs")
    proc = run_cli("train.py", *TRAIN_ARGS, "--log_root", str(log_root), "--run_name", "first")
    (run_dir,) = (log_root / "tron1_flat").iterdir()
    return log_root, run_dir, proc


def scalar_tags(run_dir: Path) -> set[str]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir))
    acc.Reload()
    return set(acc.Tags()["scalars"])


def test_train_writes_run_directory(trained):
    _, run_dir, proc = trained
    assert re.fullmatch(r"\d{4}-\d\d-\d\d_\d\d-\d\d-\d\d_first", run_dir.name)
    assert (run_dir / "model_0.pt").is_file() and (run_dir / "model_1.pt").is_file()
    assert not list(run_dir.glob(".*tmp")), "no temporary checkpoint left behind"
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert set(saved) == {"task", "algo", "imports", "env", "train"}
    assert saved["task"] == "tron1_flat" and saved["algo"] == "barlow" and saved["env"]["num_envs"] == 8
    # One line per iteration: iteration, reward, episode length, steps/s, ETA.
    lines = [line for line in proc.stdout.splitlines() if re.match(r"\[\d/1\]", line)]  # numbered as saved
    assert len(lines) == 2 and all("steps/s" in line and "ETA" in line for line in lines)
    tags = scalar_tags(run_dir)
    for tag in ("Train/mean_reward", "Loss/learning_rate", "Loss/barlow", "Loss/barlow_on_diag",
                "Loss/barlow_off_diag", "Metrics/lin_vel_error", "Metrics/ang_vel_error",
                "Episode_Reward/tracking_lin_vel"):
        assert tag in tags


def test_saved_config_reproduces_the_run(trained):
    from barlowwalk import run_config
    from barlowwalk.checkpoint import read_checkpoint, saved_run_config

    _, run_dir, _ = trained
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert run_config.resolve(config=run_dir / "config.yaml").to_dict() == saved
    assert saved_run_config(read_checkpoint(run_dir / "model_1.pt")) == saved


def test_resume_continues_iterations_and_learning_rate(trained):
    from barlowwalk.checkpoint import read_checkpoint

    log_root, first_run, _ = trained
    proc = run_cli("train.py", "--resume", "--log_root", str(log_root), "--load_run", "first",
                   "--num_envs", "8", "--max_iterations", "1", "--run_name", "resumed")
    last = read_checkpoint(first_run / "model_1.pt")
    assert set(last["infos"]["episode_window"]) == {"ended", "returns", "lengths"}  # resumed curves continue
    lr = last["optimizer_state_dict"]["param_groups"][0]["lr"]
    assert f"at iteration 2, learning rate {lr:.6g}." in proc.stdout
    (resumed,) = (log_root / "tron1_flat").glob("*_resumed")
    assert (resumed / "model_2.pt").is_file() and read_checkpoint(resumed / "model_2.pt")["iter"] == 2
    assert "[2/2]" in proc.stdout


def test_ctrl_c_saves_and_prints_a_command_that_resumes(tmp_path):
    """SIGINT after the first iteration: the last completed iteration is saved and the printed command, pasted,
    finds that checkpoint (its --log_root is not the default) and asks for the iterations that were left."""
    import shlex
    import signal

    train = importlib.import_module("train")
    from barlowwalk.cli import train_parser

    log_root = tmp_path / "my logs"  # a space: the command must quote it
    proc = subprocess.Popen([sys.executable, str(REPO / "train.py"), "--num_envs", "4", "--max_iterations", "1000",
                             "--log_root", str(log_root), "--set", "train.save_interval=1000"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in proc.stdout:
        lines.append(line)
        if line.startswith("[") and "ETA" in line:
            proc.send_signal(signal.SIGINT)
            break
    out = "".join(lines) + proc.communicate(timeout=300)[0]
    assert proc.returncode == 130, out
    command = out.strip().splitlines()[-1].strip()
    words = shlex.split(command)
    assert words[:3] == ["python", "train.py", "--resume"]
    args = train_parser().parse_args(words[2:])
    assert Path(args.log_root) == log_root and args.device is None
    config, checkpoint = train.resume_source(args)
    saved = int(checkpoint.stem.split("_")[1])
    assert f"saved {checkpoint}" in out and args.max_iterations == 1000 - saved - 1
    assert config == checkpoint.parent / "config.yaml"


def test_init_from_starts_a_new_run_from_a_checkpoints_weights(trained):
    import torch

    from barlowwalk.checkpoint import read_checkpoint

    log_root, first_run, _ = trained
    source = first_run / "model_1.pt"
    proc = run_cli("train.py", "--task", "tron1_flat", "--num_envs", "8", "--max_iterations", "1", "--log_root",
                   str(log_root), "--run_name", "initialised", "--init_from", str(source))
    assert f"Initialised from the weights of {source}." in proc.stdout
    (run_dir,) = (log_root / "tron1_flat").glob("*_initialised")
    new, old = read_checkpoint(run_dir / "model_0.pt"), read_checkpoint(source)  # the count starts again at 0
    for key, value in old["actor_state_dict"].items():  # one update (20 Adam steps) away from the source's
        assert (new["actor_state_dict"][key] - value).abs().max() < 0.05, key
    refused = run_cli("train.py", "--resume", "--init_from", str(source), "--log_root", str(log_root),
                      expect_ok=False)
    assert refused.returncode != 0 and "use one of them" in refused.stderr


def test_play_prints_metrics_exports_and_onnx_matches_torch(trained):
    import onnxruntime

    from barlowwalk import run_config
    from barlowwalk.runner import BarlowRunner

    log_root, run_dir, _ = trained
    video = log_root / "play.mp4"
    extra = ["--video", str(video)] if can_render_video() else []
    proc = run_cli("play.py", "--task", "tron1_flat", "--log_root", str(log_root), "--load_run", run_dir.name,
                   "--num_envs", "4", "--num_steps", "20", *extra)
    for label in ("episode length", "lin vel error", "yaw rate error", "falls", "distance"):
        assert label in proc.stdout
    assert "model_1.pt" in proc.stdout  # the latest checkpoint of that run
    if extra:
        assert video.stat().st_size > 0 and "(20 frames)" in proc.stdout
    onnx_path = run_dir / "exported" / "policy.onnx"
    assert onnx_path.is_file() and (run_dir / "exported" / "policy.pt").is_file()

    # The exported ONNX graph, run by ONNX Runtime, against the checkpoint's torch actor on real observations.
    run = run_config.resolve(config=run_dir / "config.yaml", flags={"env.num_envs": 3})
    runner = BarlowRunner.build(run, "cpu")
    runner.load(str(run_dir / "model_1.pt"), load_cfg={"actor": True})
    actor = runner.get_inference_policy("cpu")
    obs = runner.env.get_observations()
    session = onnxruntime.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    feeds = {"policy": obs["policy"].numpy(), "history": obs["history"].numpy(),
             "h_in": np.zeros([1, 3, 64], np.float32)}
    onnx_actions = session.run(["actions"], feeds)[0]
    with torch.inference_mode():
        torch_actions = actor(obs).numpy()
    np.testing.assert_allclose(onnx_actions, torch_actions, atol=1e-5)


def test_bad_set_key_fails_naming_the_key_and_writes_nothing(tmp_path):
    proc = run_cli("train.py", "--log_root", str(tmp_path / "logs"), "--max_iterations", "1",
                   "--set", "env.rewards.wieghts.torques=0", expect_ok=False)
    assert proc.returncode == 2
    assert "env.rewards.wieghts" in proc.stderr and "'weights'" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "logs").exists()


# ------------------------------------------------------------------------------------------------------------
# In process: the config tree, its errors, evaluate(), the README.
# ------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"task": "tron1_flt"}, "Unknown task 'tron1_flt'. Did you mean 'tron1_flat'"),
        ({"algo": "barlw"}, "Unknown algo 'barlw'. Did you mean 'barlow'"),
        ({"sets": ["train.num_step_per_env=8"]}, "'train.num_step_per_env'. Did you mean 'num_steps_per_env'"),
        ({"sets": ["train.algorithm.learnig_rate=1e-3"]}, "'train.algorithm.learnig_rate' for BarlowPPO"),
        ({"sets": ["train.actor.hiden_dims=[8]"]}, "Did you mean 'hidden_dims'"),
        ({"sets": ["train.algorithm.gamma=fast"]}, "'train.algorithm.gamma' must be a number"),
        ({"sets": ["train.algorithm.update_mode=grap"]}, "Did you mean 'graph'? Valid choices: auto, graph, rollout,"),
        ({"sets": ["rewards.weights.torques=0"]}, "must start with 'env.' or 'train.'"),
        ({"sets": ["env.sim.compile_torch=gpu"]},
         "'env.sim.compile_torch' = 'gpu' is not allowed. Valid choices: cuda."),
    ],
)
def test_config_errors_name_the_key_and_the_closest_choices(kwargs, message):
    from tron1_env.utils.config import ConfigError

    from barlowwalk import run_config

    with pytest.raises(ConfigError, match=re.escape(message)):
        run_config.resolve(**kwargs)


def test_a_list_without_brackets_gets_one_error_that_shows_the_fix():
    from tron1_env.utils.config import ConfigError

    from barlowwalk import run_config

    with pytest.raises(ConfigError) as err:
        run_config.resolve(sets=["train.actor.hidden_dims=64,32"])
    assert str(err.value) == "'train.actor.hidden_dims' must be a list, got '64,32': write it in brackets, e.g. [64,32]."


@pytest.mark.parametrize("value", ["0", "-5", "inf", "nan", "ten"])
def test_a_bad_time_limit_is_refused_naming_the_flag(value, capsys):
    from barlowwalk.cli import train_parser

    with pytest.raises(SystemExit) as exit_info:
        train_parser().parse_args(["--time_limit", value])
    assert exit_info.value.code == 2
    assert f"argument --time_limit: '{value}' is not a number of seconds above 0" in capsys.readouterr().err
    assert train_parser().parse_args(["--time_limit", "400"]).time_limit == 400.0


def test_cpu_run_defaults_give_way_to_flags_sets_and_saved_configs():
    from barlowwalk import cpu_run
    from barlowwalk.cli import train_parser

    def defaults(*argv, device="cpu", config=None):
        return cpu_run.cpu_defaults(train_parser().parse_args(list(argv)), device, config)

    assert defaults() == {"env.num_envs": 64, "train.max_iterations": 200}
    assert "about 6 minutes" in cpu_run.cpu_defaults_message(defaults(), "tron1_flat")
    assert defaults("--max_iterations", "5") == {"env.num_envs": 64}
    assert defaults("--set", "train.max_iterations=5", "--num_envs", "8") == {}
    assert defaults(device="cuda:0") == {} and defaults(config="run/config.yaml") == {}


def test_set_scheme_and_algo_env_overrides():
    from barlowwalk import run_config
    from barlowwalk.train_config import list_algos

    assert {"barlow", "ppo_no_barlow", "mlp_history", "slr"} <= set(list_algos())
    run = run_config.resolve(algo="slr", sets=[
        "env.rewards.weights.torques=0", "train.algorithm.learning_rate=1e-3",
        "train.actor.distribution_cfg.init_std=0.5",
    ])
    assert run.env.observations.slr_history  # the slr YAML's env_overrides
    assert run.env.rewards.weights["torques"] == 0.0 and "tracking_lin_vel" in run.env.rewards.weights
    assert run.train.algorithm["learning_rate"] == 1e-3
    assert run.train.actor["distribution_cfg"] == {**run_config.from_yamls("tron1_flat", "slr").train.actor[
        "distribution_cfg"], "init_std": 0.5}


def test_evaluate_metrics_under_a_fixed_command():
    import tron1_env

    from barlowwalk.evaluate import command_overrides, evaluate

    command = [0.4, 0.0, 0.2]
    env = tron1_env.make("tron1_flat", num_envs=4, device="cpu", **command_overrides(command))
    metrics = evaluate(env, lambda obs: torch.zeros(env.num_envs, env.num_actions), 12, command)
    assert metrics["num_envs"] == 4 and metrics["num_steps"] == 12
    assert 0.0 < metrics["episode_length_steps"] <= 12 and metrics["falls"] >= 0
    # relative to the episode's maximum (20 s at 50 Hz), not to the 12 steps run
    assert metrics["max_episode_length"] == 1000
    assert metrics["episode_length"] == pytest.approx(metrics["episode_length_steps"] / 1000)
    assert metrics["lin_vel_error"] > 0.0 and metrics["yaw_rate_error"] >= 0.0 and metrics["distance"] >= 0.0
    with pytest.raises(ValueError, match="command_overrides"):
        evaluate(env, lambda obs: torch.zeros(4, env.num_actions), 1, [1.0, 0.0, 0.0])


def readme_examples() -> dict[str, str]:
    """The files README.md shows under ``<!-- example: NAME -->`` markers."""
    text = (REPO / "README.md").read_text()
    return dict(re.findall(r"<!-- example: (\S+) -->\s*```\w*\n(.*?)```", text, flags=re.S))


def test_readme_custom_task_example(tmp_path, monkeypatch):
    import tron1_env

    from barlowwalk import run_config

    examples = readme_examples()
    assert {"my_tasks.py", "tron1_forward.yaml"} <= set(examples)
    for name, text in examples.items():
        (tmp_path / name).write_text(text)
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        run = run_config.resolve(task="tron1_forward", imports=["my_tasks"], flags={"env.num_envs": 2})
        assert run.env.rewards.weights["forward_speed"] == 0.5
        assert "tracking_lin_vel" in run.env.rewards.weights  # the YAML adds a term, the others stay
        env = tron1_env.make(run.task, cfg=run.env, device="cpu")
        _, _, _, extras = env.step(torch.zeros(2, env.num_actions))
        assert "Episode_Reward/forward_speed" in extras["episode"]
    finally:
        tron1_env.TASKS.pop("tron1_forward", None)
        sys.modules.pop("my_tasks", None)


def test_readme_quick_start_is_what_ci_runs():
    ci = (REPO / ".ci" / "run").read_text()
    readme = (REPO / "README.md").read_text()
    commands = [line for line in ci.splitlines() if line.startswith("python3 -m venv")]
    assert commands, ".ci/run must run the README's quick-start command"
    for command in commands:
        assert command in readme


def test_play_policy_file_outside_a_run_directory(trained, tmp_path, capsys):
    """``play.py --policy FILE.pt`` (in process: play's main() itself), from a checkpoint copied out of its run."""
    import shutil

    _, run_dir, _ = trained
    policy = tmp_path / "policies" / "walker.pt"
    policy.parent.mkdir()
    shutil.copy(run_dir / "model_1.pt", policy)
    play = load_script("play.py")
    play.main(["--policy", str(policy), "--num_envs", "2", "--num_steps", "5", "--command", "0.3", "0", "0"])
    out = capsys.readouterr().out
    assert "Evaluation: 2 envs x 5 steps" in out and "distance" in out
    assert (policy.parent / "exported" / "policy.onnx").is_file()
    # Another policy beside it exports to its own folder: the first export stays.
    other = policy.parent / "runner.pt"
    shutil.copy(run_dir / "model_1.pt", other)
    play.main(["--policy", str(other), "--num_envs", "2", "--num_steps", "5"])
    assert f"{policy.parent / 'exported_runner'}" in capsys.readouterr().out
    assert json.loads((policy.parent / "exported" / "policy.json").read_text())["source_checkpoint"] == str(policy)
    assert (policy.parent / "exported_runner" / "policy.onnx").is_file()


def test_train_in_chunks_starts_from_a_checkpoint_file(trained, tmp_path):
    """A fresh machine with only a committed checkpoint (no run directory): START_FROM resumes it, with the config
    the file holds, at the iteration after its own. A chunk of 1 s stops after its first iteration (the start takes
    longer), saves it and exits 0 (train.py --time_limit)."""
    _, first_run, _ = trained
    policy = tmp_path / "policies" / "tron1_flat_barlow.pt"
    policy.parent.mkdir()
    shutil.copy(first_run / "model_1.pt", policy)
    chunk = [str(REPO / "scripts" / "train_in_chunks.sh"), "1", str(tmp_path / "runs"), "--max_iterations", "5"]
    proc = subprocess.run(chunk, cwd=tmp_path, capture_output=True, text=True, timeout=900,
                          env={**os.environ, "START_FROM": str(policy)})
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"Resuming {policy} at iteration 2," in proc.stdout
    (run,) = (tmp_path / "runs" / "tron1_flat").iterdir()
    assert f"Time limit of 1 s reached: saved {run / 'model_2.pt'}. To continue (4 iterations left)" in proc.stdout
    assert sorted(p.name for p in run.glob("model_*.pt")) == ["model_2.pt"]
    assert yaml.safe_load((run / "config.yaml").read_text())["env"]["num_envs"] == 8
    usage = subprocess.run([*chunk[:1], "0.5", *chunk[2:]], cwd=tmp_path, capture_output=True, text=True)
    assert usage.returncode == 2 and "SECONDS: a whole number above 0, got '0.5'" in usage.stderr


def test_train_in_chunks_starts_a_new_run_from_init_from_weights(trained, tmp_path):
    """INIT_FROM: the first chunk starts a new run from a checkpoint's weights (iteration 0); the next one resumes
    that run, not the checkpoint."""
    _, first_run, _ = trained
    chunk = [str(REPO / "scripts" / "train_in_chunks.sh"), "600", str(tmp_path / "runs"), *TRAIN_ARGS[:4],
             "--max_iterations", "1"]
    env = {**os.environ, "INIT_FROM": str(first_run / "model_1.pt")}
    outputs = [subprocess.run(chunk, cwd=tmp_path, capture_output=True, text=True, timeout=900, env=env)
               for _ in range(2)]
    assert [p.returncode for p in outputs] == [0, 0], outputs[-1].stderr[-3000:]
    assert "Initialised from the weights of" in outputs[0].stdout and "Resuming" not in outputs[0].stdout
    assert "Initialised" not in outputs[1].stdout and "at iteration 1," in outputs[1].stdout
    assert len(list((tmp_path / "runs" / "tron1_flat").iterdir())) == 2


def test_train_in_chunks_resumes_the_newest_run(tmp_path):
    from barlowwalk.curves import read_curves

    # LOG_ROOT, COPY_TO and PACK_TO relative to the caller's directory (the chunks train from the repository root)
    chunk = [str(REPO / "scripts" / "train_in_chunks.sh"), "600", "chunks", "--task", "tron1_flat",
             "--num_envs", "8", "--max_iterations", "1"]
    copies, pack = tmp_path / "out", tmp_path / "packed" / "arm.tgz"
    outputs = [subprocess.run(chunk, cwd=tmp_path, capture_output=True, text=True, timeout=900,
                              env={**os.environ, "COPY_TO": "out", "PACK_TO": "packed/arm.tgz"}) for _ in range(2)]
    assert [p.returncode for p in outputs] == [0, 0], outputs[-1].stderr[-3000:]
    assert "Resuming" not in outputs[0].stdout and "at iteration 1," in outputs[1].stdout
    runs = sorted((tmp_path / "chunks" / "tron1_flat").iterdir())
    assert len(runs) == 2
    copied = sorted(p.name for p in copies.iterdir())  # each chunk's newest checkpoint: model_0, then model_1
    assert {"config.yaml", "model_0.pt", "model_1.pt"} <= set(copied)
    assert sum(n.startswith("events.") for n in copied) == 2
    assert (copies / "model_1.pt").read_bytes() == (runs[1] / "model_1.pt").read_bytes()
    assert sorted(read_curves(runs)["collection_time"]) == [0, 1]  # one curve across the two runs
    with tarfile.open(pack) as packed:  # the last chunk's pack: both runs' configs and events, the newest checkpoint
        members = sorted(packed.getnames())
    names = {f"tron1_flat/{runs[0].name}/config.yaml", f"tron1_flat/{runs[1].name}/config.yaml",
             f"tron1_flat/{runs[1].name}/model_1.pt"}
    assert names <= set(members) and not any(m.endswith("model_0.pt") for m in members)
    assert sum("/events.out.tfevents." in m for m in members) == 2 and len(members) == 5
    # A fresh machine with only that pack (UNPACK_FROM): the chunk unpacks it and resumes the newest run.
    third = subprocess.run([*chunk[:2], "fresh", *chunk[3:]], cwd=tmp_path, capture_output=True, text=True,
                           timeout=900, env={**os.environ, "UNPACK_FROM": "packed/arm.tgz"})
    assert third.returncode == 0, third.stderr[-3000:]
    assert "Unpacked" in third.stdout and "at iteration 2," in third.stdout
    fresh_runs = sorted((tmp_path / "fresh" / "tron1_flat").iterdir())
    assert len(fresh_runs) == 3 and (fresh_runs[-1] / "model_2.pt").is_file()
    assert sorted(read_curves(fresh_runs)["collection_time"]) == [0, 1, 2]


def test_train_detached_runs_on_between_calls_and_packs_while_training(tmp_path):
    """scripts/train_detached.sh: ``start`` returns at once with the chunk training in its own session; ``wait``
    packs a checkpoint while it trains (exit 0), and once the chunk's time limit has ended it, packs the last one and
    exits with the chunk's status. The pack resumes like a chunk's PACK_TO."""
    script = str(REPO / "scripts" / "train_detached.sh")

    def detached(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([script, *args], cwd=tmp_path, capture_output=True, text=True, timeout=900)

    started = detached("start", "runs", "45", *TRAIN_ARGS[:4], "--max_iterations", "100000",
                       "--set", "train.save_interval=1", "--set", "env.episode_length_s=0.4")
    assert started.returncode == 0 and "Training detached" in started.stdout, started.stderr
    assert "already runs" in detached("start", "runs", "45", "--task", "tron1_flat").stderr
    runs = tmp_path / "runs" / "tron1_flat"
    deadline = time.monotonic() + 600
    while not list(runs.glob("*/model_*.pt")) and time.monotonic() < deadline:
        time.sleep(1)
    during = detached("wait", "runs", "1", "out/mid.tgz")
    assert during.returncode == 0 and "Still training after 1 s" in during.stdout, during.stdout + during.stderr
    with tarfile.open(tmp_path / "out" / "mid.tgz") as packed:
        assert sum(CHECKPOINT.match(Path(m).name) is not None for m in packed.getnames()) == 1
    ended = detached("wait", "runs", "600", "out/end.tgz")
    assert ended.returncode == 0 and "The training has ended with status 0" in ended.stdout, ended.stdout
    log = (tmp_path / "out" / "detached.log").read_text()
    (run,) = runs.iterdir()
    last = max(checkpoints(run))
    assert f"Time limit of 45 s reached: saved {run / f'model_{last}.pt'}" in log
    with tarfile.open(tmp_path / "out" / "end.tgz") as packed:
        assert f"tron1_flat/{run.name}/model_{last}.pt" in packed.getnames()
    resumed = subprocess.run([str(REPO / "scripts" / "train_in_chunks.sh"), "600", "fresh", "--task", "tron1_flat",
                              "--max_iterations", "1"], cwd=tmp_path, capture_output=True, text=True, timeout=900,
                             env={**os.environ, "UNPACK_FROM": "out/end.tgz"})
    assert resumed.returncode == 0 and f"at iteration {last + 1}," in resumed.stdout, resumed.stderr[-3000:]
    assert detached("wait", "nothing", "1", "out/x.tgz").returncode == 1
    assert detached("wait", "runs", "1.5", "out/x.tgz").returncode == 2
