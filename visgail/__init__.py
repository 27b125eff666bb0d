"""visgail: a reproducible companion to "Learning a Visual State Representation for
Generative Adversarial Imitation Learning" (Ivanovic, Zhu, Garg, Savarese).

Importing the package registers the paper's 11 games with gymnasium; ``GAMES[n]`` is
the id of game ``n`` (1 to 11, the paper's numbering in Section 3.1). It also pins torch's
CPU kernels to AVX2 on x86-64 (``visgail.kernels``), so that a seed gives the same numbers
on every host.
"""

from __future__ import annotations

from visgail.kernels import pin_kernels

pin_kernels()  # before any module below can run a torch operator

from visgail.env.constants import Action, Obj  # noqa: E402
from visgail.env.expert import Expert  # noqa: E402
from visgail.env.games import get_game  # noqa: E402
from visgail.env.registry import GAMES  # noqa: E402

__all__ = ["GAMES", "Action", "Expert", "Obj", "get_game"]
