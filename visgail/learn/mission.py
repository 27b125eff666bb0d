"""Reading the mission text (issue 10, beyond the paper): a word tokenizer and a GRU.

The paper's agent sees the image alone; BabyAI's (Chevalier-Boisvert et al. 2019) reads
its instruction with a GRU over word embeddings and conditions its visual features on
the result by FiLM. This module is the reading half:

- ``tokenize``: lower-cased words, with every digit and every punctuation mark a token
  of its own, so ``"Go to 2,9"`` is ``["go", "to", "2", ",", "9"]`` and ``"Goal0"`` is
  ``["goal", "0"]``: a mission not seen in training (a held-out target cell, offset or
  order) is a new combination of known tokens.
- ``MissionVocab``: the tokens of the 11 games' mission texts (``MISSION_VOCAB``, built by
  drawing layouts of every game from fixed seeds); ``encode`` turns a batch of missions
  into padded ids, and a word outside the vocabulary is a ``ValueError`` naming it.
- ``MissionEncoder``: ids -> Embedding(``embed``) -> GRU(``hidden``) -> ``(B, hidden)``,
  the GRU's state after each mission's last token (padding skipped).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from functools import cache

import torch
from gymnasium.utils import seeding
from torch import nn

from visgail.env.games import GAME_CLASSES, get_game

_TOKEN = re.compile(r"[a-z]+|[0-9]|[^\sa-z0-9]")
PAD: int = 0
"""Id of the padding token (no word maps to it)."""
VOCAB_LAYOUTS: int = 400
"""Layouts drawn per game (seeds ``0 .. VOCAB_LAYOUTS - 1``) to collect the vocabulary."""


def tokenize(mission: str) -> list[str]:
    """Lower-cased tokens of ``mission``: runs of letters, single digits, single marks."""
    if not isinstance(mission, str):
        raise ValueError(f"a mission must be a str, got {type(mission).__name__}: {mission!r}")
    return _TOKEN.findall(mission.lower())


class MissionVocab:
    """Token ids (``PAD`` is 0, words from 1 in sorted order) of a fixed word list."""

    def __init__(self, words: Sequence[str]) -> None:
        self.words: tuple[str, ...] = ("<pad>", *sorted(set(words)))
        self.ids: dict[str, int] = {w: i for i, w in enumerate(self.words) if i != PAD}
        self._cache: dict[str, list[int]] = {}

    def __len__(self) -> int:
        return len(self.words)

    def ids_of(self, mission: str) -> list[int]:
        """The ids of one mission's tokens; ``ValueError`` naming a word outside the vocabulary."""
        if mission not in self._cache:
            tokens = tokenize(mission)
            unknown = [t for t in tokens if t not in self.ids]
            if unknown or not tokens:
                raise ValueError(
                    f"mission {mission!r} has words outside the vocabulary: {unknown or '(no words)'}; "
                    f"known words: {list(self.words[1:])}"
                )
            self._cache[mission] = [self.ids[t] for t in tokens]
        return self._cache[mission]

    def encode(self, missions: Sequence[str]) -> tuple[torch.Tensor, torch.Tensor]:
        """``(ids (B, L) int64 padded with PAD, lengths (B,) int64)`` of ``B`` missions."""
        if isinstance(missions, str):
            raise ValueError("encode takes a sequence of missions, got one str")
        rows = [self.ids_of(m) for m in missions]
        if not rows:
            raise ValueError("encode got no missions")
        lengths = torch.tensor([len(r) for r in rows], dtype=torch.int64)
        ids = torch.full((len(rows), int(lengths.max())), PAD, dtype=torch.int64)
        for i, r in enumerate(rows):
            ids[i, : len(r)] = torch.tensor(r)
        return ids, lengths


def game_missions(game: int, n_layouts: int = VOCAB_LAYOUTS) -> list[str]:
    """Missions of ``game``'s layouts drawn from seeds ``0 .. n_layouts - 1``."""
    g = get_game(game)
    return [g.sample(seeding.np_random(s)[0]).mission for s in range(n_layouts)]


@cache
def mission_vocab() -> MissionVocab:
    """The vocabulary of the 11 games' missions (built once, from fixed seeds)."""
    return MissionVocab([t for g in sorted(GAME_CLASSES) for m in set(game_missions(g)) for t in tokenize(m)])


class MissionEncoder(nn.Module):
    """Mission strings -> ``(B, hidden)``: Embedding(``embed``) then a one-layer GRU; the
    output is the GRU state after each mission's last token."""

    def __init__(self, vocab: MissionVocab | None = None, *, embed: int = 32, hidden: int = 128) -> None:
        super().__init__()
        self.vocab = vocab if vocab is not None else mission_vocab()
        self.embed = nn.Embedding(len(self.vocab), embed, padding_idx=PAD)
        self.gru = nn.GRU(embed, hidden, batch_first=True)
        self.out_dim = hidden

    def forward(self, missions: Sequence[str]) -> torch.Tensor:
        return self.read(missions)[0]

    def read(self, missions: Sequence[str]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(summary, words, lengths)`` of ``B`` missions, each distinct one tokenised and
        read once: ``summary`` ``(B, hidden)`` (``forward``'s output), ``words`` ``(B, L,
        embed)`` each token's embedding (zero-padded to the longest mission's ``L`` tokens)
        and ``lengths`` ``(B,)`` tokens per mission."""
        if isinstance(missions, str):
            raise ValueError("MissionEncoder takes a sequence of missions, got one str")
        unique = sorted(set(missions))  # a batch repeats few missions: read each once
        ids, lengths = self.vocab.encode(unique)
        words = self.embed(ids)
        packed = nn.utils.rnn.pack_padded_sequence(words, lengths, batch_first=True, enforce_sorted=False)
        _, h = self.gru(packed)
        row = {m: i for i, m in enumerate(unique)}
        rows = torch.tensor([row[m] for m in missions], dtype=torch.int64)
        return h[0][rows], words[rows], lengths[rows]
