"""One image policy for all 11 games (issue 5, beyond the paper): keypoints + a task vector.

``visgail.studies.multitask`` trains and evaluates it per seed.

What the 53x53 frame shows, and what only the mission says (``visgail.env.games``):

====  =========================================  ==========================================
game  the agent must                              not in the image (so in the task vector)
====  =========================================  ==========================================
1     reach Goal0 (Goal1 distracts)               -
2     visit Goal{a}, Goal{b}, then Goal{c}        the order; how many are already visited
3     reach Goal0 if the indicator is red,        -
      else Goal1
4     red: the corner farthest from Goal0         whether the corner was visited (red)
      first, then Goal0; green: Goal0
5     reach the tile left/right/above/below       the side, as a cell offset
      Goal0
6     reach Goal0 + (dx, dy), 1..3 each           the offset
7     reach a named corner                        the corner's cell
8     reach cell (x, y)                           the cell
9     reach any Water (or any Grass) tile         the tile type
10    reach the midpoint of Goal0 and Goal1       -
11    reach the north/south/east/west half        the half, as a direction
====  =========================================  ==========================================

Visiting a waypoint leaves no mark on the frame, so in Games 2 and 4 the image alone is
not Markov: the task vector also carries the number of waypoints visited (``progress``,
``World.progress``; off with ``MultiTaskConfig.progress_input=False``). Everything is
read from the layout's structured fields (waypoints, region, objects), never the text.

``task_features`` layout, ``(B, TASK_DIM = 31)`` float32, zeros where a slot does not
apply; positions are in the keypoint units of ``CellKeypointEncoder`` (cell centre
``(c + 0.5) / 5 - 1``, so one cell is 0.2):

- ``[0:11]``  game one-hot (game ``g`` at ``g - 1``);
- ``[11:20]`` Game 2's order: ``[11 + 3 i + j] = 1`` when the ``i``-th goal to visit is Goal``j``;
- ``[20:22]`` Games 5, 6: target minus Goal0, ``0.2 * (dx, dy)``;
- ``[22:24]`` Games 7, 8: the target cell's position;
- ``[24:26]`` Game 9: one-hot (Water, Grass);
- ``[26:28]`` Game 11: the half's direction, north ``(0, -1)``, south ``(0, 1)``, west ``(-1, 0)``, east ``(1, 0)``;
- ``[28:31]`` progress one-hot: waypoints visited (0, 1, 2), for every game (0 where none).

Network (``MultiTaskPolicy``): ``CellKeypointEncoder``'s score maps (``K``) give, per
map, its keypoint ``(x, y)``, its presence (logsumexp of its cell scores) and, for every
anchor keypoint ``i``, the soft position of the map's instance *nearest* ``i`` (softmax
over cells of ``logit - beta |cell - kp_i|_1``, minus ``kp_i``), which a plain
soft-argmax cannot give when a map has several instances (Game 9's four tiles of a
type): ``K (3 + 2K)`` features; with the task vector, FC(``mix_hidden``)-LeakyReLU, then
``visgail.learn.nets.Policy``'s head over the 4 moves.
Training: BC (cross-entropy) on 100 noisy-expert trajectories per game, then DAgger
rounds labelled by the noise-free expert (``heading_actions``) on the visited states.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from gymnasium.utils import seeding
from torch import nn
from tqdm.auto import tqdm

from visgail.env.constants import GRID_SIZE, Obj
from visgail.env.datasets import expert_dataset
from visgail.env.expert import find_world, heading_actions
from visgail.env.games import GAME_CLASSES, get_game
from visgail.env.registry import GAMES
from visgail.env.world import World
from visgail.learn.evaluate import EnvPolicy
from visgail.learn.keypoints import CellKeypointEncoder, map_features
from visgail.learn.nets import Policy

ALL_GAMES: tuple[int, ...] = tuple(sorted(GAME_CLASSES))
TASK_DIM: int = 31
_ORDER, _OFFSET, _CELL, _TILE, _HALF, _PROGRESS = 11, 20, 22, 24, 26, 28
_GOALS = (Obj.GOAL0, Obj.GOAL1, Obj.GOAL2)
DAGGER_SEED: int = 500_000
"""Seed of the first DAgger layout (training seeds and ``EVAL_SEED`` are elsewhere)."""


def _kp(c: int) -> float:
    return (c + 0.5) / GRID_SIZE * 2.0 - 1.0


def check_games(games) -> tuple[int, ...]:
    """``games`` as a tuple of game numbers, or ``ValueError`` naming the unknown ones."""
    games = tuple(games)
    bad = [g for g in games if isinstance(g, bool) or not isinstance(g, (int, np.integer)) or g not in GAME_CLASSES]
    if bad or not games:
        raise ValueError(f"unknown games {bad or games!r}: choose a non-empty subset of {list(ALL_GAMES)}")
    return tuple(int(g) for g in games)


def task_features(world: World, *, progress_input: bool = True) -> np.ndarray:
    """``(B, TASK_DIM)`` float32 task vectors of a world's current layouts (see the module
    docstring for the layout); the progress slots stay zero if not ``progress_input``."""
    game = world.game.number
    out = np.zeros((world.num_worlds, TASK_DIM), dtype=np.float32)
    out[:, game - 1] = 1.0
    for b, layout in enumerate(world.layouts):
        if layout is None:
            raise RuntimeError("task_features needs reset worlds (a layout in every world)")
        where = {(x, y): o for o, x, y in layout.objects}
        ys, xs = np.nonzero(layout.region)
        target = (int(xs[0]), int(ys[0]))
        if game == 2:
            for i, cell in enumerate([*layout.waypoints, target]):
                out[b, _ORDER + 3 * i + _GOALS.index(where[cell])] = 1.0
        elif game in (5, 6):
            g0 = next((x, y) for o, x, y in layout.objects if o is Obj.GOAL0)
            out[b, _OFFSET : _OFFSET + 2] = 0.2 * (target[0] - g0[0]), 0.2 * (target[1] - g0[1])
        elif game in (7, 8):
            out[b, _CELL : _CELL + 2] = _kp(target[0]), _kp(target[1])
        elif game == 9:
            out[b, _TILE + (0 if where[target] is Obj.WATER else 1)] = 1.0
        elif game == 11:
            centre = (GRID_SIZE - 1) / 2
            out[b, _HALF : _HALF + 2] = np.sign([xs.mean() - centre, ys.mean() - centre])
    if progress_input:
        out[np.arange(world.num_worlds), _PROGRESS + np.minimum(world.progress, 2)] = 1.0
    return out


@dataclass(frozen=True)
class MultiTaskConfig:
    """Multi-task BC + DAgger settings (ours: the paper trains one network per game)."""

    games: tuple[int, ...] = ALL_GAMES
    """Games trained (and evaluated by ``run_multitask``) together."""
    n_trajectories: int = 100
    """Expert demonstrations per game (noisy expert, ``visgail.env.datasets.expert_dataset``)."""
    keypoints: int = 12
    """Score maps of the ``CellKeypointEncoder`` (the games draw 8 object types in all)."""
    hidden: int = 32
    """Per-cell MLP width of the encoder."""
    logit_scale: float = 1.0
    """Factor on the encoder's cell scores before every softmax (sharper maps). The
    trained maps stay diffuse (keypoints far from cell centres); 10 did not fix that nor
    single-task Game 3 (30% vs 25% success), so the default leaves the scores alone."""
    nearest_beta: float = 3.0
    """Distance penalty per cell (Manhattan) of the nearest-instance summaries; 0 disables them."""
    selectors: int = 0
    """Task-conditioned attentions over the maps (an MLP of task vector and presences
    gives softmax weights over the ``K`` maps; each yields the weighted map features), so
    "go to the goal the mission or the indicator names" is a selection, not a gate. Off
    by default: single-task Game 3 did not improve with 2 (17.5% vs 23.5% success)."""
    mix_hidden: int = 256
    """Width of the FC-LeakyReLU layer that mixes image features and task vector."""
    progress_input: bool = True
    """Whether the task vector says how many waypoints were visited (Games 2, 4)."""
    epochs: int = 24
    """BC epochs over the expert data, before any DAgger round."""
    dagger_rounds: int = 2
    """DAgger rounds: roll out, label the visited states with the expert, retrain."""
    dagger_envs: int = 16
    """Worlds per game rolled out in a DAgger round."""
    dagger_steps: int = 24
    """Steps per DAgger rollout (episodes reset in the same step)."""
    dagger_epochs: int = 6
    """Epochs over the aggregated data after each DAgger round."""
    label_noise_std: float = 0.0
    """Noise of the expert that labels DAgger states."""
    batch_size: int = 128
    """Samples per Adam step."""
    lr: float = 1e-3
    """Adam learning rate (constant)."""
    deterministic: bool = False
    """Evaluate (and roll out DAgger) with the argmax action instead of a sample."""


class TaskEncoder(nn.Module):
    """``(images (B, H, W, 3) uint8, task (B, TASK_DIM))`` -> ``(B, mix_hidden)``."""

    def __init__(
        self, keypoints: int, hidden: int, nearest_beta: float, mix_hidden: int, selectors: int, logit_scale: float
    ) -> None:
        super().__init__()
        self.logit_scale = float(logit_scale)
        self.cells = CellKeypointEncoder(keypoints=keypoints, hidden=hidden)
        self.nearest_beta = float(nearest_beta)
        k, self.selectors = keypoints, selectors
        per_map = 2 + (2 * k if nearest_beta > 0 else 0)  # a keypoint and its nearest-instance offsets
        self.select = (
            nn.Sequential(nn.Linear(TASK_DIM + k, 64), nn.LeakyReLU(), nn.Linear(64, selectors * k))
            if selectors
            else None
        )
        feats = k * (per_map + 1) + selectors * per_map + TASK_DIM
        self.mix = nn.Sequential(nn.Linear(feats, mix_hidden), nn.LeakyReLU())
        self.out_dim = mix_hidden

    def image_features(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``visgail.learn.keypoints.map_features`` of the encoder's score maps."""
        enc = self.cells
        logits = self.logit_scale * enc.cell_logits(images)  # (B, K, C)
        return map_features(logits, torch.stack([enc.grid_x, enc.grid_y], dim=1), self.nearest_beta)

    def forward(self, obs: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
        images, task = obs
        task = task.float()
        maps, presence = self.image_features(images)  # (B, K, F), (B, K)
        feats = [maps.flatten(1), presence, task]
        if self.select is not None:
            b, k, _ = maps.shape
            weights = self.select(torch.cat([task, presence], dim=1)).view(b, self.selectors, k).softmax(-1)
            feats.append((weights @ maps).flatten(1))  # (B, selectors * F)
        return self.mix(torch.cat(feats, dim=1))


class MultiTaskPolicy(Policy):
    """A discrete ``visgail.learn.nets.Policy`` whose observation is ``(images, task)``: frames
    ``(B, 53, 53, 3)`` uint8 and ``task_features`` ``(B, TASK_DIM)``; ``policy(obs)`` is
    a categorical over {left, up, right, down}."""

    def __init__(self, config: MultiTaskConfig = MultiTaskConfig()) -> None:
        enc = TaskEncoder(
            config.keypoints,
            config.hidden,
            config.nearest_beta,
            config.mix_hidden,
            config.selectors,
            config.logit_scale,
        )
        super().__init__(enc, discrete=True)
        self.progress_input = config.progress_input


class MultiTaskEnvPolicy(EnvPolicy):
    """``MultiTaskPolicy`` as a ``visgail.learn.evaluate.EnvPolicy``: frames and task vectors
    come from the env's world; samples from a generator seeded by ``seed``."""

    def __init__(self, policy: MultiTaskPolicy, *, deterministic: bool = False, seed: int = 0) -> None:
        self.policy, self.deterministic = policy, deterministic
        self.gen = torch.Generator().manual_seed(seed)

    @torch.no_grad()
    def act(self, env, index: np.ndarray) -> np.ndarray:
        world = find_world(env)
        images = torch.from_numpy(world.images(index))
        task = torch.from_numpy(task_features(world, progress_input=self.policy.progress_input)[index])
        probs = self.policy((images, task)).probs
        if self.deterministic:
            return probs.argmax(-1).numpy()
        return torch.multinomial(probs, 1, generator=self.gen).squeeze(1).numpy()


def replay_dataset(game: int, n: int, *, seed: int, progress_input: bool = True):
    """``(images, task, actions)`` of ``expert_dataset(game, n, seed=seed)`` (discrete
    images), the task vectors rebuilt by replaying each trajectory in a ``World`` from the
    dataset's seeds (world ``i`` seeded ``seed + i``); checks the replayed positions."""
    ds = expert_dataset(game, n, obs_type="image", action_type="discrete", seed=seed, progress=False)
    world = World(get_game(game), n, continuous=False)
    world.rngs = [seeding.np_random(seed + i)[0] for i in range(n)]
    world.reset_worlds(np.arange(n))
    starts, lengths = ds.episode_starts[:-1], ds.lengths
    task = np.zeros((len(ds.actions), TASK_DIM), dtype=np.float32)
    for t in range(int(lengths.max())):
        live = np.nonzero(lengths > t)[0]
        rows = starts[live] + t
        if not np.allclose(world.agent[live], ds.positions[rows]):
            raise RuntimeError(f"replay of game {game} (seed {seed}) left the dataset's trajectory at step {t}")
        task[rows] = task_features(world, progress_input=progress_input)[live]
        actions = np.zeros(n, dtype=np.int64)
        actions[live] = ds.actions[rows]
        world.move(actions)
    return ds.observations, task, ds.actions.astype(np.int64)


def _epochs(policy, opt, data, epochs: int, batch: int, rng, history: list, phase: str, bar) -> None:
    images, task, actions = data
    for _ in range(epochs):
        order = rng.permutation(len(actions))
        loss_sum, correct = 0.0, 0
        for a in range(0, len(order), batch):
            rows = order[a : a + batch]
            dist = policy((torch.from_numpy(images[rows]), torch.from_numpy(task[rows])))
            act = torch.from_numpy(actions[rows])
            loss = -dist.log_prob(act).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            loss_sum += loss.item() * len(rows)
            correct += int((dist.probs.argmax(-1) == act).sum())
        history.append(
            {
                "epoch": len(history),
                "phase": phase,
                "samples": len(actions),
                "train_loss": loss_sum / len(actions),
                "train_acc": correct / len(actions),
            }
        )
        bar.update(1)
        bar.set_postfix(loss=f"{history[-1]['train_loss']:.3f}", samples=len(actions))


@torch.no_grad()
def dagger_labels(policy: MultiTaskPolicy, game: int, config: MultiTaskConfig, *, seed: int, gen: torch.Generator):
    """Roll ``policy`` for ``config.dagger_steps`` steps in ``config.dagger_envs`` worlds
    of ``game`` (layouts from ``seed``) and return the visited ``(images, task, expert
    actions)``; ``heading_actions`` labels them (noise ``label_noise_std``)."""
    env = gym.make_vec(
        GAMES[game],
        num_envs=config.dagger_envs,
        vectorization_mode="vector_entry_point",
        obs_type="image",
        action_type="discrete",
    )
    env.reset(seed=seed)
    world, rng = find_world(env), np.random.default_rng([seed, 2])
    agent = MultiTaskEnvPolicy(policy, deterministic=config.deterministic)
    agent.gen = gen
    every = np.arange(config.dagger_envs)
    chunks = []
    for _ in range(config.dagger_steps):
        task = task_features(world, progress_input=config.progress_input)
        chunks.append((world.images(), task, heading_actions(world, rng, config.label_noise_std)))
        env.step(agent.act(env, every))
    env.close()
    return tuple(np.concatenate(parts) for parts in zip(*chunks))


def train_multitask(config: MultiTaskConfig = MultiTaskConfig(), *, seed: int, progress: bool = True):
    """BC on ``config.n_trajectories`` expert trajectories per game (dataset seed
    ``seed``), then ``config.dagger_rounds`` DAgger rounds. Returns ``(policy, history)``:
    one dict per epoch (``epoch``, ``phase`` "bc" or "dagger<r>", ``samples``,
    ``train_loss``, ``train_acc``)."""
    games = check_games(config.games)
    torch.manual_seed(seed)
    rng, gen = np.random.default_rng([seed, 3]), torch.Generator().manual_seed(seed)
    parts = [replay_dataset(g, config.n_trajectories, seed=seed, progress_input=config.progress_input) for g in games]
    data = tuple(np.concatenate(p) for p in zip(*parts))
    policy = MultiTaskPolicy(config)
    opt = torch.optim.Adam(policy.parameters(), lr=config.lr)
    history: list[dict] = []
    total = config.epochs + config.dagger_rounds * config.dagger_epochs
    with tqdm(total=total, desc="multi-task BC", unit="epoch", disable=not progress) as bar:
        _epochs(policy, opt, data, config.epochs, config.batch_size, rng, history, "bc", bar)
        for r in range(config.dagger_rounds):
            new = [
                dagger_labels(policy, g, config, seed=DAGGER_SEED + 10_000 * r + 1_000 * g + seed, gen=gen)
                for g in games
            ]
            data = tuple(np.concatenate([d, *n]) for d, *n in zip(data, *new))
            _epochs(policy, opt, data, config.dagger_epochs, config.batch_size, rng, history, f"dagger{r + 1}", bar)
    return policy, history
