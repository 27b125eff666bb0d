"""GAIL on CartPole, the paper's healthy reference (Fig. 3(b, d)): the scripted expert
balances for 500 steps, and GAIL with a GAN discriminator reaches the expert's return
while the discriminator's accuracy falls from clearly above 0.5 back to about 0.5."""

import time

import numpy as np
import pytest

from visgail.learn.cartpole import (
    MAX_RETURN,
    CartPoleExpert,
    cartpole_demonstrations,
    cartpole_gail_config,
    expert_agreement,
    run_episodes,
    train_cartpole_gail,
)
from visgail.learn.evaluate import torch_policy

pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture(scope="module")
def demos():
    return cartpole_demonstrations(10, seed=0)


def test_expert_balances_for_500_steps(demos):
    assert demos.returns.tolist() == [MAX_RETURN] * 10
    assert demos.observations.shape == (5000, 4) and demos.observations.dtype == np.float32
    assert demos.actions.shape == (5000,) and demos.actions.dtype == np.int64
    assert demos.episode_starts.tolist() == list(range(0, 5001, 500))
    noisy = run_episodes(CartPoleExpert(noise=0.1, seed=0), 20, seed=100)
    assert noisy.returns.min() == MAX_RETURN
    # both actions are used about equally: the expert balances, it does not drift off
    assert 0.4 < demos.actions.mean() < 0.6


def test_expert_rule_and_bad_arguments():
    obs = np.array([[0, 0, 0.1, 0], [0, 0, -0.1, 0], [0, 0, 0.01, -0.1]], dtype=np.float32)
    assert CartPoleExpert()(obs).tolist() == [1, 0, 0]  # lean right -> push right; falling back -> left
    assert expert_agreement(CartPoleExpert(), obs) == 1.0
    with pytest.raises(ValueError, match="noise"):
        CartPoleExpert(noise=1.5)
    with pytest.raises(ValueError, match="n_episodes"):
        run_episodes(CartPoleExpert(), 0, seed=0)
    demos = cartpole_demonstrations(1, seed=0)
    with pytest.raises(ValueError, match="iterations"):
        train_cartpole_gail(cartpole_gail_config(), demos, iterations=0, seed=0, progress=False)


def test_gail_is_deterministic_given_the_seed(demos):
    config = cartpole_gail_config(num_envs=2, n_steps=50)
    drop = lambda r: {k: v for k, v in r.items() if not k.endswith("_s")}  # noqa: E731 (timings differ)
    _, a = train_cartpole_gail(config, demos, iterations=2, seed=3, progress=False)
    _, b = train_cartpole_gail(config, demos, iterations=2, seed=3, progress=False)
    assert [drop(r) for r in a] == [drop(r) for r in b]


def test_gail_imitates_the_expert_and_fools_its_discriminator(demos):
    config = cartpole_gail_config()
    start = time.perf_counter()
    models, rows = train_cartpole_gail(config, demos, iterations=40, seed=0, progress=False)
    wall = time.perf_counter() - start
    acc = np.array([r["disc_acc"] for r in rows])
    loss = np.array([r["disc_loss"] for r in rows])
    returns = np.array([r["mean_return"] for r in rows])
    policy = torch_policy(models.policy, deterministic=True)
    evaluation = run_episodes(policy, 10, seed=1000)
    print(
        f"CartPole GAIL: {wall:.1f} s; accuracy {np.round(acc, 2).tolist()}; loss {np.round(loss, 2).tolist()}; "
        f"returns {np.round(returns, 0).tolist()}; evaluation {evaluation.returns.mean():.1f}; "
        f"agreement {expert_agreement(policy, evaluation.observations):.3f}"
    )
    assert returns[0] < 50  # the untrained policy drops the pole within a few dozen steps
    assert evaluation.returns.mean() >= 0.9 * demos.returns.mean()
    assert np.mean(returns[-5:]) >= 0.9 * demos.returns.mean()
    # Fig. 3(b): the discriminator first separates expert from policy, then is fooled
    assert acc[1:11].mean() > 0.75
    assert acc[-5:].mean() < 0.65
    # Fig. 3(d): its loss climbs back towards log 2 (chance) as it is fooled
    assert loss[-5:].mean() > loss[1:11].mean() + 0.1
    assert all(r["kl"] <= config.trpo.kl_tolerance * config.trpo.max_kl for r in rows)
