"""``precision="bf16"`` (issue 12): the networks run in bfloat16 under autocast, while
weights, optimiser state, outputs and TRPO's trust-region arithmetic stay float32; a bf16
TRPO step goes where the float32 one goes; bf16 runs resume exactly, for every
discriminator and both policy optimisers."""

import dataclasses

import numpy as np
import pytest
import torch

import visgail.learn.trpo as trpo_mod
from visgail.env.datasets import generate_dataset
from visgail.learn.adversarial import GANConfig, WGANConfig
from visgail.learn.airl import AIRLConfig
from visgail.learn.gail import GAILConfig, train_gail
from visgail.learn.nets import ImageEncoder, Policy
from visgail.learn.ppo import PPOConfig
from visgail.learn.precision import PRECISIONS, autocast, full_precision
from visgail.learn.trpo import TRPOConfig, trpo_step

TINY = GAILConfig(
    iterations=2,
    num_envs=2,
    n_steps=8,
    max_steps=20,
    checkpoint_every=1,
    goal_pos=(5, 5),
    spawn_radius=1.5,
    precision="bf16",
    wgan=WGANConfig(warmup_iters=3, warmup_decrement=1, warmup_iterations=2, critic_iters=2, batch_size=32),
    gan=GANConfig(batch_size=32, steps=2),
    trpo=TRPOConfig(cg_iters=3, value_epochs=1),  # the claims below do not need a full TRPO step
)
VARIANTS = {
    "wgan-trpo": TINY,
    "gan-r1-discrete": dataclasses.replace(
        TINY, discriminator="gan", action_type="discrete", gan=GANConfig(batch_size=32, steps=2, grad_penalty=1.0)
    ),
    "airl": dataclasses.replace(TINY, discriminator="airl", airl=AIRLConfig(batch_size=32, steps=2)),
    "absorbing": dataclasses.replace(TINY, absorbing=True),
    "keypoints-ppo": dataclasses.replace(
        TINY, encoder="keypoints", policy_optimizer="ppo", ppo=PPOConfig(epochs=2, minibatch_size=8)
    ),
}


@pytest.fixture(scope="module")
def experts():
    kw = dict(obs_type="image", seed=0, goal_pos=(5, 5), spawn_radius=1.5, max_steps=20)
    return {a: generate_dataset(1, 6, action_type=a, **kw) for a in ("continuous", "discrete")}


def test_unknown_precision_is_refused_naming_the_choices():
    assert PRECISIONS == ("fp32", "bf16")
    with pytest.raises(ValueError, match=r"precision 'fp16'.*\['fp32', 'bf16'\]"):
        GAILConfig(precision="fp16")
    with pytest.raises(ValueError, match="precision"):
        autocast("half")


@pytest.mark.parametrize("name", list(VARIANTS))
def test_bf16_runs_keep_float32_state_and_resume_exactly(experts, tmp_path, name):
    config = VARIANTS[name]
    expert = experts[config.action_type]
    seen: set[torch.dtype] = set()
    hooks = []

    def spy(models_module):
        for m in models_module.modules():
            if isinstance(m, (torch.nn.Conv2d, torch.nn.Linear)):
                hooks.append(m.register_forward_hook(lambda _m, _i, out: seen.add(out.dtype)))

    import visgail.learn.gail as gail_mod

    build = gail_mod.build_models

    def spying_build(*args, **kwargs):
        models = build(*args, **kwargs)
        for net in (models.policy, models.value, models.disc):
            spy(net)
        return models

    gail_mod.build_models = spying_build
    try:
        full, full_rows = train_gail(config, expert, tmp_path / "full", seed=3, progress=False)
    finally:
        gail_mod.build_models = build
        for h in hooks:
            h.remove()
    assert torch.bfloat16 in seen  # the layers did run in bfloat16
    for net in (full.policy, full.value, full.disc):
        assert all(p.dtype == torch.float32 for p in net.parameters())
    for opt in (full.value_opt, full.disc_opt, full.policy_opt):
        for state in [] if opt is None else opt.state.values():
            assert all(v.dtype == torch.float32 for v in state.values() if torch.is_tensor(v) and v.ndim > 0)
    for row in full_rows:
        assert all(v is None or np.isfinite(v) for v in row.values() if isinstance(v, float))

    train_gail(config, expert, tmp_path / "part", seed=3, stop_after=1, progress=False)
    resumed, resumed_rows = train_gail(config, expert, tmp_path / "part", seed=3, progress=False)
    for a, b in zip(full.policy.state_dict().values(), resumed.policy.state_dict().values()):
        assert torch.equal(a, b)
    drop = lambda r: {k: v for k, v in r.items() if not k.endswith("_s")}  # noqa: E731 (timings differ)
    assert [drop(r) for r in resumed_rows] == [drop(r) for r in full_rows]


def _policy_and_batch(seed: int = 0):
    torch.manual_seed(seed)
    policy = Policy(ImageEncoder(), discrete=False)
    gen = torch.Generator().manual_seed(seed)
    obs = torch.randint(0, 256, (96, 53, 53, 3), generator=gen, dtype=torch.uint8)
    with torch.no_grad():
        actions = policy(obs).sample()
    adv = torch.randn(96, generator=gen)
    return policy, obs, actions, adv


def _step(precision: str, config: TRPOConfig):
    policy, obs, actions, adv = _policy_and_batch()
    theta0 = torch.cat([p.detach().flatten().clone() for p in policy.parameters()])
    with autocast(precision):
        stats = trpo_step(policy, obs, actions, adv, None, config, generator=torch.Generator().manual_seed(1))
    return torch.cat([p.detach().flatten() for p in policy.parameters()]) - theta0, stats


def test_a_bf16_trpo_step_goes_where_the_fp32_step_goes():
    config = TRPOConfig(fvp_subsample=0.5)
    step32, stats32 = _step("fp32", config)
    step16, stats16 = _step("bf16", config)
    assert stats32["accepted"] == 1.0 and stats16["accepted"] == 1.0
    cosine = float(step16.dot(step32) / (step16.norm() * step32.norm()))
    assert cosine > 0.95, cosine
    assert 0.5 < float(step16.norm() / step32.norm()) < 2.0
    assert stats16["kl"] <= config.kl_tolerance * config.max_kl


def test_trpo_trust_region_runs_in_float32_under_autocast(monkeypatch):
    """Only the policy gradient's forward runs under autocast; the Fisher products, the
    line search and the KL after the step do not."""
    policy, obs, actions, adv = _policy_and_batch()
    states: list[bool] = []
    policy.register_forward_hook(lambda *_: states.append(torch.is_autocast_enabled("cpu")))
    fvp_states: list[bool] = []
    make_fvp = trpo_mod.make_fvp

    def spying_make_fvp(*args, **kwargs):
        fvp = make_fvp(*args, **kwargs)

        def wrapped(v):
            fvp_states.append(torch.is_autocast_enabled("cpu"))
            return fvp(v)

        return wrapped

    monkeypatch.setattr(trpo_mod, "make_fvp", spying_make_fvp)
    with autocast("bf16"):
        stats = trpo_step(policy, obs, actions, adv, None, TRPOConfig(), generator=torch.Generator().manual_seed(1))
        with full_precision():
            assert not torch.is_autocast_enabled("cpu")
        assert torch.is_autocast_enabled("cpu")
    assert stats["accepted"] == 1.0
    assert states[0] is True and len(states) >= 2 and not any(states[1:])
    assert fvp_states and not any(fvp_states)


def test_parity_summary_gives_intervals_per_precision_and_the_overlap():
    from visgail.studies.precision_parity import parity_job, parity_summary

    jobs = [{"seed": s, "precision": p} for s in range(5) for p in ("fp32", "bf16")]
    success = {"fp32": [0.50, 0.55, 0.60, 0.52, 0.58], "bf16": [0.10, 0.12, 0.08, 0.11, 0.09]}
    results = [
        {"success": success[j["precision"]][j["seed"]], "mean_steps": 100.0 + j["seed"], "train_s": 2.0} for j in jobs
    ]
    out = parity_summary(jobs, results)
    assert out["fp32"]["success"]["values"] == success["fp32"]
    assert out["fp32"]["success"]["lo"] <= 0.55 <= out["fp32"]["success"]["hi"]
    assert out["overlap"] is False  # 0.08-0.12 against 0.50-0.60
    results = [r | {"success": success["fp32"][j["seed"]]} for j, r in zip(jobs, results)]
    assert parity_summary(jobs, results)["overlap"] is True
    assert parity_summary(jobs, results)["seconds_ratio"] == 1.0
    with pytest.raises(ValueError, match="precision"):
        parity_job(seed=0, precision="fp8", iterations=1, eval_layouts=1, expert_trajectories=1)
    with pytest.raises(ValueError, match="iterations"):
        parity_job(seed=0, precision="bf16", iterations=0, eval_layouts=1, expert_trajectories=1)


def test_a_bf16_critic_learns_as_the_fp32_one_does_within_one_context(experts):
    """Many optimiser steps inside one autocast context (as in a GAIL iteration) must each
    see the updated weights: autocast's weight cache would keep the first bfloat16 copy."""
    from visgail.learn.adversarial import train_discriminator
    from visgail.learn.gail import build_models, make_env

    expert = experts["continuous"]
    other = generate_dataset(1, 6, obs_type="image", action_type="continuous", seed=1)  # start anywhere
    obs, act = expert.observations, expert.actions.astype(np.float32)
    fake_obs = other.observations
    fake = np.random.default_rng(0).uniform(-1, 1, (len(fake_obs), 2)).astype(np.float32)
    gaps = {}
    for precision in PRECISIONS:
        config = dataclasses.replace(TINY, precision=precision, wgan=WGANConfig(batch_size=64, critic_iters=10))
        venv = make_env(config)
        models = build_models(config, venv.single_observation_space.shape, seed=0)
        venv.close()
        rng = np.random.default_rng(0)
        with autocast(precision):
            stats = [
                train_discriminator(
                    models.disc,
                    models.disc_opt,
                    (obs, act),
                    (fake_obs, fake),
                    config.wgan,
                    iteration=9,
                    rng=rng,
                    clip_params=list(models.disc.net.parameters()),
                )  # fmt: skip
                for _ in range(6)
            ]
        gaps[precision] = [s["gap"] for s in stats]
    assert gaps["fp32"][-1] > 5 * abs(gaps["fp32"][0]) > 0  # the float32 critic learns in these steps
    assert abs(gaps["bf16"][-1] - gaps["fp32"][-1]) < 0.1 * gaps["fp32"][-1], gaps


def test_every_committed_training_result_records_its_precision():
    """Issue 12: each results JSON of a notebook that trains (02 on) says which precision
    its runs used; the committed ones all ran in float32."""
    import json

    from visgail.paths import RESULTS

    paths = sorted(p for p in RESULTS.rglob("*.json") if not p.name.startswith("01_"))
    assert len(paths) >= 9  # 02-08 at the CPU budget, 04 and 05 at the paper's
    for path in paths:
        assert json.loads(path.read_text())["precision"] == "fp32", path
