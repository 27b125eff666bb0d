"""visgail: a reproducible companion to "Learning a Visual State Representation for
Generative Adversarial Imitation Learning" (Ivanovic, Zhu, Garg, Savarese).

Importing the package registers the paper's 11 games with gymnasium; ``GAMES[n]`` is
the id of game ``n`` (1 to 11, the paper's numbering in Section 3.1).
"""

from __future__ import annotations

from visgail.env.constants import Action, Obj
from visgail.env.expert import Expert
from visgail.env.games import get_game
from visgail.env.registry import GAMES

__all__ = ["GAMES", "Action", "Expert", "Obj", "get_game"]
