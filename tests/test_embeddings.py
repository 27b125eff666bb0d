"""Embeddings of expert vs policy states (``visgail.studies.embeddings``) and the training-curve
plots (``visgail.plots.training``), on tiny inputs that can be checked by hand."""

from __future__ import annotations

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
import torch
from matplotlib.axes import Axes

from visgail.env.datasets import generate_dataset
from visgail.learn.gail import GAILConfig, build_policy
from visgail.learn.nets import FlatEncoder, ImageEncoder, ManyHotEncoder
from visgail.plots.training import (
    goals_per_layout,
    metric_series,
    moving_average,
    plot_disc_accuracy,
    plot_disc_loss,
    plot_embedding_map,
    plot_episode_length,
    plot_goals_per_layout,
    plot_steps_comparison,
)
from visgail.studies.embeddings import (
    EXPERT,
    POLICY,
    embedding_map,
    encode,
    expert_states,
    neighbour_agreement,
    policy_states,
    tsne_2d,
)

MANYHOT = GAILConfig(obs_type="manyhot", action_type="discrete", manyhot_layers=2)


pytestmark = pytest.mark.usefixtures("one_thread")


def blobs(n: int, dim: int, gap: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points per group in ``dim`` dimensions, the policy group shifted by ``gap``."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(2 * n, dim)).astype(np.float32)
    x[n:] += gap
    return x, np.repeat([EXPERT, POLICY], n)


# -- states and their encodings --------------------------------------------------------
def test_encode_shapes_chunks_and_mode():
    torch.manual_seed(0)
    enc = ImageEncoder()
    obs = np.random.default_rng(0).integers(0, 256, size=(7, 53, 53, 3), dtype=np.uint8)
    out = encode(enc, obs, batch_size=3)
    assert out.shape == (7, 9216) and out.dtype == np.float32
    with torch.no_grad():
        direct = enc(torch.from_numpy(obs)).numpy()
    np.testing.assert_allclose(out, direct, rtol=1e-5, atol=1e-6)  # chunking changes nothing
    assert enc.training, "encode must restore the encoder's training mode"
    hot = np.random.default_rng(1).integers(0, 2, size=(5, 10, 10, 3), dtype=np.uint8)
    assert encode(ManyHotEncoder(3, layers=2), hot).shape == (5, 3200)
    np.testing.assert_array_equal(encode(ManyHotEncoder(3, layers=0), hot), hot.reshape(5, 300))  # the grid, flat
    np.testing.assert_array_equal(encode(FlatEncoder(4), np.eye(4, dtype=np.float32)), np.eye(4))
    with pytest.raises(ValueError, match="empty"):
        encode(enc, obs[:0])


def test_expert_states_are_distinct_dataset_rows():
    ds = generate_dataset(1, 6, obs_type="manyhot", action_type="discrete", seed=0)
    a = expert_states(ds, 10, seed=3)
    assert a.shape == (10, 10, 10, 3) and a.dtype == np.uint8
    np.testing.assert_array_equal(a, expert_states(ds, 10, seed=3))
    flat = ds.observations.reshape(len(ds.observations), -1)
    rows = [int(np.nonzero((flat == s.ravel()).all(1))[0][0]) for s in a]
    assert rows == sorted(rows)  # kept in dataset order
    assert len(expert_states(ds, 10_000, seed=0)) == len(ds.observations)  # capped at the dataset
    with pytest.raises(ValueError, match="n_states"):
        expert_states(ds, 0, seed=0)


def test_policy_states_count_and_seed():
    torch.manual_seed(0)
    policy = build_policy(MANYHOT, (10, 10, 3))
    a = policy_states(policy, MANYHOT, 25, seed=1, num_envs=4)
    assert a.shape == (25, 10, 10, 3) and a.dtype == np.uint8
    np.testing.assert_array_equal(a, policy_states(policy, MANYHOT, 25, seed=1, num_envs=4))
    assert not np.array_equal(a, policy_states(policy, MANYHOT, 25, seed=2, num_envs=4))
    assert (a[:, :, :, 0].reshape(25, -1).sum(1) == 1).all()  # one agent in every state
    with pytest.raises(ValueError, match="num_envs"):
        policy_states(policy, MANYHOT, 5, seed=0, num_envs=0)


# -- t-SNE and the agreement measure ---------------------------------------------------
def test_neighbour_agreement_by_hand():
    pts = np.array([[0.0], [1.0], [10.0], [11.0]])
    assert neighbour_agreement(pts, np.array([0, 0, 1, 1]), k=1) == 1.0
    assert neighbour_agreement(pts, np.array([0, 1, 0, 1]), k=1) == 0.0
    # k = 2: each point's nearest is its twin, the second is across the gap
    assert neighbour_agreement(pts, np.array([0, 0, 1, 1]), k=2) == 0.5
    dup = np.zeros((3, 2))  # identical points: a point never counts itself
    assert neighbour_agreement(dup, np.array([0, 1, 1]), k=2) == pytest.approx((0 + 0.5 + 0.5) / 3)
    with pytest.raises(ValueError, match="k must be below"):
        neighbour_agreement(pts, np.array([0, 0, 1, 1]), k=4)
    with pytest.raises(ValueError, match="labels"):
        neighbour_agreement(pts, np.array([0, 1]), k=1)


def test_tsne_is_deterministic_for_a_seed():
    x, _ = blobs(40, 60, gap=0.0)
    a = tsne_2d(x, seed=0, perplexity=10, pca_dim=20)
    assert a.shape == (80, 2) and a.dtype == np.float32
    np.testing.assert_array_equal(a, tsne_2d(x, seed=0, perplexity=10, pca_dim=20))
    assert not np.allclose(a, tsne_2d(x, seed=1, perplexity=10, pca_dim=20))
    with pytest.raises(ValueError, match="perplexity"):
        tsne_2d(x, seed=0, perplexity=80)


def test_separated_groups_land_apart_and_mixed_ones_do_not():
    apart, labels = blobs(60, 100, gap=3.0)
    mixed, _ = blobs(60, 100, gap=0.0, seed=1)
    a = neighbour_agreement(tsne_2d(apart, seed=0, perplexity=15), labels)
    m = neighbour_agreement(tsne_2d(mixed, seed=0, perplexity=15), labels)
    assert a > 0.97, a
    assert 0.3 < m < 0.65, m
    # in the map the groups' centres sit far apart relative to their spread
    pts = tsne_2d(apart, seed=0, perplexity=15)
    centres = [pts[labels == g].mean(0) for g in (EXPERT, POLICY)]
    spread = max(pts[labels == g].std(0).max() for g in (EXPERT, POLICY))
    assert np.linalg.norm(centres[0] - centres[1]) > 2 * spread


def test_embedding_map_end_to_end():
    x, _ = blobs(30, 8, gap=6.0)
    m = embedding_map(FlatEncoder(8), x[:30], x[30:], seed=0, perplexity=10, k=5)
    assert m.features.shape == (60, 8) and m.points.shape == (60, 2)
    assert m.labels.tolist() == [EXPERT] * 30 + [POLICY] * 30
    assert m.agreement_features == 1.0 and m.agreement_map > 0.95
    s = m.summary()
    assert s == {
        "n_expert": 30,
        "n_policy": 30,
        "embedding_dim": 8,
        "k": 5,
        "agreement_map": m.agreement_map,
        "agreement_features": 1.0,
    }
    with pytest.raises(ValueError, match="expert and policy"):
        embedding_map(FlatEncoder(8), x[:0], x, seed=0)


# -- plots -----------------------------------------------------------------------------
ROWS = [
    {
        "iteration": 0,
        "disc_acc": 0.6,
        "disc_acc_expert": 0.7,
        "disc_acc_policy": 0.5,
        "disc_loss": -0.01,
        "episodes": 0.0,
        "mean_length": None,
        "success_rate": None,
    },
    {
        "iteration": 1,
        "disc_acc": 0.9,
        "disc_acc_expert": 1.0,
        "disc_acc_policy": 0.8,
        "disc_loss": -0.02,
        "episodes": 4.0,
        "mean_length": 12.5,
        "success_rate": 0.5,
    },
]


def test_metric_series_and_goals_per_layout():
    it, val = metric_series(ROWS, "mean_length")
    assert it.tolist() == [0.0, 1.0] and np.isnan(val[0]) and val[1] == 12.5
    _, goals = goals_per_layout(ROWS, num_envs=2)
    assert goals.tolist() == [0.0, 1.0]  # 4 episodes, half successful, over 2 layouts
    with pytest.raises(KeyError, match="kl"):
        metric_series(ROWS, "kl")
    with pytest.raises(ValueError, match="num_envs"):
        goals_per_layout(ROWS, 0)


def test_moving_average_by_hand():
    v = np.array([1.0, np.nan, 3.0, 5.0])
    np.testing.assert_allclose(moving_average(v, 2), [1.0, 1.0, 3.0, 4.0])
    np.testing.assert_allclose(moving_average(v, 3), [1.0, 1.0, 2.0, 4.0])
    np.testing.assert_array_equal(moving_average(v, 1)[[0, 2, 3]], [1.0, 3.0, 5.0])
    assert np.isnan(moving_average(np.array([np.nan, np.nan, 2.0]), 2)[1])
    with pytest.raises(ValueError, match="window"):
        moving_average(v, 0)


def test_plots_return_axes_and_write_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc = dict(matplotlib.rcParams)
    ax = plot_disc_accuracy(ROWS, title="a")
    assert isinstance(ax, Axes) and ax.get_title() == "a"
    assert [line.get_label() for line in ax.get_lines()] == ["overall", "on expert pairs", "on policy pairs", "chance"]
    np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), [0.6, 0.9])
    fig, axes = plt.subplots(1, 4)
    assert plot_disc_loss(ROWS, axes[0]) is axes[0]
    assert plot_episode_length(ROWS, axes[1], label="x", smooth=2) is axes[1]
    assert [line.get_label() for line in axes[1].get_lines()][1] == "x, mean of 2"
    np.testing.assert_array_equal(axes[1].get_lines()[1].get_ydata(), [np.nan, 12.5])
    assert plot_goals_per_layout(ROWS, 2, axes[2]) is axes[2]
    np.testing.assert_array_equal(axes[2].get_lines()[0].get_ydata(), [0.0, 1.0])
    pts, labels = blobs(5, 2, gap=4.0)
    assert plot_embedding_map(pts, labels, axes[3]) is axes[3]
    assert [t.get_text() for t in axes[3].get_legend().get_texts()] == ["expert (5)", "policy (5)"]
    ours = {
        "expert": {"mean": 5.0, "std": 2.0, "success_rate": 1.0},
        "model": {"mean": 200.0, "std": 90.0, "success_rate": 0.4},
    }
    bars = plot_steps_comparison(ours, {"expert": (5.39, 1.87)})
    heights = sorted(round(p.get_height(), 2) for p in bars.patches)
    assert heights == [5.0, 5.39, 200.0]
    assert "40%" in [t.get_text() for t in bars.texts]
    with pytest.raises(ValueError, match="points must be"):
        plot_embedding_map(pts[:, :1], labels)
    plt.close("all")
    assert dict(matplotlib.rcParams) == rc, "plots must not change global rcParams"
    assert list(tmp_path.iterdir()) == [], "plot functions must not write files"


def test_many_hot_encoder_layers_are_checked():
    assert [ManyHotEncoder(3, layers=n).out_dim for n in (0, 1, 2)] == [300, 3200, 3200]
    assert list(ManyHotEncoder(3, layers=0).parameters()) == []  # no filters: an MLP through the heads
    for bad in (3, -1):
        with pytest.raises(ValueError, match="ManyHotEncoder layers must be 0, 1 or 2"):
            ManyHotEncoder(3, layers=bad)
