"""Discriminator and critic updates on separable toy data, reward signs, schedules."""

import numpy as np
import pytest
import torch

from visgail.learn import adversarial as adv
from visgail.learn.nets import Discriminator, FlatEncoder, ImageEncoder

pytestmark = pytest.mark.usefixtures("one_thread")


def _toy(n=2000, seed=0):
    """Expert pairs around +1, policy pairs around -1: separable, (N, 4) obs and (N, 2) actions."""
    rng = np.random.default_rng(seed)
    e_obs = rng.normal(1.0, 0.5, (n, 4)).astype(np.float32)
    p_obs = rng.normal(-1.0, 0.5, (n, 4)).astype(np.float32)
    e_act = rng.uniform(0.0, 1.0, (n, 2)).astype(np.float32)
    p_act = rng.uniform(-1.0, 0.0, (n, 2)).astype(np.float32)
    return (e_obs, e_act), (p_obs, p_act)


def _disc(seed=0):
    torch.manual_seed(seed)
    return Discriminator(FlatEncoder(4), discrete=False)


def _accuracy(scores_e, scores_p, threshold):
    return 0.5 * ((scores_e > threshold).mean() + (scores_p <= threshold).mean())


def test_gan_discriminator_accuracy_rises_on_separable_data():
    expert, policy = _toy()
    disc = _disc()
    opt = adv.discriminator_optimizer(disc.parameters(), adv.GANConfig(lr=1e-3))
    rng = np.random.default_rng(0)
    first = adv.gan_step(disc, opt, *expert, *policy, rng=rng, batch_size=128)
    for _ in range(100):
        last = adv.gan_step(disc, opt, *expert, *policy, rng=rng, batch_size=128)
    se, sp = adv.discriminator_scores(disc, *expert), adv.discriminator_scores(disc, *policy)
    assert _accuracy(se, sp, 0.0) > 0.98  # logit > 0 means "expert"
    assert last["acc"] > 0.95 and last["loss"] < first["loss"] - 0.3
    assert last["d_expert"] > 0.8 > 0.2 > last["d_policy"]
    # D = P(expert): the expert's rewards beat the policy's in every form
    for kind in ("neg_log_1m_d", "log_d"):
        assert adv.reward(kind, se).mean() > adv.reward(kind, sp).mean()


def test_wgan_critic_gap_rises_and_weights_stay_clipped():
    expert, policy = _toy()
    disc = _disc()
    cfg = adv.WGANConfig()
    adv.clip_weights(disc.parameters(), cfg.clip)
    gap0 = adv.discriminator_scores(disc, *expert).mean() - adv.discriminator_scores(disc, *policy).mean()
    opt = adv.discriminator_optimizer(disc.parameters(), cfg)
    assert isinstance(opt, torch.optim.RMSprop) and opt.param_groups[0]["lr"] == 5e-5
    rng = np.random.default_rng(0)
    stats = [adv.wgan_critic_step(disc, opt, *expert, *policy, rng=rng, batch_size=100) for _ in range(100)]
    assert all(p.abs().max() <= cfg.clip + 1e-9 for p in disc.parameters())
    se, sp = adv.discriminator_scores(disc, *expert), adv.discriminator_scores(disc, *policy)
    gap = se.mean() - sp.mean()
    assert gap > 0.02 and gap > abs(gap0) + 0.02  # f high for expert, and it grew
    assert stats[-1]["gap"] > stats[0]["gap"] and stats[-1]["gap"] == pytest.approx(-stats[-1]["loss"])
    assert _accuracy(se, sp, 0.5 * (se.mean() + sp.mean())) > 0.95 and stats[-1]["acc"] > 0.95


def test_train_discriminator_follows_the_schedules():
    expert, policy = _toy(300)
    disc = _disc()
    wcfg = adv.WGANConfig()
    stats = adv.train_discriminator(
        disc,
        adv.discriminator_optimizer(disc.parameters(), wcfg),
        expert,
        policy,
        wcfg,
        iteration=0,
        rng=np.random.default_rng(0),
        clip_params=disc.net.parameters(),
    )  # a one-shot generator
    assert stats["steps"] == 120 and {"loss", "gap", "acc"} <= stats.keys()
    assert max(p.abs().max().item() for p in disc.net.parameters()) <= wcfg.clip + 1e-9
    gcfg = adv.GANConfig(steps=3)
    stats = adv.train_discriminator(
        disc,
        adv.discriminator_optimizer(disc.parameters(), gcfg),
        expert,
        policy,
        gcfg,
        iteration=9,
        rng=np.random.default_rng(0),
    )
    assert stats["steps"] == 3 and {"loss", "acc_expert", "acc_policy"} <= stats.keys()
    assert [adv.critic_iterations(i) for i in range(8)] == [120, 100, 80, 60, 40, 20, 10, 10]
    with pytest.raises(ValueError, match="iteration"):
        adv.critic_iterations(-1)
    with pytest.raises(TypeError, match="GANConfig or WGANConfig"):
        adv.discriminator_optimizer(disc.parameters(), object())


def test_reward_forms_and_signs():
    s = np.linspace(-50.0, 50.0, 201)
    r = {k: adv.reward(k, s) for k in adv.REWARD_KINDS}
    assert all(np.isfinite(v).all() for v in r.values())
    assert (r["neg_log_1m_d"] >= 0).all() and (r["log_d"] <= 0).all()
    mid = np.abs(s) < 10
    d = 1.0 / (1.0 + np.exp(-s[mid]))
    np.testing.assert_allclose(r["neg_log_1m_d"][mid], -np.log(1.0 - d), rtol=1e-9)
    np.testing.assert_allclose(r["log_d"][mid], np.log(d), rtol=1e-9)
    np.testing.assert_allclose(r["infogail"], 2.0 + 0.1 * s)
    np.testing.assert_array_equal(r["critic"], s)
    assert all(np.all(np.diff(v) > 0) for v in r.values())  # higher score, higher reward
    t = torch.tensor([0.0, 3.0], requires_grad=True)
    out = adv.reward("log_d", t)
    assert isinstance(out, torch.Tensor) and out.requires_grad
    with pytest.raises(ValueError, match="neg_log_1m_d.*log_d.*infogail.*critic"):
        adv.reward("gail", s)


def test_minibatches_of_uint8_images_are_sampled_reproducibly():
    torch.manual_seed(0)
    disc = Discriminator(ImageEncoder(), discrete=True)
    rng = np.random.default_rng(1)
    obs = rng.integers(0, 256, (40, 53, 53, 3), dtype=np.uint8)
    act = rng.integers(0, 4, 40)
    opt = adv.discriminator_optimizer(disc.parameters(), adv.GANConfig())
    stats = adv.gan_step(disc, opt, obs, act, obs[::-1].copy(), act, rng=np.random.default_rng(0), batch_size=8)
    assert np.isfinite(stats["loss"])
    a = adv.sample_indices(1000, 50, np.random.default_rng(5))
    assert len(set(a.tolist())) == 50 and np.array_equal(a, adv.sample_indices(1000, 50, np.random.default_rng(5)))
    assert sorted(adv.sample_indices(7, 50, np.random.default_rng(5)).tolist()) == list(range(7))
    r = adv.discriminator_reward(disc, obs, act, "neg_log_1m_d", batch_size=16)
    assert r.shape == (40,) and r.dtype == np.float64 and (r >= 0).all()
    with pytest.raises(ValueError, match="40 observations but 3 actions"):
        adv.gan_step(disc, opt, obs, act[:3], obs, act, rng=rng)


@pytest.mark.parametrize("config", [adv.WGANConfig(), adv.GANConfig()])
def test_discriminator_optimizer_steps_like_the_plain_optimizer(config):
    """The multi-tensor (foreach / fused) optimizers make the plain optimizer's updates."""
    nets = [_disc(0), _disc(0)]
    plain = (
        torch.optim.RMSprop(nets[0].parameters(), lr=config.lr)
        if isinstance(config, adv.WGANConfig)
        else torch.optim.Adam(nets[0].parameters(), lr=config.lr, betas=config.betas)
    )
    opts = [plain, adv.discriminator_optimizer(nets[1].parameters(), config)]
    obs, act = torch.randn(16, 4), torch.randn(16, 2)
    for _ in range(3):
        for net, opt in zip(nets, opts):
            opt.zero_grad()
            net(obs, act).square().mean().backward()
            opt.step()
    for a, b in zip(nets[0].parameters(), nets[1].parameters()):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-7)
    assert not torch.equal(next(_disc(0).parameters()), next(nets[1].parameters()))  # they did move


def test_image_encoder_matches_its_layers_forward_and_backward():
    """The channels-last forward (in-place LeakyReLU, layout-keeping flatten) computes
    ``self.conv`` on the normalised NCHW frames, values and gradients."""
    torch.manual_seed(0)
    enc = ImageEncoder()
    obs = torch.randint(0, 256, (4, 53, 53, 3), dtype=torch.uint8)
    weight = torch.randn(4, enc.out_dim)
    got = enc(obs)
    (got * weight).sum().backward()
    grads = [p.grad.clone() for p in enc.parameters()]
    enc.zero_grad()
    want = enc.conv(((obs.float() - 128.0) / 128.0).permute(0, 3, 1, 2).contiguous())
    (want * weight).sum().backward()
    assert got.shape == (4, 9216) and got.is_contiguous()
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-6)
    for g, p in zip(grads, enc.parameters()):
        torch.testing.assert_close(g, p.grad, rtol=1e-4, atol=1e-5)


def test_image_encoder_and_its_nets_take_an_empty_batch():
    """Zero frames give zero rows, with and without gradients (the contiguous copy must not
    hand the in-place LeakyReLU an alias of its input)."""
    enc = ImageEncoder()
    empty = torch.zeros(0, 53, 53, 3, dtype=torch.uint8)
    assert enc(empty).shape == (0, enc.out_dim)
    disc = Discriminator(enc, discrete=False)
    assert disc(empty, torch.zeros(0, 2)).shape == (0,)
    with torch.no_grad():
        assert enc(empty).shape == (0, enc.out_dim)
