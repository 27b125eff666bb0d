"""The gymnasium ids of the paper's 11 games, registered on import.

``GAMES[n]`` is the id of game ``n`` (1 to 11, the paper's numbering in Section 3.1);
``gymnasium.make(GAMES[n], ...)`` gives ``visgail.env.maze_env.MazeEnv`` and
``gymnasium.make_vec(GAMES[n], ..., vectorization_mode="vector_entry_point")`` gives
``MazeVectorEnv``. ``visgail`` re-exports ``GAMES``.
"""

from __future__ import annotations

import gymnasium as gym

from visgail.env.games import GAME_CLASSES

GAMES: dict[int, str] = {n: f"visgail/{cls.name}-v0" for n, cls in GAME_CLASSES.items()}
"""Ordered mapping from the paper's game number to its gymnasium id."""

for _n, _id in GAMES.items():
    if _id not in gym.registry:
        gym.register(
            id=_id,
            entry_point="visgail.env.maze_env:MazeEnv",
            vector_entry_point="visgail.env.maze_env:MazeVectorEnv",
            kwargs={"game": _n},
        )
