"""Behavioural Cloning (Sections 2 and 4.2): supervised learning of expert actions.

``train_bc(policy, dataset, config, seed=...)`` splits the dataset's trajectories into
training and validation sets (by trajectory, so no layout is in both), fits the policy
to the expert's actions with Adam, and leaves it holding the weights of the epoch with
the lowest validation loss (InfoGAIL ``wgail_info_0/behavior_clone.py``: batch 1600, Adam
lr 1e-4, 80/20 split, keep the best validation weights; its lr decay of 0.99 every 20
epochs too).

Loss (``BCConfig.loss``):

- ``"nll"``: the negative log-likelihood of the expert action under the policy,
  ``-log pi(a_E | s)``: cross-entropy for the categorical policy; for the Gaussian it
  also fits a learned log-std (which settles near the expert's residual noise: the
  expert's noise keeps the variance away from zero, so the NLL does not degenerate).
- ``"mse"`` (continuous only): ``mean |mu(s) - a_E|^2`` on the Gaussian mean, what the
  InfoGAIL code does; the log-std is left alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from visgail.env.datasets import ExpertDataset
from visgail.learn.checkpoint import config_to_dict, load_checkpoint, save_checkpoint

BC_LOSSES: tuple[str, ...] = ("nll", "mse")


@dataclass(frozen=True)
class BCConfig:
    """Behavioural Cloning settings (InfoGAIL ``behavior_clone.py`` unless noted)."""

    epochs: int = 1000
    """Passes over the training set (the paper's Fig. 7: 1000 iterations of BC)."""
    batch_size: int = 1600
    """Samples per Adam step."""
    lr: float = 1e-4
    """Adam learning rate."""
    lr_decay: float = 0.99
    """Factor applied to the learning rate every ``lr_decay_every`` epochs."""
    lr_decay_every: int = 20
    """Epochs between learning-rate decays."""
    val_fraction: float = 0.2
    """Fraction of the trajectories held out for validation (80/20 split)."""
    loss: str = "nll"
    """``"nll"`` (any policy) or ``"mse"`` on the Gaussian mean (continuous only)."""
    eval_batch_size: int = 2048
    """Chunk size for computing validation metrics."""


@dataclass(frozen=True)
class BCResult:
    """What ``train_bc`` did; the policy itself now holds the best weights."""

    history: list[dict[str, float]] = field(repr=False)
    """One dict per epoch: ``epoch``, ``lr``, ``train_loss``, ``val_loss`` and ``val_mse``
    (continuous: MSE of the Gaussian mean) or ``val_acc`` (discrete: argmax accuracy)."""
    best_epoch: int
    """Epoch (0-based) whose weights the policy holds: the lowest ``val_loss``."""
    best_val_loss: float
    """``val_loss`` of that epoch."""
    train_trajectories: np.ndarray = field(repr=False)
    """``(N_train,)`` int64 indices of the training trajectories."""
    val_trajectories: np.ndarray = field(repr=False)
    """``(N_val,)`` int64 indices of the validation trajectories."""


def split_trajectories(n: int, val_fraction: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random ``(train, val)`` trajectory indices; at least one of each."""
    if not 0.0 < val_fraction < 1.0:
        raise ValueError(f"val_fraction must be in (0, 1), got {val_fraction!r}")
    if n < 2:
        raise ValueError(f"need at least 2 trajectories to split into training and validation, got {n}")
    n_val = min(max(1, int(round(val_fraction * n))), n - 1)
    perm = rng.permutation(n)
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


def trajectory_rows(dataset: ExpertDataset, trajectories: np.ndarray) -> np.ndarray:
    """Row indices of the given trajectories, concatenated."""
    starts = dataset.episode_starts
    return np.concatenate([np.arange(starts[i], starts[i + 1]) for i in trajectories])


def _check(policy: torch.nn.Module, dataset: ExpertDataset, config: BCConfig) -> None:
    if config.loss not in BC_LOSSES:
        raise ValueError(f"unknown BC loss {config.loss!r}: choose one of {list(BC_LOSSES)}")
    if config.loss == "mse" and policy.discrete:
        raise ValueError("BC loss 'mse' needs a continuous policy; use 'nll' (cross-entropy) for discrete")
    discrete_data = dataset.actions.ndim == 1
    if discrete_data != policy.discrete:
        have, want = ("discrete", "continuous") if discrete_data else ("continuous", "discrete")
        raise ValueError(f"dataset has {have} actions but the policy is {want}")
    for name in ("epochs", "batch_size", "lr_decay_every", "eval_batch_size"):
        if getattr(config, name) < 1:
            raise ValueError(f"BCConfig.{name} must be >= 1, got {getattr(config, name)!r}")


def bc_loss(policy: torch.nn.Module, obs: torch.Tensor, actions: torch.Tensor, loss: str) -> torch.Tensor:
    """Mean BC loss of a batch: ``-log pi(a|s)`` (``"nll"``) or the mean's MSE (``"mse"``)."""
    if loss == "mse":
        return ((policy(obs).mean - actions) ** 2).sum(-1).mean()
    return -policy.log_prob(obs, actions).mean()


def _batch(dataset: ExpertDataset, rows: np.ndarray, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    obs = torch.from_numpy(np.ascontiguousarray(dataset.observations[rows])).to(device)
    return obs, torch.from_numpy(np.ascontiguousarray(dataset.actions[rows])).to(device)


@torch.no_grad()
def validate(policy: torch.nn.Module, dataset: ExpertDataset, rows: np.ndarray, config: BCConfig) -> dict[str, float]:
    """``val_loss`` and ``val_mse`` / ``val_acc`` over ``rows`` of ``dataset``."""
    device = next(policy.parameters()).device
    loss_sum, metric_sum = 0.0, 0.0
    for a in range(0, len(rows), config.eval_batch_size):
        obs, act = _batch(dataset, rows[a : a + config.eval_batch_size], device)
        loss_sum += bc_loss(policy, obs, act, config.loss).item() * len(obs)
        dist = policy(obs)
        if policy.discrete:
            metric_sum += (dist.probs.argmax(-1) == act).float().sum().item()
        else:
            metric_sum += ((dist.mean - act) ** 2).sum(-1).sum().item()
    n = len(rows)
    return {"val_loss": loss_sum / n, ("val_acc" if policy.discrete else "val_mse"): metric_sum / n}


def seeded_split(
    dataset: ExpertDataset, config: BCConfig, seed: int
) -> tuple[np.ndarray, np.ndarray, np.random.Generator]:
    """``train_bc``'s trajectory split of ``dataset`` under ``seed``: ``(train, val, rng)``,
    the split being the first draw of ``rng = np.random.default_rng(seed)``, whose later
    draws order ``train_bc``'s minibatches (``load_bc_checkpoint`` draws it again)."""
    rng = np.random.default_rng(seed)
    train_traj, val_traj = split_trajectories(dataset.n_trajectories, config.val_fraction, rng)
    return train_traj, val_traj, rng


def train_bc(
    policy: torch.nn.Module,
    dataset: ExpertDataset,
    config: BCConfig = BCConfig(),
    *,
    seed: int,
    progress: bool = True,
) -> BCResult:
    """Fit ``policy`` (a ``visgail.learn.nets.Policy``) to ``dataset`` by Behavioural Cloning.

    ``seed`` drives the trajectory split and the minibatch order (the weights'
    initialisation is the caller's). Afterwards ``policy`` holds the weights of the epoch
    with the lowest validation loss.
    """
    _check(policy, dataset, config)
    train_traj, val_traj, rng = seeded_split(dataset, config, seed)
    train_rows, val_rows = trajectory_rows(dataset, train_traj), trajectory_rows(dataset, val_traj)
    device = next(policy.parameters()).device
    optimizer = torch.optim.Adam(policy.parameters(), lr=config.lr)
    scheduler = torch.optim.lr_scheduler.StepLR(optimizer, config.lr_decay_every, gamma=config.lr_decay)
    history: list[dict[str, float]] = []
    best_epoch, best_loss, best_state = -1, float("inf"), None
    bar = tqdm(range(config.epochs), desc="behavioural cloning", unit="epoch", disable=not progress)
    for epoch in bar:
        lr = optimizer.param_groups[0]["lr"]
        order = rng.permutation(train_rows)
        total = 0.0
        for a in range(0, len(order), config.batch_size):
            obs, act = _batch(dataset, order[a : a + config.batch_size], device)
            loss = bc_loss(policy, obs, act, config.loss)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            total += loss.item() * len(obs)
        scheduler.step()
        row = {"epoch": float(epoch), "lr": lr, "train_loss": total / len(order)}
        row.update(validate(policy, dataset, val_rows, config))
        history.append(row)
        if row["val_loss"] < best_loss:
            best_epoch, best_loss = epoch, row["val_loss"]
            best_state = {k: v.detach().clone() for k, v in policy.state_dict().items()}
        bar.set_postfix(train=f"{row['train_loss']:.4f}", val=f"{row['val_loss']:.4f}", best=best_epoch)
    if best_state is not None:
        policy.load_state_dict(best_state)
    return BCResult(history, best_epoch, best_loss, train_traj, val_traj)


def save_bc_checkpoint(path, policy: torch.nn.Module, result: BCResult, config: BCConfig, *, seconds: float) -> None:
    """Write a ``kind="bc"`` checkpoint: the policy's (best) weights, ``history``,
    ``best_epoch`` and the wall ``seconds`` the training took, with ``config``."""
    state = {"policy": policy.state_dict(), "history": result.history, "best_epoch": result.best_epoch}
    save_checkpoint(path, kind="bc", state=state | {"seconds": float(seconds)}, config=config)


def load_bc_checkpoint(
    path, policy: torch.nn.Module, dataset: ExpertDataset, config: BCConfig, *, seed: int
) -> tuple[BCResult, float] | None:
    """Read back what ``train_bc(policy, dataset, config, seed=seed)`` would train, from a
    ``save_bc_checkpoint`` file: loads the weights into ``policy`` and returns
    ``(BCResult, seconds)``. The trajectory split is drawn again from ``seed``, as
    ``train_bc`` draws it. Returns ``None`` (``policy`` untouched) when there is no file,
    or when it was written with another config or without ``seconds``; a corrupt or
    foreign file raises ``CheckpointError``."""
    if not Path(path).is_file():
        return None
    saved = load_checkpoint(path, expect_kind="bc")
    if saved.config != config_to_dict(config) or "seconds" not in saved.state:
        return None
    policy.load_state_dict(saved.state["policy"])
    history, best = saved.state["history"], int(saved.state["best_epoch"])
    train_traj, val_traj, _ = seeded_split(dataset, config, seed)
    return BCResult(history, best, history[best]["val_loss"], train_traj, val_traj), float(saved.state["seconds"])
