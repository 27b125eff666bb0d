"""Linear probes: the data hold the true cells and split by layout, the dual CV picks
the same penalty as refitting sklearn's Ridge, a probe reads the agent's cell off the
raw many-hot state but not off noise, and run_probes / GAIL-run probing work at the
quick budget."""

import numpy as np
import pytest
import torch
from sklearn.linear_model import Ridge
from sklearn.model_selection import GroupKFold

from visgail.env.constants import Obj
from visgail.env.datasets import expert_dataset
from visgail.learn.gail import GAILConfig, train_gail
from visgail.learn.nets import ManyHotEncoder
from visgail.studies.linear_probe import ALPHAS, cv_alphas, encoder_features, linear_probe, probe_data, probe_features
from visgail.studies.probes import ProbeBudget, probe_encoder, probe_gail_run, run_probes


def test_probe_data_hold_the_true_cells_and_split_by_layout():
    data = probe_data("manyhot", 30, seed=1, cells_per_layout=4)
    obs, rows = data.observations, np.arange(120)
    assert obs.shape == (120, 10, 10, 3) and data.agent.shape == data.goal.shape == (120, 2)
    assert (obs[rows, data.agent[:, 1], data.agent[:, 0], Obj.AGENT] == 1).all()
    assert (obs[..., Obj.AGENT].sum(axis=(1, 2)) == 1).all()
    assert (obs[rows, data.goal[:, 1], data.goal[:, 0], Obj.GOAL0] == 1).all()
    assert (obs[rows, data.agent[:, 1], data.agent[:, 0], 1:] == 0).all()  # never on an object
    for i in range(30):  # distinct cells within a layout, one goal per layout
        mine = data.layout == i
        assert len({tuple(c) for c in data.agent[mine]}) == 4 and len({tuple(g) for g in data.goal[mine]}) == 1
    assert not set(data.layout[data.train]) & set(data.layout[~data.train])
    assert (~data.train).sum() == 6 * 4
    images = probe_data("image", 30, seed=1, cells_per_layout=4)
    assert images.observations.shape == (120, 53, 53, 3)
    np.testing.assert_array_equal(images.goal, data.goal)  # same layouts, other rendering
    np.testing.assert_array_equal(images.train, data.train)
    again = probe_data("manyhot", 30, seed=1, cells_per_layout=4)
    np.testing.assert_array_equal(again.observations, obs)
    assert not np.array_equal(probe_data("manyhot", 30, seed=2, cells_per_layout=4).goal, data.goal)
    with pytest.raises(ValueError, match="obs_type"):
        probe_data("pixels", 30, seed=0)


def test_dual_cross_validation_matches_refitting_sklearn_ridge():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(60, 25))
    y = x[:, :4] @ rng.normal(size=(4, 4)) + rng.normal(scale=[0.1, 1.0, 3.0, 10.0], size=(60, 4))
    groups = np.repeat(np.arange(20), 3)
    alphas = np.logspace(-2, 4, 7)
    err = np.zeros((len(alphas), 4))
    for a, alpha in enumerate(alphas):
        for tr, va in GroupKFold(4).split(x, y, groups):
            err[a] += ((Ridge(alpha=alpha).fit(x[tr], y[tr]).predict(x[va]) - y[va]) ** 2).sum(axis=0)
    np.testing.assert_array_equal(cv_alphas(x, y, groups=groups, alphas=alphas, n_folds=4), alphas[err.argmin(0)])


def test_probe_reads_the_agent_off_raw_manyhot_but_not_off_noise():
    """Both cells are one-hot in the many-hot state, so a linear map reads them exactly
    where training covered them. Goal0 is one per layout: with 400 training layouts
    nearly every cell was a goal; with 160 (fewer layouts than the 200 Goal0 + Goal1
    features) R^2 falls to about 0.6."""
    data = probe_data("manyhot", 500, seed=0)
    raw = probe_encoder(None, "manyhot", 0, data=data)
    assert raw["r2_agent"] > 0.99 and raw["cell_acc_agent"] > 0.95 and raw["dim"] == 300
    assert raw["r2_goal"] > 0.9
    noise = np.random.default_rng(0).normal(size=(len(data.agent), 300))
    fake = probe_features(noise, data)
    assert fake["r2_agent"] < 0.1 and fake["r2_goal"] < 0.1
    assert fake["cell_error_agent"] > 10 * raw["cell_error_agent"] + 1.0


def test_linear_probe_checks_shapes():
    with pytest.raises(ValueError, match="train_y"):
        linear_probe(np.zeros((10, 3)), np.zeros((10, 2)), np.zeros((5, 3)), np.zeros((5, 2)))


def test_encoder_features_shape_and_mode(one_thread):
    enc = ManyHotEncoder(3, layers=2)
    enc.train()
    obs = probe_data("manyhot", 10, seed=0, cells_per_layout=2).observations
    feats = encoder_features(enc, obs, batch_size=7)
    assert feats.shape == (20, enc.out_dim) and feats.dtype == np.float64 and enc.training
    with torch.no_grad():
        np.testing.assert_allclose(feats, enc(torch.from_numpy(obs)).numpy(), rtol=1e-6)


def test_run_probes_quick_and_a_gail_run(one_thread, tmp_path):
    extra = {"given many-hot": (ManyHotEncoder(3), "manyhot")}
    out = run_probes(0, budget="quick", extra=extra)
    rows = out["rows"]
    assert out["budget"] == "quick" and 0 < out["cpu_s"] < 60
    assert [r["training"] for r in rows].count("bc") == 4 and [r["training"] for r in rows].count("random") == 4
    assert {r["encoder"] for r in rows} >= {
        "CNN (paper), BC",
        "cell keypoints, random init",
        "image pixels",
        "many-hot input",
        "given many-hot",
    }
    for r in rows:
        assert r["seed"] == 0 and np.isfinite([r["r2_agent"], r["r2_goal"], r["cell_error_goal"]]).all()
    assert all(0.0 <= r["bc_val_acc"] <= 1.0 for r in rows if r["training"] == "bc")
    cfg = GAILConfig(obs_type="manyhot", action_type="discrete", iterations=1, num_envs=2, n_steps=8)
    expert = expert_dataset(1, 10, obs_type="manyhot", action_type="discrete", seed=0, progress=False)
    train_gail(cfg, expert, tmp_path / "gail", seed=0, progress=False)
    tiny = ProbeBudget(
        n_layouts=60, cells_per_layout=3, n_folds=3, n_demos=10, cnn_epochs=1, manyhot_epochs=1, keypoint_epochs=1
    )
    row = probe_gail_run(tmp_path / "gail", 0, tiny, label="GAIL tiny")
    assert row["encoder"] == "GAIL tiny" and row["training"] == "gail" and row["representation"] == "manyhot1"
    assert row["dim"] == 3200 and np.isfinite(row["r2_agent"])


def test_alpha_grid_is_wide():
    assert ALPHAS.min() <= 1e-3 and ALPHAS.max() >= 1e6
