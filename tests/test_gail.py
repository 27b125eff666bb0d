"""GAIL end to end at a tiny budget: it runs, writes metrics and a checkpoint, resumes
exactly, and refuses foreign or mismatched checkpoints; the same for the DAC absorbing
and AIRL options, plus the absorbing bookkeeping and the sign of its terminal bonus."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from visgail.env.datasets import generate_dataset
from visgail.learn.absorbing import absorbing_value, add_absorbing_bonus, with_absorbing
from visgail.learn.adversarial import WGANConfig
from visgail.learn.airl import AIRLConfig
from visgail.learn.checkpoint import CheckpointError, save_checkpoint
from visgail.learn.gail import GAILConfig, load_gail_policy, train_gail
from visgail.learn.rollout import RolloutBatch
from visgail.learn.trpo import gae

TINY = GAILConfig(
    iterations=4,
    num_envs=2,
    n_steps=6,
    max_steps=20,
    checkpoint_every=2,
    wgan=WGANConfig(warmup_iters=3, warmup_decrement=1, warmup_iterations=2, critic_iters=2, batch_size=32),
)


@pytest.fixture(scope="module")
def expert():
    return generate_dataset(1, 10, obs_type="image", action_type="continuous", seed=0)


def params(models):
    return torch.cat([p.detach().flatten() for p in models.policy.parameters()])


def test_runs_and_writes_metrics_and_checkpoint(expert, tmp_path):
    models, rows = train_gail(TINY, expert, tmp_path, seed=0, progress=False)
    assert [r["iteration"] for r in rows] == [0, 1, 2, 3]
    lines = [json.loads(x) for x in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    assert lines == rows
    for key in ("disc_acc_expert", "disc_acc_policy", "disc_loss", "mean_length", "success_rate", "kl", "entropy"):
        assert key in rows[0]
    assert rows[0]["disc_steps"] == 3 and rows[3]["disc_steps"] == 2
    policy, config = load_gail_policy(tmp_path)
    assert config == TINY
    for a, b in zip(policy.state_dict().values(), models.policy.state_dict().values()):
        assert torch.equal(a, b)


def test_interrupted_and_resumed_run_ends_where_the_uninterrupted_one_ends(expert, tmp_path):
    full, full_rows = train_gail(TINY, expert, tmp_path / "full", seed=1, progress=False)
    _, part_rows = train_gail(TINY, expert, tmp_path / "part", seed=1, stop_after=2, progress=False)
    assert len(part_rows) == 2
    resumed, resumed_rows = train_gail(TINY, expert, tmp_path / "part", seed=1, progress=False)
    assert torch.equal(params(full), params(resumed))
    drop = lambda r: {k: v for k, v in r.items() if not k.endswith("_s")}  # noqa: E731 (timings differ)
    assert [drop(r) for r in resumed_rows] == [drop(r) for r in full_rows]


def test_resume_refuses_another_config_and_foreign_files(expert, tmp_path):
    train_gail(TINY, expert, tmp_path, seed=2, stop_after=2, progress=False)
    with pytest.raises(CheckpointError, match="another run"):
        train_gail(TINY, expert, tmp_path, seed=3, progress=False)
    warm = {k: torch.zeros_like(v) for k, v in load_gail_policy(tmp_path)[0].state_dict().items()}
    with pytest.raises(CheckpointError, match="init_policy"):
        train_gail(TINY, expert, tmp_path, seed=2, init_policy=warm, progress=False)
    other = tmp_path / "other"
    other.mkdir()
    save_checkpoint(other / "checkpoint.pt", kind="bc", state={"x": torch.zeros(1)})
    with pytest.raises(CheckpointError, match="'bc' checkpoint"):
        train_gail(TINY, expert, other, seed=2, progress=False)
    (other / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        train_gail(TINY, expert, other, seed=2, progress=False)


def test_nan_stops_the_run_naming_iteration_and_quantity(expert, tmp_path):
    actions = expert.actions.copy()
    actions[:] = np.nan  # a corrupted demonstration set poisons the critic's loss
    poisoned = dataclasses.replace(expert, actions=actions)
    with pytest.raises(FloatingPointError, match=r"iteration 0: discriminator loss"):
        train_gail(TINY, poisoned, tmp_path, seed=0, progress=False)


def test_bad_config_and_mismatched_expert(expert, tmp_path):
    with pytest.raises(ValueError, match="discriminator"):
        GAILConfig(discriminator="vae")
    with pytest.raises(ValueError, match="reward"):
        GAILConfig(reward="bonus")
    with pytest.raises(ValueError, match="action_type"):
        train_gail(GAILConfig(action_type="discrete"), expert, tmp_path, seed=0, progress=False)


def test_clipped_actions_reach_the_discriminator(expert, tmp_path):
    """Policy pairs are scored with the env-clipped action, as the expert's are."""
    from visgail.learn.gail import _env_actions

    a = _env_actions(np.array([[3.0, -2.0], [0.5, 0.1]]), discrete=False)
    assert np.array_equal(a, np.array([[1.0, -1.0], [0.5, 0.1]], dtype=np.float32))


# ---------------------------------------------------------------- absorbing states and AIRL

# Goal0 fixed near the spawn so that some rollout episodes end in success.
NEAR = dataclasses.replace(TINY, goal_pos=(5, 5), spawn_radius=1.5, n_steps=8, iterations=3)
ABSORBING = dataclasses.replace(NEAR, absorbing=True)
AIRL = dataclasses.replace(NEAR, discriminator="airl", airl=AIRLConfig(batch_size=32, steps=2))


@pytest.fixture(scope="module")
def near_expert():
    return generate_dataset(
        1, 10, obs_type="image", action_type="continuous", seed=0, goal_pos=(5, 5), spawn_radius=1.5, max_steps=20
    )


@pytest.mark.parametrize("config", [ABSORBING, AIRL], ids=["absorbing", "airl"])
def test_new_options_resume_bit_identically(near_expert, tmp_path, config):
    full, full_rows = train_gail(config, near_expert, tmp_path / "full", seed=1, progress=False)
    train_gail(config, near_expert, tmp_path / "part", seed=1, stop_after=2, progress=False)
    resumed, resumed_rows = train_gail(config, near_expert, tmp_path / "part", seed=1, progress=False)
    assert torch.equal(params(full), params(resumed))
    for a, b in zip(full.disc.state_dict().values(), resumed.disc.state_dict().values()):
        assert torch.equal(a, b)
    drop = lambda r: {k: v for k, v in r.items() if not k.endswith("_s")}  # noqa: E731
    assert [drop(r) for r in resumed_rows] == [drop(r) for r in full_rows]
    policy, saved = load_gail_policy(tmp_path / "full")
    assert saved == config


def test_run_identity_includes_the_new_fields(near_expert, tmp_path):
    train_gail(NEAR, near_expert, tmp_path, seed=0, stop_after=1, progress=False)
    for other in (ABSORBING, dataclasses.replace(NEAR, discriminator="airl")):
        with pytest.raises(CheckpointError, match="config"):
            train_gail(other, near_expert, tmp_path, seed=0, progress=False)


def test_checkpoint_from_before_the_new_fields_still_resumes(near_expert, tmp_path):
    train_gail(NEAR, near_expert, tmp_path, seed=0, stop_after=2, progress=False)
    path = tmp_path / "checkpoint.pt"
    payload = torch.load(path, weights_only=True)
    for name in ("absorbing", "airl"):
        del payload["config"][name]
    torch.save(payload, path)
    _, rows = train_gail(NEAR, near_expert, tmp_path, seed=0, progress=False)
    assert [r["iteration"] for r in rows] == [0, 1, 2]


def test_absorbing_samples_are_added_once_per_successful_end(near_expert, tmp_path, monkeypatch):
    import visgail.learn.gail as gail

    seen = []
    real = gail.train_discriminator

    def spy(disc, opt, expert_pair, policy_pair, *args, **kwargs):
        seen.append((expert_pair, policy_pair))
        return real(disc, opt, expert_pair, policy_pair, *args, **kwargs)

    monkeypatch.setattr(gail, "train_discriminator", spy)
    config = dataclasses.replace(ABSORBING, spawn_radius=1.0, num_envs=4, n_steps=12, iterations=2)
    _, rows = train_gail(config, near_expert, tmp_path, seed=0, progress=False)
    zero = lambda obs: (obs == 0).all(axis=tuple(range(1, obs.ndim)))  # noqa: E731
    assert not zero(near_expert.observations).any()  # no real frame looks like s_abs
    goals = 0
    for ((e_obs, e_act), (p_obs, _p_act)), row in zip(seen, rows):
        n_real = len(near_expert.observations)
        assert len(e_obs) == n_real + near_expert.successes.sum()
        assert zero(e_obs[n_real:]).all() and not zero(e_obs[:n_real]).any()
        assert (e_act[n_real:] == 0).all()
        n_steps = config.n_steps * config.num_envs
        successes = row["episodes"] * (row["success_rate"] or 0.0)
        assert len(p_obs) - n_steps == row["absorbing_policy"] == successes
        assert zero(p_obs[n_steps:]).all() and not zero(p_obs[:n_steps]).any()
        goals += successes
    assert goals > 0  # the check above was exercised


def _batch(terminated: np.ndarray, truncated: np.ndarray) -> RolloutBatch:
    t, n = terminated.shape
    idx = np.argwhere(terminated | truncated)
    k = len(idx)
    return RolloutBatch(
        obs=np.zeros((t, n, 1)),
        actions=np.zeros((t, n, 2), np.float32),
        log_probs=np.zeros((t, n), np.float32),
        rewards=terminated.astype(float),
        terminated=terminated,
        truncated=truncated,
        next_obs=np.zeros((n, 1)),
        final_obs=np.zeros((k, 1)),
        final_index=idx.astype(np.int64),
        episode_returns=np.zeros(k),
        episode_lengths=np.ones(k, np.int64),
        episode_terminated=terminated[idx[:, 0], idx[:, 1]],
        episode_successes=terminated[idx[:, 0], idx[:, 1]],
    )


def test_terminal_bonus_has_the_documented_sign_and_size():
    term = np.array([[False, False], [True, False], [False, False]])
    trunc = np.array([[False, False], [False, False], [False, True]])
    batch = _batch(term, trunc)
    base = np.full((3, 2), 2.0)
    for r_abs in (2.0, -0.5):
        out = add_absorbing_bonus(base, batch, r_abs, 0.95)
        bonus = out - base
        assert bonus[1, 0] == pytest.approx(0.95 / 0.05 * r_abs)  # sign of r(s_abs)
        bonus[1, 0] = 0.0
        assert (bonus == 0).all()  # truncated and ordinary steps untouched
    assert absorbing_value(1.0, 0.0) == 0.0
    with pytest.raises(ValueError, match="gamma"):
        absorbing_value(1.0, 1.0)


def test_absorbing_removes_the_survival_bias_of_a_constant_reward():
    """With every step and s_abs paid the same c, an episode's discounted return is
    c / (1 - gamma) however soon it ends: reaching the goal is no longer penalised."""
    gamma, c = 0.9, 2.0
    returns = []
    for end in (0, 3):  # episode ends terminated at step `end` of a 6-step batch
        term = np.zeros((6, 1), bool)
        term[end] = True
        batch = _batch(term, np.zeros_like(term))
        r = add_absorbing_bonus(np.full((6, 1), c), batch, c, gamma)
        _, ret = gae(r, np.zeros((6, 1)), np.zeros((6, 1)), term, np.zeros_like(term), gamma, 1.0)
        returns.append(float(ret[0, 0]))
        without = gae(np.full((6, 1), c), np.zeros((6, 1)), np.zeros((6, 1)), term, np.zeros_like(term), gamma, 1.0)
        assert without[1][0, 0] < returns[-1]  # without absorbing, ending early returns less
    np.testing.assert_allclose(returns, c / (1 - gamma), rtol=1e-5)


def test_with_absorbing_appends_zero_samples():
    obs, act = np.ones((3, 4, 4, 3), np.uint8), np.ones((3, 2), np.float32)
    o, a = with_absorbing(obs, act, 2, discrete=False)
    assert o.shape == (5, 4, 4, 3) and a.shape == (5, 2) and o.dtype == np.uint8
    assert (o[3:] == 0).all() and (a[3:] == 0).all() and (o[:3] == 1).all()
    o, a = with_absorbing(obs, np.ones(3, np.int64), 1, discrete=True)
    assert a.tolist() == [1, 1, 1, 0]


def test_new_options_are_validated():
    with pytest.raises(ValueError, match="airl"):
        GAILConfig(discriminator="airl", reward="log_d")
    with pytest.raises(ValueError, match="absorbing"):
        GAILConfig(discriminator="airl", absorbing=True)
    with pytest.raises(ValueError, match="batch_size"):
        AIRLConfig(batch_size=0)
    assert GAILConfig(discriminator="airl").reward_kind == "airl"


def test_absorbing_state_gets_the_zero_representation_and_no_encoder_gradient():
    from visgail.learn.absorbing import AbsorbingFeatures
    from visgail.learn.nets import ImageEncoder

    torch.manual_seed(0)
    enc = AbsorbingFeatures(ImageEncoder())
    obs = torch.randint(1, 255, (3, 53, 53, 3), dtype=torch.uint8)
    obs[1] = 0
    z = enc(obs)
    assert (z[1] == 0).all() and (z[0] != 0).any()
    torch.testing.assert_close(z[[0, 2]], enc.encoder(obs[[0, 2]]))
    z[1].sum().backward()  # only the absorbing row: nothing flows into the CNN
    assert all(p.grad is None or (p.grad == 0).all() for p in enc.parameters())
    detached = AbsorbingFeatures(enc.encoder, detach=True)
    zd = detached(obs)
    assert not zd.requires_grad  # no row's gradient reaches the CNN
    torch.testing.assert_close(zd, z.detach())


def test_absorbing_wgan_critic_leaves_an_unclipped_shared_encoder_to_trpo(near_expert):
    from visgail.learn.gail import build_models

    assert build_models(ABSORBING, (53, 53, 3), seed=0).disc.encoder.detach
    clipped = dataclasses.replace(ABSORBING, clip_shared_encoder=True)
    assert not build_models(clipped, (53, 53, 3), seed=0).disc.encoder.detach


def test_disc_trains_encoder_false_leaves_the_shared_encoder_to_trpo(near_expert):
    from visgail.learn.gail import build_models

    for config in (
        dataclasses.replace(NEAR, disc_trains_encoder=False),
        dataclasses.replace(AIRL, disc_trains_encoder=False),
    ):
        models = build_models(config, (53, 53, 3), seed=0)
        assert models.disc.encoder.encoder is models.policy.encoder and models.disc.encoder.detach
    models = build_models(NEAR, (53, 53, 3), seed=0)
    assert models.disc.encoder is models.policy.encoder  # the default: Fig. 2's sharing
