"""CellKeypointEncoder: shapes, range, and that its keypoints can locate a cell."""

import pytest
import torch

from visgail.learn.keypoints import CellKeypointEncoder
from visgail.studies.action_field import layout_with_agent_everywhere


def test_shapes_and_range():
    torch.manual_seed(0)
    enc = CellKeypointEncoder(keypoints=5, hidden=7)
    _, obs = layout_with_agent_everywhere(1, obs_type="image", continuous=False, seed=0)
    out = enc(torch.from_numpy(obs))
    assert out.shape == (100, 10) and enc.out_dim == 10
    assert enc.cell_logits(torch.from_numpy(obs)).shape == (100, 5, 100)
    assert out.min() >= -1 and out.max() <= 1 and torch.isfinite(out).all()


def test_keypoint_is_the_cell_centre_of_a_peaked_score_map():
    """With all score on one cell, the soft-argmax is that cell's centre (x right, y down)."""
    enc = CellKeypointEncoder(keypoints=1)
    logits = torch.full((1, 1, 100), -1e4)
    logits[0, 0, 3 * 10 + 7] = 0.0  # cell (x=7, y=3)
    p = logits.softmax(-1)
    x, y = (p @ enc.grid_x).item(), (p @ enc.grid_y).item()
    assert x == pytest.approx((7 + 0.5) / 10 * 2 - 1) and y == pytest.approx((3 + 0.5) / 10 * 2 - 1)


def test_trained_keypoint_tracks_the_agent():
    """Fit one keypoint to the agent's cell centre on one layout: it then finds the agent
    (within half a cell) in most of the 100 placements, a map no constant could fit."""
    torch.manual_seed(0)
    world, obs = layout_with_agent_everywhere(1, obs_type="image", continuous=False, seed=3)
    target = torch.from_numpy((world.agent + 0.5) / 10 * 2 - 1).float()
    enc = CellKeypointEncoder(keypoints=1, hidden=16)
    opt = torch.optim.Adam(enc.parameters(), lr=1e-2)
    x = torch.from_numpy(obs)
    for _ in range(300):
        loss = ((enc(x) - target) ** 2).sum(-1).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    err = (enc(x).detach() - target).abs().max(-1).values.numpy()
    assert (err < 0.1).mean() > 0.9  # 0.1 in [-1, 1] units is half a cell


def test_bad_sizes_raise():
    with pytest.raises(ValueError, match="keypoints"):
        CellKeypointEncoder(keypoints=0)
