"""The four algo YAMLs: Table III values, and each builds through rsl-rl's OnPolicyRunner and learns one iteration."""

from barlow_synthetic_env import make_runner, single_thread_torch  # noqa: F401

import math
import pytest

from barlow_rsl import ALGOS
from barlow_rsl.algorithms import BarlowPPO, SLRPPO
from barlow_rsl.config import algo_config_path, apply_overrides, load_algo_config
from barlow_rsl.models import BarlowActor, HistoryMLPModel, SLRActor, SLRCritic
from rsl_rl.algorithms import PPO
from rsl_rl.models import RNNModel

TABLE_III = {
    "num_learning_epochs": 5,
    "num_mini_batches": 4,
    "clip_param": 0.2,
    "entropy_coef": 0.01,
    "gamma": 0.99,
    "lam": 0.95,
    "schedule": "adaptive",
    "desired_kl": 0.01,
}
EXPECTED_CLASSES = {
    "barlow": (BarlowPPO, BarlowActor, RNNModel),
    "ppo_no_barlow": (BarlowPPO, BarlowActor, RNNModel),
    "mlp_history": (PPO, HistoryMLPModel, HistoryMLPModel),
    "slr": (SLRPPO, SLRActor, SLRCritic),
}


@pytest.mark.parametrize("algo", ALGOS)
def test_yaml_format_and_table3(algo):
    assert algo_config_path(algo).read_text().startswith("#")  # documented at the top
    cfg = load_algo_config(algo)
    assert cfg["num_steps_per_env"] == 24
    assert {"save_interval", "obs_groups", "algorithm", "actor", "critic", "max_iterations"} <= set(cfg)
    assert all(":" in cfg[section]["class_name"] for section in ("algorithm", "actor", "critic"))
    for key, value in TABLE_III.items():
        assert cfg["algorithm"][key] == value, key
    assert isinstance(cfg["algorithm"]["learning_rate"], float)
    if algo in ("barlow", "ppo_no_barlow"):
        assert cfg["algorithm"]["barlow_lambda"] == 5e-3
        assert cfg["algorithm"]["barlow_coef"] == (1.0 if algo == "barlow" else 0.0)
    if algo == "slr":
        assert cfg["env_overrides"] == {"observations.slr_history": True}
        assert cfg["algorithm"]["triplet_coef"] == 1e-3 and cfg["algorithm"]["triplet_margin"] == 1.0
    if algo == "mlp_history":
        assert "critic" not in cfg["obs_groups"]["critic"]  # no terrain / privileged inputs


@pytest.mark.parametrize("algo", ALGOS)
def test_yaml_builds_through_on_policy_runner_and_learns_one_iteration(algo):
    runner = make_runner(algo, num_envs=8)
    alg_class, actor_class, critic_class = EXPECTED_CLASSES[algo]
    assert type(runner.alg) is alg_class
    assert type(runner.alg.actor) is actor_class and type(runner.alg.critic) is critic_class
    before = {k: v.clone() for k, v in runner.alg.actor.state_dict().items()}
    runner.learn(num_learning_iterations=1)
    assert any(not (before[k] == v).all() for k, v in runner.alg.actor.state_dict().items())
    assert all(math.isfinite(p.abs().sum().item()) for p in runner.alg.actor.parameters())


def test_overrides_and_float_strings(tmp_path):
    cfg = load_algo_config("barlow", {"algorithm.num_mini_batches": 2, "actor.obs_normalization": True})
    assert cfg["algorithm"]["num_mini_batches"] == 2 and cfg["actor"]["obs_normalization"] is True
    with pytest.raises(KeyError):
        apply_overrides(cfg, {"algorithm.num_minibatches": 2})
    bad = tmp_path / "bad.yaml"
    bad.write_text("algorithm:\n  learning_rate: 1e-3\n")
    with pytest.raises(ValueError, match="1.0e-3"):
        load_algo_config(bad)
