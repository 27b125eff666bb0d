"""Expert vs policy states in the encoder's representation, mapped to 2-D (the paper's Fig. 4).

The paper's Fig. 4 is a t-SNE (van der Maaten & Hinton 2008) of the state vectors that
its encoder gives to expert states and to the trained policy's states; the two groups
fall on opposite sides, which is why its discriminator was right every time. This
module builds that picture and a number for it:

- ``expert_states`` / ``policy_states``: ``(N, *obs_shape)`` uint8 observations, drawn
  from the demonstrations and from fresh rollouts of a policy;
- ``encode``: the encoder's ``(N, D)`` float32 representation of them (``D`` = 3200 for
  the many-hot encoders, 9216 for the image encoder; ``visgail.learn.nets``);
- ``tsne_2d``: PCA to at most ``pca_dim`` dimensions (a usual first step that makes
  t-SNE cheaper and less noisy), then scikit-learn's Barnes-Hut ``TSNE`` at a fixed
  ``random_state``, run on one thread so the result depends only on the inputs;
- ``neighbour_agreement``: the mean fraction of each point's ``k`` nearest neighbours
  that share its label. About the label share (0.5 for equal groups) when the groups
  are mixed, 1.0 when they are apart: a measure of "the groups land apart" that does
  not depend on where t-SNE happens to put them.

Labels: 0 is expert, 1 is policy (``EXPERT``, ``POLICY``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from sklearn.decomposition import PCA
from sklearn.manifold import TSNE
from sklearn.neighbors import NearestNeighbors
from threadpoolctl import threadpool_limits
from torch import nn

from visgail.env.datasets import ExpertDataset
from visgail.learn.gail import GAILConfig, make_env
from visgail.learn.rollout import collect_rollout, start_rollout

EXPERT: int = 0
"""Label of expert states."""
POLICY: int = 1
"""Label of the policy's states."""
GROUP_NAMES: tuple[str, str] = ("expert", "policy")
"""Names of labels 0 and 1."""


@dataclass(frozen=True)
class EmbeddingMap:
    """Expert and policy states in the encoder's space and on a 2-D t-SNE map."""

    features: np.ndarray
    """``(N, D)`` float32 encoder outputs."""
    points: np.ndarray
    """``(N, 2)`` float32 t-SNE coordinates."""
    labels: np.ndarray
    """``(N,)`` int64, ``EXPERT`` (0) or ``POLICY`` (1)."""
    agreement_map: float
    """``neighbour_agreement`` of the 2-D points."""
    agreement_features: float
    """``neighbour_agreement`` in the full ``D``-dimensional space."""
    k: int
    """Neighbours counted by both agreements."""

    def summary(self) -> dict[str, float | int]:
        """The numbers for a results file."""
        return {
            "n_expert": int((self.labels == EXPERT).sum()),
            "n_policy": int((self.labels == POLICY).sum()),
            "embedding_dim": int(self.features.shape[1]),
            "k": self.k,
            "agreement_map": self.agreement_map,
            "agreement_features": self.agreement_features,
        }


def _check_count(name: str, value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def expert_states(dataset: ExpertDataset, n_states: int, *, seed: int) -> np.ndarray:
    """``min(n_states, T)`` distinct observations of ``dataset`` (``(n, *obs_shape)``
    uint8), chosen uniformly with ``np.random.default_rng(seed)`` and kept in dataset order."""
    n = _check_count("n_states", n_states)
    total = len(dataset.observations)
    idx = np.arange(total) if n >= total else np.sort(np.random.default_rng(seed).choice(total, n, replace=False))
    return dataset.observations[idx]


@torch.no_grad()
def policy_states(policy: nn.Module, config: GAILConfig, n_states: int, *, seed: int, num_envs: int = 10) -> np.ndarray:
    """``n_states`` observations the policy visits: ``num_envs`` fresh layouts of
    ``config``'s game (reset with ``seed``; ``config`` also gives the observation and
    action types, the episode cap and any fixed goal or spawn radius) rolled out for
    ``ceil(n_states / num_envs)`` steps with sampled actions, as in training (finished
    episodes restart in a new layout). Returns ``(n_states, *obs_shape)`` uint8, rows in
    ``(step, env)`` order minus a random few dropped to make the count exact."""
    n = _check_count("n_states", n_states)
    envs = _check_count("num_envs", num_envs)
    venv = make_env(config, num_envs=envs)
    try:
        state = start_rollout(venv, seed)
        gen = torch.Generator().manual_seed(seed)
        batch, _ = collect_rollout(policy, venv, math.ceil(n / envs), state=state, generator=gen)
    finally:
        venv.close()
    obs = batch.obs.reshape(-1, *batch.obs.shape[2:])
    keep = np.sort(np.random.default_rng(seed).choice(len(obs), n, replace=False))
    return obs[keep]


@torch.no_grad()
def encode(encoder: nn.Module, observations: np.ndarray, *, batch_size: int = 256) -> np.ndarray:
    """``encoder``'s representation of ``(N, *obs_shape)`` observations, in chunks of
    ``batch_size``: ``(N, encoder.out_dim)`` float32. The encoder is put in eval mode for
    the call (ours have no dropout or batch norm, so this changes nothing today)."""
    _check_count("batch_size", batch_size)
    if len(observations) == 0:
        raise ValueError("observations is empty: nothing to encode")
    param = next(encoder.parameters(), None)
    device = param.device if param is not None else torch.device("cpu")
    was_training = encoder.training
    encoder.eval()
    try:
        out = [
            encoder(torch.from_numpy(np.ascontiguousarray(observations[a : a + batch_size])).to(device)).float().cpu()
            for a in range(0, len(observations), batch_size)
        ]
    finally:
        encoder.train(was_training)
    return torch.cat(out).numpy().astype(np.float32)


def tsne_2d(features: np.ndarray, *, seed: int, perplexity: float = 30.0, pca_dim: int = 50) -> np.ndarray:
    """``(N, D)`` features -> ``(N, 2)`` float32 t-SNE map.

    PCA (randomized SVD, seeded) to ``min(pca_dim, N, D)`` components first, then ``TSNE(perplexity,
    init="pca", learning_rate="auto", random_state=seed)`` (scikit-learn's defaults
    otherwise: Barnes-Hut, 1000 iterations). ``perplexity`` must be below ``N``. Runs
    with every thread pool limited to one thread: the same inputs and seed give the
    same map."""
    x = np.asarray(features, dtype=np.float64)
    if x.ndim != 2 or len(x) < 3:
        raise ValueError(f"features must be (N, D) with N >= 3, got shape {x.shape}")
    if not 0 < perplexity < len(x):
        raise ValueError(f"perplexity must lie in (0, N={len(x)}), got {perplexity!r}")
    _check_count("pca_dim", pca_dim)
    with threadpool_limits(limits=1):
        dim = min(pca_dim, *x.shape)
        if dim < x.shape[1]:
            x = PCA(n_components=dim, svd_solver="randomized", random_state=seed).fit_transform(x)
        tsne = TSNE(n_components=2, perplexity=perplexity, init="pca", learning_rate="auto", random_state=seed)
        return tsne.fit_transform(x).astype(np.float32)


def neighbour_agreement(points: np.ndarray, labels: np.ndarray, k: int = 10) -> float:
    """Mean over points of the fraction of their ``k`` nearest other points (Euclidean)
    that carry the same label. ``points`` ``(N, d)``, ``labels`` ``(N,)``; needs
    ``k < N``. Equal-sized, fully mixed groups give about ``(N/2 - 1) / (N - 1)``."""
    x = np.asarray(points, dtype=np.float64)
    y = np.asarray(labels)
    if x.ndim != 2 or y.shape != (len(x),):
        raise ValueError(f"points must be (N, d) and labels (N,), got {x.shape} and {y.shape}")
    k = _check_count("k", k)
    if k >= len(x):
        raise ValueError(f"k must be below the number of points {len(x)}, got {k}")
    with threadpool_limits(limits=1):
        _, idx = NearestNeighbors(n_neighbors=k + 1).fit(x).kneighbors(x)
    # column 0 is normally the point itself; with duplicate points it may be a twin, so
    # drop each row's own index wherever it landed and keep k others
    others = np.array([[j for j in row if j != i][:k] for i, row in enumerate(idx)])
    return float((y[others] == y[:, None]).mean())


def embedding_map(
    encoder: nn.Module,
    expert_obs: np.ndarray,
    policy_obs: np.ndarray,
    *,
    seed: int,
    perplexity: float = 30.0,
    pca_dim: int = 50,
    k: int = 10,
) -> EmbeddingMap:
    """Encode expert then policy observations, map them with ``tsne_2d`` and measure how
    far apart the groups are (``neighbour_agreement``, in the map and in the features)."""
    if len(expert_obs) == 0 or len(policy_obs) == 0:
        raise ValueError(f"need expert and policy states, got {len(expert_obs)} and {len(policy_obs)}")
    features = encode(encoder, np.concatenate([expert_obs, policy_obs]))
    labels = np.concatenate([np.full(len(expert_obs), EXPERT), np.full(len(policy_obs), POLICY)]).astype(np.int64)
    points = tsne_2d(features, seed=seed, perplexity=perplexity, pca_dim=pca_dim)
    return EmbeddingMap(
        features=features,
        points=points,
        labels=labels,
        agreement_map=neighbour_agreement(points, labels, k),
        agreement_features=neighbour_agreement(features, labels, k),
        k=k,
    )
