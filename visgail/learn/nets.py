"""The paper's networks (Section 3.2, Fig. 2; Section 4.1 for the many-hot encoders).

Encoders map raw observations to the state representation:

- ``ImageEncoder``: ``(B, 53, 53, 3)`` uint8 -> ``(x - 128) / 128`` (the InfoGAIL code's
  normalisation) -> Conv(32, 5, pad 0, stride 2) - LeakyReLU - Conv(64, 3, 0, 2) -
  LeakyReLU - Flatten -> ``(B, 9216)`` (25x25x32 then 12x12x64).
- ``ManyHotEncoder``: ``(B, 10, 10, O)`` uint8 -> 32 1x1 filters - LeakyReLU - Flatten
  (``layers=1``, 3200 features) or 1x1 then 32 3x3 filters (``layers=2``, padding 1);
  ``layers=0`` (beyond the paper) only flattens the grid (``100 * O`` features), so the
  heads make a plain MLP on the many-hot world.

Heads on top of the representation:

- ``Policy``: FC(256) - LeakyReLU - FC(128) - FC(out) (no nonlinearity between the last
  two, as the paper explains). Continuous: Tanh gives the mean of a diagonal Gaussian
  with a state-independent log-std parameter. Discrete: the logits of a categorical
  over {left, up, right, down}.
- ``Discriminator``: [representation, action] - FC(256) - LeakyReLU - FC(128) -
  LeakyReLU - FC(1) -> ``(B,)`` score (a logit for the GAN, a critic score for WGAN);
  discrete actions enter one-hot.
- ``ValueNet``: the policy's FC layers with a scalar output, for TRPO's baseline.

Passing one encoder instance to both ``Policy`` and ``Discriminator`` shares it, so
both losses update it (the paper's Fig. 2).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn
from torch.distributions import Categorical, Distribution, Independent, Normal

from visgail.env.constants import GRID_SIZE, IMAGE_SIZE
from visgail.learn.keypoints import CellKeypointEncoder


class _ToContiguous(torch.autograd.Function):
    """``x.contiguous()`` whose gradient goes back in ``x``'s memory format.

    ``ImageEncoder`` computes its convolutions channels-last (the NHWC frames, permuted,
    already are) and flattens in NCHW order; a plain ``.contiguous()`` would send the
    flattened features' NCHW gradient into the channels-last convolution backward and the
    LeakyReLU backward, which then run on mismatched layouts (measured: about a quarter of
    a critic step). Only the layout of the copy differs: the values are the same."""

    @staticmethod
    def forward(x: torch.Tensor) -> torch.Tensor:
        # always a new tensor: the caller's in-place LeakyReLU may not act on an alias of the
        # input (an already-contiguous one, e.g. an empty batch)
        return x.clone() if x.is_contiguous() else x.contiguous()

    @staticmethod
    def setup_context(ctx, inputs, output) -> None:
        (x,) = inputs
        ctx.channels_last = (
            x.dim() == 4 and not x.is_contiguous() and x.is_contiguous(memory_format=torch.channels_last)
        )

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> torch.Tensor:
        return grad.contiguous(memory_format=torch.channels_last) if ctx.channels_last else grad

    @staticmethod
    def jvp(ctx, tangent: torch.Tensor) -> torch.Tensor:
        return tangent.contiguous()


class ImageEncoder(nn.Module):
    """``(B, 53, 53, 3)`` uint8 frames -> ``(B, 9216)`` features.

    ``self.conv`` holds the layers (Conv, LeakyReLU, Conv, LeakyReLU, Flatten); ``forward``
    applies them in that order, in channels-last layout (the frames' own), with the first
    LeakyReLU in place and the features flattened in NCHW order (channel, row, column)."""

    def __init__(self, image_size: int = IMAGE_SIZE) -> None:
        super().__init__()
        self.conv = nn.Sequential(
            nn.Conv2d(3, 32, 5, stride=2, padding=0),
            nn.LeakyReLU(),
            nn.Conv2d(32, 64, 3, stride=2, padding=0),
            nn.LeakyReLU(),
            nn.Flatten(),
        )
        side = ((image_size - 5) // 2 + 1 - 3) // 2 + 1
        self.out_dim = 64 * side * side

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        conv1, act1, conv2, act2, flatten = self.conv
        x = ((obs.float() - 128.0) / 128.0).permute(0, 3, 1, 2)
        h = nn.functional.leaky_relu(conv1(x), act1.negative_slope, inplace=True)
        h = nn.functional.leaky_relu(_ToContiguous.apply(conv2(h)), act2.negative_slope, inplace=True)
        return flatten(h)


class ManyHotEncoder(nn.Module):
    """``(B, 10, 10, O)`` many-hot states -> ``(B, 32 * 100)`` features (``layers`` 1 or 2:
    Section 4.1's filters), or ``(B, 100 * O)``, the grid flattened in (row, column, object)
    order (``layers=0``: no filters, so a ``trunk`` on top is a plain MLP)."""

    def __init__(self, channels: int, layers: int = 1, filters: int = 32) -> None:
        super().__init__()
        if layers not in (0, 1, 2):
            raise ValueError(f"ManyHotEncoder layers must be 0, 1 or 2, got {layers!r}")
        self.layers = layers
        if layers == 0:
            self.conv = nn.Flatten()
            self.out_dim = channels * GRID_SIZE * GRID_SIZE
            return
        mods: list[nn.Module] = [nn.Conv2d(channels, filters, 1), nn.LeakyReLU()]
        if layers == 2:
            mods += [nn.Conv2d(filters, filters, 3, padding=1), nn.LeakyReLU()]
        self.conv = nn.Sequential(*mods, nn.Flatten())
        self.out_dim = filters * GRID_SIZE * GRID_SIZE

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        if self.layers == 0:
            return self.conv(obs.float())
        return self.conv(obs.float().permute(0, 3, 1, 2))


class FlatEncoder(nn.Module):
    """``(B, D)`` vector observations (e.g. CartPole's) passed through as floats."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.out_dim = dim

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return obs.float()


ENCODERS: tuple[str, ...] = ("paper", "keypoints")
"""``make_encoder`` kinds: the paper's networks, or the cell-keypoint encoder (images only)."""


def make_encoder(
    obs_type: str, obs_shape: tuple[int, ...], manyhot_layers: int = 1, *, kind: str = "paper", keypoints: int = 8
) -> nn.Module:
    """The encoder for an observation type (``"image"`` or ``"manyhot"``): the paper's
    (``kind="paper"``), or ``visgail.learn.keypoints.CellKeypointEncoder`` with
    ``keypoints`` maps (``kind="keypoints"``, images only; beyond the paper)."""
    if kind not in ENCODERS:
        raise ValueError(f"unknown encoder {kind!r}: choose one of {list(ENCODERS)}")
    if kind == "keypoints":
        if obs_type != "image":
            raise ValueError(f"the keypoint encoder reads images, not obs_type {obs_type!r}")
        return CellKeypointEncoder(keypoints, matmul=True)
    if obs_type == "image":
        return ImageEncoder(obs_shape[0])
    if obs_type == "manyhot":
        return ManyHotEncoder(obs_shape[-1], layers=manyhot_layers)
    raise ValueError(f"unknown obs_type {obs_type!r}: choose 'image' or 'manyhot'")


@torch.no_grad()
def prepare_observations(encoder: nn.Module, obs: np.ndarray, *, batch_size: int = 4096) -> np.ndarray:
    """``obs`` ``(N, *obs_shape)`` through ``encoder.prepare`` (its parameter-free first
    step, e.g. ``CellKeypointEncoder``'s pooling) in chunks, as a numpy array; ``obs``
    itself for an encoder without one. All-zero rows (DAC's absorbing state) stay zero."""
    prepare = getattr(encoder, "prepare", None)
    if prepare is None or len(obs) == 0:
        return obs
    out = np.concatenate(
        [
            prepare(torch.from_numpy(np.ascontiguousarray(obs[a : a + batch_size]))).numpy()
            for a in range(0, len(obs), batch_size)
        ]
    )
    zero = ~obs.reshape(len(obs), -1).any(1)
    out[zero] = 0.0
    return out


def trunk(in_dim: int, out_dim: int) -> nn.Sequential:
    """FC(256) - LeakyReLU - FC(128) - FC(out): the generator's layers (Section 3.2)."""
    return nn.Sequential(nn.Linear(in_dim, 256), nn.LeakyReLU(), nn.Linear(256, 128), nn.Linear(128, out_dim))


def action_distribution(out: torch.Tensor, discrete: bool, log_std: torch.Tensor) -> Distribution:
    """The policy head's output ``(B, act_dim)`` as a distribution: a categorical over its
    logits (discrete), or a diagonal Gaussian with mean ``tanh(out)`` and std ``exp(log_std)``;
    float32 even when ``out`` comes from bfloat16 autocast (``visgail.learn.precision``)."""
    out = out.float()
    if discrete:
        return Categorical(logits=out)
    return Independent(Normal(torch.tanh(out), log_std.exp().expand_as(out)), 1)


class Policy(nn.Module):
    """A stochastic policy over the representation of ``encoder``.

    Args:
        encoder: module with ``out_dim``; shared if also given to a ``Discriminator``.
        discrete: categorical over ``act_dim`` actions if True, else a Gaussian over
            ``act_dim`` dimensions (default: 4 moves, or the 2-D move).
        log_std_init: initial log-std of the Gaussian (ignored when discrete).
        learn_log_std: whether the log-std is trained (a parameter) or fixed.
    """

    def __init__(
        self,
        encoder: nn.Module,
        *,
        discrete: bool,
        act_dim: int | None = None,
        log_std_init: float = -0.5,
        learn_log_std: bool = True,
    ) -> None:
        super().__init__()
        self.encoder = encoder
        self.discrete = discrete
        self.act_dim = act_dim if act_dim is not None else (4 if discrete else 2)
        self.head = trunk(encoder.out_dim, self.act_dim)
        log_std = torch.full((self.act_dim,), float(log_std_init))
        if learn_log_std and not discrete:
            self.log_std = nn.Parameter(log_std)
        else:
            self.register_buffer("log_std", log_std)

    def forward(self, obs: torch.Tensor) -> Distribution:
        return action_distribution(self.head(self.encoder(obs)), self.discrete, self.log_std)

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``(B,)`` log-probabilities of ``actions`` (``(B,)`` long or ``(B, 2)`` float)."""
        return self(obs).log_prob(actions)

    @torch.no_grad()
    def act(self, obs: torch.Tensor, deterministic: bool = False) -> torch.Tensor:
        """Sampled (or modal) actions; continuous samples are *not* clipped here."""
        dist = self(obs)
        if deterministic:
            return dist.probs.argmax(-1) if self.discrete else dist.mean
        return dist.sample()


class Discriminator(nn.Module):
    """``D(s, a)``: ``(B,)`` raw scores over [representation, action] (Section 3.2)."""

    def __init__(self, encoder: nn.Module, *, discrete: bool, act_dim: int | None = None) -> None:
        super().__init__()
        self.encoder = encoder
        self.discrete = discrete
        self.act_dim = act_dim if act_dim is not None else (4 if discrete else 2)
        act_dim = self.act_dim
        self.net = nn.Sequential(
            nn.Linear(encoder.out_dim + act_dim, 256),
            nn.LeakyReLU(),
            nn.Linear(256, 128),
            nn.LeakyReLU(),
            nn.Linear(128, 1),
        )

    def features(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``(B, out_dim + act_dim)``: the head's input, [representation, action] (a
        discrete action one-hot): what a gradient penalty differentiates by."""
        if self.discrete:
            a = nn.functional.one_hot(actions.long(), self.act_dim).float()
        else:
            a = actions.float()
        return torch.cat([self.encoder(obs), a], dim=1)

    def head(self, features: torch.Tensor) -> torch.Tensor:
        """``(B,)`` float32 scores of ``features`` rows."""
        return self.net(features).squeeze(-1).float()

    def forward(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(obs, actions))


class ValueNet(nn.Module):
    """``V(s)``: ``(B,)`` state values for TRPO's baseline, with its own encoder."""

    def __init__(self, encoder: nn.Module) -> None:
        super().__init__()
        self.encoder = encoder
        self.head = trunk(encoder.out_dim, 1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(obs)).squeeze(-1).float()
