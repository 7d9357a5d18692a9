"""Export of every algo's actor to TorchScript and ONNX: same outputs as the live model, metadata embedded."""

from barlow_synthetic_env import SyntheticHistoryEnv, make_runner, single_thread_torch  # noqa: F401

import json
import numpy as np
import onnx
import onnxruntime
import pytest
import torch

from barlow_rsl.export import ExportedPolicy, export_policy, io_entries, read_metadata

METADATA = {
    "joint_names": ["abad_L_Joint", "hip_L_Joint", "knee_L_Joint", "ankle_L_Joint",
                    "abad_R_Joint", "hip_R_Joint", "knee_R_Joint", "ankle_R_Joint"],
    "default_joint_pos": [0.0, 0.1, -0.2, 0.1, 0.0, 0.1, -0.2, 0.1],
    "kp": 45.0, "kd": 1.5, "action_scale": 0.25, "obs_scales": {"ang_vel": 0.25, "dof_vel": 0.05},
}  # fmt: skip
HISTORY_GROUP = {"barlow": "history", "mlp_history": "history", "slr": "slr_history"}


def trained_actor(algo: str):
    """An actor with normalizers that are far from identity (so that baking them in is tested)."""
    overrides = {"actor.obs_normalization": True}
    runner = make_runner(algo, num_envs=16, overrides=overrides)
    actor = runner.alg.get_policy()
    obs = runner.env.get_observations()
    stats = obs.apply(lambda x: 3.0 * torch.randn(64, x.shape[-1]) + 2.0, batch_size=[64])
    actor.update_normalization(stats)
    assert actor.obs_normalizer.count > 0 and actor.history_normalizer.count > 0
    actor.eval()
    return actor, runner.env


@pytest.mark.parametrize("algo", ["barlow", "mlp_history", "slr"])
def test_export_matches_live_actor(tmp_path, algo):
    actor, _ = trained_actor(algo)
    jit_path, onnx_path = export_policy(actor, tmp_path, METADATA)

    # both files carry the metadata
    for path in (jit_path, onnx_path):
        meta = read_metadata(path)
        assert {k: meta[k] for k in METADATA} == json.loads(json.dumps(METADATA))
        assert meta["recurrent"] == actor.is_recurrent
        assert io_entries(meta)["history"]["obs_groups"] == [HISTORY_GROUP[algo]]
    onnx.checker.check_model(onnx_path, full_check=True)  # self-contained, valid graph
    props = {p.key for p in onnx.load(onnx_path).metadata_props}
    assert set(METADATA) | {"io", "recurrent"} <= props

    session = onnxruntime.InferenceSession(onnx_path, providers=["CPUExecutionProvider"])
    # the metadata lists the graph's inputs and outputs in the graph's positional order
    meta = read_metadata(onnx_path)
    assert [i["name"] for i in meta["io"]["inputs"]] == [i.name for i in session.get_inputs()]
    assert [o["name"] for o in meta["io"]["outputs"]] == [o.name for o in session.get_outputs()]
    assert json.loads((tmp_path / "policy.json").read_text()) == meta
    scripted = torch.jit.load(jit_path)
    env = SyntheticHistoryEnv(num_envs=3, slr_history=(algo == "slr"), seed=5)
    obs = env.get_observations()
    h = torch.zeros(1, 3, 64)
    actor.reset()
    with torch.inference_mode():
        for _ in range(6):  # a few steps, so the recurrent state is exercised
            expected = actor(obs)
            policy, history = obs["policy"], obs[HISTORY_GROUP[algo]]
            feeds = {"policy": policy.numpy(), "history": history.numpy()}
            if actor.is_recurrent:
                feeds["h_in"] = h.numpy()
                onnx_actions, onnx_h = session.run(["actions", "h_out"], feeds)
                jit_actions, jit_h = scripted(policy, history, h)
                np.testing.assert_allclose(onnx_h, jit_h.numpy(), atol=1e-5)
                np.testing.assert_allclose(jit_h.numpy(), actor.get_hidden_state().numpy(), atol=1e-5)
                h = jit_h
            else:
                (onnx_actions,) = session.run(["actions"], feeds)
                jit_actions = scripted(policy, history)
            np.testing.assert_allclose(onnx_actions, expected.numpy(), atol=1e-5)
            np.testing.assert_allclose(jit_actions.numpy(), expected.numpy(), atol=1e-5)
            obs, _, _, _ = env.step(expected)

    # ExportedPolicy keeps the hidden state itself (batch of 1, as on the robot)
    for path in (onnx_path, jit_path):
        runner_policy = ExportedPolicy(path, batch_size=1)
        actor.reset()
        env = SyntheticHistoryEnv(num_envs=1, slr_history=(algo == "slr"), seed=6)
        obs = env.get_observations()
        with torch.inference_mode():
            for _ in range(3):
                expected = actor(obs)
                actions = runner_policy(obs["policy"], obs[HISTORY_GROUP[algo]])
                np.testing.assert_allclose(actions, expected.numpy(), atol=1e-5)
                obs, _, _, _ = env.step(expected)


def test_rsl_rl_runner_exports_the_same_graph(tmp_path):
    """rsl-rl's own OnPolicyRunner.export_policy_to_jit goes through as_jit() and gets the full graph."""
    runner = make_runner("barlow", num_envs=4)
    runner.export_policy_to_jit(str(tmp_path))
    scripted = torch.jit.load(str(tmp_path / "policy.pt"))
    obs = runner.env.get_observations()
    actor = runner.alg.get_policy()
    actor.eval()
    actor.reset()
    with torch.inference_mode():
        actions, _ = scripted(obs["policy"], obs["history"], torch.zeros(1, 4, 64))
        np.testing.assert_allclose(actions.numpy(), actor(obs).numpy(), atol=1e-5)


def test_export_refuses_reserved_metadata(tmp_path):
    actor = make_runner("mlp_history", num_envs=4).alg.get_policy()
    with pytest.raises(ValueError):
        export_policy(actor, tmp_path, {"io": 1})
