"""BC from the best of several random initialisations (notebook 07's recurrent BC agent).

``fit_bc`` trains ``MissionBCConfig.restarts`` initialisations of a ``MissionPolicy`` for
the first ``restart_epochs`` epochs of the schedule (``visgail.learn.mission_bc.train_bc``),
then trains on the one with the lowest training loss: best of several random restarts,
chosen on the training data alone. Notebook 07's continuous loss starts on a plateau that an
initialisation leaves after a few epochs or, now and then, not at all (README, notebook 07).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import NamedTuple

import numpy as np
import torch

from visgail.learn.mission_bc import Episodes, MissionBCConfig, train_bc
from visgail.learn.mission_policy import MissionPolicy


class BCFit(NamedTuple):
    """What ``fit_bc`` returns: the trained ``policy``, its ``opt`` and batch ``rng`` (for
    more epochs), the ``chosen`` initialisation and each one's ``restart_losses`` (training
    loss in its last tried epoch; one entry when ``restarts`` is 1)."""

    policy: MissionPolicy
    opt: torch.optim.Optimizer
    rng: np.random.Generator
    chosen: int
    restart_losses: list[float]


def fit_bc(
    make_policy: Callable[[], MissionPolicy],
    data: Episodes,
    config: MissionBCConfig,
    *,
    seed: int,
    history: list[dict],
    phase: str = "bc",
    bar=None,
) -> BCFit:
    """``config.epochs`` epochs of ``train_bc`` from the best of ``config.restarts``
    initialisations. Initialisation ``c`` seeds torch with ``seed`` (c = 0) or
    ``SeedSequence([seed, c])``'s first word before ``make_policy()``, draws its batches
    from ``np.random.default_rng([seed, 8])`` (c = 0) or ``[seed, 8, c]``, and steps the
    optimiser ``config.optimizer`` builds; with one, this is a single run from
    ``torch.manual_seed(seed)``. Each
    trains the schedule's first ``config.restart_epochs`` epochs; the lowest last-epoch
    ``train_loss`` (the first of equals) trains on. ``history`` gets the chosen run's epochs.
    With ``config.ema_decay``, tried epochs that are not the whole schedule train the raw
    weights (no average) and the rest of the schedule ends at the average of its own steps
    (``train_bc``). ``bar``: a progress bar ``train_bc`` updates once an epoch, the tried
    epochs of every initialisation included."""
    tried = config.restart_epochs if config.restarts > 1 else config.epochs
    trial = config if tried == config.epochs else replace(config, ema_decay=0.0)
    runs, losses = [], []
    for c in range(config.restarts):
        torch.manual_seed(seed if c == 0 else int(np.random.SeedSequence([seed, c]).generate_state(1)[0]))
        policy = make_policy()
        opt = config.optimizer(policy)
        rng = np.random.default_rng([seed, 8] if c == 0 else [seed, 8, c])
        own: list[dict] = []
        train_bc(policy, data, trial, epochs=tried, opt=opt, rng=rng, history=own, phase=phase,
                 schedule=(0, config.epochs), bar=bar)  # fmt: skip
        runs.append((policy, opt, rng, own))
        losses.append(own[-1]["train_loss"])
    chosen = int(np.argmin(losses))
    policy, opt, rng, own = runs[chosen]
    history.extend(own)
    if tried < config.epochs:
        train_bc(policy, data, config, epochs=config.epochs - tried, opt=opt, rng=rng, history=history,
                 phase=phase, schedule=(tried, config.epochs), bar=bar)  # fmt: skip
    return BCFit(policy, opt, rng, chosen, losses)
