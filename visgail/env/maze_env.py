"""Gymnasium environments over ``visgail.env.world.World``: one world, or a batch of them.

``gymnasium.make(GAMES[n], obs_type=..., action_type=...)`` gives ``MazeEnv`` and
``gymnasium.make_vec(GAMES[n], num_envs=N, vectorization_mode="vector_entry_point",
...)`` gives ``MazeVectorEnv``, which resets finished worlds in the same step
(``AutoresetMode.SAME_STEP``: the returned observation starts the next episode; the
last one is in ``info["final_obs"]``, masked by ``info["_final_obs"]``).

Reward: 1 on the step that succeeds, else 0; ``terminated`` on success, ``truncated``
when an episode reaches ``max_steps`` (300, Section 4.2) without success.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv

from visgail.env.constants import ACTION_TYPES, GRID_SIZE, IMAGE_SIZE, MAX_STEPS, OBS_TYPES
from visgail.env.games import Cell, get_game
from visgail.env.world import World


def _check_options(
    game: int, obs_type: str, action_type: str, max_steps: int, goal_pos: Cell | None, spawn_radius: float | None
) -> None:
    g = get_game(game)
    if obs_type not in OBS_TYPES:
        raise ValueError(f"unknown obs_type {obs_type!r}: choose one of {list(OBS_TYPES)}")
    if action_type not in ACTION_TYPES:
        raise ValueError(f"unknown action_type {action_type!r}: choose one of {list(ACTION_TYPES)}")
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
    if (goal_pos is not None or spawn_radius is not None) and not g.has_goal0:
        raise ValueError(f"goal_pos and spawn_radius place things around Goal0, which game {game} ({g.title}) has not")
    if goal_pos is not None:
        ok = len(goal_pos) == 2 and all(isinstance(v, (int, np.integer)) and 0 <= v < GRID_SIZE for v in goal_pos)
        if not ok:
            raise ValueError(f"goal_pos must be two integers in 0..{GRID_SIZE - 1}, got {goal_pos!r}")
    if spawn_radius is not None and not (np.isfinite(spawn_radius) and spawn_radius >= 1):
        raise ValueError(f"spawn_radius must be a finite number >= 1, got {spawn_radius!r}")


def validate_actions(actions: Any, continuous: bool, num: int) -> np.ndarray:
    """Check a batch of ``num`` actions and return it as an array, or raise ``ValueError``
    saying what is wrong (shape, dtype, range or non-finite values)."""
    arr = np.asarray(actions)
    if continuous:
        if arr.shape != (num, 2):
            raise ValueError(f"continuous actions must have shape ({num}, 2), got {arr.shape}")
        if not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.complexfloating):
            raise ValueError(f"continuous actions must be real numbers, got dtype {arr.dtype}")
        arr = arr.astype(np.float64)
        if not np.isfinite(arr).all():
            raise ValueError(f"continuous actions contain NaN or Inf: {arr[~np.isfinite(arr).all(1)]}")
        if (np.abs(arr) > 1.0 + 1e-6).any():
            raise ValueError(f"continuous actions must lie in [-1, 1]^2, got {arr[(np.abs(arr) > 1 + 1e-6).any(1)]}")
        return np.clip(arr, -1.0, 1.0)
    if arr.shape != (num,):
        raise ValueError(f"discrete actions must have shape ({num},), got {arr.shape}")
    if np.issubdtype(arr.dtype, np.floating):
        if not np.isfinite(arr).all() or (arr != np.round(arr)).any():
            raise ValueError(f"discrete actions must be integers 0..3, got {arr}")
    elif not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"discrete actions must be integers 0..3, got dtype {arr.dtype}")
    arr = arr.astype(np.int64)
    if ((arr < 0) | (arr > 3)).any():
        raise ValueError(f"discrete actions must be in 0..3 (left, up, right, down), got {arr}")
    return arr


def _spaces(world: World, obs_type: str, continuous: bool) -> tuple[gym.Space, gym.Space]:
    if obs_type == "image":
        size = IMAGE_SIZE * world.image_scale
        obs = gym.spaces.Box(0, 255, (size, size, 3), np.uint8)
    else:
        obs = gym.spaces.Box(0, 1, (GRID_SIZE, GRID_SIZE, len(world.game.objects)), np.uint8)
    act = gym.spaces.Box(-1.0, 1.0, (2,), np.float32) if continuous else gym.spaces.Discrete(4)
    return obs, act


class _WorldMixin:
    """What both environments share: building the world and reading observations."""

    world: World
    obs_type: str

    def _build(self, game, num, obs_type, action_type, max_steps, goal_pos, spawn_radius, image_scale) -> None:
        _check_options(game, obs_type, action_type, max_steps, goal_pos, spawn_radius)
        self.game_number = int(game)
        self.obs_type = obs_type
        self.action_type = action_type
        goal = None if goal_pos is None else (int(goal_pos[0]), int(goal_pos[1]))
        self.world = World(
            get_game(game),
            num,
            continuous=action_type == "continuous",
            max_steps=max_steps,
            goal_pos=goal,
            spawn_radius=spawn_radius,
            image_scale=image_scale,
        )

    def _observe(self) -> np.ndarray:
        return self.world.images() if self.obs_type == "image" else self.world.manyhot()

    def _observe_some(self, index: np.ndarray) -> np.ndarray:
        return self.world.images(index) if self.obs_type == "image" else self.world.manyhot()[index]


class MazeEnv(_WorldMixin, gym.Env):
    """One world of a game, as a gymnasium ``Env``.

    Args:
        game: the paper's game number, 1 to 11.
        obs_type: ``"image"`` (53x53x3 uint8) or ``"manyhot"`` (10x10xO uint8).
        action_type: ``"continuous"`` (Box(-1, 1, (2,))) or ``"discrete"`` (left, up,
            right, down).
        max_steps: episode cap (truncation).
        goal_pos: fix Goal0 at this ``(x, y)`` cell (Section 4.2 uses ``(5, 5)``).
        spawn_radius: start the agent within this distance of Goal0 (Section 4.2: 3).
        render_mode: ``"rgb_array"`` or None; ``render_scale`` magnifies ``render()``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        game: int = 1,
        obs_type: str = "image",
        action_type: str = "continuous",
        max_steps: int = MAX_STEPS,
        goal_pos: Cell | None = None,
        spawn_radius: float | None = None,
        render_mode: str | None = None,
        render_scale: int = 4,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"unknown render_mode {render_mode!r}: choose None or 'rgb_array'")
        self._build(game, 1, obs_type, action_type, max_steps, goal_pos, spawn_radius, 1)
        self.observation_space, self.action_space = _spaces(self.world, obs_type, action_type == "continuous")
        self.render_mode = render_mode
        self.render_scale = render_scale

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.world.rngs[0] = self.np_random
        self.world.reset_worlds([0])
        return self._observe()[0], self._info(np.zeros(1, dtype=bool))

    def step(self, action):
        if self.world.layouts[0] is None:
            raise RuntimeError("call reset() before step()")
        continuous = self.action_type == "continuous"
        act = validate_actions(np.asarray(action)[None], continuous, 1)
        success = self.world.move(act)
        terminated = bool(success[0])
        truncated = not terminated and bool(self.world.steps[0] >= self.world.max_steps)
        return self._observe()[0], float(terminated), terminated, truncated, self._info(success)

    def _info(self, success: np.ndarray) -> dict[str, Any]:
        return {"mission": self.world.missions[0], "success": bool(success[0]), "steps": int(self.world.steps[0])}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from visgail.env.render import draw_agents, render_static

        frame = render_static(self.world.static, self.world.game.objects, scale=self.render_scale)
        draw_agents(frame, self.world.agent, scale=self.render_scale)
        return frame[0]


class MazeVectorEnv(_WorldMixin, VectorEnv):
    """``num_envs`` worlds of one game stepped together; finished worlds reset in the
    same step. Takes the arguments of ``MazeEnv`` plus ``num_envs``; world ``i`` reset
    with ``seed=s`` matches ``MazeEnv`` reset with ``seed=s + i``.

    Info (arrays of length ``num_envs``): ``success`` and ``steps`` of the step just
    taken, ``mission`` of the episode now running; for finished worlds ``final_obs``
    and ``final_info`` (masked by ``_final_obs`` / ``_final_info``).
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        game: int = 1,
        obs_type: str = "image",
        action_type: str = "continuous",
        max_steps: int = MAX_STEPS,
        goal_pos: Cell | None = None,
        spawn_radius: float | None = None,
        render_mode: str | None = None,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self._build(game, int(num_envs), obs_type, action_type, max_steps, goal_pos, spawn_radius, 1)
        self.num_envs = int(num_envs)
        self.single_observation_space, self.single_action_space = _spaces(
            self.world, obs_type, action_type == "continuous"
        )
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self._seeded = False

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if seed is None and self._seeded:
            seeds: list[int | None] | None = None
        elif seed is None or isinstance(seed, (int, np.integer)):
            seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset got {len(seeds)} seeds for {self.num_envs} environments")
        if seeds is not None:
            self.world.rngs = [seeding.np_random(s)[0] for s in seeds]
            self._seeded = True
        self.world.reset_worlds(np.arange(self.num_envs))
        zeros = np.zeros(self.num_envs, dtype=bool)
        return self._observe(), {"success": zeros, "steps": self.world.steps.copy(), "mission": self._missions()}

    def step(self, actions):
        if not self._seeded:
            raise RuntimeError("call reset() before step()")
        act = validate_actions(actions, self.action_type == "continuous", self.num_envs)
        success = self.world.move(act)
        steps = self.world.steps.copy()
        terminated = success
        truncated = ~success & (steps >= self.world.max_steps)
        done = terminated | truncated
        info: dict[str, Any] = {"success": success, "steps": steps}
        if done.any():
            idx = np.nonzero(done)[0]
            # like gymnasium's SyncVectorEnv: an object array, filled where an episode ended
            final = np.full(self.num_envs, None, dtype=object)
            final[idx] = list(self._observe_some(idx))
            info["final_obs"] = final
            info["_final_obs"] = done.copy()
            info["final_info"] = {
                "success": success.copy(),
                "steps": steps,
                "mission": self._missions(),
                "_success": done.copy(),
                "_steps": done.copy(),
                "_mission": done.copy(),
            }
            info["_final_info"] = done.copy()
            self.world.reset_worlds(idx)
        info["mission"] = self._missions()
        return self._observe(), terminated.astype(np.float64), terminated, truncated, info

    def _missions(self) -> np.ndarray:
        return np.array(self.world.missions, dtype=object)

    def state_dict(self) -> dict:
        """The running worlds (``World.state_dict``): restoring it with ``load_state_dict``
        continues every episode exactly where it was."""
        return {"seeded": self._seeded, "world": self.world.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.world.load_state_dict(state["world"])
        self._seeded = bool(state["seeded"])

    def observe(self) -> np.ndarray:
        """The observations of the current states (what the last step or reset returned)."""
        return self._observe()

    def render(self):
        """``(num_envs, 53, 53, 3)`` frames of the current states."""
        return self.world.images() if self.render_mode == "rgb_array" else None
