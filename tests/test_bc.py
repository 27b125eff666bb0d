"""Behavioural Cloning: it beats the random agent on images, splits by trajectory, keeps
the best validation weights, and names its bad arguments."""

import numpy as np
import pytest
import torch

from visgail.env.datasets import generate_dataset
from visgail.learn.bc import (
    BCConfig,
    load_bc_checkpoint,
    save_bc_checkpoint,
    split_trajectories,
    train_bc,
    trajectory_rows,
    validate,
)
from visgail.learn.checkpoint import CheckpointError
from visgail.learn.evaluate import evaluate, random_policy, torch_policy
from visgail.learn.keypoints import CellKeypointEncoder
from visgail.learn.nets import ImageEncoder, ManyHotEncoder, Policy


def test_bc_on_image_expert_data_beats_the_random_agent():
    """Section 4.2's setting: Goal0 fixed at (5, 5), the agent spawned anywhere, image
    input, continuous actions. 300 trajectories: with 100 (about 400 training frames) the
    CNN memorises them and does not generalise to new start cells (see the report);
    300 cover the grid. Paper: BC 64.70 +- 117.68 steps against random 155.18 +- 90.90."""
    data = generate_dataset(1, 300, obs_type="image", action_type="continuous", seed=0, goal_pos=(5, 5))
    torch.manual_seed(0)
    policy = Policy(ImageEncoder(), discrete=False)
    result = train_bc(policy, data, BCConfig(epochs=25, batch_size=256, lr=1e-3), seed=0, progress=False)
    assert result.history[result.best_epoch]["val_mse"] < 0.2 < result.history[0]["val_mse"]
    bc = evaluate(torch_policy(policy, deterministic=True), 1, 200, goal_pos=(5, 5))
    rand = evaluate(random_policy("continuous", seed=0), 1, 200, goal_pos=(5, 5))
    assert bc.success_rate >= 0.9 and rand.success_rate < 0.9
    assert bc.mean < 0.25 * rand.mean, (bc, rand)


def test_bc_on_100_random_layout_image_demos_beats_the_random_agent():
    """Issue 3's claim on fully random Game 1 layouts, 100 image trajectories. The paper's
    CNN does not get there (notebook 05 and the report: about 280 steps); the cell-keypoint
    encoder (``visgail.learn.keypoints``, beyond the paper) does, because it reads positions."""
    data = generate_dataset(1, 100, obs_type="image", action_type="discrete", seed=0)
    torch.manual_seed(0)
    policy = Policy(CellKeypointEncoder(keypoints=8, hidden=32), discrete=True)
    cfg = BCConfig(epochs=150, batch_size=64, lr=1e-3, lr_decay=1.0)
    result = train_bc(policy, data, cfg, seed=0, progress=False)
    assert result.history[result.best_epoch]["val_acc"] > 0.7 > result.history[0]["val_acc"]
    bc = evaluate(torch_policy(policy, deterministic=False), 1, 200, action_type="discrete")
    rand = evaluate(random_policy("discrete", seed=0), 1, 200, action_type="discrete")
    assert bc.success_rate >= 0.95 and rand.success_rate < 0.9
    assert bc.mean < 0.25 * rand.mean, (bc, rand)


@pytest.fixture(scope="module")
def small():
    return generate_dataset(1, 20, obs_type="manyhot", action_type="discrete", seed=0)


def _discrete_policy(data, seed=0):
    torch.manual_seed(seed)
    return Policy(ManyHotEncoder(data.observations.shape[-1]), discrete=True)


def test_split_is_by_trajectory_and_reproducible(small):
    train, val = split_trajectories(20, 0.2, np.random.default_rng(0))
    assert len(val) == 4 and len(train) == 16 and sorted({*train, *val}) == list(range(20))
    rows = trajectory_rows(small, val)
    assert len(rows) == small.lengths[val].sum()
    assert np.array_equal(small.observations[rows[: small.lengths[val[0]]]], small.trajectory(val[0])[0])
    again = split_trajectories(20, 0.2, np.random.default_rng(0))
    assert all(np.array_equal(x, y) for x, y in zip((train, val), again))
    assert len(split_trajectories(2, 0.2, np.random.default_rng(0))[1]) == 1


def test_keeps_the_best_validation_weights(small):
    """A large learning rate on 16 training trajectories overfits, so the best epoch
    comes before the last; the policy must hold that epoch's weights, not the last."""
    cfg = BCConfig(epochs=12, batch_size=16, lr=1e-2)
    policy = _discrete_policy(small)
    res = train_bc(policy, small, cfg, seed=0, progress=False)
    losses = [h["val_loss"] for h in res.history]
    assert len(res.history) == 12 and set(res.history[0]) == {"epoch", "lr", "train_loss", "val_loss", "val_acc"}
    assert res.best_epoch == int(np.argmin(losses)) < 11 and res.best_val_loss == min(losses)
    assert res.history[-1]["train_loss"] < 0.5 * res.history[0]["train_loss"]
    now = validate(policy, small, trajectory_rows(small, res.val_trajectories), cfg)
    assert now["val_loss"] == pytest.approx(res.best_val_loss, rel=1e-5)
    assert 0.0 <= now["val_acc"] <= 1.0
    again = train_bc(_discrete_policy(small), small, cfg, seed=0, progress=False)
    assert again.history == res.history  # deterministic given the seeds


def test_a_checkpoint_reads_back_what_training_gave(small, tmp_path):
    """Notebook 04's ``resume``: the weights, history, best epoch, split and seconds come
    back; another config, no file, or a foreign file do not pass for it."""
    cfg = BCConfig(epochs=3, batch_size=32, lr=1e-3)
    policy = _discrete_policy(small)
    result = train_bc(policy, small, cfg, seed=4, progress=False)
    path = tmp_path / "bc.pt"
    save_bc_checkpoint(path, policy, result, cfg, seconds=1.5)
    fresh = _discrete_policy(small, seed=1)
    back, seconds = load_bc_checkpoint(path, fresh, small, cfg, seed=4)
    assert seconds == 1.5 and back.best_epoch == result.best_epoch and back.history == result.history
    assert back.best_val_loss == result.best_val_loss
    assert np.array_equal(back.train_trajectories, result.train_trajectories)
    assert np.array_equal(back.val_trajectories, result.val_trajectories)
    for k, v in policy.state_dict().items():
        assert torch.equal(fresh.state_dict()[k], v), k
    other = _discrete_policy(small, seed=1)
    before = {k: v.clone() for k, v in other.state_dict().items()}
    assert load_bc_checkpoint(path, other, small, BCConfig(epochs=4, batch_size=32, lr=1e-3), seed=4) is None
    assert load_bc_checkpoint(tmp_path / "missing.pt", other, small, cfg, seed=4) is None
    assert all(torch.equal(other.state_dict()[k], v) for k, v in before.items())
    (tmp_path / "foreign.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="foreign.pt"):
        load_bc_checkpoint(tmp_path / "foreign.pt", other, small, cfg, seed=4)


def test_bad_arguments_are_named(small):
    policy = _discrete_policy(small)
    with pytest.raises(ValueError, match="'mse' needs a continuous policy"):
        train_bc(policy, small, BCConfig(loss="mse"), seed=0, progress=False)
    with pytest.raises(ValueError, match="unknown BC loss 'l1'.*nll.*mse"):
        train_bc(policy, small, BCConfig(loss="l1"), seed=0, progress=False)
    with pytest.raises(ValueError, match="discrete actions but the policy is continuous"):
        train_bc(Policy(ManyHotEncoder(small.observations.shape[-1]), discrete=False), small, seed=0)
    with pytest.raises(ValueError, match="val_fraction"):
        train_bc(policy, small, BCConfig(val_fraction=1.0), seed=0, progress=False)
    with pytest.raises(ValueError, match="epochs"):
        train_bc(policy, small, BCConfig(epochs=0), seed=0, progress=False)
    with pytest.raises(ValueError, match="at least 2 trajectories"):
        split_trajectories(1, 0.2, np.random.default_rng(0))
