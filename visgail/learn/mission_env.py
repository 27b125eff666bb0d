"""``MissionPolicy`` in a vector env: acting, and DAgger's expert-labelled rollouts (issue 10).

``MissionEnvPolicy`` runs the policy in a vector env: it keeps one hidden state per
world and zeroes it whenever that world starts an episode (``World.steps == 0``: reset,
or the vector env's reset of a finished world in the same step). ``dagger_episodes``
rolls it out and labels every visited state with the noise-free expert
(``visgail.env.expert.heading_actions``): those labels are expert queries. Training on
them is ``visgail.learn.mission_bc.train_bc``.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
import torch

from visgail.env.expert import find_world, heading_actions
from visgail.env.games import Layout
from visgail.env.registry import GAMES
from visgail.learn.evaluate import EnvPolicy, sample_actions
from visgail.learn.mission_bc import Episodes, MissionBCConfig
from visgail.learn.mission_policy import MissionPolicy


class MissionEnvPolicy(EnvPolicy):
    """``MissionPolicy`` as a ``visgail.learn.evaluate.EnvPolicy`` (frames and missions from
    the env's world, one hidden state per world, zeroed as each episode starts; samples
    from a generator seeded by ``seed``)."""

    def __init__(self, policy: MissionPolicy, *, deterministic: bool = False, seed: int = 0) -> None:
        self.policy, self.deterministic = policy, deterministic
        self.gen = torch.Generator().manual_seed(seed)
        self.hidden: torch.Tensor | None = None

    @torch.no_grad()
    def act(self, env, index: np.ndarray) -> np.ndarray:
        world = find_world(env)
        if self.hidden is None or len(self.hidden) != world.num_worlds:
            self.hidden = self.policy.initial_state(world.num_worlds)
        self.hidden[index[world.steps[index] == 0]] = 0.0
        images = torch.from_numpy(world.images(index))
        dist, h = self.policy(images, [world.missions[i] for i in index], self.hidden[index])
        self.hidden[index] = h
        act = sample_actions(dist, self.policy.discrete, deterministic=self.deterministic, gen=self.gen)
        return act.numpy().astype(np.int64 if self.policy.discrete else np.float32)


@torch.no_grad()
def dagger_episodes(
    policy: MissionPolicy,
    game: int,
    config: MissionBCConfig,
    *,
    seed: int,
    gen: torch.Generator,
    exclude: Callable[[Layout], bool] | None = None,
) -> Episodes:
    """Roll ``policy`` for ``config.dagger_steps`` steps in ``config.dagger_envs`` worlds of
    ``game`` (reset with ``seed``) and return the visited states as episodes (each from
    its start; the last of each world may be cut off), labelled by the noise-free expert;
    episodes whose layout ``exclude`` flags (held-out missions) are left out."""
    env = gym.make_vec(GAMES[game], num_envs=config.dagger_envs, vectorization_mode="vector_entry_point",
                       obs_type="image", action_type="discrete" if policy.discrete else "continuous")  # fmt: skip
    env.reset(seed=seed)
    world = find_world(env)
    agent = MissionEnvPolicy(policy)
    agent.gen = gen
    every = np.arange(config.dagger_envs)
    episode = np.arange(config.dagger_envs)  # the episode id each world is in
    next_id = config.dagger_envs
    cells, labels, ids, missions, dropped = [], [], [], {}, set()
    for _ in range(config.dagger_steps):
        for w in every:
            if int(episode[w]) not in missions:
                missions[int(episode[w])] = world.missions[w]
                if exclude is not None and exclude(world.layouts[w]):
                    dropped.add(int(episode[w]))
        cells.append(policy.prepare(torch.from_numpy(world.images())))
        labels.append(heading_actions(world))
        ids.append(episode.copy())
        _, _, terminated, truncated, _ = env.step(agent.act(env, every))
        for w in np.nonzero(terminated | truncated)[0]:
            episode[w], next_id = next_id, next_id + 1
    env.close()
    ids = np.concatenate(ids)
    order = np.argsort(ids, kind="stable")  # group by episode, keeping time order
    order = order[~np.isin(ids[order], list(dropped))]
    kept = np.unique(ids[order])
    counts = np.bincount(ids[order])[kept]
    return Episodes(
        cells=torch.cat(cells)[torch.from_numpy(order)],
        actions=torch.from_numpy(np.concatenate(labels)[order]),
        starts=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        missions=[missions[int(e)] for e in kept],
        games=np.full(len(kept), game, dtype=np.int64),
    )
