"""visgail: a reproducible companion to "Learning a Visual State Representation for
Generative Adversarial Imitation Learning" (Ivanovic, Zhu, Garg, Savarese).

Importing the package registers the paper's 11 games with gymnasium; ``GAMES[n]`` is
the id of game ``n`` (1 to 11, the paper's numbering in Section 3.1).
"""

from __future__ import annotations

import gymnasium as gym

from visgail.env.constants import Action, Obj
from visgail.env.expert import Expert
from visgail.env.games import GAME_CLASSES, get_game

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

__all__ = ["GAMES", "Action", "Expert", "Obj", "get_game"]
