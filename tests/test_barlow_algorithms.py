"""BarlowPPO / SLRPPO: the auxiliary loss is inside PPO's backward, stats, checkpoints, logging."""

from barlow_synthetic_env import collect_rollout, make_runner, single_thread_torch  # noqa: F401

import glob
import math
import pytest
import torch

from barlow_rsl.algorithms import BarlowPPO, SLRPPO


def snapshot(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def changed(before: dict, module: torch.nn.Module, prefix: str) -> bool:
    after = module.state_dict()
    keys = [k for k in before if k.startswith(prefix)]
    assert keys, prefix
    return any(not torch.equal(before[k], after[k]) for k in keys)


def test_barlow_update_runs_recurrent_mini_batches_and_reports_stats():
    runner = make_runner("barlow", num_envs=16, overrides={"algorithm.update_mode": "trajectories"})  # the slot
    assert isinstance(runner.alg, BarlowPPO) and runner.alg.actor.is_recurrent
    collect_rollout(runner)
    loss = runner.alg.update()
    assert {"value", "surrogate", "entropy", "barlow", "barlow_on_diag", "barlow_off_diag"} <= set(loss)
    assert "symmetry" not in loss
    assert all(isinstance(v, float) and math.isfinite(v) for v in loss.values())
    assert 0.0 <= loss["barlow_on_diag"] <= 1.0 and 0.0 <= loss["barlow_off_diag"] <= 1.0
    assert runner.alg.symmetry.num_calls == 5 * 4  # epochs x mini-batches


def test_barlow_loss_is_the_loss_of_the_two_windows_encoded_apart():
    """compute_aux_loss encodes both windows in one batch; loss, gradient and stats are those of two passes."""
    from barlow_rsl.losses import barlow_twins_loss

    runner = make_runner("barlow", num_envs=16)
    collect_rollout(runner)
    alg, actor = runner.alg, runner.alg.actor
    obs = alg.storage.observations.flatten(0, 1)
    loss, stats = alg.compute_aux_loss(obs)
    grad = torch.autograd.grad(loss, actor.history_encoder.parameters())
    u_prev = actor.project(actor.encode(actor.get_history(obs, prev=True)))
    u_curr = actor.project(actor.encode(actor.get_history(obs)))
    assert not torch.allclose(u_prev, u_curr)  # two different windows
    ref, c = barlow_twins_loss(u_prev, u_curr, alg.barlow_lambda, alg.barlow_normalization,
                               return_cross_correlation=True)
    ref_grad = torch.autograd.grad(ref, actor.history_encoder.parameters())
    torch.testing.assert_close(loss, ref)
    for g, r in zip(grad, ref_grad):
        torch.testing.assert_close(g, r)
    torch.testing.assert_close(stats["barlow_on_diag"], c.detach().abs().diagonal().mean())


@pytest.mark.parametrize("algo, coef", [("barlow", 1.0), ("ppo_no_barlow", 0.0)])
def test_barlow_loss_is_in_the_ppo_backward(algo, coef):
    """Only the Barlow loss trains the projector: it moves iff barlow_coef > 0; the encoder moves either way."""
    runner = make_runner(algo, num_envs=16)
    assert runner.alg.aux_loss_coef == coef
    collect_rollout(runner)
    before = snapshot(runner.alg.actor)
    loss = runner.alg.update()
    assert changed(before, runner.alg.actor, "projector.") == (coef > 0)
    assert changed(before, runner.alg.actor, "history_encoder.")
    assert math.isfinite(loss["barlow"])  # logged in the ablation too


def test_barlow_training_reduces_the_barlow_loss():
    runner = make_runner("barlow", num_envs=16)
    values = []
    for _ in range(4):
        collect_rollout(runner)
        values.append(runner.alg.update()["barlow"])
    assert values[-1] < values[0]


def test_slr_update_trains_encoder_and_transition_model():
    runner = make_runner("slr", num_envs=16)
    assert isinstance(runner.alg, SLRPPO) and not runner.alg.actor.is_recurrent
    collect_rollout(runner)
    before = snapshot(runner.alg.actor)
    loss = runner.alg.update()
    assert {"triplet", "triplet_pos", "triplet_neg"} <= set(loss)
    assert loss["triplet"] == pytest.approx(loss["triplet_pos"] + loss["triplet_neg"], rel=1e-4)
    assert changed(before, runner.alg.actor, "transition_model.")
    assert changed(before, runner.alg.actor, "history_encoder.")


def _optimizer_states_equal(a: dict, b: dict) -> bool:
    if a["param_groups"] != b["param_groups"] or a["state"].keys() != b["state"].keys():
        return False
    return all(
        all(torch.equal(sa[k], b["state"][i][k]) for k in sa) for i, sa in a["state"].items()
    )


@pytest.mark.parametrize("algo", ["barlow", "slr"])
def test_checkpoint_round_trip(tmp_path, algo):
    runner = make_runner(algo, num_envs=8, seed=0)
    collect_rollout(runner)
    runner.alg.update()
    runner.current_learning_iteration = 7
    path = str(tmp_path / "model.pt")
    runner.save(path)

    other = make_runner(algo, num_envs=8, seed=1)
    assert any(not torch.equal(v, other.alg.actor.state_dict()[k]) for k, v in runner.alg.actor.state_dict().items())
    other.load(path)
    for mine, theirs in ((runner.alg.actor, other.alg.actor), (runner.alg.critic, other.alg.critic)):
        a, b = mine.state_dict(), theirs.state_dict()
        assert a.keys() == b.keys()
        assert all(torch.equal(a[k], b[k]) for k in a)
    assert _optimizer_states_equal(runner.alg.optimizer.state_dict(), other.alg.optimizer.state_dict())
    assert other.alg.learning_rate == runner.alg.learning_rate and other.current_learning_iteration == 7
    # every parameter is covered by the checkpoint and by the optimizer, exactly once
    params = {id(p) for g in other.alg.optimizer.param_groups for p in g["params"]}
    n_params = sum(len(g["params"]) for g in other.alg.optimizer.param_groups)
    assert n_params == len(params) == len(list(other.alg.actor.parameters())) + len(list(other.alg.critic.parameters()))
    # and training continues from the loaded state
    collect_rollout(other)
    other.alg.update()


def test_barlow_scalars_reach_tensorboard(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    runner = make_runner("barlow", num_envs=8, log_dir=str(tmp_path))
    runner.learn(num_learning_iterations=1)
    events = EventAccumulator(glob.glob(str(tmp_path / "events.out.tfevents.*"))[0])
    events.Reload()
    tags = set(events.Tags()["scalars"])
    assert {"Loss/barlow", "Loss/barlow_on_diag", "Loss/barlow_off_diag", "Loss/surrogate"} <= tags


def test_symmetry_config_is_refused():
    alg = make_runner("barlow", num_envs=8).alg
    with pytest.raises(ValueError, match="symmetry"):
        BarlowPPO(alg.actor, alg.critic, alg.storage, symmetry_cfg={"use_mirror_loss": True})
