"""``torchrun --nproc_per_node 2 train.py --device cpu``: rsl-rl's multi-GPU training, on two CPU processes (gloo).

A check that rsl-rl's gradient all-reduce covers every optimized parameter (synthetic env, in process), then one
torchrun run of ``tests/distributed_train.py`` (``train.main`` that records each rank's final state) trains
tron1_flat for 2 iterations with 8 envs per rank (with a ``--time_limit`` it does not reach, whose check after each
iteration is a broadcast from rank 0); its checkpoint then resumes in this (single) process.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch

REPO = Path(__file__).resolve().parents[1]
NPROC = 2
TRAIN_ARGS = ["--task", "tron1_flat", "--device", "cpu", "--num_envs", "8", "--max_iterations", "2",
              "--set", "train.num_steps_per_env=8", "--set", "train.save_interval=1",
              "--time_limit", "3600"]  # not reached: every iteration's deadline check is a collective of the ranks


def test_rank_device_and_seed_under_torchrun(monkeypatch):
    from tron1_env.utils.config import ConfigError

    from barlowwalk import distributed

    assert (distributed.rank_device("cuda:3", "cuda:3"), distributed.rank_seed(5)) == ("cuda:3", 5)  # no torchrun
    monkeypatch.setenv("WORLD_SIZE", "2")
    monkeypatch.setenv("RANK", "1")
    monkeypatch.setenv("LOCAL_RANK", "1")
    assert distributed.rank_seed(5) == 6 and distributed.rank_device(None, "cpu") == "cpu"
    with pytest.raises(ConfigError, match=r"--device cuda:0: .*cuda:1 here.*--device cuda"):
        distributed.rank_device("cuda:0", "cuda:0")


@pytest.mark.parametrize("algo", ["barlow", "ppo_no_barlow", "mlp_history", "slr"])
def test_gradient_all_reduce_covers_every_optimized_parameter(algo, monkeypatch):
    """rsl-rl's ``PPO.reduce_parameters`` averages the gradients of every parameter the optimizer steps, including
    those only the auxiliary losses train (Barlow projector, SLR transition model); else ranks would drift apart."""
    import rsl_rl.algorithms.ppo as ppo_module
    from barlow_synthetic_env import make_runner

    alg = make_runner(algo, num_envs=4).alg
    reduced: list[torch.nn.Parameter] = []
    monkeypatch.setattr(ppo_module, "reduce_gradients_in_buckets", lambda params, *_: reduced.extend(params))
    alg.reduce_parameters()
    reduced_ids = {id(p) for p in reduced}
    assert {id(p) for group in alg.optimizer.param_groups for p in group["params"]} == reduced_ids
    aux_only = {"barlow": "projector.", "ppo_no_barlow": "projector.", "slr": "transition_model."}.get(algo)
    if aux_only:
        aux = {id(p) for name, p in alg.actor.named_parameters() if name.startswith(aux_only)}
        assert aux and aux <= reduced_ids


@pytest.fixture(scope="module", params=["trajectories", "rollout"])
def torchrun(request, tmp_path_factory):
    """``(log_root, the run directory, {rank: record}, completed process)`` of one 2-process run, with rsl-rl's
    update and with the rollout form (whose KL-adapted learning rate each rank computes from the all-reduced KL)."""
    log_root, records = tmp_path_factory.mktemp("logs"), tmp_path_factory.mktemp("ranks")
    command = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", str(NPROC),
               str(REPO / "tests" / "distributed_train.py"), str(records),
               *TRAIN_ARGS, "--set", f"train.algorithm.update_mode={request.param}",
               "--log_root", str(log_root), "--run_name", "ddp"]
    proc = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=900)
    if proc.returncode != 0:
        pytest.fail(f"torchrun failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}")
    runs = list((log_root / "tron1_flat").iterdir())
    ranks = {int(p.stem.removeprefix("rank")): torch.load(p, weights_only=False) for p in records.glob("rank*.pt")}
    return log_root, runs, ranks, proc


def assert_same_state(a: dict, b: dict, where: str = "") -> None:
    """Equal nested dicts of tensors and numbers, bit for bit."""
    assert a.keys() == b.keys(), where
    for key in a:
        if isinstance(a[key], dict):
            assert_same_state(a[key], b[key], f"{where}.{key}")
        elif isinstance(a[key], torch.Tensor):
            assert torch.equal(a[key], b[key]), f"{where}.{key} differs"
        elif isinstance(a[key], list):
            assert len(a[key]) == len(b[key]), f"{where}.{key}"
            for i, (x, y) in enumerate(zip(a[key], b[key])):
                assert_same_state({i: x}, {i: y}, f"{where}.{key}")
        else:
            assert a[key] == b[key], f"{where}.{key}: {a[key]} != {b[key]}"


def test_ranks_train_one_policy_on_their_own_envs(torchrun):
    _, _, ranks, _ = torchrun
    assert sorted(ranks) == list(range(NPROC))
    assert all(r["backend"] == "gloo" and r["world_size"] == NPROC for r in ranks.values())
    first, second = ranks[0], ranks[1]
    # Each rank stepped its own envs, seeded apart: different observations...
    assert (first["env_seed"], second["env_seed"]) == (0, 1)
    assert not torch.allclose(first["policy_obs"], second["policy_obs"])
    # ...yet, the gradients being averaged, identical actor, critic (incl. the Barlow projector) and optimizer state.
    assert any(k.startswith("projector.") for k in first["alg"]["actor_state_dict"])
    assert_same_state(first["alg"], second["alg"], "alg")


def test_only_rank_0_writes_one_run_directory(torchrun):
    _, runs, ranks, proc = torchrun
    assert len(runs) == 1
    (run_dir,) = runs
    assert all(Path(r["log_dir"]) == run_dir for r in ranks.values()), "every rank was told the same run directory"
    assert ranks[1]["saved"] == [] and set(ranks[0]["saved"]) == {"model_0.pt", "model_1.pt"}
    assert sorted(p.name for p in run_dir.glob("*.pt")) == ["model_0.pt", "model_1.pt"]
    assert len(list(run_dir.glob("events.out.tfevents.*"))) == 1
    assert "Training tron1_flat with barlow on 2 processes (cpu here, gloo)" in proc.stdout
    assert len(re.findall(r"^\[[01]/1\] reward", proc.stdout, re.MULTILINE)) == 2, "one console line per iteration"
    checkpoint = torch.load(run_dir / "model_1.pt", weights_only=False)
    assert checkpoint["infos"]["config"]["env"]["seed"] == 0, "the run config keeps the configured seed"
    assert_same_state({k: checkpoint[k] for k in ranks[0]["alg"]}, ranks[0]["alg"], "checkpoint")


def test_checkpoint_resumes_in_a_single_process(torchrun, capsys):
    import train

    log_root, (run_dir,), _, _ = torchrun
    train.main(["--resume", "--log_root", str(log_root), "--load_run", run_dir.name, "--device", "cpu",
                "--num_envs", "4", "--max_iterations", "1", "--run_name", "single"])
    out = capsys.readouterr().out
    assert f"Resuming {run_dir / 'model_1.pt'} at iteration 2" in out and "[2/2]" in out
    (resumed,) = (log_root / "tron1_flat").glob("*_single")
    assert (resumed / "model_2.pt").is_file()
