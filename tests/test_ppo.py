"""PPO (visgail.learn.ppo): the clipped surrogate and value clip by hand, bad settings
named, PPO solving CartPole through visgail.learn.onpolicy, and GAIL+PPO on CartPole
reaching the expert's 500."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import torch

from visgail.learn.cartpole import cartpole_demonstrations, cartpole_gail_config, run_episodes, train_cartpole_gail
from visgail.learn.evaluate import torch_policy
from visgail.learn.gail import GAILConfig
from visgail.learn.nets import FlatEncoder, Policy, ValueNet
from visgail.learn.onpolicy import train_onpolicy
from visgail.learn.ppo import PPOConfig, clipped_surrogate, ppo_optimizer, ppo_step, value_loss

pytestmark = pytest.mark.usefixtures("one_thread")


def test_clipped_surrogate_by_hand():
    old = torch.zeros(4)
    logp = torch.log(torch.tensor([1.5, 1.5, 0.5, 0.5]))  # ratios 1.5, 1.5, 0.5, 0.5
    adv = torch.tensor([1.0, -1.0, 1.0, -1.0])
    surrogate, ratio = clipped_surrogate(logp, old, adv, clip=0.2)
    # min(1.5, 1.2) = 1.2; min(-1.5, -1.2) = -1.5; min(0.5, 0.8) = 0.5; min(-0.5, -0.8) = -0.8
    assert math.isclose(float(surrogate), (1.2 - 1.5 + 0.5 - 0.8) / 4, rel_tol=1e-6)
    assert torch.allclose(ratio, torch.tensor([1.5, 1.5, 0.5, 0.5]))


def test_value_clip_by_hand():
    values, old, ret = torch.tensor([2.0, 0.0]), torch.tensor([0.0, 0.0]), torch.tensor([3.0, 1.0])
    assert math.isclose(float(value_loss(values, old, ret, None)), (1.0 + 1.0) / 2)
    # clipped value of sample 0: 0 + clip(2, -0.5, 0.5) = 0.5, error 2.5^2 > 1
    assert math.isclose(float(value_loss(values, old, ret, 0.5)), (6.25 + 1.0) / 2)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"clip": 0.0}, "PPOConfig.clip"),
        ({"epochs": 0}, "PPOConfig.epochs"),
        ({"minibatch_size": 2.5}, "PPOConfig.minibatch_size"),
        ({"gamma": 1.5}, "PPOConfig.gamma"),
        ({"entropy_coef": -0.1}, "PPOConfig.entropy_coef"),
        ({"value_clip": 0.0}, "PPOConfig.value_clip"),
    ],
)
def test_bad_settings_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PPOConfig(**kwargs)


def test_unknown_policy_optimizer_is_named():
    with pytest.raises(ValueError, match="policy_optimizer 'sgd': choose one of \\['trpo', 'ppo'\\]"):
        GAILConfig(policy_optimizer="sgd")


def _cartpole_nets():
    torch.manual_seed(0)
    return Policy(FlatEncoder(4), discrete=True, act_dim=2), ValueNet(FlatEncoder(4))


@pytest.mark.parametrize("shared", [False, True])
def test_ppo_step_improves_the_surrogate_and_checks_shapes(shared):
    """Separate nets take one backward pass for both losses; a value net that shares the
    policy's encoder is stepped after the policy, on the moved encoder."""
    policy, value = _cartpole_nets()
    if shared:
        encoder = torch.nn.Linear(4, 8)
        encoder.out_dim = 8
        policy, value = Policy(encoder, discrete=True, act_dim=2), ValueNet(encoder)
    gen = torch.Generator().manual_seed(0)
    obs = torch.randn(256, 4, generator=gen)
    actions = torch.randint(0, 2, (256,), generator=gen)
    with torch.no_grad():
        old_logp = policy.log_prob(obs, actions)
        old_values = value(obs)
    adv = torch.where(actions == 1, 1.0, -1.0)  # action 1 is better everywhere
    returns = torch.ones(256)
    config = PPOConfig(epochs=4, minibatch_size=64)
    p_opt, v_opt = ppo_optimizer(policy, config), ppo_optimizer(value, config)
    stats = ppo_step(policy, value, p_opt, v_opt, obs, actions, old_logp, adv, returns, old_values, config)
    with torch.no_grad():
        p_right = policy(obs).probs[:, 1].mean()
    assert p_right > 0.55 and stats["kl"] > 0 and stats["value_loss_after"] < stats["value_loss_before"]
    assert 0 <= stats["clip_frac"] <= 1 and stats["epochs_run"] == 4
    with pytest.raises(ValueError, match="advantages must have shape \\(256,\\)"):
        ppo_step(policy, value, p_opt, v_opt, obs, actions, old_logp, adv[:10], returns, old_values, config)


def test_ppo_solves_cartpole():
    policy, value = _cartpole_nets()
    config = PPOConfig()  # stable-baselines3's defaults
    start = time.perf_counter()
    history = train_onpolicy(
        "CartPole-v1", policy, value, config, iterations=16, n_steps=256, seed=0, num_envs=8, progress=False
    )
    returns = [row["mean_return"] for row in history]
    print(f"CartPole PPO: {time.perf_counter() - start:.1f} s, mean returns {np.round(returns, 0).tolist()}")
    assert returns[0] < 50  # a random policy lasts about 20 steps
    assert np.mean(returns[-3:]) >= 475


def test_gail_with_ppo_reaches_the_experts_500():
    demos = cartpole_demonstrations(10, seed=0)
    config = cartpole_gail_config(policy_optimizer="ppo", iterations=20)
    start = time.perf_counter()
    models, rows = train_cartpole_gail(config, demos, seed=0, progress=False)
    returns = [r["mean_return"] for r in rows]
    evaluation = run_episodes(torch_policy(models.policy, deterministic=True), 10, seed=1000)
    print(f"CartPole GAIL+PPO: {time.perf_counter() - start:.1f} s, returns {np.round(returns, 0).tolist()}")
    assert returns[0] < 50
    assert np.mean(returns[-3:]) >= 475 and evaluation.returns.mean() >= 475
    assert models.policy_opt is not None and "approx_kl" in rows[-1]


def test_kl_of_a_nearly_deterministic_policy_stays_finite():
    from torch.distributions import Categorical, kl_divergence

    from visgail.learn.ppo import mean_kl

    old, new = Categorical(logits=torch.tensor([[0.0, -50.0]])), Categorical(logits=torch.tensor([[0.0, -200.0]]))
    assert math.isinf(float(kl_divergence(old, new)))  # torch's: new's probability underflowed to 0
    assert float(mean_kl(old, new)) == pytest.approx(math.exp(-50) * 150, rel=1e-3)
    a, b = Categorical(logits=torch.randn(6, 4)), Categorical(logits=torch.randn(6, 4))
    assert float(mean_kl(a, b)) == pytest.approx(float(kl_divergence(a, b).mean()), rel=1e-5)
