"""Linear probes of a frozen encoder: can the agent's and Goal0's cells be read off its
features by a linear map? (Alain & Bengio 2016.) ``visgail.studies.probes`` runs the study.

Protocol (``probe_encoder``):

1. ``probe_data``: ``n_layouts`` fresh Game 1 layouts (random streams disjoint from every
   environment seed), the agent placed at ``cells_per_layout`` distinct free cells of
   each (never on Goal0 or Goal1), observations rendered by ``visgail.env.world.World``.
   Layouts, not frames, are split into training and test (``test_fraction``), so no
   Goal0 cell configuration is shared between the two.
2. ``encoder_features``: the frozen encoder's ``(N, D)`` output.
3. ``linear_probe``: features standardised with the training split's statistics, ridge
   regression ``min_w |Y - X w - b|^2 + alpha |w|^2`` to the 4 targets
   ``(agent x, agent y, goal x, goal y)`` (cells, ``y`` down), ``alpha`` chosen per
   target from ``ALPHAS`` by grouped K-fold cross-validation on the training split
   (folds by layout: sklearn's ``RidgeCV`` default, leave-one-out, would leak Goal0's
   cell between frames of one layout), then a ``sklearn.linear_model.Ridge`` refit on
   the whole training split. The folds' ridge paths are computed in the dual from one
   Gram matrix (exact, cheap when ``D`` is in the thousands). Test features are clipped
   to their training range and predictions to the grid (``linear_probe``'s ``clip``).
4. Metrics on the held-out layouts: ``r2_*`` (coefficient of determination averaged
   over x and y; 1 is perfect, 0 is "predict the mean", negative is worse),
   ``cell_error_*`` (mean Euclidean error, in cells), ``cell_acc_*`` (fraction of
   predictions that round to the true cell).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from sklearn.linear_model import Ridge
from sklearn.metrics import r2_score
from sklearn.model_selection import GroupKFold, KFold
from sklearn.preprocessing import StandardScaler

from visgail.env.constants import GRID_SIZE, Obj
from visgail.env.games import get_game
from visgail.env.world import World

OBS_TYPES: tuple[str, ...] = ("image", "manyhot")
TARGETS: tuple[str, ...] = ("agent x", "agent y", "goal x", "goal y")
ALPHAS: np.ndarray = np.logspace(-3, 7, 21)
"""Ridge penalties tried by cross-validation (on standardised features)."""
PROBE_STREAM: int = 50_505
"""First word of the probe layouts' seed sequences ``(PROBE_STREAM, seed, layout)`` (the
split's: ``(PROBE_STREAM + 1, seed)``), so they are never the layouts of an environment
seeded with an integer."""


@dataclass(frozen=True)
class ProbeData:
    """Observations with known agent and Goal0 cells, split by layout."""

    observations: np.ndarray
    """``(N, 53, 53, 3)`` or ``(N, 10, 10, 3)`` uint8."""
    agent: np.ndarray
    """``(N, 2)`` int64 agent cell ``(x, y)``."""
    goal: np.ndarray
    """``(N, 2)`` int64 Goal0 cell ``(x, y)``."""
    layout: np.ndarray
    """``(N,)`` int64 index of the layout each observation shows."""
    train: np.ndarray
    """``(N,)`` bool, True for the training split (whole layouts)."""

    @property
    def targets(self) -> np.ndarray:
        """``(N, 4)`` float64: agent x, agent y, goal x, goal y (``TARGETS``)."""
        return np.concatenate([self.agent, self.goal], axis=1).astype(np.float64)


def probe_data(
    obs_type: str,
    n_layouts: int,
    seed: int,
    *,
    cells_per_layout: int = 3,
    test_fraction: float = 0.2,
    game: int = 1,
) -> ProbeData:
    """``n_layouts * cells_per_layout`` observations of fresh layouts of ``game`` (Goal0
    anywhere), the agent at distinct free cells of each; layouts split train/test."""
    if obs_type not in OBS_TYPES:
        raise ValueError(f"unknown obs_type {obs_type!r}: choose one of {list(OBS_TYPES)}")
    n_test = int(round(test_fraction * n_layouts))
    if n_layouts < 4 or not 1 <= n_test <= n_layouts - 2:
        raise ValueError(f"n_layouts={n_layouts} with test_fraction={test_fraction} leaves no train or test layouts")
    if not 1 <= cells_per_layout <= GRID_SIZE * GRID_SIZE - 2:
        raise ValueError(f"cells_per_layout must be in 1..98, got {cells_per_layout!r}")
    world = World(get_game(game), n_layouts, continuous=False)
    world.rngs = [np.random.default_rng([PROBE_STREAM, seed, i]) for i in range(n_layouts)]
    world.reset_worlds(np.arange(n_layouts))
    cells = np.zeros((n_layouts, cells_per_layout, 2), dtype=np.int64)
    goal = np.zeros((n_layouts, 2), dtype=np.int64)
    for i, layout in enumerate(world.layouts):
        taken = {(x, y) for _, x, y in layout.objects}
        goal[i] = next((x, y) for o, x, y in layout.objects if o is Obj.GOAL0)
        free = np.array([(x, y) for y in range(GRID_SIZE) for x in range(GRID_SIZE) if (x, y) not in taken])
        cells[i] = free[world.rngs[i].choice(len(free), cells_per_layout, replace=False)]
    frames = []
    for j in range(cells_per_layout):
        world.agent = cells[:, j].astype(np.float64)
        frames.append(world.images() if obs_type == "image" else world.manyhot())
    obs = np.stack(frames, axis=1).reshape(n_layouts * cells_per_layout, *frames[0].shape[1:])
    test_layouts = np.random.default_rng([PROBE_STREAM + 1, seed]).permutation(n_layouts)[:n_test]
    layout_idx = np.repeat(np.arange(n_layouts), cells_per_layout)
    return ProbeData(
        obs,
        cells.reshape(-1, 2),
        np.repeat(goal, cells_per_layout, axis=0),
        layout_idx,
        ~np.isin(layout_idx, test_layouts),
    )


@torch.no_grad()
def encoder_features(encoder: torch.nn.Module, obs: np.ndarray, batch_size: int = 256) -> np.ndarray:
    """``(N, D)`` float64 output of ``encoder`` (or of a policy's ``.encoder``) on
    ``obs``, in eval mode, batch by batch; the module's train/eval mode is restored."""
    encoder = getattr(encoder, "encoder", encoder)
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size!r}")
    device = next(encoder.parameters()).device
    was_training = encoder.training
    encoder.eval()
    try:
        out = [
            encoder(torch.from_numpy(np.ascontiguousarray(obs[a : a + batch_size])).to(device)).cpu().numpy()
            for a in range(0, len(obs), batch_size)
        ]
    finally:
        encoder.train(was_training)
    return np.concatenate(out).reshape(len(obs), -1).astype(np.float64)


def cv_alphas(
    x: np.ndarray, y: np.ndarray, *, groups: np.ndarray | None = None, alphas: np.ndarray = ALPHAS, n_folds: int = 5
) -> np.ndarray:
    """``(T,)`` the penalty in ``alphas`` with the least K-fold squared error for each of
    the ``T`` columns of ``y``; folds by ``groups`` when given (``GroupKFold``).

    Ridge with an intercept in the dual: with ``Kc`` the fold's centred Gram matrix
    ``= Q diag(lam) Q^T``, validation predictions are
    ``ybar + Kvc Q diag(1 / (lam + alpha)) Q^T (y_tr - ybar)``."""
    splitter = GroupKFold(n_folds) if groups is not None else KFold(n_folds)
    gram = x @ x.T
    err = np.zeros((len(alphas), y.shape[1]))
    for tr, va in splitter.split(x, y, groups):
        k_tt = gram[np.ix_(tr, tr)]
        m = k_tt.mean(axis=0)
        k_c = k_tt - m[:, None] - m[None, :] + m.mean()
        k_vt = gram[np.ix_(va, tr)]
        k_vc = k_vt - k_vt.mean(axis=1, keepdims=True) - m[None, :] + m.mean()
        lam, q = np.linalg.eigh(k_c)
        ybar = y[tr].mean(axis=0)
        b, c = q.T @ (y[tr] - ybar), k_vc @ q
        for a, alpha in enumerate(alphas):
            pred = ybar + c @ (b / (np.clip(lam, 0.0, None) + alpha)[:, None])
            err[a] += ((pred - y[va]) ** 2).sum(axis=0)
    return np.asarray(alphas)[err.argmin(axis=0)]


def linear_probe(
    train_x: np.ndarray,
    train_y: np.ndarray,
    test_x: np.ndarray,
    test_y: np.ndarray,
    *,
    groups: np.ndarray | None = None,
    alphas: np.ndarray = ALPHAS,
    n_folds: int = 5,
    clip: bool = True,
) -> dict:
    """Fit standardised ridge from features ``(N, D)`` to ``(N, 4)`` targets
    ``(agent x, agent y, goal x, goal y)`` and score it on the test split (module
    docstring). ``groups``: ``(N_train,)`` layout of each training row, for the folds.

    ``clip`` (default): standardised test features are clipped to their training range
    and predictions to the grid ``[0, 9]``. Without it a pixel that was non-background
    in one training frame (standardised by a tiny std) can put a whole test layout 27
    cells off and drag the raw-pixel R^2 from 0.97 to 0.06 (seed 0).

    Returns ``r2_agent``, ``r2_goal``, ``cell_error_agent``, ``cell_error_goal``,
    ``cell_acc_agent``, ``cell_acc_goal``, ``alphas`` (the 4 chosen penalties), ``dim``."""
    train_x, test_x = np.asarray(train_x, np.float64), np.asarray(test_x, np.float64)
    train_y, test_y = np.asarray(train_y, np.float64), np.asarray(test_y, np.float64)
    if train_y.ndim != 2 or train_y.shape[1] != len(TARGETS) or test_y.shape[1:] != train_y.shape[1:]:
        raise ValueError(f"train_y and test_y must be (N, 4) {TARGETS}, got {train_y.shape} and {test_y.shape}")
    if len(train_x) != len(train_y) or len(test_x) != len(test_y) or train_x.shape[1:] != test_x.shape[1:]:
        raise ValueError(
            f"features and targets disagree: {train_x.shape}, {train_y.shape}, {test_x.shape}, {test_y.shape}"
        )
    scaler = StandardScaler().fit(train_x)
    xtr, xte = scaler.transform(train_x), scaler.transform(test_x)
    if clip:  # no extrapolation along a feature seen (almost) constant in training
        xte = np.clip(xte, xtr.min(axis=0), xtr.max(axis=0))
    chosen = cv_alphas(xtr, train_y, groups=groups, alphas=alphas, n_folds=n_folds)
    pred = Ridge(alpha=chosen).fit(xtr, train_y).predict(xte)
    if clip:
        pred = np.clip(pred, 0.0, GRID_SIZE - 1)
    out: dict = {}
    for name, cols in (("agent", slice(0, 2)), ("goal", slice(2, 4))):
        p, t = pred[:, cols], test_y[:, cols]
        out[f"r2_{name}"] = float(r2_score(t, p))
        out[f"cell_error_{name}"] = float(np.linalg.norm(p - t, axis=1).mean())
        out[f"cell_acc_{name}"] = float((np.rint(np.clip(p, 0, GRID_SIZE - 1)) == t).all(axis=1).mean())
    out["alphas"] = [float(a) for a in chosen]
    out["dim"] = int(train_x.shape[1])
    return out


def probe_features(features: np.ndarray, data: ProbeData, *, n_folds: int = 5) -> dict:
    """``linear_probe`` of ``(N, D)`` features of ``data.observations``, on its split."""
    y, tr = data.targets, data.train
    return linear_probe(features[tr], y[tr], features[~tr], y[~tr], groups=data.layout[tr], n_folds=n_folds)
