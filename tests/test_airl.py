"""AIRL's discriminator on hand-checkable inputs: the form of f, the expert transitions,
and that it learns to tell expert-like transitions from others and rewards them more."""

import numpy as np
import pytest
import torch

from visgail.env.datasets import DatasetMeta, ExpertDataset
from visgail.learn.airl import (
    AIRLConfig,
    AIRLDiscriminator,
    Transitions,
    airl_reward,
    expert_transitions,
    policy_log_probs,
    train_airl,
)
from visgail.learn.nets import FlatEncoder, Policy

pytestmark = pytest.mark.usefixtures("one_thread")


def test_f_is_g_plus_discounted_next_h_minus_h():
    torch.manual_seed(0)
    disc = AIRLDiscriminator(FlatEncoder(3), gamma=0.9)
    s, s2 = torch.randn(5, 3), torch.randn(5, 3)
    term = torch.tensor([False, True, False, False, True])
    g = disc.g(s).squeeze(-1)
    h, h2 = disc.h(s).squeeze(-1), disc.h(s2).squeeze(-1)
    want = g + 0.9 * h2 * (~term).float() - h
    torch.testing.assert_close(disc.f(s, s2, term), want)
    log_pi = torch.randn(5)
    torch.testing.assert_close(disc(s, s2, term, log_pi), want - log_pi)  # logit of D = f - log pi
    # a terminal step's f does not depend on s'
    torch.testing.assert_close(disc.f(s, s2 * 0 + 7, term)[term], want[term])


def _dataset(lengths, successes) -> ExpertDataset:
    starts = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    n = int(starts[-1])
    obs = np.arange(n, dtype=np.uint8).reshape(n, 1)  # row i holds i
    meta = DatasetMeta(1, "image", "continuous", len(lengths), 0, 0.1, None, None, 300)
    return ExpertDataset(
        obs,
        np.zeros((n, 2), np.float32),
        np.zeros((n, 2), np.float32),
        starts,
        np.array(successes),
        tuple("m" for _ in lengths),
        meta,
    )


def test_expert_transitions_follow_trajectories():
    tr = expert_transitions(_dataset([3, 2, 2], [True, False, True]))
    # rows 0,1,2 | 3,4 | 5,6; trajectory 1 was capped: its last row (4) has no s' and is dropped
    assert tr.obs[:, 0].tolist() == [0, 1, 2, 3, 5, 6]
    assert tr.terminal.tolist() == [False, False, True, False, False, True]
    nxt = tr.next_obs[:, 0]
    assert nxt[~tr.terminal].tolist() == [1, 2, 4, 6]


def _toy(rng, n, expert: bool) -> Transitions:
    """States in [-1, 1]^2; the expert halves its distance to the origin each step, the
    other agent moves at random."""
    s = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
    a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
    s2 = 0.5 * s if expert else np.clip(s + 0.5 * a, -1, 1).astype(np.float32)
    return Transitions(s, a, s2, np.zeros(n, bool))


def test_discriminator_learns_to_separate_and_rewards_expert_like_transitions_more():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    disc = AIRLDiscriminator(FlatEncoder(2), gamma=0.9)
    policy = Policy(FlatEncoder(2), discrete=False, log_std_init=0.0)
    opt = torch.optim.Adam(disc.parameters(), lr=1e-3)
    expert, other = _toy(rng, 512, True), _toy(rng, 512, False)
    cfg = AIRLConfig(batch_size=128, steps=50)
    first = train_airl(disc, opt, policy, expert, other, AIRLConfig(batch_size=128, steps=1), rng=rng)
    for _ in range(8):
        last = train_airl(disc, opt, policy, expert, other, cfg, rng=rng)
    assert last["loss"] < 0.6 * first["loss"]
    assert last["acc"] > 0.85
    # held-out transitions: expert-like ones earn more reward, and r = f - log pi exactly
    r_e, f_e = airl_reward(disc, policy, _toy(rng, 256, True))
    held = _toy(rng, 256, False)
    r_o, f_o = airl_reward(disc, policy, held)
    assert r_e.mean() > r_o.mean() + 1.0 and f_e.mean() > f_o.mean() + 1.0
    np.testing.assert_allclose(r_o, f_o - policy_log_probs(policy, held.obs, held.actions), rtol=1e-5, atol=1e-5)
