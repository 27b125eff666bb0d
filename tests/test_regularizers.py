"""Discriminator regularisers (visgail.learn.regularizers) and the GAIL options that use
them: penalties checked by hand on a linear head, spectral norm's largest singular
value, penalised discriminators still separating separable data, bad settings named."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from torch import nn

from visgail.env.datasets import generate_dataset
from visgail.learn.adversarial import GANConfig, WGANConfig, discriminator_optimizer, train_discriminator
from visgail.learn.gail import GAILConfig, train_gail
from visgail.learn.nets import Discriminator, FlatEncoder
from visgail.learn.ppo import PPOConfig
from visgail.learn.regularizers import gradient_penalty, spectral_norm

pytestmark = pytest.mark.usefixtures("one_thread")


def test_penalties_of_a_linear_head_by_hand():
    head = nn.Linear(3, 1, bias=False)
    with torch.no_grad():
        head.weight.copy_(torch.tensor([[3.0, 0.0, 4.0]]))  # |grad| = 5 everywhere
    z_e, z_p = torch.randn(8, 3), torch.randn(8, 3)
    rng = np.random.default_rng(0)
    assert math.isclose(gradient_penalty(head, z_e, z_p, "r1", rng).item(), 25.0, rel_tol=1e-6)
    assert math.isclose(gradient_penalty(head, z_e, z_p, "gp", rng).item(), 16.0, rel_tol=1e-6)
    with pytest.raises(ValueError, match="unknown gradient penalty 'l2'"):
        gradient_penalty(head, z_e, z_p, "l2", rng)


def test_spectral_norm_bounds_each_layer():
    torch.manual_seed(0)
    net = spectral_norm(nn.Sequential(nn.Linear(6, 16), nn.LeakyReLU(), nn.Linear(16, 1)))
    for _ in range(20):  # power iterations run on forwards in training mode
        net(torch.randn(4, 6))
    for layer in (net[0], net[2]):
        assert torch.linalg.matrix_norm(layer.weight.detach(), ord=2) == pytest.approx(1.0, abs=0.05)


def separable(n=256, seed=0):
    rng = np.random.default_rng(seed)
    e = rng.normal(1.0, 0.5, (n, 4)).astype(np.float32)
    p = rng.normal(-1.0, 0.5, (n, 4)).astype(np.float32)
    return (e, np.zeros(n, np.int64)), (p, np.ones(n, np.int64))


@pytest.mark.parametrize(
    "config",
    [
        GANConfig(lr=1e-2, steps=30, batch_size=64, grad_penalty=1.0, penalty="r1"),
        GANConfig(lr=1e-2, steps=30, batch_size=64, grad_penalty=1.0, penalty="gp"),
        WGANConfig(lr=1e-3, warmup_iterations=0, critic_iters=30, batch_size=64, grad_penalty=10.0),
    ],
    ids=["gan-r1", "gan-gp", "wgan-gp"],
)
def test_penalised_discriminators_separate_separable_data(config):
    torch.manual_seed(0)
    disc = Discriminator(FlatEncoder(4), discrete=True, act_dim=2)
    opt = discriminator_optimizer(disc.parameters(), config)
    expert, policy = separable()
    rng = np.random.default_rng(0)
    first = train_discriminator(disc, opt, expert, policy, config, iteration=0, rng=rng)
    last = train_discriminator(disc, opt, expert, policy, config, iteration=1, rng=rng)
    assert "penalty" in last and last["acc"] > 0.95
    assert last["loss"] < first["loss"]
    if isinstance(config, WGANConfig):  # no clipping: weights leave [-0.01, 0.01]
        assert max(p.detach().abs().max().item() for p in disc.parameters()) > config.clip


@pytest.mark.parametrize(
    "make,match",
    [
        (lambda: GANConfig(penalty="l2"), "GANConfig.penalty 'l2'"),
        (lambda: GANConfig(grad_penalty=-1.0), "GANConfig.grad_penalty must be a number >= 0"),
        (lambda: WGANConfig(grad_penalty=-1.0), "WGANConfig.grad_penalty must be a number >= 0"),
        (lambda: GAILConfig(obs_type="manyhot", encoder="keypoints"), "encoder='keypoints' reads images"),
        (lambda: GAILConfig(encoder="resnet"), "unknown encoder 'resnet': choose one of \\['paper', 'keypoints'\\]"),
        (lambda: GAILConfig(reward_norm="minmax"), "unknown reward_norm 'minmax'"),
        (lambda: GAILConfig(discriminator="airl", disc_spectral_norm=True), "disc_spectral_norm applies"),
    ],
)
def test_bad_settings_are_named(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_keypoint_gail_with_every_option_runs(tmp_path):
    expert = generate_dataset(1, 8, obs_type="image", action_type="discrete", seed=0)
    config = GAILConfig(
        action_type="discrete",
        encoder="keypoints",
        discriminator="gan",
        gan=GANConfig(batch_size=64, grad_penalty=1.0),
        disc_spectral_norm=True,
        reward_norm="std",
        policy_optimizer="ppo",
        ppo=PPOConfig(epochs=1, minibatch_size=256, entropy_coef=0.01),
        rollout="episodes",
        num_envs=16,
        n_steps=128,
        iterations=2,
    )
    models, rows = train_gail(config, expert, tmp_path, seed=0, progress=False)
    assert models.policy.encoder.__class__.__name__ == "CellKeypointEncoder"
    assert all(r["reward_std"] > 0 and r["disc_penalty"] >= 0 for r in rows)
    assert rows[-1]["env_steps"] == 2 * 16 * 128
