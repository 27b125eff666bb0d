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

import torch
import torch.nn.functional as F
from torch import nn

from visgail.env.constants import GRID_SIZE


def map_features(
    logits: torch.Tensor, grid: torch.Tensor, nearest_beta: float, anchors: int | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """Summaries of ``K`` score maps over the cells: ``logits`` ``(B, K, C)``, ``grid``
    ``(C, 2)`` cell centres in keypoint units. Returns per map ``(B, K, 2 [+ 2K])``: its
    keypoint (soft-argmax), then, if ``nearest_beta > 0``, for every anchor keypoint ``i``
    (the first ``anchors`` maps' keypoints; None: all ``K``)
    the soft position of the map's instance *nearest* ``i`` (softmax over cells of
    ``logit - nearest_beta * |cell - kp_i|_1`` in cells, minus ``kp_i``: what a plain
    soft-argmax cannot give when a map has several instances); and ``(B, K)`` presences
    (logsumexp of the map's scores: a soft-argmax alone cannot tell an absent object from
    one at the centre)."""
    kp = logits.softmax(-1) @ grid  # (B, K, 2)
    per_map = [kp]
    if nearest_beta > 0:
        side = round(grid.shape[0] ** 0.5)
        anchor = kp if anchors is None else kp[:, :anchors]
        cells_away = (grid[None, None] - anchor[:, :, None]).abs().sum(-1) * (side / 2)  # (B, anchor, C)
        scores = logits[:, None] - nearest_beta * cells_away[:, :, None]  # (B, anchor, map, C)
        near = scores.softmax(-1) @ grid - anchor[:, :, None]  # (B, anchor, map, 2)
        per_map.append(near.transpose(1, 2).flatten(2))  # (B, map, 2 * anchors)
    return torch.cat(per_map, dim=2), logits.logsumexp(-1)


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
        # matmul: the per-cell MLP as matrix products over the cells (the same function and
        # weights; about 3x faster forward and backward at minibatch sizes on this CPU, last
        # bits may round differently). Off by default: notebook 06's committed results were
        # computed with the 1x1 convolutions; GAIL's encoder="keypoints" turns it on.
        self.out_dim = 2 * keypoints

    def prepare(self, obs: torch.Tensor) -> torch.Tensor:
        """``(B, H, W, 3)`` uint8 frames -> ``(B, 3, grid, grid)`` float32 normalised cell
        colours: the encoder's parameter-free first step. A learner that reads the same
        frames many times (PPO's epochs, the discriminator's steps) prepares them once;
        ``forward`` takes either form."""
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
        first, last = self.cell[0], self.cell[2]
        h = F.leaky_relu(F.linear(x.flatten(2).transpose(1, 2), first.weight.flatten(1), first.bias))
        return F.linear(h, last.weight.flatten(1), last.bias).transpose(1, 2)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        p = self.cell_logits(obs).softmax(-1)
        return torch.cat([p @ self.grid_x, p @ self.grid_y], dim=1)
