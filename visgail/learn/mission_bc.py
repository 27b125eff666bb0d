"""Behavioural cloning of ``MissionPolicy`` on whole episodes, and DAgger rounds (issue 10).

Data are ``Episodes``: every frame already pooled to cell colours (``MissionPolicy.prepare``,
done once), the action taken, and per episode its mission. ``train_bc`` runs epochs of
minibatches of whole episodes (episodes of similar length batched together, padding
masked out), the recurrent state carried along each episode and cut every ``tbptt``
steps (truncated backpropagation through time: the state goes on, its gradient stops);
the loss is the mean negative log-likelihood of the demonstrated actions. With
``MissionBCConfig.repeat_states``, a batch shows some states more than once, the copies
masked out: the demonstrations at varied paces. A batch stores each state once
(``EpisodeBatch``), and the network's per-frame layers see it once however often it is
shown (``MissionPolicy.unroll``'s ``steps``); only the memory steps through the copies.

The policy in a vector env (acting, DAgger's rollouts) is ``visgail.learn.mission_env``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

from visgail.env.datasets import ExpertDataset
from visgail.learn.mission_policy import MissionPolicy

LR_SCHEDULES: tuple[str, ...] = ("constant", "cosine")
"""``MissionBCConfig.lr_schedule``'s choices."""
LOSS_PER: tuple[str, ...] = ("batch", "state")
"""``MissionBCConfig.loss_per``'s choices."""


@dataclass(frozen=True)
class MissionBCConfig:
    """Training settings (ours)."""

    epochs: int = 10
    """Passes over the demonstrations."""
    batch_episodes: int = 8
    """Episodes per Adam step."""
    tbptt: int = 32
    """Steps between two cuts of the recurrent state's gradient."""
    lr: float = 1e-3
    """Adam learning rate (the first epoch's, under ``lr_schedule="cosine"``)."""
    lr_schedule: str = "constant"
    """``"constant"``: ``lr`` every epoch. ``"cosine"``: epoch ``e`` of a ``train_bc`` call of
    ``E`` epochs runs at ``lr * (1 + cos(pi * e / E)) / 2`` (cosine annealing without
    restarts, Loshchilov & Hutter 2017, stepped per epoch), from ``lr`` down towards 0."""
    loss_per: str = "batch"
    """A batch's summed NLL divided by its trained steps (``"batch"``: every Adam step weighs
    alike, a state of a long episode, batched with long ones, less than one of a short) or by
    the epoch's mean trained steps a batch (``"state"``: every trained state alike, as language
    models normalise by tokens). Notebook 08: Game 2 is 33% of the episodes, 59% of the states."""
    weight_decay: float = 0.0
    """Decoupled weight decay (AdamW, Loshchilov & Hutter 2019); 0: plain Adam (``optimizer``)."""
    max_grad_norm: float = 0.0
    """Each Adam step's gradient rescaled to at most this L2 norm over all parameters
    (``torch.nn.utils.clip_grad_norm_``; CleanRL's PPO clips at 0.5); 0: not clipped.
    Off in notebook 08; its probe with ``film_memory="positions"`` is in ``notebooks/08_probes.md``."""
    ema_decay: float = 0.0
    """Each ``train_bc`` call ends with the policy's weights set to their exponential moving
    average over the call's Adam steps, ``avg <- decay * avg + (1 - decay) * w`` after each
    (Polyak averaging; ``torch.optim.swa_utils.AveragedModel``); 0: the last step's
    weights. Notebook 08 uses 0.999 (an average over about 1,000 of a run's ~40,000
    steps; its paired probe, seeds 0 and 1, is in ``notebooks/08_probes.md``, "the weights
    averaged": seed 0's Games 2, 4 and 6 from 4.46x, 3.54x, 4.05x to 3.25x, 2.31x, 1.00x)."""
    dagger_rounds: int = 1
    """DAgger rounds after BC (the DAgger row only)."""
    dagger_envs: int = 32
    """Worlds per game rolled out in a DAgger round."""
    dagger_steps: int = 48
    """Steps of each DAgger rollout (finished worlds start new episodes)."""
    dagger_epochs: int = 3
    """Epochs over the aggregated data after each DAgger round."""
    repeat_states: float = 0.0
    """Probability that a demonstrated state is first shown 1 to 3 extra times, those
    copies training no action (``Episodes.batch``): the demonstrations at varied paces,
    as if the agent had paused, so that the memory cannot keep track of an episode by the
    number of steps taken (the expert's demonstrations all go straight to each goal) and
    has to keep it by what it has seen. Off by default (notebook 07's recurrent BC agent
    trains without it); notebook 08 uses 0.25 (``visgail.studies.all_games.BUDGETS["full"]``;
    what it measured: ``notebooks/08_probes.md``, "the demonstrations at varied paces")."""
    restarts: int = 1
    """Initialisations tried by ``visgail.learn.bc_restarts.fit_bc``: each trains the schedule's first
    ``restart_epochs`` epochs, and the one with the lowest training loss in its last epoch
    trains on to ``epochs`` (best of several random restarts, chosen on the training data
    alone). 1: a single initialisation. Notebook 07's recurrent BC agent uses 3: its
    continuous loss starts on a plateau near 1.4 that an initialisation leaves after 2 to 9
    epochs or, now and then, not within the 80 (README, notebook 07). With ``ema_decay`` the
    average covers the chosen initialisation's epochs after ``restart_epochs``. Notebook 08's
    agent (``run_all_games``) uses 1; a probe at 2 (6 epochs each, the summary-dropout
    pointer, seeds 0-4; ``notebooks/08_probes.md``) left the plateaus the first initialisations
    of seeds 3 and 4 sat in."""
    restart_epochs: int = 8
    """Epochs each initialisation trains before ``fit_bc`` chooses (``restarts > 1``)."""

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_episodes", "tbptt", "dagger_envs", "dagger_steps", "restarts",
                     "restart_epochs"):  # fmt: skip
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if not (0 <= self.ema_decay < 1):
            raise ValueError(f"ema_decay must be in [0, 1) (0: no averaging), got {self.ema_decay!r}")
        if not (0 <= self.repeat_states < 1):
            raise ValueError(f"repeat_states must be in [0, 1), got {self.repeat_states!r}")
        if not (self.lr > 0):
            raise ValueError(f"lr must be > 0, got {self.lr!r}")
        if self.lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"unknown lr_schedule {self.lr_schedule!r}: choose one of {list(LR_SCHEDULES)}")
        if self.loss_per not in LOSS_PER:
            raise ValueError(f"unknown loss_per {self.loss_per!r}: choose one of {list(LOSS_PER)}")
        for name in ("weight_decay", "max_grad_norm"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {getattr(self, name)!r}")
        if self.restarts > 1 and not self.restart_epochs <= self.epochs:
            raise ValueError(f"restart_epochs must be at most epochs ({self.epochs}), got {self.restart_epochs!r}")

    def optimizer(self, module: torch.nn.Module) -> torch.optim.Optimizer:
        """Adam over ``module``'s parameters at ``lr``, or AdamW with ``weight_decay`` > 0."""
        kw = {} if self.weight_decay == 0 else {"weight_decay": self.weight_decay}
        return (torch.optim.AdamW if kw else torch.optim.Adam)(module.parameters(), lr=self.lr, **kw)

    def epoch_lr(self, epoch: int, epochs: int) -> float:
        """The learning rate of epoch ``epoch`` (from 0) of a ``train_bc`` call of ``epochs``."""
        if self.lr_schedule == "cosine":
            return self.lr * 0.5 * (1.0 + math.cos(math.pi * epoch / epochs))
        return self.lr


@dataclass
class Episodes:
    """``E`` episodes, frames stacked: ``cells`` ``(N, 3, 10, 10)`` float32, ``actions``
    ``(N,)`` int64 or ``(N, 2)`` float32, ``starts`` ``(E + 1,)`` (episode ``e`` is rows
    ``starts[e]:starts[e + 1]``), ``missions`` ``E`` strings, ``games`` ``(E,)``;
    ``groups`` ``(E,)`` int64 or None: episodes of one group are alternative versions of one
    demonstration (Game 2's renamings, ``visgail.studies.all_games_data.demonstrations``), of
    which ``train_bc`` shows one, drawn anew each epoch (``draw``); None: every episode is
    its own. ``trained`` ``(N,)`` bool or None: whether each state's action is trained (a
    state shown but not trained still steps the memory: ``visgail.learn.recovery``'s walks
    to a goal out of turn); None: every state's is."""

    cells: torch.Tensor
    actions: torch.Tensor
    starts: np.ndarray
    missions: list[str]
    games: np.ndarray
    groups: np.ndarray | None = None
    trained: torch.Tensor | None = None

    def __len__(self) -> int:
        return len(self.missions)

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """The episodes one epoch shows: all of them without ``groups``, else one of each
        group drawn from ``rng`` (in the order of the groups' first episodes)."""
        if self.groups is None:
            return np.arange(len(self))
        ids, first, inverse = np.unique(self.groups, return_index=True, return_inverse=True)
        key = rng.random(len(self)) + inverse  # within a group, a random member sorts first
        order = np.argsort(key, kind="stable")
        starts = np.searchsorted(inverse[order], np.arange(len(ids)))
        return order[starts][np.argsort(first)]

    @property
    def lengths(self) -> np.ndarray:
        return np.diff(self.starts)

    def trained_steps(self, episodes: np.ndarray) -> int:
        """The trained states (``trained``; all, without it) of ``episodes`` ``(k,)``."""
        flags = None if self.trained is None else self.trained.numpy().astype(np.int64)
        per = self.lengths if flags is None else np.add.reduceat(flags, self.starts[:-1])  # no episode is empty
        return int(per[episodes].sum())

    @classmethod
    def from_dataset(
        cls, ds: ExpertDataset, keep: Sequence[int], policy: MissionPolicy, trained: np.ndarray | None = None
    ) -> Episodes:
        """Trajectories ``keep`` of an image dataset (frames pooled by ``policy.prepare``);
        ``trained``: ``(len(ds.actions),)`` bool, whether each row's action is trained (None: all)."""
        rows = np.concatenate([np.arange(ds.episode_starts[i], ds.episode_starts[i + 1]) for i in keep])
        with torch.no_grad():
            cells = torch.cat([policy.prepare(torch.from_numpy(ds.observations[rows[a : a + 4096]]))
                               for a in range(0, len(rows), 4096)])  # fmt: skip
        lengths = np.array([ds.lengths[i] for i in keep])
        return cls(
            cells=cells,
            actions=torch.from_numpy(ds.actions[rows]),
            starts=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
            missions=[ds.missions[i] for i in keep],
            games=np.full(len(keep), ds.meta.game, dtype=np.int64),
            trained=None if trained is None else torch.from_numpy(np.asarray(trained, dtype=bool)[rows]),
        )

    @classmethod
    def concat(cls, parts: Sequence[Episodes], *, groups: np.ndarray | None = None) -> Episodes:
        """``parts`` one after the other; their groups stay apart (an episode without one is
        its own). ``groups`` ``(E,)``: group the result so instead (``parts`` then have none)."""
        lengths = np.concatenate([p.lengths for p in parts])
        if groups is not None:
            if any(p.groups is not None for p in parts) or len(groups) != len(lengths):
                raise ValueError(f"groups must give {len(lengths)} ungrouped episodes a group each, got {len(groups)}")
            groups = np.asarray(groups, dtype=np.int64)
        elif any(p.groups is not None for p in parts):
            ids, offset = [], 0
            for p in parts:
                own = np.arange(len(p)) if p.groups is None else np.unique(p.groups, return_inverse=True)[1]
                ids.append(own + offset)
                offset += int(own.max()) + 1 if len(p) else 0
            groups = np.concatenate(ids)
        return cls(
            cells=torch.cat([p.cells for p in parts]),
            actions=torch.cat([p.actions for p in parts]),
            starts=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
            missions=[m for p in parts for m in p.missions],
            games=np.concatenate([p.games for p in parts]),
            groups=groups,
            trained=None
            if all(p.trained is None for p in parts)
            else torch.cat(
                [torch.ones(len(p.actions), dtype=torch.bool) if p.trained is None else p.trained for p in parts]
            ),
        )

    def batch(self, index: np.ndarray, *, repeat: float = 0.0, rng: np.random.Generator | None = None) -> EpisodeBatch:
        """Episodes ``index`` as an ``EpisodeBatch``, padded to the longest. With
        ``repeat > 0``, each state is first shown 1 to 3 extra times with probability
        ``repeat`` (drawn from ``rng``), the copies masked out
        (``MissionBCConfig.repeat_states``); a repeated state is stored once and shown
        through ``EpisodeBatch.steps``."""
        if repeat > 0 and rng is None:
            raise ValueError(f"repeat={repeat!r} needs rng, the generator the repeats are drawn from")
        lengths = self.lengths[index]
        b, s = len(index), int(lengths.max())
        cells = self.cells.new_zeros(b, s, *self.cells.shape[1:])
        for j, e in enumerate(index):
            cells[j, : lengths[j]] = self.cells[self.starts[e] : self.starts[e + 1]]
        reps = [np.ones(n, dtype=np.int64) for n in lengths]
        if repeat > 0:
            reps = [r + np.where(rng.random(len(r)) < repeat, rng.integers(1, 4, len(r)), 0) for r in reps]
        t = max(int(r.sum()) for r in reps)
        steps = torch.zeros(b, t, dtype=torch.int64)
        actions = self.actions.new_zeros(b, t, *self.actions.shape[1:])
        mask = torch.zeros(b, t, dtype=torch.bool)
        for j, (e, r) in enumerate(zip(index, reps)):
            shown = np.repeat(np.arange(len(r)), r)
            steps[j, : len(shown)] = torch.from_numpy(shown)
            steps[j, len(shown) :] = len(r) - 1  # padding shows the last state again, computed already
            actions[j, : len(shown)] = self.actions[self.starts[e] + shown]
            mask[j, np.cumsum(r) - 1] = (
                True if self.trained is None else self.trained[self.starts[e] : self.starts[e + 1]]
            )
        missions = [self.missions[e] for e in index]
        return EpisodeBatch(cells, None if repeat == 0 else steps, actions, mask, missions, self.games[index])


class EpisodeBatch(NamedTuple):
    """A padded batch of ``B`` episodes (``Episodes.batch``), ``T`` time steps each.

    ``cells`` ``(B, S, 3, 10, 10)``: each episode's states once, in order, zero frames
    after its last (``S``: the longest episode); ``steps`` ``(B, T)`` int64: the state
    step ``t`` shows (``cells[b, steps[b, t]]``; padded steps show the episode's last
    state), or None when every step shows the next state (``T == S``); ``actions``
    ``(B, T[, 2])``; ``mask`` ``(B, T)`` bool: the steps whose action is trained (not a
    repeat, not padding); ``missions``: ``B`` strings; ``games`` ``(B,)`` int64 or None:
    each episode's game (read by ``episode_loss`` for
    ``MissionPolicyConfig.film_summary_dropout_games`` alone)."""

    cells: torch.Tensor
    steps: torch.Tensor | None
    actions: torch.Tensor
    mask: torch.Tensor
    missions: list[str]
    games: np.ndarray | None = None

    def framewise(self) -> EpisodeBatch:
        """The same batch with every step's frame stored (``steps`` None, ``cells``
        ``(B, T, ...)``): what the network computes when each showing is a frame of its own."""
        if self.steps is None:
            return self
        shown = self.cells[torch.arange(len(self.missions))[:, None], self.steps]
        return self._replace(cells=shown, steps=None)


def _batches(lengths: np.ndarray, size: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Episodes in batches of ``size`` of similar length (little padding), batches shuffled."""
    order = np.lexsort((rng.random(len(lengths)), lengths))
    batches = [order[a : a + size] for a in range(0, len(order), size)]
    return [batches[i] for i in rng.permutation(len(batches))]


def episode_loss(
    policy: MissionPolicy,
    batch: EpisodeBatch,
    tbptt: int,
    opt=None,
    *,
    per: float | None = None,
    max_grad_norm: float = 0.0,
) -> tuple[float, int]:
    """Mean negative log-likelihood of ``batch``'s trained steps, in chunks of ``tbptt``
    time steps (an Adam step per chunk when ``opt`` is given, its gradient clipped to
    ``max_grad_norm`` if > 0); with ``per``, the summed negative log-likelihood divided by
    ``per`` instead of by the trained steps (``MissionBCConfig.loss_per="state"``).
    Returns (summed NLL, trained steps)."""
    b, t = batch.mask.shape
    hidden = policy.initial_state(b)
    mission = policy.read(batch.missions, batch.games)
    total, count = 0.0, int(batch.mask.sum())
    if per is not None and not (math.isfinite(per) and per > 0):
        raise ValueError(f"per must be a finite number > 0 or None, got {per!r}")
    scale = max(count, 1) if per is None else per  # no trained step: a zero loss
    for a in range(0, t, tbptt):
        z = min(a + tbptt, t)
        if batch.steps is None:
            out, hidden = policy.unroll(batch.cells[:, a:z], mission, hidden)
        else:
            out, hidden = policy.unroll(batch.cells, mission, hidden, steps=batch.steps[:, a:z])
        nll = -policy.distribution(out).log_prob(batch.actions[:, a:z])  # (B, chunk)
        loss = (nll * batch.mask[:, a:z]).sum() / scale
        if opt is not None:
            opt.zero_grad(set_to_none=True)
            loss.backward()
            if max_grad_norm > 0:
                torch.nn.utils.clip_grad_norm_(policy.parameters(), max_grad_norm)
            opt.step()
            hidden = hidden.detach()
            if mission is not None and a + tbptt < t:
                mission = policy.read(batch.missions, batch.games)  # its graph was freed by the step
        total += float(loss.detach()) * scale
    return total, count


def train_bc(
    policy: MissionPolicy,
    data: Episodes,
    config: MissionBCConfig,
    *,
    epochs: int,
    opt: torch.optim.Optimizer,
    rng: np.random.Generator,
    history: list[dict],
    phase: str,
    bar=None,
    schedule: tuple[int, int] | None = None,
) -> None:
    """``epochs`` passes over ``data``, each at ``config.epoch_lr`` (set on every parameter
    group of ``opt``); appends ``{"epoch", "phase", "episodes", "samples", "lr",
    "train_loss"}`` to ``history`` per epoch. ``schedule`` ``(first, total)``: these epochs
    are epochs ``first, first + 1, ...`` of a ``total``-epoch schedule (default ``(0,
    epochs)``: the whole schedule). With ``config.ema_decay``, the policy ends with the
    moving average of its weights over this call's steps (``train_loss`` is the raw
    weights' during training)."""
    first, total_epochs = (0, epochs) if schedule is None else schedule
    policy.train()
    average = hook = None
    if config.ema_decay > 0:
        average = AveragedModel(policy, multi_avg_fn=get_ema_multi_avg_fn(config.ema_decay), use_buffers=True)
        hook = opt.register_step_post_hook(lambda *_: average.update_parameters(policy))
    try:
        for epoch in range(epochs):
            lr = config.epoch_lr(first + epoch, total_epochs)
            for group in opt.param_groups:
                group["lr"] = lr
            total, count = 0.0, 0
            shown = data.draw(rng)
            batches = _batches(data.lengths[shown], config.batch_episodes, rng)
            per = data.trained_steps(shown) / len(batches) if config.loss_per == "state" else None
            for index in batches:
                batch = data.batch(shown[index], repeat=config.repeat_states, rng=rng)
                s, c = episode_loss(policy, batch, config.tbptt, opt, per=per, max_grad_norm=config.max_grad_norm)
                total, count = total + s, count + c
            history.append({"epoch": len(history), "phase": phase, "episodes": len(shown), "samples": count,
                            "lr": lr, "train_loss": total / count})  # fmt: skip
            if bar is not None:
                bar.update(1)
                bar.set_postfix(loss=f"{total / count:.3f}", episodes=len(shown))
    finally:
        if hook is not None:
            hook.remove()  # an interrupted call leaves the optimiser as it found it
    if average is not None:
        policy.load_state_dict(average.module.state_dict())
    policy.eval()
