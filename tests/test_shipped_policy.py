"""The shipped policy (resources/policies/tron1_flat_barlow.pt) walks, and its export is a complete contract.

On the CPU with few envs: it walks 10 s at 0.5 m/s without a fall and within the tracking bar; the exported files
are what the export code makes of the checkpoint today; the contract (policy.json) rebuilds the training env's
observations and history exactly; and barlowwalk.sim2sim, which reads nothing but the exported files, walks it in
plain MuJoCo without importing tron1_env, barlow_rsl or torch. The committed tron1_rough policy's export
(resources/policies/exported_tron1_rough_barlow/) is checked to be current and to walk in plain MuJoCo too.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

REPO = Path(__file__).resolve().parents[1]
POLICY = REPO / "resources" / "policies" / "tron1_flat_barlow.pt"
EXPORTED = POLICY.parent / "exported"
ROUGH_POLICY = POLICY.parent / "tron1_rough_barlow.pt"
ROUGH_EXPORTED = POLICY.parent / "exported_tron1_rough_barlow"
COMMAND = [0.5, 0.0, 0.0]


def shipped_runner(num_envs: int, sets: list[str] = (), policy: Path = POLICY):
    """A runner with a shipped checkpoint's actor, its env built from the checkpoint's own config under ``COMMAND``
    (what ``play.py --policy`` does)."""
    from tron1_env.utils.config import dotted_to_nested, merge

    from barlowwalk import run_config
    from barlowwalk.checkpoint import read_checkpoint, saved_run_config
    from barlowwalk.evaluate import command_overrides
    from barlowwalk.runner import BarlowRunner

    run = run_config.resolve(config=saved_run_config(read_checkpoint(policy)), sets=list(sets),
                             flags={"env.num_envs": num_envs})
    run.env = merge(run.env, dotted_to_nested(command_overrides(COMMAND, run.env)), "env")
    runner = BarlowRunner.build(run, "cpu")
    runner.load(str(policy), load_cfg={"actor": True}, map_location="cpu")
    return runner, run


@pytest.fixture(scope="module")
def played():
    """``(runner, run)`` of the shipped policy on 4 envs, as trained (observation noise on)."""
    torch.set_num_threads(1)
    return shipped_runner(num_envs=4)


def test_shipped_policy_walks(played):
    from barlowwalk.evaluate import evaluate

    runner, _ = played
    env = runner.env
    metrics = evaluate(env, runner.get_inference_policy("cpu"), round(10.0 / env.dt), COMMAND)
    assert metrics["falls"] == 0 and metrics["episode_length_steps"] == metrics["num_steps"], metrics
    assert metrics["lin_vel_error"] < 0.2 and metrics["yaw_rate_error"] < 0.3, metrics
    assert metrics["distance"] > 0.8 * 10.0 * COMMAND[0], metrics  # it walks forward, not only in place


@pytest.mark.parametrize("policy, exported", [(POLICY, EXPORTED), (ROUGH_POLICY, ROUGH_EXPORTED)], ids=["flat", "rough"])
def test_shipped_export_is_current(policy, exported, tmp_path):
    """The committed exports are what the export code writes for their checkpoints now (re-export with ``python
    play.py --policy resources/policies/<name>.pt`` when this fails)."""
    from barlowwalk.checkpoint import read_checkpoint
    from barlowwalk.exporting import export

    runner, run = shipped_runner(num_envs=1, policy=policy)
    iteration = read_checkpoint(policy)["iter"]
    export(runner.get_inference_policy("cpu"), runner.env, run, tmp_path, str(policy), iteration)
    fresh = json.loads((tmp_path / "policy.json").read_text())
    shipped = json.loads((exported / "policy.json").read_text())
    assert shipped["source_checkpoint"] == str(policy.relative_to(REPO))
    fresh["source_checkpoint"] = shipped["source_checkpoint"]
    assert fresh == shipped
    assert (exported / "policy.pt").is_file()


def test_contract_rebuilds_the_env_observations():
    """Driven by the exported ONNX policy, the contract's controller (sim2sim's, fed with the env's joint and base
    state as sensors) builds exactly the env's ``policy`` and ``history`` observations, step after step, and the
    ONNX policy acts as the checkpoint's torch actor."""
    from barlowwalk import sim2sim

    runner, _ = shipped_runner(num_envs=1, sets=["env.observations.noise.enabled=false"])
    env, actor = runner.env, runner.get_inference_policy("cpu")
    meta, session = sim2sim.load_contract(EXPORTED)
    controller = sim2sim.Controller(meta, session, np.array(COMMAND))
    obs = env.get_observations()
    actor.reset()
    for _ in range(30):
        qpos, qvel = env.sim.qpos[0].numpy().astype(np.float64), env.sim.qvel[0].numpy().astype(np.float64)
        sensors = {"ang_vel": qvel[3:6], "projected_gravity": sim2sim.projected_gravity(qpos[3:7]),
                   "q": qpos[env.qpos_ids.numpy()], "qd": qvel[env.dof_ids.numpy()]}
        controller.act(sensors)
        np.testing.assert_allclose(controller.frames[-1], obs["policy"][0].numpy(), atol=1e-5)
        np.testing.assert_allclose(np.concatenate(controller.frames), obs["history"][0].numpy(), atol=1e-5)
        with torch.inference_mode():
            torch_action = actor(obs)
        np.testing.assert_allclose(controller.last_action, torch_action[0].numpy(), atol=1e-4)
        obs, _, dones, _ = env.step(torch.as_tensor(controller.last_action, dtype=torch.float32)[None])
        assert not dones.any()
    np.testing.assert_allclose(controller.q_target, env.sim.ctrl[0].numpy(), atol=1e-5)


# the share of the commanded distance each must walk: the flat walking bar's, and the fixed-level evaluation's success
@pytest.mark.parametrize("exported, min_share", [(EXPORTED, 0.8), (ROUGH_EXPORTED, 0.5)], ids=["flat", "rough"])
def test_sim2sim_walks_the_shipped_export_without_our_env_or_learning_code(exported, min_share):
    forbidden = ["tron1_env", "barlow_rsl", "torch", "warp", "mujoco_warp", "rsl_rl"]
    script = (
        "import atexit, runpy, sys\n"
        f"atexit.register(lambda: print('IMPORTED', sorted({{m.split('.')[0] for m in sys.modules}} & {set(forbidden)!r})))\n"
        f"sys.argv = ['sim2sim', {str(exported)!r}, '--seconds', '5']\n"
        "runpy.run_module('barlowwalk.sim2sim', run_name='__main__')\n"
    )
    proc = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "IMPORTED []" in proc.stdout, proc.stdout
    assert "fell               no (after 5.00 s)" in proc.stdout, proc.stdout
    distance = float(proc.stdout.split("distance")[1].split()[0])
    assert distance > min_share * 5.0 * COMMAND[0], proc.stdout


def test_sim2sim_falls_without_the_recurrent_state_rule(monkeypatch):
    """The check can fail: the same loop that does not feed h_out back (h_in zeros every step) falls, and the
    command line exits non-zero on a fall."""
    from barlowwalk import sim2sim

    act = sim2sim.Controller.act

    def act_forgetting_the_state(self, sensors):
        act(self, sensors)
        self.hidden = np.zeros_like(self.hidden)

    monkeypatch.setattr(sim2sim.Controller, "act", act_forgetting_the_state)
    with pytest.raises(SystemExit) as exit_info:
        sim2sim.main([str(EXPORTED), "--seconds", "5"])
    assert exit_info.value.code == 1


def test_sim2sim_names_a_missing_export(tmp_path, capsys):
    from barlowwalk import sim2sim

    with pytest.raises(SystemExit) as exit_info:
        sim2sim.main([str(tmp_path)])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'policy.onnx'}: no such file (play.py exports it)"


def test_sim2sim_takes_the_fall_rule_from_the_export(monkeypatch):
    """The fall thresholds are the export's ``termination``: one that no standing robot meets ends the run at once."""
    from barlowwalk import sim2sim

    load = sim2sim.load_contract

    def stricter(export_dir):
        meta, session = load(export_dir)
        assert meta["termination"]["min_base_height"] == pytest.approx(0.3)
        return {**meta, "termination": {**meta["termination"], "min_base_height": 2.0}}, session

    monkeypatch.setattr(sim2sim, "load_contract", stricter)
    result = sim2sim.run(EXPORTED, seconds=1.0)
    assert result["fell"] and result["seconds"] == pytest.approx(0.02)
