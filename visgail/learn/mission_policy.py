"""One recurrent policy for all 11 games from the image and the mission text (issue 10).

Beyond the paper: the paper trains one image network per game; notebook 06's multi-task
agent (``visgail.learn.multitask``) reads a hand-built task vector. This one reads only
what a person playing would have: the frame, the mission string and its own memory.
``MissionPolicy.forward(images, missions, hidden)`` takes exactly those.

Network (BabyAI's design, Chevalier-Boisvert et al. 2019, on the cell grid of
``visgail.learn.keypoints``), per frame ``(B, 53, 53, 3)`` uint8:

1. cells: the frame average-pooled to 10x10 cell colours (``CellKeypointEncoder.prepare``),
   each with its cell's ``(x, y)`` -> FC(``cell_hidden``)-LeakyReLU per cell;
2. FiLM (Perez et al. 2018): the mission (``visgail.learn.mission.MissionEncoder``, a GRU
   over word embeddings) and, with ``frame_context``, the frame's contents (the features'
   maximum over the cells) give a scale and shift per feature, ``h <- LeakyReLU(W h *
   (1 + gamma(m, f)) + beta(m, f))``, the same for every cell, so the mission decides what
   the score maps light up ("the Water tiles", "cell 2,9", "the north half") and the
   frame can change it (Game 3: the goal the indicator's colour names);
   ``conditioning="concat"`` skips this (the mission joins at step 4 only) and ``"none"``
   reads no mission at all (the paper's input); with ``film_memory``, FiLM also reads the
   memory (its state, or the mission word it points at), so step 2 runs step by step;
3. ``keypoints`` score maps over the cells, summarised by
   ``visgail.learn.keypoints.map_features`` (keypoint, presence, nearest instances);
4. [summaries, mission] -> FC(``mix_hidden``)-LeakyReLU -> GRU(``memory``), whose state
   carries what the frame does not show (Game 2's visited goals, Game 4's corner);
   ``memory=0`` drops it;
5. [step 4's features, GRU output] -> ``visgail.learn.nets.trunk`` -> a categorical over the
   4 moves or a Gaussian over the 2-D move (``action_distribution``).

Hidden state: ``(B, memory)`` float32, zeros at an episode's start (``initial_state``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from torch.distributions import Distribution

from visgail.env.games import GAME_CLASSES
from visgail.learn.keypoints import CellKeypointEncoder, map_features
from visgail.learn.mission import MissionEncoder
from visgail.learn.nets import action_distribution, trunk

CONDITIONINGS: tuple[str, ...] = ("film", "concat", "none")
FILM_MEMORIES: tuple[str, ...] = ("none", "state", "words", "positions")
"""``MissionPolicyConfig.film_memory``'s choices."""
POINTERS: tuple[str, ...] = ("words", "positions")
"""The ``film_memory`` choices that read the mission through a pointer (``pointer_weights``)."""
MAX_MISSION_TOKENS = 32
"""Positions of the ``film_memory`` ``"words"`` and ``"positions"`` pointer (the 11 games'
missions have at most 20 tokens)."""


class Mission(NamedTuple):
    """A batch of read missions with ``film_memory`` ``"words"`` or ``"positions"``:
    ``summary`` ``(B, mission_hidden)`` (the mission GRU's last state), ``keys`` ``(B, L,
    embed)`` (each token's word and position, or position alone), ``words`` ``(B, L,
    embed)`` (each token's word embedding), ``mask`` ``(B, L)`` bool (True on real tokens);
    ``film_summary`` ``(B, mission_hidden)``: the summary FiLM reads (``summary``, or zeros
    for the episodes whose summary ``MissionPolicyConfig.film_summary_dropout`` dropped);
    ``droppable`` ``(B,)`` bool or None: the episodes whose summary the dropout may drop (those
    of ``MissionPolicyConfig.film_summary_dropout_games``; None: all)."""

    summary: torch.Tensor
    keys: torch.Tensor
    words: torch.Tensor
    mask: torch.Tensor
    film_summary: torch.Tensor
    droppable: torch.Tensor | None = None


def _summary(mission: torch.Tensor | Mission | None) -> torch.Tensor | None:
    return mission.summary if isinstance(mission, Mission) else mission


def _film_summary(mission: torch.Tensor | Mission | None) -> torch.Tensor | None:
    return mission.film_summary if isinstance(mission, Mission) else mission


@dataclass(frozen=True)
class MissionPolicyConfig:
    """Network sizes (ours; the paper has no such agent)."""

    keypoints: int = 16
    """Score maps over the cells."""
    cell_hidden: int = 32
    """Per-cell feature width (the FiLM-modulated layer)."""
    nearest_beta: float = 3.0
    """Distance penalty per cell of the nearest-instance summaries (0: none)."""
    nearest_gain: float = 5.0
    """Factor on the (standardised) map scores inside the nearest-instance softmax only.
    At 1 (before 2026-12-18), an instance more than 1.6 cells (four of a kind, Game 9's
    tiles) or 3.3 cells (one) from the anchor was not seen at all
    (``visgail.learn.keypoints.map_features``), and Game 9's agent headed for its tiles'
    centroid: 1.36x and 6.21x the expert's steps on seeds 0 and 1, 1.05x and 1.03x at 5."""
    normalise_maps: bool = True
    """Standardise each score map over the cells (zero mean, unit std) before its
    softmaxes: a thing in one cell of 100 then stands ~10 std out from the start, so every
    keypoint locates *something* at initialisation. Without it the random maps are flat,
    every keypoint sits near the centre whatever the frame, and BC sits at the uniform
    policy's loss for many epochs. Presences read the raw scores."""
    anchors: int = 4
    """Maps whose keypoints anchor the nearest-instance summaries (the first ``anchors``;
    all ``keypoints`` would cost ``keypoints / anchors`` times as much)."""
    embed: int = 32
    """Word embedding width."""
    mission_hidden: int = 128
    """Width of the mission GRU."""
    mix_hidden: int = 256
    """Width of the FC layer over the map summaries and the mission."""
    memory: int = 16
    """Width of the GRU over time steps; 0: no memory (the ablation). Small on purpose: with
    100 demonstrations a game, a 128-wide GRU learned to recognise each demonstration and
    replay its actions (Game 1 alone, 2,000 Adam steps: training NLL 0.018, 28% success on
    fresh layouts; 16 wide: 99%; none: 100%)."""
    conditioning: str = "film"
    """How the mission enters: ``"film"``, ``"concat"`` (beside the map summaries only) or
    ``"none"`` (image only, the paper's input)."""
    log_std_init: float = -0.5
    """Initial log-std of the Gaussian (continuous actions)."""
    frame_context: bool = True
    """FiLM reads the frame's contents as well as the mission: the max over the cells of
    the per-cell features (BabyAI's global max-pool), so that a score map can light the
    cell that matters *given the rest of the frame*: Game 3's goal is named by the
    indicator's colour, elsewhere on the grid, and a per-cell layer conditioned on the
    mission alone cannot tell which goal that is. Without it (before 2026-12-20) the
    agent of seed 0 went first to Goal0 on 60% of 200 fresh Game 3 layouts whatever the
    colour, and on 80% (red) and 41% (green) of its own training layouts; a one-seed
    probe pair (seeds 0 and 2, all 11 games, BC only) then took 1.29x and 1.27x the
    expert's steps on Game 3, from 2.14x and 2.45x. Only with ``conditioning="film"``."""

    film_memory: str = "none"
    """What FiLM reads of the memory, so that the score maps can light what the mission
    and the past together name (Game 2: the goal due next, once the agent has been to the
    ones before; Game 4: the corner, then Goal0):

    - ``"none"``: nothing; the maps follow the mission and the frame only, and the choice
      of the goal due next is left to the layers after the maps;
    - ``"state"``: the GRU's state after the previous step joins FiLM's context;
    - ``"words"``: the state points at one word of the mission (scaled dot-product
      attention over its tokens, queries FC(``embed``) of the state, keys FC(``embed``) of
      each token's word plus position embeddings), and the pointed-at word's embedding joins FiLM's context: the
      memory picks *which* word matters now ("Goal 2", then "Goal 0", ...), the word
      itself says what to light, so that an order never trained on is made of known steps;
    - ``"positions"``: the same pointer with keys FC(``embed``) of the position embeddings
      alone: the state can point at a place in the mission ("the second goal named"), not at
      a word, so which word it reads cannot depend on the order it was trained on.

    With ``"state"``, ``"words"`` or ``"positions"`` the steps of an episode run one after
    another through steps 2-4 (step 1 still runs once per state), at 2.5-3.1x the CPU time of a run. Needs
    ``conditioning="film"`` and ``memory > 0``. Off in notebook 08: in probes on Games 2 and
    4 trained alone (2026-12-22, seeds 0 and 1, the README's notebook 08 section) ``"state"``
    took Game 2 from 1.75x and 1.55x the expert's steps to 1.07x and 1.02x but its held-out
    order from 99.5% success to 29.5% and 71.0%, and ``"words"`` trained unstably (its loss
    rising by up to 0.8 nats a step from one epoch to the next). ``"positions"`` with
    ``MissionBCConfig.max_grad_norm`` 0.5, all 11 games, 5 seeds (2026-12-24,
    ``notebooks/08_probes.md``): Game 2 at 1.17x the expert's steps (run d 1.51x), faster on
    every seed, at 1.1-1.8x the CPU time, and Game 2's held-out order at 23% and 64% success on
    seeds 0 and 3, whose pointers code the episode's phase instead of pointing at the goal due
    (``tools/pointer.py``)."""

    film_summary_dropout: float = 0.0
    """With a pointer (``film_memory`` ``"words"`` or ``"positions"``), the probability that an
    episode's FiLM context lacks the mission summary (zeros in its place) for one
    ``unroll`` call in training (``module.train()``; drawn per episode from torch's global
    generator; never in ``eval()``): its score maps must then light what the pointed-at word
    names, so that the pointer has to read the mission rather than code the episode's phase
    for FiLM to decode with the summary (``tools/pointer.py``: seed 0's pointer in the
    2026-12-24 probe). The later layers read the summary always. 0: never dropped (notebook
    08). Its probe at 0.5 (``film_memory="positions"``, gradients clipped at 0.5; all 11 games;
    ``notebooks/08_probes.md``): seed 3 kept Game 2's held-out order (99.4% success, from 64.0%)
    with every game within 1.2x the expert's steps; seed 0 trained unstably at notebook 08's
    learning rate (1e-3), and at 5e-4 seeds 0 and 1 trained smoothly, seed 1 meeting every target."""
    film_summary_dropout_games: tuple[int, ...] = ()
    """The games whose episodes ``film_summary_dropout`` applies to (training only: ``read``
    is then given each episode's game, which the policy's forward never sees); ``()``: every
    game. Its probe at ``(2,)`` (dropout 0.5, 7e-4, 30 epochs, seeds 0 and 3;
    ``notebooks/08_probes.md``): Game 2 at 1.06x and 1.03x, but Game 4 slower than with the
    dropout on every game or none (1.66x, 1.85x), its episodes at a wrong corner ending at the cap."""

    def __post_init__(self) -> None:
        if self.conditioning not in CONDITIONINGS:
            raise ValueError(f"unknown conditioning {self.conditioning!r}: choose one of {list(CONDITIONINGS)}")
        for name in ("keypoints", "anchors", "cell_hidden", "embed", "mission_hidden", "mix_hidden"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)!r}")
        if not self.nearest_gain > 0:
            raise ValueError(f"nearest_gain must be > 0, got {self.nearest_gain!r}")
        if self.anchors > self.keypoints:
            raise ValueError(f"anchors must be <= keypoints ({self.keypoints}), got {self.anchors!r}")
        if self.frame_context and self.conditioning != "film":
            raise ValueError(f"frame_context needs conditioning='film', got {self.conditioning!r}")
        if self.memory < 0:
            raise ValueError(f"memory must be >= 0 (0: no memory), got {self.memory!r}")
        if self.film_memory not in FILM_MEMORIES:
            raise ValueError(f"unknown film_memory {self.film_memory!r}: choose one of {list(FILM_MEMORIES)}")
        if self.film_memory != "none" and (self.conditioning != "film" or self.memory == 0):
            got = f"conditioning={self.conditioning!r}, memory={self.memory!r}"
            raise ValueError(f"film_memory={self.film_memory!r} needs conditioning='film' and memory > 0, got {got}")
        if not (0 <= self.film_summary_dropout < 1):
            raise ValueError(f"film_summary_dropout must be in [0, 1), got {self.film_summary_dropout!r}")
        if self.film_summary_dropout > 0 and self.film_memory not in POINTERS:
            raise ValueError(
                f"film_summary_dropout > 0 needs a pointer, film_memory one of {list(POINTERS)}, "
                f"got {self.film_memory!r}"
            )
        games = self.film_summary_dropout_games
        if isinstance(games, (str, int)) or not all(isinstance(g, int) and g in GAME_CLASSES for g in games):
            raise ValueError(
                f"film_summary_dropout_games must be a tuple of game numbers from {sorted(GAME_CLASSES)}, got {games!r}"
            )
        if games and self.film_summary_dropout == 0:
            raise ValueError("film_summary_dropout_games needs film_summary_dropout > 0")


class MissionPolicy(nn.Module):
    """``forward(images, missions, hidden) -> (distribution, hidden)`` (see the module docstring)."""

    def __init__(self, config: MissionPolicyConfig = MissionPolicyConfig(), *, discrete: bool) -> None:
        super().__init__()
        c = self.config = config
        self.discrete = discrete
        self.act_dim = 4 if discrete else 2
        self.cells = CellKeypointEncoder(keypoints=1)  # its pooling and cell grid only
        self.register_buffer("grid", torch.stack([self.cells.grid_x, self.cells.grid_y], dim=1), persistent=False)
        self.cell_in = nn.Linear(3 + 2, c.cell_hidden)
        self.cell_mid = nn.Linear(c.cell_hidden, c.cell_hidden)
        self.scores = nn.Linear(c.cell_hidden, c.keypoints)
        self.mission = MissionEncoder(embed=c.embed, hidden=c.mission_hidden) if c.conditioning != "none" else None
        from_memory = {"none": 0, "state": c.memory, "words": c.embed, "positions": c.embed}[c.film_memory]
        film_in = c.mission_hidden + (c.cell_hidden if c.frame_context else 0) + from_memory
        self.film = nn.Linear(film_in, 2 * c.cell_hidden) if c.conditioning == "film" else None
        if c.film_memory in POINTERS:
            self.positions = nn.Embedding(MAX_MISSION_TOKENS, c.embed)
            self.word_key = nn.Linear(c.embed, c.embed)
            self.word_query = nn.Linear(c.memory, c.embed)
        per_map = 3 + (2 * c.anchors if c.nearest_beta > 0 else 0)
        mix_in = c.keypoints * per_map + (c.mission_hidden if self.mission is not None else 0)
        self.mix = nn.Sequential(nn.Linear(mix_in, c.mix_hidden), nn.LeakyReLU())
        self.memory = nn.GRU(c.mix_hidden, c.memory, batch_first=True) if c.memory else None
        self.head = trunk(c.mix_hidden + c.memory, self.act_dim)
        log_std = torch.full((self.act_dim,), float(c.log_std_init))
        if discrete:
            self.register_buffer("log_std", log_std)
        else:
            self.log_std = nn.Parameter(log_std)

    # -- pieces ----------------------------------------------------------------------
    def prepare(self, images: torch.Tensor) -> torch.Tensor:
        """``(N, 53, 53, 3)`` uint8 -> ``(N, 3, 10, 10)`` cell colours (parameter-free)."""
        return self.cells.prepare(images)

    def initial_state(self, batch: int) -> torch.Tensor:
        """``(batch, memory)`` zeros: the hidden state at an episode's start."""
        return torch.zeros(batch, self.config.memory)

    def read(self, missions: Sequence[str], games: Sequence[int] | None = None) -> torch.Tensor | Mission | None:
        """``(B, mission_hidden)`` mission features (a ``Mission`` with
        ``film_memory`` ``"words"`` or ``"positions"``), or None when the policy reads none.
        ``games`` ``(B,)``: each mission's game, read only to mark the episodes
        ``film_summary_dropout_games`` names (``Mission.droppable``; a training input, not
        the policy's: ``forward`` passes none)."""
        if self.mission is None:
            return None
        if self.config.film_memory not in POINTERS:
            return self.mission(list(missions))
        summary, words, lengths = self.mission.read(list(missions))  # words (B, L, embed)
        if words.shape[1] > MAX_MISSION_TOKENS:
            raise ValueError(
                f"a mission has {words.shape[1]} tokens; film_memory={self.config.film_memory!r} reads at most "
                f"{MAX_MISSION_TOKENS}"
            )
        where = self.positions.weight[: words.shape[1]]
        keys = self.word_key(words + where if self.config.film_memory == "words" else where.expand_as(words))
        droppable = None
        if games is not None and self.config.film_summary_dropout_games:
            if len(games) != len(missions):
                raise ValueError(f"games must give each of the {len(missions)} missions its game, got {len(games)}")
            droppable = torch.from_numpy(np.isin(np.asarray(games), self.config.film_summary_dropout_games))
        mask = torch.arange(words.shape[1]) < lengths[:, None]
        return Mission(summary, keys, words, mask, summary, droppable)

    def pointer_weights(self, mission: Mission, hidden: torch.Tensor) -> torch.Tensor:
        """``film_memory`` ``"words"`` or ``"positions"``: ``(B, L)`` attention weights of the
        ``(B, memory)`` state's pointer over the mission's tokens (padding at 0; rows sum to 1)."""
        query = self.word_query(hidden).unsqueeze(-1) / mission.keys.shape[-1] ** 0.5  # scaled dot product
        scores = (mission.keys @ query).squeeze(-1)  # (B, L)
        return scores.masked_fill(~mission.mask, float("-inf")).softmax(-1)

    def pointed_word(self, mission: Mission, hidden: torch.Tensor) -> torch.Tensor:
        """``film_memory`` ``"words"`` or ``"positions"``: the ``(B, embed)`` embedding of the
        mission word the ``(B, memory)`` state points at (``pointer_weights`` over the words)."""
        return (self.pointer_weights(mission, hidden).unsqueeze(-1) * mission.words).sum(1)

    def cell_inputs(self, cells: torch.Tensor) -> torch.Tensor:
        """``(N, 3, 10, 10)`` prepared frames -> ``(N, C, 5)``: each cell's colour and centre."""
        n = cells.shape[0]
        return torch.cat([cells.flatten(2).transpose(1, 2), self.grid.expand(n, -1, -1)], dim=2)

    def cell_features(self, cells: torch.Tensor) -> torch.Tensor:
        """``(N, 3, 10, 10)`` prepared frames -> ``(N, C, cell_hidden)``: step 1, before FiLM."""
        return self.cell_mid(F.leaky_relu(self.cell_in(self.cell_inputs(cells))))

    def score_maps(
        self, cells: torch.Tensor, mission: torch.Tensor | None, hidden: torch.Tensor | None = None
    ) -> torch.Tensor:
        """``(N, 3, 10, 10)`` prepared frames (or their ``cell_features`` ``(N, C,
        cell_hidden)``), ``(N, mission_hidden)`` mission features (or None) and, with
        ``film_memory``, the ``(N, memory)`` state before this step -> ``(N, keypoints, C)``
        raw per-cell scores of the score maps (steps 1-3 before the softmaxes)."""
        h = cells if cells.dim() == 3 else self.cell_features(cells)  # (N, C, cell_hidden)
        if self.film is not None:
            context = [_film_summary(mission)] + ([h.amax(1)] if self.config.frame_context else [])
            if self.config.film_memory != "none":
                if hidden is None:
                    raise ValueError(
                        f"film_memory={self.config.film_memory!r}: score_maps needs the hidden state before the step"
                    )
                context.append(hidden if self.config.film_memory == "state" else self.pointed_word(mission, hidden))
            gamma, beta = self.film(torch.cat(context, dim=1)).unsqueeze(1).chunk(2, dim=2)
            h = h * (1.0 + gamma) + beta
        return self.scores(F.leaky_relu(h)).transpose(1, 2).contiguous()

    def frame_features(
        self, cells: torch.Tensor, mission: torch.Tensor | None, hidden: torch.Tensor | None = None
    ) -> torch.Tensor:
        """``score_maps``'s inputs -> ``(N, mix_hidden)``: steps 1-4 before the memory."""
        raw = self.score_maps(cells, mission, hidden)  # (N, K, C)
        c = self.config
        logits = _standardise(raw) if c.normalise_maps else raw
        maps, _ = map_features(logits, self.grid, c.nearest_beta, c.anchors, nearest_gain=c.nearest_gain)
        presence = raw.logsumexp(-1)
        feats = [maps.flatten(1), presence] + ([_summary(mission)] if mission is not None else [])
        return self.mix(torch.cat(feats, dim=1))

    def unroll(
        self,
        cells: torch.Tensor,
        mission: torch.Tensor | None,
        hidden: torch.Tensor,
        *,
        steps: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``T`` consecutive steps of ``B`` episodes: ``(B, T, 3, 10, 10)`` prepared frames,
        ``(B, mission_hidden)`` mission features (or None) and the ``(B, memory)`` state
        before them -> ``(B, T, act_dim)`` head outputs and the state after them.

        With ``steps`` ``(B, T)`` int64, ``cells`` ``(B, S, 3, 10, 10)`` holds each episode's
        states and step ``t`` of episode ``b`` shows ``cells[b, steps[b, t]]``: a state
        shown at several steps (``visgail.learn.mission_bc.EpisodeBatch``) goes through
        steps 1-4 once, and a state no step shows not at all."""
        if self.config.film_memory != "none":
            return self._unroll_film_memory(cells, mission, hidden, steps)
        return self.decide(per_step(self.frame_features, cells, mission, steps), hidden)

    def _unroll_film_memory(
        self, cells: torch.Tensor, mission: torch.Tensor | None, hidden: torch.Tensor, steps: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``unroll`` with ``film_memory`` ``"state"``, ``"words"`` or ``"positions"``:
        step 1 once per state, steps 2-5 step by step (FiLM's summary dropped per episode with
        ``film_summary_dropout`` in training)."""
        p = self.config.film_summary_dropout
        if p > 0 and self.training and isinstance(mission, Mission):
            keep = torch.rand(mission.summary.shape[0], 1) >= p
            if self.config.film_summary_dropout_games:
                if mission.droppable is None:
                    raise ValueError(
                        "film_summary_dropout_games is set: in training, read(missions, games=...) must give "
                        "each episode's game"
                    )
                keep = keep | ~mission.droppable[:, None]
            keep = keep.to(mission.summary.dtype)
            mission = mission._replace(film_summary=mission.summary * keep)
        h = per_step(lambda x, _: self.cell_features(x), cells, None, steps)  # (B, T, C, cell_hidden)
        outs = []
        for frame in h.unbind(1):  # unbind's backward stacks once; h[:, t]'s zero-fills h per step
            feats = self.frame_features(frame, mission, hidden)
            out, hidden = self.decide(feats.unsqueeze(1), hidden)
            outs.append(out)
        return torch.cat(outs, dim=1), hidden

    def decide(self, feats: torch.Tensor, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(B, T, mix_hidden)`` features of ``T`` consecutive steps and ``(B, memory)``
        state before them -> ``(B, T, act_dim)`` head outputs and the state after them."""
        if self.memory is None:
            return self.head(feats), hidden
        out, h = self.memory(feats, hidden.unsqueeze(0))
        return self.head(torch.cat([feats, out], dim=2)), h[0]

    def distribution(self, out: torch.Tensor) -> Distribution:
        """Head outputs ``(..., act_dim)`` as the action distribution."""
        return action_distribution(out, self.discrete, self.log_std)

    # -- one step ----------------------------------------------------------------------
    def forward(
        self, images: torch.Tensor, missions: Sequence[str], hidden: torch.Tensor | None
    ) -> tuple[Distribution, torch.Tensor]:
        """One step of ``B`` worlds: ``images`` ``(B, 53, 53, 3)`` uint8 (or prepared
        ``(B, 3, 10, 10)``), ``missions`` ``B`` strings, ``hidden`` ``(B, memory)`` (None:
        zeros) -> (action distribution over ``B``, the new ``(B, memory)`` state)."""
        b = images.shape[0]
        if isinstance(missions, str) or len(missions) != b:
            got = "one str" if isinstance(missions, str) else f"{len(missions)} missions"
            raise ValueError(f"missions must be a sequence of {b} strings, one per image, got {got}")
        if hidden is None:
            hidden = self.initial_state(b)
        if tuple(hidden.shape) != (b, self.config.memory):
            raise ValueError(f"hidden must have shape ({b}, {self.config.memory}), got {tuple(hidden.shape)}")
        cells = images if self.cells.is_prepared(images) else self.prepare(images)
        out, hidden = self.unroll(cells.unsqueeze(1), self.read(missions), hidden)
        return self.distribution(out[:, 0]), hidden


def per_step(fn, cells: torch.Tensor, mission: torch.Tensor | None, steps: torch.Tensor | None) -> torch.Tensor:
    """``fn(states, missions)`` (``(N, 3, 10, 10)`` and ``(N, mission_hidden)`` or None ->
    ``(N, ...)``) of the state each of ``B`` episodes' ``T`` steps shows, ``(B, T, ...)``:
    ``cells`` ``(B, T, 3, 10, 10)``, or with ``steps`` ``(B, T)`` ``cells`` ``(B, S, 3, 10,
    10)`` and step ``t`` of episode ``b`` showing ``cells[b, steps[b, t]]`` (``fn`` then
    sees each shown state once); ``mission`` ``(B, mission_hidden)`` or None."""
    b, s = cells.shape[:2]
    if steps is None:
        m = None if mission is None else mission.repeat_interleave(s, dim=0)
        return fn(cells.flatten(0, 1), m).unflatten(0, (b, s))
    rows, shown = distinct_states(steps, s)
    return fn(cells.flatten(0, 1)[rows], None if mission is None else mission[rows // s])[shown]


def distinct_states(steps: torch.Tensor, states: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The states ``steps`` ``(B, T)`` shows, of ``states`` per episode: ``rows`` ``(R,)``
    their sorted flat indices into ``(B * states)`` (each once) and ``shown`` ``(B, T)``
    each step's position in ``rows`` (``rows[shown]`` is ``b * states + steps``)."""
    flat = torch.arange(steps.shape[0])[:, None] * states + steps
    return torch.unique(flat, return_inverse=True)


def _standardise(scores: torch.Tensor) -> torch.Tensor:
    """Each map of ``scores`` ``(..., C)`` at zero mean and unit std over its cells."""
    return (scores - scores.mean(-1, keepdim=True)) / (scores.std(-1, keepdim=True) + 1e-3)
