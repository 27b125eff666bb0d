"""CellKeypointEncoder: shapes, range, and that its keypoints can locate a cell."""

import pytest
import torch

from visgail.learn.keypoints import CellKeypointEncoder, map_features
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


def _frames(game: int, n: int, action_type: str = "discrete") -> torch.Tensor:
    from visgail.env.datasets import generate_dataset

    demos = generate_dataset(game, 4, obs_type="image", action_type=action_type, seed=0)
    return torch.from_numpy(demos.observations[:n])


@pytest.mark.parametrize("game, action_type", [(1, "discrete"), (2, "discrete"), (1, "continuous")])
def test_fast_mode_computes_the_same_function_and_gradients(game, action_type):
    """``matmul=True`` (matrix-product pooling, colour-grouped soft-argmax) against the
    plain 1x1-convolution encoder with the same weights, on real frames (few distinct cell
    colours: the grouped path) and on noise (every cell distinct: the dense fallback)."""
    torch.manual_seed(0)
    fast, plain = CellKeypointEncoder(matmul=True), CellKeypointEncoder()
    plain.load_state_dict(fast.state_dict())
    noise = torch.randint(0, 256, (12, 53, 53, 3), dtype=torch.uint8, generator=torch.Generator().manual_seed(1))
    for x in (_frames(game, 150, action_type), noise):
        assert torch.allclose(fast.prepare(x), plain.prepare(x), atol=1e-6)
        out_fast, out_plain = fast(x), plain(x)
        assert torch.allclose(out_fast, out_plain, atol=1e-6)
        fast.zero_grad(), plain.zero_grad()
        (out_fast**2).sum().backward()
        (out_plain**2).sum().backward()
        for (name, a), (_, b) in zip(fast.named_parameters(), plain.named_parameters(), strict=True):
            assert torch.allclose(a.grad, b.grad, atol=1e-6), name


def test_distinct_rows_is_exact_and_falls_back_on_nan():
    from visgail.learn.keypoints import distinct_rows

    frames = CellKeypointEncoder(matmul=True).prepare(_frames(1, 64))
    rows = frames.flatten(2).transpose(1, 2).reshape(-1, 3)
    palette, inverse = distinct_rows(rows)
    assert torch.equal(palette[inverse], rows)
    assert len(palette) == len(torch.unique(rows, dim=0)) < 100 < len(rows)
    rows[5, 1] = float("nan")  # NaN equals nothing: the identity, not a wrong palette
    palette, inverse = distinct_rows(rows)
    assert palette is rows and torch.equal(inverse, torch.arange(len(rows)))


def test_grouped_keypoints_survive_an_underflowing_frame():
    """Frame 1's colours all score 200 below frame 2's best colour: the palette-wide shift
    underflows its sum, and the frame is redone with its own shift, as softmax would be."""
    from visgail.learn.keypoints import colour_tables, grouped_keypoints

    enc = CellKeypointEncoder(keypoints=1, grid=2)
    inverse = torch.tensor([[0, 1, 1, 0], [1, 1, 1, 1], [2, 0, 1, 1]])
    scores = torch.tensor([[0.0], [-200.0], [5.0]], requires_grad=True)
    dense = scores.detach().clone().requires_grad_(True)
    p = dense[inverse].squeeze(-1).softmax(-1)
    want = torch.stack([p @ enc.grid_x, p @ enc.grid_y], dim=1)
    got = grouped_keypoints(scores, colour_tables(inverse, 3, enc.grid_x, enc.grid_y))
    assert torch.allclose(got, want, atol=1e-6)
    got.sum().backward()
    want.sum().backward()
    assert torch.isfinite(scores.grad).all() and torch.allclose(scores.grad, dense.grad, atol=1e-6)


def test_fast_pooling_matches_adaptive_pooling_on_frames_of_any_shape():
    """The matrix-product pooling uses each axis's own bins (53 and 61 are not multiples of 10)."""
    fast, plain = CellKeypointEncoder(matmul=True), CellKeypointEncoder()
    for shape in [(3, 53, 53, 3), (70, 40, 61, 3)]:  # 70 frames: more than one chunk
        x = torch.randint(0, 256, shape, dtype=torch.uint8, generator=torch.Generator().manual_seed(2))
        got = fast.prepare(x)
        assert got.shape == (shape[0], 3, 10, 10) and got.dtype == torch.float32
        assert torch.allclose(got, plain.prepare(x), atol=1e-6)


def test_colour_groups_of_a_batch_serve_its_minibatches_and_every_keypoint_net():
    """``group_frames`` finds a batch's colours once: a minibatch of the groups gives the
    plain encoder's keypoints and gradients on those frames, for the policy and the value
    net alike; a net of another kind, or noise with too many colours, gets the frames back."""
    from visgail.learn.keypoints import ColourGroups, group_frames
    from visgail.learn.nets import FlatEncoder, Policy, ValueNet

    torch.manual_seed(0)
    policy = Policy(CellKeypointEncoder(matmul=True), discrete=True)
    value = ValueNet(CellKeypointEncoder(matmul=True))
    plain = CellKeypointEncoder()
    plain.load_state_dict(policy.encoder.state_dict())
    x = torch.cat([_frames(1, 150), _frames(2, 150)])  # 122 frames of two games
    groups = group_frames(x, policy, value)
    assert isinstance(groups, ColourGroups) and len(groups) == groups.shape[0] == len(x) == 122
    idx = torch.randperm(len(x), generator=torch.Generator().manual_seed(0))[:40]
    sub = groups[idx]
    assert torch.equal(sub.palette, groups.palette) and len(sub) == 40
    out, want = policy.encoder(sub), plain(x[idx])
    assert torch.allclose(out, want, atol=1e-6)
    (out**2).sum().backward()
    (want**2).sum().backward()
    for (name, a), (_, b) in zip(policy.encoder.named_parameters(), plain.named_parameters(), strict=True):
        assert torch.allclose(a.grad, b.grad, atol=1e-6), name
    assert torch.allclose(value(sub), value(x[idx]), atol=1e-6)
    assert group_frames(x, policy, ValueNet(FlatEncoder(4))) is x  # not every net reads keypoints
    noise = torch.randint(0, 256, (12, 53, 53, 3), dtype=torch.uint8, generator=torch.Generator().manual_seed(1))
    assert group_frames(noise, policy, value) is noise  # 1,200 distinct colours: the dense path
    with pytest.raises(ValueError, match="a 10x10 grid, this encoder.s is 5x5"):
        CellKeypointEncoder(grid=5, matmul=True)(groups)


def test_small_batches_without_gradients_skip_the_grouping_and_agree():
    """A rollout step's batch (at most ``PLAIN_FRAMES``) under ``no_grad`` takes the
    per-cell path: the same keypoints as the grouped path with gradients on; the grouped
    path is what a batch with gradients, or a bigger one, takes."""
    from unittest import mock

    from visgail.learn import keypoints

    torch.manual_seed(0)
    enc = CellKeypointEncoder(matmul=True)
    x = _frames(1, 150)[:64]
    with_grad = enc(x).detach()
    with mock.patch.object(keypoints, "grouped_keypoints", side_effect=AssertionError("grouped")):
        with torch.no_grad():
            without = enc(x)
        with pytest.raises(AssertionError, match="grouped"):
            enc(x)  # gradients on: grouped
    assert torch.allclose(without, with_grad, atol=1e-6)
    big = _frames(1, 150).repeat(20, 1, 1, 1)[: keypoints.PLAIN_FRAMES + 1]
    assert len(big) == keypoints.PLAIN_FRAMES + 1
    with mock.patch.object(keypoints, "grouped_keypoints", side_effect=AssertionError("grouped")):
        with torch.no_grad(), pytest.raises(AssertionError, match="grouped"):
            enc(big)


def test_colour_groups_index_by_tensor_slice_and_mask_alike():
    from visgail.learn.keypoints import group_frames
    from visgail.learn.nets import ValueNet

    torch.manual_seed(0)
    value = ValueNet(CellKeypointEncoder(matmul=True))
    groups = group_frames(_frames(1, 150), value)
    idx = torch.tensor([5, 0, 7, 7])
    mask = torch.zeros(len(groups), dtype=torch.bool)
    mask[[0, 5, 7]] = True
    assert torch.equal(groups[idx].tables, groups.tables[:, idx])
    assert torch.equal(groups[2:9].tables, groups.tables[:, 2:9])
    assert torch.equal(groups[mask].tables, groups.tables[:, [0, 5, 7]])


def _standardised_maps(anchor: tuple[int, int], instances: list[tuple[int, int]]) -> torch.Tensor:
    """``(1, 2, 100)`` standardised score maps: map 0 peaks at ``anchor``, map 1 at ``instances``."""
    raw = torch.zeros(1, 2, 100)
    raw[0, 0, anchor[1] * 10 + anchor[0]] = 1.0
    for x, y in instances:
        raw[0, 1, y * 10 + x] = 1.0
    return (raw - raw.mean(-1, keepdim=True)) / raw.std(-1, keepdim=True)


@pytest.mark.parametrize("tiles", [[(6, 5)], [(7, 1), (8, 8), (1, 8), (6, 5)]])
def test_nearest_instance_summary_needs_gain_to_see_far_instances(tiles):
    enc = CellKeypointEncoder()
    grid = torch.stack([enc.grid_x, enc.grid_y], dim=1)
    maps = _standardised_maps((2, 2), tiles)
    nearest = min(tiles, key=lambda c: abs(c[0] - 2) + abs(c[1] - 2))
    want = torch.tensor([nearest[0] - 2, nearest[1] - 2], dtype=torch.float32)

    def offset(gain: float) -> torch.Tensor:  # map 1's nearest instance to anchor 0, in cells
        feats, _ = map_features(maps, grid, 3.0, anchors=1, nearest_gain=gain)
        return feats[0, 1, 2:4] * 5

    assert offset(1.0).abs().max() < 0.3  # 4 or more cells away: not seen at gain 1
    assert torch.allclose(offset(5.0), want, atol=0.6)
