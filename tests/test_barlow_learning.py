"""Short learning test: BarlowWalk (barlow.yaml through rsl-rl's OnPolicyRunner) improves on a partially observable
synthetic env within a few dozen iterations on CPU."""

from barlow_synthetic_env import evaluate_return, make_runner, single_thread_torch  # noqa: F401

MEMORYLESS_ZERO_ACTION_RETURN = 0.214  # E[exp(-2 ||c||^2)], c ~ U(-1, 1)^3: the return of doing nothing


def test_barlow_return_improves_on_synthetic_env():
    # barlow.yaml as is (Table III PPO settings, Barlow loss on), shrunk: 64 envs instead of 4096, 40 iterations.
    runner = make_runner("barlow", num_envs=64, overrides={"max_iterations": 40}, seed=0)
    initial = evaluate_return(runner)
    runner.learn(num_learning_iterations=runner.cfg["max_iterations"], init_at_random_ep_len=True)
    final = evaluate_return(runner)
    print(f"deterministic mean reward per step: {initial:.3f} -> {final:.3f}")
    assert final > initial + 0.15
    assert final > MEMORYLESS_ZERO_ACTION_RETURN + 0.1
