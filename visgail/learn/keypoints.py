"""A cell-keypoint image encoder: beyond the paper (issue 5), not the paper's network.

The paper's encoder (``visgail.learn.nets.ImageEncoder``) flattens a 12x12x64 feature map into
9216 features, so what its fully connected layers learn about "the agent is at cell c"
is learned separately for each c: from 100 demonstrations (about 500 frames) it cannot
generalise to agent and goal cells it has not seen. This encoder builds in the two
priors the task has:

1. the world is a 10x10 grid: the frame is average-pooled to 10x10 (one bin per cell,
   up to a pixel at the bin edges, since 53 is not a multiple of 10), and a per-cell MLP
   (1x1 convolutions) turns each cell's mean colour into ``k`` scores; every frame gives
   100 training examples of "what a cell holding X looks like";
2. what matters is *where* things are: a softmax over the 100 cells of each score map
   gives a distribution whose expected ``(x, y)`` is a keypoint (a spatial soft-argmax,
   as in Levine et al. 2016's deep spatial autoencoders).

``(B, 53, 53, 3)`` uint8 -> ``(x - 128) / 128`` -> AdaptiveAvgPool2d(10) -> Conv1x1(hidden)
- LeakyReLU - Conv1x1(k) -> softmax over cells -> ``(B, 2k)`` keypoints in ``[-1, 1]``
(first the ``k`` x coordinates, then the ``k`` y coordinates; ``y`` grows downwards).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from visgail.env.constants import GRID_SIZE


def map_features(
    logits: torch.Tensor,
    grid: torch.Tensor,
    nearest_beta: float,
    anchors: int | None = None,
    *,
    nearest_gain: float = 1.0,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Summaries of ``K`` score maps over the cells: ``logits`` ``(B, K, C)``, ``grid``
    ``(C, 2)`` cell centres in keypoint units. Returns per map ``(B, K, 2 [+ 2K])``: its
    keypoint (soft-argmax), then, if ``nearest_beta > 0``, for every anchor keypoint ``i``
    (the first ``anchors`` maps' keypoints; None: all ``K``)
    the soft position of the map's instance *nearest* ``i`` (softmax over cells of
    ``nearest_gain * logit - nearest_beta * |cell - kp_i|_1`` in cells, minus ``kp_i``:
    what a plain soft-argmax cannot give when a map has several instances); and ``(B, K)`` presences
    (logsumexp of the map's scores: a soft-argmax alone cannot tell an absent object from
    one at the centre).

    An instance ``d`` cells from the anchor is found only while its logit stands more
    than ``nearest_beta * d / nearest_gain`` above the empty cells next to the anchor.
    Standardised maps (zero mean, unit std over 100 cells) cap that contrast at about
    10 for one instance and 4.9 for four, so at gain 1 and beta 3 the summary sees no
    instance beyond 3.3 (one) or 1.6 (four) cells and reads about 0 instead."""
    kp = logits.softmax(-1) @ grid  # (B, K, 2)
    per_map = [kp]
    if nearest_beta > 0:
        side = round(grid.shape[0] ** 0.5)
        anchor = kp if anchors is None else kp[:, :anchors]
        cells_away = (grid[None, None] - anchor[:, :, None]).abs().sum(-1) * (side / 2)  # (B, anchor, C)
        gained = logits if nearest_gain == 1.0 else nearest_gain * logits
        scores = gained[:, None] - nearest_beta * cells_away[:, :, None]  # (B, anchor, map, C)
        near = scores.softmax(-1) @ grid - anchor[:, :, None]  # (B, anchor, map, 2)
        per_map.append(near.transpose(1, 2).flatten(2))  # (B, map, 2 * anchors)
    return torch.cat(per_map, dim=2), logits.logsumexp(-1)


GROUPED_COLOURS_PER_CELL = 8
"""``forward`` (``matmul`` mode) groups by colour while a batch holds at most this many
distinct cell colours per cell of a frame: its ``(B, U)`` tables then stay within a few
times the plain path's ``(B, cells, hidden)`` tensors. Game 1's discrete frames hold 40-90
distinct colours in a minibatch of 256; continuous ones, where the agent sits between
cells, about 180 (measured: 3x faster grouped than plain there)."""
PLAIN_FRAMES = 256
"""``forward`` (``matmul`` mode) without gradients skips the colour grouping for batches of at
most this many frames (a rollout step's): finding the distinct colours then costs more than
the per-cell MLP on every cell (measured on 2 threads: 0.39 against 0.76 ms for 64 frames,
1.09 against 1.66 ms for 256, equal at 512)."""
PREPARE_CHUNK = 64
"""Frames ``prepare`` pools at a time (``matmul`` mode): a chunk's float copy fits in cache."""


@functools.cache
def pool_matrix(size: int, grid: int) -> torch.Tensor:
    """``(grid, size)`` rows averaging the pixel bins ``AdaptiveAvgPool`` uses: bin ``i``
    covers ``[floor(i * size / grid), ceil((i + 1) * size / grid))``."""
    weights = torch.zeros(grid, size)
    for i in range(grid):
        start, end = (i * size) // grid, -((-(i + 1) * size) // grid)
        weights[i, start:end] = 1.0 / (end - start)
    return weights


def distinct_rows(rows: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(palette, inverse)`` with ``palette[inverse]`` equal to ``rows`` ``(R, D)``
    element for element: ``palette`` ``(U, D)`` holds each distinct row once (in no
    promised order), ``inverse`` ``(R,)`` long. A function applied row by row then runs
    on ``U`` rows instead of ``R``.

    Rows are told apart by a 64-bit hash of their float32 bits (a 1-D ``torch.unique``,
    far cheaper than ``unique(dim=0)``), and the result is checked: if two different rows
    ever shared a hash, or a row holds NaN (equal to nothing), or ``rows`` is not float32,
    ``palette`` is ``rows`` itself and ``inverse`` the identity, so the answer is exact."""
    identity = torch.arange(rows.shape[0], device=rows.device)
    if rows.shape[0] == 0 or rows.dtype != torch.float32:
        return rows, identity
    with torch.no_grad():
        bits = rows.detach().contiguous().view(torch.int32).to(torch.int64)
        key = bits[:, 0]
        for d in range(1, rows.shape[1]):  # int64 products wrap around; a collision is caught below
            key = key * 0x9E3779B97F4A7C15 + bits[:, d]
        _, inverse = torch.unique(key, return_inverse=True)
        first = torch.full((int(inverse.max()) + 1,), rows.shape[0], device=rows.device)
        first = first.scatter_reduce(0, inverse, identity, "amin")
        if not torch.equal(rows[first][inverse], rows):
            return rows, identity
    return rows[first], inverse


def colour_tables(inverse: torch.Tensor, colours: int, grid_x: torch.Tensor, grid_y: torch.Tensor) -> torch.Tensor:
    """``(3, B, U)`` float32 per-frame tables of ``inverse`` ``(B, C)`` (each cell's colour,
    in ``[0, colours)``) over the ``U = colours`` palette entries: the number of frame
    ``b``'s cells of colour ``u``, and the sums of those cells' x and y centres
    (``grid_x`` / ``grid_y`` ``(C,)``). Parameter-free: what ``grouped_keypoints`` reads."""
    b = inverse.shape[0]
    flat = (torch.arange(b, device=inverse.device)[:, None] * colours + inverse).flatten()
    with torch.no_grad():
        return torch.stack(
            [
                torch.bincount(flat, weights=w, minlength=b * colours).view(b, colours).float()
                for w in (None, grid_x.repeat(b), grid_y.repeat(b))
            ]
        )


def grouped_keypoints(scores: torch.Tensor, tables: torch.Tensor) -> torch.Tensor:
    """The soft-argmax keypoints of score maps whose cells take few distinct values:
    ``scores`` ``(U, K)`` per palette colour, ``tables`` ``(3, B, U)`` (``colour_tables``).
    Returns ``(B, 2K)``, equal to ``softmax(scores[inverse]) @ grid`` (x then y) up to
    rounding.

    A softmax over cells groups by colour: with ``n[b, u]`` the number of frame ``b``'s
    cells of colour ``u`` and ``gx[b, u]`` the sum of their centres,
    ``x_bk = sum_u gx[b, u] e^(s_uk) / sum_u n[b, u] e^(s_uk)``: three ``(B, U) @ (U, K)``
    products, so the gradient reaches the ``U`` scores without a scatter over every cell
    (slow on two threads) and without ``(B, C, K)`` tensors. The exponent is shifted by
    each map's largest score over the palette; should a frame's sum underflow (its
    colours all score about 87 below another palette colour), that frame is recomputed
    with its own shift, as the plain softmax would."""
    scores = scores.float()
    e = (scores - scores.detach().amax(0)).exp()  # (U, K)
    counts, sum_x, sum_y = tables
    z = counts @ e
    low = (z.detach() < 1e-30).any(1)
    z = z.masked_fill(low[:, None], 1.0)  # those rows are recomputed below; no 0/0 in the graph
    out = torch.cat([(sum_x @ e) / z, (sum_y @ e) / z], dim=1)
    if bool(low.any()):  # per-frame shift for the frames whose sum underflowed
        present = counts[low, :, None] > 0
        shift = scores.detach()[None].masked_fill(~present, float("-inf")).amax(1, keepdim=True)
        el = (scores[None] - shift).clamp(max=0.0).exp()  # (L, U, K); absent colours clamped
        zl = (counts[low, :, None] * el).sum(1)
        fix = torch.cat([(sum_x[low, :, None] * el).sum(1) / zl, (sum_y[low, :, None] * el).sum(1) / zl], dim=1)
        out = out.index_put((low.nonzero().squeeze(1),), fix)
    return out


@dataclass(frozen=True)
class ColourGroups:
    """A batch of ``B`` prepared frames held by cell colour, for a learner that reads the
    same frames many times (PPO's epochs and minibatches): ``palette`` ``(U, 3)`` the
    batch's distinct cell colours, ``tables`` ``(3, B, U)`` their ``colour_tables``, and
    the ``grid`` they were counted on. Built once by ``CellKeypointEncoder.group``, so the
    per-minibatch forward skips the search for distinct colours; indexing (``groups[idx]``)
    selects frames and keeps the palette, ``len`` and ``shape[0]`` count frames, and every
    ``CellKeypointEncoder`` of the same grid reads it (policy and value net alike)."""

    palette: torch.Tensor
    tables: torch.Tensor
    grid: int

    def __len__(self) -> int:
        return self.tables.shape[1]

    @property
    def shape(self) -> torch.Size:
        return torch.Size([len(self)])

    @property
    def device(self) -> torch.device:
        return self.tables.device

    def __getitem__(self, idx) -> ColourGroups:
        if isinstance(idx, torch.Tensor) and idx.dim() == 1 and not idx.is_floating_point() and idx.dtype != torch.bool:
            return ColourGroups(self.palette, self.tables.index_select(1, idx), self.grid)  # a minibatch: 3x cheaper
        return ColourGroups(self.palette, self.tables[:, idx], self.grid)


def group_frames(obs: torch.Tensor, *nets: nn.Module) -> torch.Tensor | ColourGroups:
    """``obs`` ``(B, ...)`` (raw or prepared frames) as ``ColourGroups`` when every net in
    ``nets`` reads it through a ``matmul``-mode ``CellKeypointEncoder`` (its ``encoder``
    attribute) of one grid and the batch holds few enough colours
    (``GROUPED_COLOURS_PER_CELL``); otherwise ``obs`` unchanged. The nets compute the
    same function either way, up to rounding."""
    encoders = [getattr(net, "encoder", None) for net in nets]
    if (
        not all(isinstance(e, CellKeypointEncoder) and e.matmul for e in encoders)
        or len({e.grid for e in encoders}) != 1
    ):
        return obs
    groups = encoders[0].group(obs)
    return obs if groups is None else groups


class CellKeypointEncoder(nn.Module):
    """``(B, H, W, 3)`` uint8 frames -> ``(B, 2 * keypoints)`` expected cell coordinates."""

    def __init__(self, keypoints: int = 8, hidden: int = 32, grid: int = GRID_SIZE, *, matmul: bool = False) -> None:
        super().__init__()
        if keypoints < 1 or hidden < 1:
            raise ValueError(f"keypoints and hidden must be >= 1, got {keypoints!r} and {hidden!r}")
        self.pool = nn.AdaptiveAvgPool2d(grid)
        self.cell = nn.Sequential(nn.Conv2d(3, hidden, 1), nn.LeakyReLU(), nn.Conv2d(hidden, keypoints, 1))
        centres = (torch.arange(grid, dtype=torch.float32) + 0.5) / grid * 2.0 - 1.0
        self.register_buffer("grid_x", centres.repeat(grid))  # cell (x, y) at flat index y * grid + x
        self.register_buffer("grid_y", centres.repeat_interleave(grid))
        self.keypoints = keypoints
        self.grid = grid
        self.matmul = bool(matmul)
        # matmul: the same function and weights, computed faster (last bits may round
        # differently): the per-cell MLP as matrix products over the cells, and ``forward``
        # by colour groups (``grouped_keypoints``) when a batch holds few distinct cell
        # colours (``GROUPED_COLOURS_PER_CELL``). Off by default: notebook 06's committed results
        # were computed with the 1x1 convolutions; GAIL's encoder="keypoints" turns it on.
        self.out_dim = 2 * keypoints

    def prepare(self, obs: torch.Tensor) -> torch.Tensor:
        """``(B, H, W, 3)`` uint8 frames -> ``(B, 3, grid, grid)`` float32 normalised cell
        colours: the encoder's parameter-free first step. A learner that reads the same
        frames many times (PPO's epochs, the discriminator's steps) prepares them once;
        ``forward`` takes either form."""
        if self.matmul:  # pool first (a linear map: two small products), then normalise
            if obs.shape[0] > PREPARE_CHUNK:  # chunks that stay in cache: 3x faster here
                return torch.cat([self.prepare(obs[a : a + PREPARE_CHUNK]) for a in range(0, len(obs), PREPARE_CHUNK)])
            b, h, w, c = obs.shape
            down, across = pool_matrix(h, self.grid).to(obs.device), pool_matrix(w, self.grid).to(obs.device)
            with torch.autocast(obs.device.type, enabled=False):  # float32 like the pooling it replaces
                rows = torch.matmul(down, obs.float().view(b, h, w * c))  # (B, grid, W * C)
                cells = torch.matmul(rows.view(b, self.grid, w, c).permute(0, 3, 1, 2), across.T)
            return (cells - 128.0) / 128.0
        x = (obs.float() - 128.0) / 128.0
        return self.pool(x.permute(0, 3, 1, 2))

    def is_prepared(self, obs: torch.Tensor) -> bool:
        """Whether ``obs`` is ``prepare``'s output (float, ``(B, 3, grid, grid)``)."""
        return obs.is_floating_point() and obs.dim() == 4 and tuple(obs.shape[1:]) == (3, self.grid, self.grid)

    def cell_logits(self, obs: torch.Tensor) -> torch.Tensor:
        """``(B, keypoints, grid * grid)`` per-cell scores before the softmax."""
        x = obs if self.is_prepared(obs) else self.prepare(obs)
        if not self.matmul:
            return self.cell(x).flatten(2)
        return self.cell_scores(x.flatten(2).transpose(1, 2)).transpose(1, 2)

    def cell_scores(self, colours: torch.Tensor) -> torch.Tensor:
        """``(N, 3)`` cell colours -> ``(N, keypoints)`` scores: the per-cell MLP on rows."""
        first, last = self.cell[0], self.cell[2]
        h = F.leaky_relu(F.linear(colours, first.weight.flatten(1), first.bias))
        return F.linear(h, last.weight.flatten(1), last.bias)

    def group(self, obs: torch.Tensor) -> ColourGroups | None:
        """``obs`` (raw or prepared frames) as ``ColourGroups``, or None when the batch
        holds more than ``GROUPED_COLOURS_PER_CELL`` distinct colours per cell."""
        x = obs if self.is_prepared(obs) else self.prepare(obs)
        palette, inverse = distinct_rows(x.flatten(2).transpose(1, 2).reshape(-1, x.shape[1]))
        if palette.shape[0] > GROUPED_COLOURS_PER_CELL * self.grid * self.grid:
            return None
        tables = colour_tables(inverse.view(x.shape[0], -1), palette.shape[0], self.grid_x, self.grid_y)
        return ColourGroups(palette, tables, self.grid)

    def forward(self, obs: torch.Tensor | ColourGroups) -> torch.Tensor:
        if isinstance(obs, ColourGroups):
            if obs.grid != self.grid:
                raise ValueError(
                    f"ColourGroups counted on a {obs.grid}x{obs.grid} grid, this encoder's is {self.grid}x{self.grid}"
                )
            return grouped_keypoints(self.cell_scores(obs.palette), obs.tables)
        if self.matmul:
            x = obs if self.is_prepared(obs) else self.prepare(obs)
            if torch.is_grad_enabled() or x.shape[0] > PLAIN_FRAMES:
                groups = self.group(x)
                if groups is not None:
                    return self(groups)
            obs = x
        p = self.cell_logits(obs).softmax(-1)
        return torch.cat([p @ self.grid_x, p @ self.grid_y], dim=1)
