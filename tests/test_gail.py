"""GAIL end to end at a tiny budget: it runs, writes metrics and a checkpoint, resumes
exactly, and refuses foreign or mismatched checkpoints."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from visgail.adversarial import WGANConfig
from visgail.checkpoint import CheckpointError, save_checkpoint
from visgail.datasets import generate_dataset
from visgail.gail import GAILConfig, load_gail_policy, train_gail

TINY = GAILConfig(
    iterations=4, num_envs=2, n_steps=6, max_steps=20, checkpoint_every=2,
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
    from visgail.gail import _env_actions

    a = _env_actions(np.array([[3.0, -2.0], [0.5, 0.1]]), discrete=False)
    assert np.array_equal(a, np.array([[1.0, -1.0], [0.5, 0.1]], dtype=np.float32))
