import time

import numpy as np
import pytest
import torch
from torch import nn
from torch.distributions import Categorical, Independent, Normal, kl_divergence

from visgail.learn.natural_gradient import (
    conjugate_gradient,
    fisher_vector_product,
    get_flat_params,
    set_flat_params,
    trainable,
)
from visgail.learn.nets import FlatEncoder, ImageEncoder, Policy, ValueNet
from visgail.learn.onpolicy import train_onpolicy
from visgail.learn.trpo import TRPOConfig, gae, line_search, trpo_step, value_step

pytestmark = pytest.mark.usefixtures("one_thread")


def test_conjugate_gradient_solves_spd_system():
    rng = np.random.default_rng(0)
    m = rng.normal(size=(6, 6))
    a = m @ m.T + 0.5 * np.eye(6)
    b = rng.normal(size=6)
    at, bt = torch.tensor(a), torch.tensor(b)
    x = conjugate_gradient(lambda v: at @ v, bt, iters=10)
    np.testing.assert_allclose(x.numpy(), np.linalg.solve(a, b), rtol=1e-8, atol=1e-8)
    # Fewer iterations than the dimension: only approximate, but closer than zero.
    x2 = conjugate_gradient(lambda v: at @ v, bt, iters=2)
    assert np.linalg.norm(a @ x2.numpy() - b) < np.linalg.norm(b)


def _gae_brute_force(r, v, nv, term, trunc, gamma, lam):
    t_len, n_env = r.shape
    adv = np.zeros_like(r)
    for n in range(n_env):
        for t in range(t_len):
            total = 0.0
            for k in range(t, t_len):
                delta = r[k, n] + (0.0 if term[k, n] else gamma * nv[k, n]) - v[k, n]
                total += (gamma * lam) ** (k - t) * delta
                if term[k, n] or trunc[k, n]:
                    break
            adv[t, n] = total
    return adv, adv + v


def test_gae_matches_brute_force_sum():
    rng = np.random.default_rng(1)
    shape = (9, 3)
    r, v, nv = rng.normal(size=shape), rng.normal(size=shape), rng.normal(size=shape)
    term = np.zeros(shape, dtype=bool)
    trunc = np.zeros(shape, dtype=bool)
    term[[2, 6], 0] = True
    trunc[4, 1] = True
    term[1, 2], trunc[5, 2], term[8, 2] = True, True, True
    adv, ret = gae(r, v, nv, term, trunc, 0.95, 0.97)
    want_adv, want_ret = _gae_brute_force(r, v, nv, term, trunc, 0.95, 0.97)
    np.testing.assert_allclose(adv, want_adv, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(ret, want_ret, rtol=1e-5, atol=1e-5)
    # V(final obs) matters after a truncation and not after a termination.
    nv2 = nv.copy()
    nv2[2, 0] += 100.0
    np.testing.assert_allclose(gae(r, v, nv2, term, trunc, 0.95, 0.97)[0], adv, atol=1e-6)
    nv2[4, 1] += 100.0
    assert gae(r, v, nv2, term, trunc, 0.95, 0.97)[0][4, 1] > adv[4, 1] + 90


class TinyPolicy(nn.Module):
    """A 28-parameter policy, small enough for an explicit Hessian."""

    def __init__(self, discrete: bool) -> None:
        super().__init__()
        self.discrete = discrete
        self.net = nn.Sequential(nn.Linear(3, 4), nn.Tanh(), nn.Linear(4, 2))
        self.log_std = nn.Parameter(torch.tensor([-0.3, 0.2]))

    def forward(self, obs):
        out = self.net(obs)
        if self.discrete:
            return Categorical(logits=out)
        return Independent(Normal(out, self.log_std.exp().expand_as(out)), 1)


def _functional(policy, obs, flat):
    """``policy(obs)`` with its parameters replaced by the flat vector ``flat``."""
    named, start = {}, 0
    for name, p in policy.named_parameters():
        named[name] = flat[start : start + p.numel()].view_as(p)
        start += p.numel()
    return torch.func.functional_call(policy, named, (obs,))


@pytest.mark.parametrize("discrete", [True, False])
def test_fvp_matches_explicit_fisher(discrete):
    torch.manual_seed(0)
    policy = TinyPolicy(discrete).double()
    obs = torch.randn(7, 3, dtype=torch.float64)
    theta = get_flat_params(trainable(policy))
    with torch.no_grad():
        old = policy(obs)
    hess = torch.autograd.functional.hessian(lambda f: kl_divergence(old, _functional(policy, obs, f)).mean(), theta)
    v = torch.randn(theta.numel(), dtype=torch.float64)
    got = fisher_vector_product(policy, obs, v, damping=0.1)
    torch.testing.assert_close(got, hess @ v + 0.1 * v, rtol=1e-8, atol=1e-10)
    if discrete:
        # The KL Hessian is the Fisher matrix E_s sum_a pi(a|s) grad log pi grad log pi^T.
        jac = torch.autograd.functional.jacobian(lambda f: _functional(policy, obs, f).logits, theta)
        probs = old.probs
        fisher = torch.einsum("ba,bap,baq->pq", probs, jac, jac) / obs.shape[0]
        torch.testing.assert_close(hess, fisher, rtol=1e-8, atol=1e-10)
    # A half subsample is the explicit Hessian of the KL over those observations only.
    gen = torch.Generator().manual_seed(3)
    idx = torch.randperm(7, generator=torch.Generator().manual_seed(3))[:4]
    sub_hess = torch.autograd.functional.hessian(
        lambda f: kl_divergence(policy(obs[idx]), _functional(policy, obs[idx], f)).mean(), theta
    )
    got_sub = fisher_vector_product(policy, obs, v, damping=0.0, subsample=0.5, generator=gen)
    torch.testing.assert_close(got_sub, sub_hess @ v, rtol=1e-8, atol=1e-10)


def test_line_search_backtracks_to_kl_bound():
    x0, step = torch.zeros(2), torch.tensor([2.0, 0.0])

    def evaluate(x):  # surrogate grows linearly, KL quadratically: 4 f^2 at fraction f
        return float(x[0]), float(x[0] ** 2)

    exact = line_search(evaluate, x0, step, 2.0, max_kl=0.8, kl_tolerance=1.0)
    assert exact.accepted and exact.step_fraction == 0.25 and exact.tries == 4
    torch.testing.assert_close(exact.params, torch.tensor([0.5, 0.0]))
    loose = line_search(evaluate, x0, step, 2.0, max_kl=0.8, kl_tolerance=1.5)
    assert loose.accepted and loose.step_fraction == 0.5


def test_line_search_rejects_worse_or_disappointing_steps():
    x0, step = torch.zeros(2), torch.tensor([1.0, 1.0])
    worse = line_search(lambda x: (-float(x.sum()), 0.0), x0, step, 2.0, max_kl=1.0)
    assert not worse.accepted and worse.step_fraction == 0.0 and torch.equal(worse.params, x0)
    assert worse.tries == 11
    # Improves, but by 5% of the first-order prediction: below the 0.1 accept ratio.
    small = line_search(lambda x: (0.05 * float(x.sum()), 0.0), x0, step, 2.0, max_kl=1.0)
    assert not small.accepted
    ok = line_search(lambda x: (0.2 * float(x.sum()), 0.0), x0, step, 2.0, max_kl=1.0)
    assert ok.accepted and ok.step_fraction == 1.0


def _toy_batch(discrete: bool):
    torch.manual_seed(0)
    policy = Policy(FlatEncoder(4), discrete=discrete, act_dim=2)
    obs = torch.randn(512, 4)
    with torch.no_grad():
        dist = policy(obs)
        actions = dist.sample()
        logp = dist.log_prob(actions)
    # Reward action 0 (discrete) or a large first component (continuous).
    adv = (actions == 0).float() * 2 - 1 if discrete else actions[:, 0] - actions[:, 0].mean()
    return policy, obs, actions, adv, logp


@pytest.mark.parametrize("discrete", [True, False])
def test_trpo_step_improves_surrogate_within_trust_region(discrete):
    policy, obs, actions, adv, logp = _toy_batch(discrete)
    with torch.no_grad():
        old = policy(obs)
    config = TRPOConfig()
    stats = trpo_step(policy, obs, actions, adv, logp, config)
    with torch.no_grad():
        new = policy(obs)
    kl = float(kl_divergence(old, new).mean())
    assert stats["accepted"] == 1.0
    assert stats["surrogate_after"] > stats["surrogate_before"]
    assert kl == pytest.approx(stats["kl"], rel=1e-4)
    assert 0.1 * config.max_kl < kl <= config.kl_tolerance * config.max_kl
    if discrete:
        assert float(new.probs[:, 0].mean()) > float(old.probs[:, 0].mean())
    else:
        assert float(new.mean[:, 0].mean()) > float(old.mean[:, 0].mean())


def test_trpo_step_exact_kl_bound_and_recomputed_log_probs():
    policy, obs, actions, adv, logp = _toy_batch(True)
    start = get_flat_params(trainable(policy))
    config = TRPOConfig(kl_tolerance=1.0, fvp_subsample=0.25)
    given = trpo_step(policy, obs, actions, adv, logp, config, generator=torch.Generator().manual_seed(0))
    after_given = get_flat_params(trainable(policy))
    assert given["accepted"] == 1.0 and given["kl"] <= config.max_kl
    set_flat_params(trainable(policy), start)
    recomputed = trpo_step(policy, obs, actions, adv, None, config, generator=torch.Generator().manual_seed(0))
    torch.testing.assert_close(get_flat_params(trainable(policy)), after_given)
    assert recomputed["kl"] == pytest.approx(given["kl"])


def test_trpo_step_names_non_finite_inputs():
    policy, obs, actions, adv, logp = _toy_batch(True)
    adv[3] = float("nan")
    with pytest.raises(FloatingPointError, match="advantages"):
        trpo_step(policy, obs, actions, adv, logp, TRPOConfig())


def test_config_refuses_unknown_advantage_norm():
    with pytest.raises(ValueError, match="advantage_norm"):
        TRPOConfig(advantage_norm="mean")


def test_value_step_fits_returns():
    torch.manual_seed(0)
    net = ValueNet(FlatEncoder(4))
    obs = torch.randn(256, 4)
    returns = 3 * obs[:, 0] - obs[:, 1]
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    stats = value_step(net, opt, obs, returns, epochs=10, batch_size=64, generator=torch.Generator().manual_seed(0))
    assert stats["value_loss_after"] < 0.1 * stats["value_loss_before"]


def _cartpole_nets():
    torch.manual_seed(0)
    return Policy(FlatEncoder(4), discrete=True, act_dim=2), ValueNet(FlatEncoder(4))


def test_train_trpo_solves_cartpole():
    policy, value = _cartpole_nets()
    # CartPole needs a longer horizon than the grid games' 0.95; a faster baseline fit.
    config = TRPOConfig(gamma=0.99, value_lr=1e-3)
    start = time.perf_counter()
    history = train_onpolicy(
        "CartPole-v1", policy, value, config, iterations=20, n_steps=256, seed=0, num_envs=8, progress=False
    )
    wall = time.perf_counter() - start
    returns = [row["mean_return"] for row in history]
    print(f"CartPole TRPO: {wall:.1f} s, mean returns {np.round(returns, 1).tolist()}")
    assert len(history) == 20 and history[-1]["env_steps"] == 20 * 256 * 8
    assert returns[0] < 50  # a random policy lasts about 20 steps
    assert max(returns) == 500.0
    assert np.mean(returns[-3:]) >= 450
    assert all(row["kl"] <= config.kl_tolerance * config.max_kl for row in history)


def test_train_trpo_names_iteration_of_non_finite_reward():
    policy, value = _cartpole_nets()
    with pytest.raises(FloatingPointError, match="iteration 0: rewards"):
        train_onpolicy(
            "CartPole-v1",
            policy,
            value,
            TRPOConfig(),
            iterations=2,
            n_steps=8,
            seed=0,
            num_envs=2,
            reward_fn=lambda batch: np.full(batch.rewards.shape, np.nan),
            progress=False,
        )


class TinyConvPolicy(nn.Module):
    """A small CNN policy in the shape of the paper's (conv - LeakyReLU - FC, Tanh mean or
    logits), with the state-independent log-std."""

    def __init__(self, discrete: bool) -> None:
        super().__init__()
        self.discrete = discrete
        self.conv = nn.Sequential(nn.Conv2d(2, 3, 3, stride=2), nn.LeakyReLU(), nn.Flatten())
        self.head = nn.Sequential(nn.Linear(12, 5), nn.LeakyReLU(), nn.Linear(5, 3 if discrete else 2))
        self.log_std = nn.Parameter(torch.tensor([-0.3, 0.2]))

    def forward(self, obs):
        out = self.head(self.conv(obs))
        if self.discrete:
            return Categorical(logits=out)
        return Independent(Normal(torch.tanh(out), self.log_std.exp().expand_as(out)), 1)


@pytest.mark.parametrize("discrete", [True, False])
@pytest.mark.parametrize("subsample", [1.0, 0.5])
def test_gauss_newton_fvp_equals_double_backward(discrete, subsample):
    torch.manual_seed(1)
    policy = TinyConvPolicy(discrete).double()
    obs = torch.randn(6, 2, 5, 5, dtype=torch.float64)
    v = torch.randn(get_flat_params(trainable(policy)).numel(), dtype=torch.float64)
    got, want = (
        fisher_vector_product(
            policy, obs, v, damping=0.1, subsample=subsample, generator=torch.Generator().manual_seed(2), method=method
        )
        for method in ("gauss_newton", "double_backward")
    )
    torch.testing.assert_close(got, want, rtol=1e-9, atol=1e-12)
    assert (got - 0.1 * v).norm() > 0.1 * got.norm()  # the Fisher part is not negligible


def test_gauss_newton_fvp_equals_double_backward_on_image_policy():
    torch.manual_seed(0)
    policy = Policy(ImageEncoder(), discrete=False)
    obs = torch.randint(0, 256, (3, 53, 53, 3), dtype=torch.uint8)
    v = torch.randn(get_flat_params(trainable(policy)).numel())
    got, want = (
        fisher_vector_product(policy, obs, v, damping=0.0, method=m) for m in ("gauss_newton", "double_backward")
    )
    torch.testing.assert_close(got, want, rtol=1e-4, atol=1e-4 * float(want.abs().max()))


def test_fvp_refuses_unknown_method():
    policy = TinyPolicy(True)
    with pytest.raises(ValueError, match="method must be one of"):
        fisher_vector_product(policy, torch.randn(2, 3), torch.zeros(28), damping=0.1, method="exact")


def test_value_step_uses_given_values_for_the_loss_before():
    torch.manual_seed(0)
    obs, returns = torch.randn(32, 4), torch.randn(32)
    stats = []
    for given in (False, True):
        torch.manual_seed(1)
        net = ValueNet(FlatEncoder(4))
        opt = torch.optim.Adam(net.parameters(), lr=1e-3)
        with torch.no_grad():
            values = net(obs) if given else None
        stats.append(
            value_step(
                net,
                opt,
                obs,
                returns,
                epochs=2,
                batch_size=8,
                generator=torch.Generator().manual_seed(0),
                values=values,
            )
        )
    assert stats[0] == pytest.approx(stats[1], rel=1e-6)
    with pytest.raises(ValueError, match="values must have"):
        value_step(net, opt, obs, returns, epochs=1, batch_size=8, values=torch.zeros(3))
