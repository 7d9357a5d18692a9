"""BarlowWalk / baseline models: Table II shapes, forward paths, gradient paths."""

from barlow_synthetic_env import SyntheticHistoryEnv, collect_rollout, make_runner, single_thread_torch  # noqa: F401

import pytest
import torch
import torch.nn as nn

from rsl_rl.utils import resolve_class

from barlow_rsl.config import load_algo_config
from barlow_rsl.losses import barlow_twins_loss
from barlow_rsl.models import BarlowActor, HistoryMLPModel, SLRActor, SLRCritic


def build_models(algo: str, num_envs: int = 8):
    """Actor and critic as ``PPO.construct_algorithm`` builds them from the YAML."""
    cfg = load_algo_config(algo)
    env = SyntheticHistoryEnv(num_envs=num_envs, slr_history=(algo == "slr"))
    obs = env.get_observations()
    actor_class, actor_cfg = resolve_class(cfg["actor"])
    critic_class, critic_cfg = resolve_class(cfg["critic"])
    actor = actor_class(obs, cfg["obs_groups"], "actor", env.num_actions, **actor_cfg)
    critic = critic_class(obs, cfg["obs_groups"], "critic", 1, **critic_cfg)
    return actor, critic, obs


def linear_shapes(module: nn.Module) -> list[tuple[int, int]]:
    return [(m.in_features, m.out_features) for m in module.modules() if isinstance(m, nn.Linear)]


def test_barlow_parameter_shapes_match_table2():
    actor, critic, _ = build_models("barlow")
    assert isinstance(actor, BarlowActor)
    assert linear_shapes(actor.history_encoder.mlp_encoder) == [(175, 128), (128, 64)]  # MLP encoder 175 -> 64
    assert linear_shapes(actor.history_encoder.latent_encoder) == [(64, 32), (32, 16)]  # latent encoder 64 -> 16
    assert linear_shapes(actor.projector) == [(16, 16), (16, 64)]  # Barlow encoder 16 -> 64
    gru = actor.rnn.rnn
    assert isinstance(gru, nn.GRU) and gru.num_layers == 1 and gru.hidden_size == 64
    assert gru.weight_ih_l0.shape == (3 * 64, 51)  # policy (35) + z_t (16) = 51 inputs
    assert linear_shapes(actor.mlp) == [(64, 32), (32, 8)]  # policy 51 -> 8
    assert actor.distribution.std_param.shape == (8,) and actor.distribution.std_param.requires_grad
    assert isinstance(critic.rnn.rnn, nn.GRU) and critic.rnn.rnn.weight_ih_l0.shape == (3 * 64, 225)
    assert critic.rnn.rnn.hidden_size == 64 and linear_shapes(critic.mlp) == [(64, 32), (32, 1)]  # critic 225 -> 1
    activations = {type(m) for m in actor.modules() if not isinstance(m, (nn.Linear, nn.GRU, nn.Sequential))}
    assert nn.ELU in activations and not activations & {nn.ReLU, nn.Tanh}


def test_baseline_parameter_shapes():
    actor, critic, _ = build_models("mlp_history")
    assert isinstance(actor, HistoryMLPModel) and isinstance(critic, HistoryMLPModel)
    for model, out in ((actor, 8), (critic, 1)):
        assert linear_shapes(model.history_encoder) == [(175, 128), (128, 64), (64, 32), (32, 16)]
        assert linear_shapes(model.mlp)[0][0] == 35 + 16 and linear_shapes(model.mlp)[-1][1] == out
    actor, critic, _ = build_models("slr")
    assert isinstance(actor, SLRActor) and isinstance(critic, SLRCritic)
    assert linear_shapes(actor.history_encoder) == [(350, 256), (256, 128), (128, 64), (64, 20)]
    assert linear_shapes(actor.transition_model) == [(28, 32), (32, 20)]
    assert linear_shapes(actor.mlp)[0][0] == 55 and linear_shapes(critic.mlp)[0][0] == 55
    assert not any(name.startswith("history") for name, _ in critic.named_parameters())  # encoder lives in the actor


@pytest.mark.parametrize("algo", ["barlow", "mlp_history", "slr"])
def test_actor_rollout_and_deterministic_outputs(algo):
    actor, _, obs = build_models(algo)
    actions = actor(obs, stochastic_output=True)
    assert actions.shape == (8, 8)
    assert actor.output_distribution_params[0].shape == (8, 8)
    mean = actor(obs)
    assert mean.shape == (8, 8)
    if actor.is_recurrent:
        assert actor.get_hidden_state().shape == (1, 8, 64)


def test_barlow_gradient_reaches_every_encoder_and_projector_parameter():
    actor, _, obs = build_models("barlow", num_envs=64)
    # decorrelate the views a little so the loss is not degenerate at initialization
    obs["history"] = obs["history"] + 0.1 * torch.randn_like(obs["history"])
    u_prev = actor.project(actor.encode(actor.get_history(obs, prev=True)))
    u_curr = actor.project(actor.encode(actor.get_history(obs)))
    barlow_twins_loss(u_prev, u_curr).backward()
    for module in (actor.history_encoder, actor.projector):
        for name, param in module.named_parameters():
            assert param.grad is not None and param.grad.abs().sum() > 0, name
    # the Barlow loss does not touch the policy head
    assert all(p.grad is None for p in actor.rnn.parameters())
    assert all(p.grad is None for p in actor.mlp.parameters())


def test_ppo_path_also_trains_the_encoder():
    actor, _, obs = build_models("barlow")
    actor(obs, stochastic_output=True)
    actor.get_output_log_prob(torch.zeros(8, 8)).sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in actor.history_encoder.parameters())
    assert all(p.grad is None for p in actor.projector.parameters())


def test_slr_gradient_paths():
    actor, critic, obs = build_models("slr")
    critic.bind_encoder(actor)
    # the actor's head reads the detached latent
    actor(obs, stochastic_output=True)
    actor.get_output_log_prob(torch.zeros(8, 8)).sum().backward()
    assert all(p.grad is None for p in actor.history_encoder.parameters())
    # the value loss trains the (shared) encoder
    critic(obs).sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in actor.history_encoder.parameters())
    with pytest.raises(RuntimeError):
        SLRCritic(obs, {"critic": ["policy"]}, "critic", 1, latent_dim=20)(obs)


def test_recurrent_mini_batch_forward_matches_rollout():
    """The padded-trajectory update path reproduces the rollout's log-probabilities."""
    runner = make_runner("barlow", num_envs=8)
    collect_rollout(runner)
    alg = runner.alg
    batch = next(alg.storage.recurrent_mini_batch_generator(num_mini_batches=2, num_epochs=1))
    alg.actor(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[0], stochastic_output=True)
    log_prob = alg.actor.get_output_log_prob(batch.actions)
    assert log_prob.shape == batch.old_actions_log_prob.shape[:-1]
    assert torch.allclose(log_prob, batch.old_actions_log_prob.squeeze(-1), atol=1e-4)
