"""Linear probes: what a learned state representation encodes (issue 5, notebook 06).

Beyond the paper. The paper asks whether a CNN trained by the imitation losses learns a
state representation as useful as the many-hot state; a *linear probe* asks a narrower,
measurable question: can the agent's cell ``(x, y)`` and Goal0's cell ``(x, y)`` be read
off the representation by a linear map? (Alain & Bengio 2016, "Understanding
intermediate layers using linear classifier probes".) A representation can hold the
positions (probe R^2 near 1) and a policy still fail to use them; a representation
that does not hold them linearly makes the MLP head's job harder.

Protocol (``probe_encoder``; the probe itself is ``visgail.studies.linear_probe``): the
frozen encoder's features of fresh Game 1 layouts, a ridge probe to the agent's and
Goal0's cells fitted on some layouts and scored on the others.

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
from tqdm.auto import tqdm

from visgail.env.datasets import expert_dataset, generate_dataset
from visgail.learn.bc import BCConfig, train_bc
from visgail.learn.keypoints import CellKeypointEncoder
from visgail.learn.nets import ImageEncoder, ManyHotEncoder, Policy
from visgail.studies.linear_probe import OBS_TYPES, ProbeData, encoder_features, probe_data, probe_features
from visgail.studies.results import choose_budget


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
BUDGETS["paper"] = BUDGETS["full"]  # the paper fixes no size for the probes (visgail.budgets)
BC_RECIPE = dict(batch_size=64, lr=1e-3, lr_decay=1.0, loss="nll")
"""BC settings for the probed policies (discrete actions): the recipe under which the
cell-keypoint policy solves Game 1 (``visgail.learn.keypoints``), used for every encoder."""


def get_budget(budget: str | ProbeBudget) -> ProbeBudget:
    """``BUDGETS[budget]`` for a name, or ``budget`` itself (a ``ProbeBudget``)."""
    return choose_budget(budget, BUDGETS)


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
    "paper": dict(iterations=75, num_envs=10, n_steps=300, critic_batch=500, warmup_iters=120, warmup_decrement=20),
}
"""``gail_manyhot_probe`` sizes: notebook 02's many-hot GAIL run (WGAN critic, InfoGAIL
reward, shared encoder) with fewer iterations (25 instead of 75: CPU budget); ``"paper"``: notebook 02's run at
``visgail.budgets.PAPER``'s sizes."""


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
