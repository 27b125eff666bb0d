"""Linear probes: what a learned state representation encodes (issue 5, notebook 06).

Beyond the paper. The paper asks whether a CNN trained by the imitation losses learns a
state representation as useful as the many-hot state; a *linear probe* asks a narrower,
measurable question: can the agent's cell ``(x, y)`` and Goal0's cell ``(x, y)`` be read
off the representation by a linear map? (Alain & Bengio 2016, "Understanding
intermediate layers using linear classifier probes".) A representation can hold the
positions (probe R^2 near 1) and a policy still fail to use them; a representation
that does not hold them linearly makes the MLP head's job harder.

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

Baselines that make the numbers mean something: the same probe on a randomly
initialised encoder of the same architecture, and on the raw input (image pixels or
the many-hot state, which holds both positions one-hot).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from sklearn.linear_model import Ridge
from sklearn.metrics import r2_score
from sklearn.model_selection import GroupKFold, KFold
from sklearn.preprocessing import StandardScaler
from tqdm.auto import tqdm

from visgail.env.constants import GRID_SIZE, Obj
from visgail.env.datasets import expert_dataset, generate_dataset
from visgail.env.games import get_game
from visgail.env.world import World
from visgail.learn.bc import BCConfig, train_bc
from visgail.learn.keypoints import CellKeypointEncoder
from visgail.learn.nets import ImageEncoder, ManyHotEncoder, Policy

OBS_TYPES: tuple[str, ...] = ("image", "manyhot")
TARGETS: tuple[str, ...] = ("agent x", "agent y", "goal x", "goal y")
ALPHAS: np.ndarray = np.logspace(-3, 7, 21)
"""Ridge penalties tried by cross-validation (on standardised features)."""
PROBE_STREAM: int = 50_505
"""First word of the probe layouts' seed sequences ``(PROBE_STREAM, seed, layout)`` (the
split's: ``(PROBE_STREAM + 1, seed)``), so they are never the layouts of an environment
seeded with an integer."""


@dataclass(frozen=True)
class ProbeBudget:
    """Sizes of one ``run_probes`` call."""

    n_layouts: int
    """Probe layouts (training + test)."""
    cells_per_layout: int
    """Agent placements per probe layout."""
    n_folds: int
    """Cross-validation folds for the ridge penalty."""
    n_demos: int
    """Expert demonstrations for BC (100: the paper's number, cached in ``data/``)."""
    cnn_epochs: int
    """BC epochs for the paper's CNN (about 0.5 CPU-s each on 100 demos)."""
    manyhot_epochs: int
    """BC epochs for the many-hot encoders."""
    keypoint_epochs: int
    """BC epochs for the cell-keypoint encoder."""
    test_fraction: float = 0.2
    """Fraction of the probe layouts held out."""


BUDGETS: dict[str, ProbeBudget] = {
    "full": ProbeBudget(
        n_layouts=500, cells_per_layout=3, n_folds=5, n_demos=100, cnn_epochs=20, manyhot_epochs=40, keypoint_epochs=200
    ),
    "quick": ProbeBudget(
        n_layouts=40, cells_per_layout=3, n_folds=3, n_demos=10, cnn_epochs=2, manyhot_epochs=5, keypoint_epochs=10
    ),
}
BC_RECIPE = dict(batch_size=64, lr=1e-3, lr_decay=1.0, loss="nll")
"""BC settings for the probed policies (discrete actions): the recipe under which the
cell-keypoint policy solves Game 1 (``visgail.learn.keypoints``), used for every encoder."""


def get_budget(budget: str | ProbeBudget) -> ProbeBudget:
    if isinstance(budget, ProbeBudget):
        return budget
    if budget not in BUDGETS:
        raise ValueError(f"unknown budget {budget!r}: choose one of {list(BUDGETS)} or pass a ProbeBudget")
    return BUDGETS[budget]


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


def _data(obs_type: str, seed: int, budget: ProbeBudget) -> ProbeData:
    return probe_data(
        obs_type, budget.n_layouts, seed, cells_per_layout=budget.cells_per_layout, test_fraction=budget.test_fraction
    )


def probe_encoder(
    encoder: torch.nn.Module | None,
    obs_type: str,
    seed: int,
    budget: str | ProbeBudget = "full",
    *,
    data: ProbeData | None = None,
) -> dict:
    """Probe ``encoder`` (a module, a ``Policy`` whose ``.encoder`` is used, or None for
    the raw observation flattened) on Game 1 ``obs_type`` observations of the probe
    layouts of ``seed`` (or on ``data``)."""
    b = get_budget(budget)
    data = data if data is not None else _data(obs_type, seed, b)
    if encoder is None:
        feats = data.observations.reshape(len(data.observations), -1).astype(np.float64)
    else:
        feats = encoder_features(encoder, data.observations)
    return probe_features(feats, data, n_folds=b.n_folds)


def _demos(obs_type: str, n: int, seed: int):
    if n == 100:  # the project's standard demonstrations, cached in data/
        return expert_dataset(1, n, obs_type=obs_type, action_type="discrete", seed=seed, progress=False)
    return generate_dataset(1, n, obs_type=obs_type, action_type="discrete", seed=seed)


def _encoders(budget: ProbeBudget) -> list[tuple[str, str, str, object, int]]:
    """(label, representation, obs_type, constructor, BC epochs) per probed architecture."""
    return [
        ("CNN (paper)", "cnn", "image", ImageEncoder, budget.cnn_epochs),
        ("many-hot 1x1", "manyhot1", "manyhot", lambda: ManyHotEncoder(3, layers=1), budget.manyhot_epochs),
        ("many-hot 1x1+3x3", "manyhot2", "manyhot", lambda: ManyHotEncoder(3, layers=2), budget.manyhot_epochs),
        ("cell keypoints", "keypoints", "image", CellKeypointEncoder, budget.keypoint_epochs),
    ]


def run_probes(
    seed: int,
    *,
    budget: str | ProbeBudget = "full",
    extra: Mapping[str, tuple[torch.nn.Module, str]] | None = None,
    demo_seed: int = 0,
    progress: bool = False,
) -> dict:
    """Train BC policies (discrete Game 1, ``BC_RECIPE``) with each encoder of
    ``_encoders`` on ``budget.n_demos`` demonstrations of ``demo_seed``, and probe each
    trained encoder, the same architecture at its random initialisation, and the raw
    image and many-hot input. ``seed`` sets the initialisations, the BC split and order,
    and the probe layouts. ``extra``: ``{label: (encoder or policy, obs_type)}`` probed
    too (e.g. GAIL policies from ``load_gail_policy``).

    Returns ``{"seed", "budget", "rows", "cpu_s"}``; ``rows`` are tidy dicts, one per
    probed representation: ``seed``, ``encoder`` (label), ``representation``,
    ``training`` (``"bc"``, ``"random"``, ``"raw"``, ``"given"``), ``obs_type``, the
    ``linear_probe`` metrics, ``probe_cpu_s``, and for BC ``bc_best_epoch`` (BC keeps
    the best validation epoch's weights), ``bc_val_acc``, ``bc_cpu_s``. ``cpu_s`` is
    this process's CPU time for the call (one torch thread: about 55 s at "full",
    2 s at "quick")."""
    b = get_budget(budget)
    start = time.process_time()
    data = {t: _data(t, seed, b) for t in OBS_TYPES}
    rows: list[dict] = []

    def add(label: str, rep: str, training: str, obs_type: str, encoder, **more) -> None:
        t0 = time.process_time()
        res = probe_encoder(encoder, obs_type, seed, b, data=data[obs_type])
        rows.append(
            {
                "seed": seed,
                "encoder": label,
                "representation": rep,
                "training": training,
                "obs_type": obs_type,
                **res,
                "probe_cpu_s": time.process_time() - t0,
                **more,
            }
        )

    demos = {t: _demos(t, b.n_demos, demo_seed) for t in OBS_TYPES}
    for k, (label, rep, obs_type, make, epochs) in enumerate(
        tqdm(_encoders(b), desc=f"probes seed {seed}", disable=not progress)
    ):
        torch.manual_seed(seed * 1000 + k)
        policy = Policy(make(), discrete=True)
        add(f"{label}, random init", rep, "random", obs_type, policy.encoder)
        t0 = time.process_time()
        result = train_bc(policy, demos[obs_type], BCConfig(epochs=epochs, **BC_RECIPE), seed=seed, progress=False)
        add(
            f"{label}, BC",
            rep,
            "bc",
            obs_type,
            policy.encoder,
            bc_best_epoch=result.best_epoch,
            bc_val_acc=float(result.history[result.best_epoch]["val_acc"]),
            bc_cpu_s=time.process_time() - t0,
        )
    add("image pixels", "pixels", "raw", "image", None)
    add("many-hot input", "manyhot_input", "raw", "manyhot", None)
    for label, (encoder, obs_type) in (extra or {}).items():
        add(label, "given", "given", obs_type, encoder)
    return {
        "seed": seed,
        "budget": budget if isinstance(budget, str) else "custom",
        "rows": rows,
        "cpu_s": time.process_time() - start,
    }


def probe_gail_run(
    run_dir: str | Path, seed: int, budget: str | ProbeBudget = "full", *, label: str | None = None
) -> dict:
    """Probe the encoder of the GAIL policy saved in ``run_dir`` (``load_gail_policy``);
    one row in ``run_probes``' format (``training="gail"``). The run must be Game 1;
    its encoder is probed on random layouts (Goal0 anywhere) whatever the run's
    ``goal_pos`` was."""
    from visgail.learn.gail import load_gail_policy

    policy, cfg = load_gail_policy(run_dir)
    if cfg.game != 1:
        raise ValueError(f"probes are defined on Game 1, but the run in {run_dir} is game {cfg.game}")
    rep = "cnn" if cfg.obs_type == "image" else f"manyhot{cfg.manyhot_layers}"
    res = probe_encoder(policy, cfg.obs_type, seed, budget)
    return {
        "seed": seed,
        "encoder": label or f"GAIL ({Path(run_dir).name})",
        "representation": rep,
        "training": "gail",
        "obs_type": cfg.obs_type,
        **res,
    }


GAIL_BUDGETS: dict[str, dict] = {
    "full": dict(iterations=25, num_envs=10, n_steps=32, critic_batch=64, warmup_iters=30, warmup_decrement=5),
    "quick": dict(iterations=2, num_envs=4, n_steps=8, critic_batch=16, warmup_iters=3, warmup_decrement=1),
}
"""``gail_manyhot_probe`` sizes: notebook 02's many-hot GAIL run (WGAN critic, InfoGAIL
reward, shared encoder) with fewer iterations (25 instead of 75: CPU budget)."""


def gail_manyhot_probe(seed: int, *, layers: int, budget: str = "full", run_dir: str | Path) -> dict:
    """Train notebook 02's many-hot GAIL (Game 1, discrete, ``layers``-layer encoder) on
    the 100 standard demonstrations into ``run_dir`` (resumable), then probe its encoder
    with ``probe_gail_run``: one row, ``encoder`` = ``"many-hot 1x1, GAIL"`` or
    ``"many-hot 1x1+3x3, GAIL"``."""
    from visgail.learn.adversarial import WGANConfig
    from visgail.learn.gail import GAILConfig, train_gail

    if budget not in GAIL_BUDGETS:
        raise ValueError(f"unknown budget {budget!r}: choose one of {list(GAIL_BUDGETS)}")
    g = GAIL_BUDGETS[budget]
    config = GAILConfig(
        obs_type="manyhot",
        action_type="discrete",
        manyhot_layers=layers,
        iterations=g["iterations"],
        num_envs=g["num_envs"],
        n_steps=g["n_steps"],
        wgan=WGANConfig(
            batch_size=g["critic_batch"], warmup_iters=g["warmup_iters"], warmup_decrement=g["warmup_decrement"]
        ),
    )
    demos = _demos("manyhot", get_budget(budget).n_demos, 0)
    start = time.process_time()
    train_gail(config, demos, run_dir, seed=seed, progress=False)
    label = {1: "many-hot 1x1, GAIL", 2: "many-hot 1x1+3x3, GAIL"}[layers]
    row = probe_gail_run(run_dir, seed, budget, label=label)
    return row | {"gail_cpu_s": time.process_time() - start, "gail_iterations": config.iterations}
