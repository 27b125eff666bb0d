"""The adversarial half of GAIL: discriminator / critic updates and the rewards they give.

Sign convention, everywhere in this module: a discriminator's raw score is **high for
expert** state-action pairs.

- GAN (GAIL, Ho & Ermon 2016): the score is a logit and ``D = sigmoid(logit)`` is the
  probability that a pair came from the expert. Trained by binary cross-entropy with
  label 1 for expert and 0 for policy pairs, minus an entropy bonus on ``D`` (openai/
  imitation's entropy regularisation; baselines/gail ``adversary_entcoeff`` 1e-3).
- WGAN (InfoGAIL, Li et al. 2017; the paper's Eq. 1 with InfoGAIL's latent code
  removed): the score is a critic value ``f``. The critic minimises
  ``mean f(policy) - mean f(expert)`` (the negative of Eq. 1's bracket), with RMSprop,
  its weights clipped to ``[-c, c]`` after every step (InfoGAIL ``wgail_info_0/
  models.py``: lr 5e-5, c = 0.01, batches of 500).

Accuracy. GAN: a pair is called "expert" when its logit is > 0 (D > 0.5). WGAN: a
critic is only defined up to a constant, so a pair is called "expert" when its score is
above the midpoint of the two batch means, ``(mean f(expert) + mean f(policy)) / 2``;
this is the accuracy we plot for the paper's Fig. 3(a).

Rewards (``reward(kind, scores)``), for a per-step score ``s``:

- ``"neg_log_1m_d"``: ``-log(1 - D)`` = softplus(s), always >= 0: every step earns
  something, so it favours long episodes (openai/imitation's default; baselines/gail).
- ``"log_d"``: ``log D`` = logsigmoid(s), always <= 0: favours ending episodes, the right
  sign for tasks that end on success (openai/imitation ``favor_zero_expert_reward``).
- ``"infogail"``: ``2 + 0.1 * s`` with ``s`` the raw critic score (InfoGAIL ``models.py``,
  its posterior term dropped): +2 for every step survived.
- ``"critic"``: the raw score ``s``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from visgail.learn.regularizers import gradient_penalty

REWARD_KINDS: tuple[str, ...] = ("neg_log_1m_d", "log_d", "infogail", "critic")
"""The reward forms ``reward`` accepts."""

ArrayLike = np.ndarray | torch.Tensor


@dataclass(frozen=True)
class GANConfig:
    """GAIL's binary-classifier discriminator. openai/imitation uses Adam lr 0.01 for
    (100, 100) tanh MLPs on low-dimensional states; that is far too large for the
    paper's 9216-feature CNN nets, so we take baselines/gail's ``d_stepsize`` 3e-4."""

    lr: float = 3e-4
    """Adam learning rate (baselines/gail ``trpo_mpi.py``)."""
    betas: tuple[float, float] = (0.9, 0.999)
    """Adam betas (PyTorch defaults)."""
    entropy_coef: float = 1e-3
    """Weight of the bonus on the Bernoulli entropy of D (baselines ``adversary_entcoeff``)."""
    batch_size: int = 500
    """Expert pairs and policy pairs per step, each (InfoGAIL ``batch_size``)."""
    steps: int = 1
    """Discriminator steps per GAIL iteration (baselines/gail ``d_step``)."""
    reward: str = "log_d"
    """Reward form: ``log D`` suits episodes that end on success (see module docstring)."""
    grad_penalty: float = 0.0
    """Weight of a gradient penalty (``visgail.learn.regularizers``; 0: none, the default)."""
    penalty: str = "r1"
    """Which penalty: ``"r1"`` (on expert pairs, zero-centred) or ``"gp"`` (WGAN-GP's)."""

    def __post_init__(self) -> None:
        _check_penalty(self, ("r1", "gp"))


@dataclass(frozen=True)
class WGANConfig:
    """InfoGAIL's Wasserstein critic (``wgail_info_0/models.py``)."""

    lr: float = 5e-5
    """RMSprop learning rate (InfoGAIL ``lr_discriminator``; the paper, Section 3.3)."""
    clip: float = 0.01
    """Critic weights are clipped to ``[-clip, clip]`` after every step (``clamp_upper``)."""
    batch_size: int = 500
    """Expert pairs and policy pairs per step, each (InfoGAIL ``batch_size``)."""
    warmup_iters: int = 120
    """Critic steps in GAIL iteration 0 (InfoGAIL: ``120 - 20 i`` while ``i <= 5``)."""
    warmup_decrement: int = 20
    """Fewer critic steps in each following warm-up iteration."""
    warmup_iterations: int = 6
    """GAIL iterations using the warm-up schedule (InfoGAIL's ``i <= 5``: i = 0..5)."""
    critic_iters: int = 10
    """Critic steps per GAIL iteration after the warm-up (InfoGAIL ``d_iter`` 10)."""
    reward: str = "infogail"
    """Reward form: InfoGAIL's ``2 + 0.1 f`` (see module docstring for its bias)."""
    grad_penalty: float = 0.0
    """WGAN-GP (Gulrajani et al. 2017; their weight: 10): a gradient penalty in place of
    the weight clipping, with Adam(betas (0, 0.9)) in place of RMSprop; 0 (the default):
    InfoGAIL's clipped critic."""

    def __post_init__(self) -> None:
        _check_penalty(self, ("gp",))

    @property
    def penalty(self) -> str:
        return "gp"


def _check_penalty(config: GANConfig | WGANConfig, kinds: tuple[str, ...]) -> None:
    name = type(config).__name__
    if not (isinstance(config.grad_penalty, (int, float)) and config.grad_penalty >= 0):
        raise ValueError(f"{name}.grad_penalty must be a number >= 0, got {config.grad_penalty!r}")
    if config.penalty not in kinds:
        raise ValueError(f"{name}.penalty {config.penalty!r}: choose one of {list(kinds)}")


def critic_iterations(iteration: int, config: WGANConfig = WGANConfig()) -> int:
    """Critic steps in GAIL iteration ``iteration`` (0-based): 120, 100, 80, 60, 40, 20,
    then 10 with the defaults. InfoGAIL's code tests ``i <= 5``, i.e. six warm-up
    iterations (ANCHORS.md summarises it as "the first 5")."""
    if iteration < 0:
        raise ValueError(f"iteration must be >= 0, got {iteration!r}")
    if iteration < config.warmup_iterations:
        return max(config.warmup_iters - config.warmup_decrement * iteration, config.critic_iters)
    return config.critic_iters


def discriminator_optimizer(params: Iterable[nn.Parameter], config: GANConfig | WGANConfig) -> torch.optim.Optimizer:
    """Adam for ``GANConfig``, RMSprop for ``WGANConfig`` (Section 3.3). Both in their
    multi-tensor forms (Adam ``fused``, RMSprop ``foreach``): the same updates without a
    temporary per parameter: on the paper's 2.4M-weight critic on one CPU core, 5.3 ms a
    step against 13.7 (RMSprop) and 3.4 against 18.1 (Adam)."""
    if isinstance(config, WGANConfig):
        if config.grad_penalty > 0:  # WGAN-GP's optimiser
            return torch.optim.Adam(params, lr=config.lr, betas=(0.0, 0.9), fused=True)
        return torch.optim.RMSprop(params, lr=config.lr, foreach=True)
    if isinstance(config, GANConfig):
        return torch.optim.Adam(params, lr=config.lr, betas=config.betas, fused=True)
    raise TypeError(f"config must be a GANConfig or WGANConfig, got {type(config).__name__}")


def sample_indices(n: int, batch_size: int, rng: np.random.Generator) -> np.ndarray:
    """``min(n, batch_size)`` distinct indices into ``n`` rows, drawn from ``rng``."""
    if n < 1:
        raise ValueError("cannot sample a minibatch from an empty set")
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size!r}")
    return rng.permutation(n) if n <= batch_size else rng.choice(n, size=batch_size, replace=False)


def _device(module: nn.Module) -> torch.device:
    return next(module.parameters()).device


def _take(x: ArrayLike, idx: np.ndarray | None, device: torch.device) -> torch.Tensor:
    """Rows ``idx`` of ``x`` (all rows if None) as a tensor on ``device``; uint8 stays
    uint8 so big image batches are only expanded to float inside the encoder."""
    if isinstance(x, torch.Tensor):
        out = x if idx is None else x[torch.from_numpy(idx).to(x.device)]
    else:
        out = torch.from_numpy(np.ascontiguousarray(x if idx is None else x[idx]))
    return out.to(device)


def _minibatch(disc: nn.Module, obs: ArrayLike, act: ArrayLike, batch_size: int, rng: np.random.Generator):
    if len(obs) != len(act):
        raise ValueError(f"{len(obs)} observations but {len(act)} actions")
    idx = sample_indices(len(obs), batch_size, rng)
    dev = _device(disc)
    return _take(obs, idx, dev), _take(act, idx, dev)


def bernoulli_entropy(logits: torch.Tensor) -> torch.Tensor:
    """Entropy of ``Bernoulli(sigmoid(logits))``: ``softplus(l) - sigmoid(l) * l``."""
    return F.softplus(logits) - torch.sigmoid(logits) * logits


def gan_step(
    disc: nn.Module,
    optimizer: torch.optim.Optimizer,
    expert_obs: ArrayLike,
    expert_act: ArrayLike,
    policy_obs: ArrayLike,
    policy_act: ArrayLike,
    *,
    rng: np.random.Generator,
    batch_size: int = GANConfig.batch_size,
    entropy_coef: float = GANConfig.entropy_coef,
    grad_penalty: float = 0.0,
    penalty: str = "r1",
) -> dict[str, float]:
    """One discriminator step on a minibatch of each set (rows drawn with ``rng``).

    Loss = ``0.5 * (BCE(l_E, 1) + BCE(l_pi, 0)) - entropy_coef * mean H(D)``, minimised;
    D = sigmoid(logit) is P(expert). Returns statistics measured on this minibatch before
    the update: ``loss``, ``bce``, ``entropy``, ``acc`` / ``acc_expert`` / ``acc_policy``
    (logit > 0 means "expert"), and the mean D on each set (``d_expert``, ``d_policy``).
    """
    e_obs, e_act = _minibatch(disc, expert_obs, expert_act, batch_size, rng)
    p_obs, p_act = _minibatch(disc, policy_obs, policy_act, batch_size, rng)
    le, lp, pen = _scores(disc, e_obs, e_act, p_obs, p_act, grad_penalty, penalty, rng)
    bce = 0.5 * (
        F.binary_cross_entropy_with_logits(le, torch.ones_like(le))
        + F.binary_cross_entropy_with_logits(lp, torch.zeros_like(lp))
    )
    entropy = 0.5 * (bernoulli_entropy(le).mean() + bernoulli_entropy(lp).mean())
    loss = bce - entropy_coef * entropy
    if pen is not None:  # R1's gamma / 2 (Mescheder et al.); WGAN-GP's weight as it is
        loss = loss + (0.5 * grad_penalty if penalty == "r1" else grad_penalty) * pen
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()
    acc_e, acc_p = (le > 0).float().mean().item(), (lp < 0).float().mean().item()
    return {
        "loss": loss.item(),
        "bce": bce.item(),
        "entropy": entropy.item(),
        "acc": 0.5 * (acc_e + acc_p),
        "acc_expert": acc_e,
        "acc_policy": acc_p,
        "d_expert": torch.sigmoid(le).mean().item(),
        "d_policy": torch.sigmoid(lp).mean().item(),
    } | ({} if pen is None else {"penalty": pen.item()})


@torch.no_grad()
def clip_weights(params: Iterable[torch.Tensor], clip: float) -> None:
    """Clamp every tensor in ``params`` to ``[-clip, clip]`` in place (WGAN, Arjovsky et al.)."""
    for p in params:
        p.clamp_(-clip, clip)


def wgan_accuracy(expert_scores: torch.Tensor, policy_scores: torch.Tensor) -> tuple[float, float]:
    """``(acc_expert, acc_policy)`` with the threshold at the midpoint of the two means."""
    mid = 0.5 * (expert_scores.mean() + policy_scores.mean())
    return (expert_scores > mid).float().mean().item(), (policy_scores <= mid).float().mean().item()


def wgan_critic_step(
    critic: nn.Module,
    optimizer: torch.optim.Optimizer,
    expert_obs: ArrayLike,
    expert_act: ArrayLike,
    policy_obs: ArrayLike,
    policy_act: ArrayLike,
    *,
    rng: np.random.Generator,
    batch_size: int = WGANConfig.batch_size,
    clip: float = WGANConfig.clip,
    clip_params: Iterable[torch.Tensor] | None = None,
    grad_penalty: float = 0.0,
) -> dict[str, float]:
    """One critic step of Eq. 1, then weight clipping.

    Loss = ``mean f(policy) - mean f(expert)``, minimised, so ``f`` rises on expert pairs.
    ``clip_params`` (default: all of ``critic``'s parameters, including a shared encoder)
    are clamped to ``[-clip, clip]`` after the step. Returns, measured on this minibatch
    before the update: ``loss``, ``gap`` (= ``-loss``, the Wasserstein estimate),
    ``score_expert``, ``score_policy`` and ``acc`` / ``acc_expert`` / ``acc_policy``
    (midpoint threshold, see the module docstring).
    """
    e_obs, e_act = _minibatch(critic, expert_obs, expert_act, batch_size, rng)
    p_obs, p_act = _minibatch(critic, policy_obs, policy_act, batch_size, rng)
    fe, fp, pen = _scores(critic, e_obs, e_act, p_obs, p_act, grad_penalty, "gp", rng)
    loss = fp.mean() - fe.mean()
    objective = loss if pen is None else loss + grad_penalty * pen
    optimizer.zero_grad(set_to_none=True)
    objective.backward()
    optimizer.step()
    if pen is None:  # WGAN-GP replaces the clipping by its penalty
        clip_weights(critic.parameters() if clip_params is None else clip_params, clip)
    acc_e, acc_p = wgan_accuracy(fe.detach(), fp.detach())
    return {
        "loss": loss.item(),
        "gap": -loss.item(),
        "score_expert": fe.mean().item(),
        "score_policy": fp.mean().item(),
        "acc": 0.5 * (acc_e + acc_p),
        "acc_expert": acc_e,
        "acc_policy": acc_p,
    } | ({} if pen is None else {"penalty": pen.item()})


def _scores(disc, e_obs, e_act, p_obs, p_act, weight: float, kind: str, rng: np.random.Generator):
    """``(expert scores, policy scores, penalty or None)``; the penalty needs the head's
    input features (``visgail.learn.regularizers``), so it is computed only when weighted."""
    if not weight:
        return disc(e_obs, e_act), disc(p_obs, p_act), None
    z_e, z_p = disc.features(e_obs, e_act), disc.features(p_obs, p_act)
    return disc.head(z_e), disc.head(z_p), gradient_penalty(disc.head, z_e, z_p, kind, rng)


def train_discriminator(
    disc: nn.Module,
    optimizer: torch.optim.Optimizer,
    expert: tuple[ArrayLike, ArrayLike],
    policy: tuple[ArrayLike, ArrayLike],
    config: GANConfig | WGANConfig,
    *,
    iteration: int,
    rng: np.random.Generator,
    clip_params: Iterable[torch.Tensor] | None = None,
) -> dict[str, float]:
    """The discriminator's share of GAIL iteration ``iteration``: ``config.steps`` GAN
    steps, or ``critic_iterations(iteration)`` critic steps (``clip_params`` as in
    ``wgan_critic_step``). ``expert`` and ``policy`` are ``(obs, actions)`` pairs. Returns
    each statistic averaged over the steps, plus ``steps``."""
    if isinstance(config, WGANConfig):
        n, step = critic_iterations(iteration, config), wgan_critic_step
        options = {"clip": config.clip, "clip_params": None if clip_params is None else list(clip_params)}
        options["grad_penalty"] = config.grad_penalty
    elif isinstance(config, GANConfig):
        n, step = config.steps, gan_step
        options = {"entropy_coef": config.entropy_coef, "grad_penalty": config.grad_penalty, "penalty": config.penalty}
    else:
        raise TypeError(f"config must be a GANConfig or WGANConfig, got {type(config).__name__}")
    history = [
        step(disc, optimizer, *expert, *policy, rng=rng, batch_size=config.batch_size, **options) for _ in range(n)
    ]
    stats = {k: float(np.mean([h[k] for h in history])) for k in history[0]}
    stats["steps"] = float(n)
    return stats


@torch.no_grad()
def discriminator_scores(disc: nn.Module, obs: ArrayLike, act: ArrayLike, *, batch_size: int = 1024) -> np.ndarray:
    """``(N,)`` float32 raw scores (logits / critic values) of ``N`` pairs, in chunks."""
    if len(obs) != len(act):
        raise ValueError(f"{len(obs)} observations but {len(act)} actions")
    dev = _device(disc)
    out = []
    for a in range(0, len(obs), batch_size):
        idx = np.arange(a, min(a + batch_size, len(obs)))
        out.append(disc(_take(obs, idx, dev), _take(act, idx, dev)).float().cpu().numpy())
    return np.concatenate(out) if out else np.zeros(0, np.float32)


def reward(kind: str, scores: ArrayLike) -> ArrayLike:
    """Per-step rewards from raw discriminator scores, in the form ``kind`` (one of
    ``REWARD_KINDS``; signs in the module docstring). Returns the input's type: a tensor
    for a tensor, a float64 array for an array."""
    if kind not in REWARD_KINDS:
        raise ValueError(f"unknown reward kind {kind!r}: choose one of {list(REWARD_KINDS)}")
    is_tensor = isinstance(scores, torch.Tensor)
    s = scores if is_tensor else torch.as_tensor(np.asarray(scores, dtype=np.float64))
    if not s.is_floating_point():
        s = s.double()
    if kind == "neg_log_1m_d":
        r = -F.logsigmoid(-s)
    elif kind == "log_d":
        r = F.logsigmoid(s)
    elif kind == "infogail":
        r = 2.0 + 0.1 * s
    else:
        r = s.clone()
    return r if is_tensor else r.numpy()


def discriminator_reward(
    disc: nn.Module, obs: ArrayLike, act: ArrayLike, kind: str, *, batch_size: int = 1024
) -> np.ndarray:
    """``reward(kind, discriminator_scores(disc, obs, act))``: ``(N,)`` float64."""
    return reward(kind, discriminator_scores(disc, obs, act, batch_size=batch_size).astype(np.float64))
