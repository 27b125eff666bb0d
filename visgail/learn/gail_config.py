"""A GAIL run's configuration and the networks it builds (Sections 3.2-3.3, Fig. 2).

``GAILConfig`` holds every setting of ``visgail.learn.gail.train_gail`` with the paper's
model as defaults; ``build_models`` turns it into the policy, value baseline and
discriminator (sharing the encoder as Fig. 2 does) with their optimizers, and
``make_env`` into the policy's batched env.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import torch

from visgail.env.constants import MAX_STEPS
from visgail.env.datasets import ExpertDataset
from visgail.env.registry import GAMES
from visgail.learn.absorbing import (
    AbsorbingFeatures,
)
from visgail.learn.adversarial import (
    REWARD_KINDS,
    GANConfig,
    WGANConfig,
    discriminator_optimizer,
)
from visgail.learn.airl import AIRLConfig, AIRLDiscriminator
from visgail.learn.nets import ENCODERS, Discriminator, Policy, ValueNet, make_encoder
from visgail.learn.onpolicy import OptimizerConfig, policy_optimizer_for, value_optimizer_for
from visgail.learn.ppo import PPOConfig
from visgail.learn.precision import PRECISIONS
from visgail.learn.regularizers import spectral_norm
from visgail.learn.trpo import TRPOConfig

DISCRIMINATORS: tuple[str, ...] = ("wgan", "gan", "airl")
POLICY_OPTIMIZERS: tuple[str, ...] = ("trpo", "ppo")
ROLLOUTS: tuple[str, ...] = ("fresh", "episodes")
REWARD_NORMS: tuple[str, ...] = ("none", "std")
MIN_EPISODE_ENVS: int = 16
"""``rollout="episodes"`` rolls out at least this many layouts side by side..."""
MIN_EPISODE_STEPS: int = 2048
"""... and at least this many policy steps an iteration, so that an iteration sees whole
episodes (the cap is 300 steps) and a learner that wanders off pays for it."""


@dataclass(frozen=True)
class GAILConfig:
    """A GAIL run. Defaults are the paper's model: InfoGAIL's WGAN critic with a shared
    image encoder (Fig. 2) on Game 1 with continuous control."""

    game: int = 1
    """The paper's game number (Section 3.1)."""
    obs_type: str = "image"
    """``"image"`` (Section 3.2) or ``"manyhot"`` (Section 4.1)."""
    action_type: str = "continuous"
    """``"continuous"`` or ``"discrete"`` (Section 3.4)."""
    manyhot_layers: int = 1
    """Many-hot encoder: 1 (1x1 filters) or 2 (1x1 then 3x3), Section 4.1; 0 flattens the
    grid (no filters: an MLP on the many-hot world, beyond the paper)."""
    encoder: str = "paper"
    """``"paper"`` (Section 3.2's CNN, or the many-hot encoder) or ``"keypoints"``
    (``visgail.learn.keypoints.CellKeypointEncoder``, images only; beyond the paper), for
    the policy, the discriminator and the value net alike."""
    keypoints: int = 8
    """Keypoint maps of ``encoder="keypoints"``."""
    discriminator: str = "wgan"
    """``"wgan"`` (InfoGAIL's critic, the paper's choice), ``"gan"`` (original GAIL) or
    ``"airl"`` (AIRL's ``f(s, s') - log pi`` discriminator, ``visgail.learn.airl``)."""
    reward: str | None = None
    """Reward form (``visgail.learn.adversarial.REWARD_KINDS``); None: the discriminator's default
    (AIRL's reward is always ``f - log pi``: leave None)."""
    absorbing: bool = False
    """DAC absorbing states (``visgail.learn.absorbing``; GAN/WGAN only). With the WGAN critic
    and a shared, unclipped encoder, the critic then stops training the encoder."""
    shared_encoder: bool = True
    """Policy and discriminator share the CNN and both losses update it (Fig. 2)."""
    disc_trains_encoder: bool = True
    """With ``shared_encoder``: the discriminator's loss trains the encoder too (Fig. 2).
    False: only TRPO does (the discriminator reads it detached); forced False by
    ``absorbing`` with an unclipped WGAN critic (``visgail.learn.absorbing``)."""
    clip_shared_encoder: bool = False
    """WGAN: also clip the shared encoder's weights (otherwise only the critic's head)."""
    iterations: int = 150
    """GAIL iterations (Section 4.2 trains for 150)."""
    num_envs: int = 10
    """Layouts rolled out per iteration (InfoGAIL collects 10 paths)."""
    n_steps: int = 32
    """Steps per layout per iteration (ours: CPU budget; InfoGAIL runs paths to 300)."""
    rollout: str = "fresh"
    """``"fresh"``: every iteration resets its layouts (InfoGAIL collects fresh paths);
    ``"episodes"``: episodes go on across iterations until success or the cap, so every
    step of a long episode is paid for (beyond the paper; at least ``MIN_EPISODE_ENVS``
    layouts and ``MIN_EPISODE_STEPS`` steps an iteration)."""
    max_steps: int = MAX_STEPS
    """Episode cap."""
    goal_pos: tuple[int, int] | None = None
    """Fix Goal0 here in the policy's layouts (Section 4.2: (5, 5))."""
    spawn_radius: float | None = None
    """Spawn the policy within this radius of Goal0 (None: anywhere)."""
    log_std_init: float = -0.5
    """Initial log-std of the Gaussian policy."""
    learn_log_std: bool = True
    """Train the log-std (InfoGAIL instead fixes and schedules it)."""
    policy_optimizer: str = "trpo"
    """``"trpo"`` (the paper's, Section 3.3) or ``"ppo"`` (``visgail.learn.ppo``, beyond the paper)."""
    trpo: TRPOConfig = field(default_factory=lambda: TRPOConfig(fvp_subsample=0.1))
    """TRPO settings; Fisher products on a 10% subsample (openai/imitation ``optim.py``)."""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    """PPO settings (used with ``policy_optimizer="ppo"``)."""
    wgan: WGANConfig = field(default_factory=WGANConfig)
    """The WGAN critic's settings (InfoGAIL)."""
    gan: GANConfig = field(default_factory=GANConfig)
    """The GAN discriminator's settings."""
    airl: AIRLConfig = field(default_factory=AIRLConfig)
    """The AIRL discriminator's settings."""
    disc_spectral_norm: bool = False
    """Spectral normalisation of the GAN/WGAN discriminator's head (``visgail.learn.regularizers``)."""
    reward_norm: str = "none"
    """``"none"``, or ``"std"``: divide each iteration's rewards by their standard deviation
    (a scale only: the sign, and with it the survival or step-penalty bias, stays)."""
    precision: str = "fp32"
    """``"fp32"`` (the paper's) or ``"bf16"``: autocast of every network's forward and
    backward, weights, optimiser state and TRPO's trust-region arithmetic in float32
    (``visgail.learn.precision``; beyond the paper, for CPUs with bfloat16 units)."""
    checkpoint_every: int = 10
    """Iterations between checkpoints."""

    def __post_init__(self) -> None:
        if self.policy_optimizer not in POLICY_OPTIMIZERS:
            raise ValueError(
                f"unknown policy_optimizer {self.policy_optimizer!r}: choose one of {list(POLICY_OPTIMIZERS)}"
            )
        for name, allowed in (("encoder", ENCODERS), ("reward_norm", REWARD_NORMS), ("precision", PRECISIONS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"unknown {name} {getattr(self, name)!r}: choose one of {list(allowed)}")
        if self.encoder == "keypoints" and self.obs_type != "image":
            raise ValueError(f"encoder='keypoints' reads images: obs_type must be 'image', got {self.obs_type!r}")
        if self.disc_spectral_norm and self.discriminator == "airl":
            raise ValueError("disc_spectral_norm applies to discriminator 'gan' or 'wgan', not 'airl'")
        if self.rollout not in ROLLOUTS:
            raise ValueError(f"unknown rollout {self.rollout!r}: choose one of {list(ROLLOUTS)}")
        if self.discriminator not in DISCRIMINATORS:
            raise ValueError(f"unknown discriminator {self.discriminator!r}: choose one of {list(DISCRIMINATORS)}")
        if self.discriminator == "airl":
            if self.reward not in (None, "airl"):
                raise ValueError(
                    f"reward {self.reward!r} does not apply to discriminator 'airl' (its reward is "
                    "f - log pi): leave reward None"
                )
            if self.absorbing:
                raise ValueError("absorbing=True is implemented for discriminator 'wgan' or 'gan', not 'airl'")
        elif self.reward is not None and self.reward not in REWARD_KINDS:
            raise ValueError(f"unknown reward {self.reward!r}: choose one of {list(REWARD_KINDS)} or None")
        if not isinstance(self.absorbing, bool):
            raise ValueError(f"absorbing must be True or False, got {self.absorbing!r}")
        for name in ("iterations", "num_envs", "n_steps", "checkpoint_every"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if self.rollout == "episodes" and (
            self.num_envs < MIN_EPISODE_ENVS or self.num_envs * self.n_steps < MIN_EPISODE_STEPS
        ):
            raise ValueError(
                f"rollout='episodes' needs num_envs >= {MIN_EPISODE_ENVS} and num_envs * n_steps >= "
                f"{MIN_EPISODE_STEPS}, got num_envs={self.num_envs}, n_steps={self.n_steps}"
            )

    @property
    def reward_kind(self) -> str:
        """The reward form in use (``"airl"`` for AIRL)."""
        if self.discriminator == "airl":
            return "airl"
        return self.reward or (self.wgan.reward if self.discriminator == "wgan" else self.gan.reward)

    @property
    def optimizer_config(self) -> OptimizerConfig:
        """The settings of the policy optimiser in use (``trpo`` or ``ppo``)."""
        return self.ppo if self.policy_optimizer == "ppo" else self.trpo

    @property
    def gamma(self) -> float:
        """The discount of the policy optimiser in use (AIRL's shaping and DAC's absorbing
        reward use it too)."""
        return self.optimizer_config.gamma

    @property
    def disc_config(self) -> WGANConfig | GANConfig | AIRLConfig:
        return {"wgan": self.wgan, "gan": self.gan, "airl": self.airl}[self.discriminator]


@dataclass
class GAILModels:
    """The networks of a run and their optimizers (``policy_opt``: PPO's Adam; None for
    TRPO, which keeps no optimiser state)."""

    policy: Policy
    value: ValueNet
    disc: Discriminator | AIRLDiscriminator
    value_opt: torch.optim.Optimizer
    disc_opt: torch.optim.Optimizer
    policy_opt: torch.optim.Optimizer | None = None

    def state(self) -> dict:
        state = {
            "policy": self.policy.state_dict(),
            "value": self.value.state_dict(),
            "disc": self.disc.state_dict(),
            "value_opt": self.value_opt.state_dict(),
            "disc_opt": self.disc_opt.state_dict(),
        }
        if self.policy_opt is not None:
            state["policy_opt"] = self.policy_opt.state_dict()
        return state

    def load(self, state: dict) -> None:
        self.policy.load_state_dict(state["policy"])
        self.value.load_state_dict(state["value"])
        self.disc.load_state_dict(state["disc"])
        self.value_opt.load_state_dict(state["value_opt"])
        self.disc_opt.load_state_dict(state["disc_opt"])
        if self.policy_opt is not None:
            self.policy_opt.load_state_dict(state["policy_opt"])


def make_env(config: GAILConfig, num_envs: int | None = None):
    """The policy's batched env for ``config``."""
    return gym.make_vec(
        GAMES[config.game],
        num_envs=num_envs or config.num_envs,
        vectorization_mode="vector_entry_point",
        obs_type=config.obs_type,
        action_type=config.action_type,
        max_steps=config.max_steps,
        goal_pos=config.goal_pos,
        spawn_radius=config.spawn_radius,
    )


def config_encoder(config: GAILConfig, obs_shape: tuple[int, ...]) -> torch.nn.Module:
    """A fresh encoder of the kind ``config`` names (``visgail.learn.nets.make_encoder``)."""
    return make_encoder(
        config.obs_type, obs_shape, config.manyhot_layers, kind=config.encoder, keypoints=config.keypoints
    )


def build_policy(config: GAILConfig, obs_shape: tuple[int, ...], encoder: torch.nn.Module | None = None) -> Policy:
    """The generator of Section 3.2 on a fresh encoder (or ``encoder``)."""
    enc = encoder or config_encoder(config, obs_shape)
    return Policy(
        enc,
        discrete=config.action_type == "discrete",
        log_std_init=config.log_std_init,
        learn_log_std=config.learn_log_std,
    )


def build_models(config: GAILConfig, obs_shape: tuple[int, ...], *, seed: int) -> GAILModels:
    """Fresh networks, initialised from ``seed``."""
    torch.manual_seed(seed)
    policy = build_policy(config, obs_shape)
    disc_enc = policy.encoder if config.shared_encoder else config_encoder(config, obs_shape)
    detach = config.shared_encoder and not config.disc_trains_encoder
    if config.absorbing:
        # DAC: s_abs reaches the critic as the zero representation, and a WGAN critic
        # must not train an unclipped shared encoder (why: visgail.learn.absorbing)
        detach |= config.discriminator == "wgan" and config.shared_encoder and not config.clip_shared_encoder
        disc_enc = AbsorbingFeatures(disc_enc, detach=detach)
    elif detach:
        disc_enc = AbsorbingFeatures(disc_enc, detach=True)  # no zero frames here: a plain detach
    if config.discriminator == "airl":
        disc = AIRLDiscriminator(disc_enc, gamma=config.gamma)
    else:
        disc = Discriminator(disc_enc, discrete=policy.discrete)
        if config.disc_spectral_norm:
            spectral_norm(disc.net)
    value = ValueNet(config_encoder(config, obs_shape))
    value_opt = value_optimizer_for(value, config.optimizer_config)
    if config.discriminator == "airl":
        disc_opt = torch.optim.Adam(disc.parameters(), lr=config.airl.lr)
    else:
        disc_opt = discriminator_optimizer(disc.parameters(), config.disc_config)
    policy_opt = policy_optimizer_for(policy, config.optimizer_config)
    return GAILModels(policy, value, disc, value_opt, disc_opt, policy_opt)


def check_expert(config: GAILConfig, expert: ExpertDataset) -> None:
    m = expert.meta
    for name in ("game", "obs_type", "action_type"):
        if getattr(m, name) != getattr(config, name):
            raise ValueError(f"expert data has {name}={getattr(m, name)!r} but the run has {getattr(config, name)!r}")
