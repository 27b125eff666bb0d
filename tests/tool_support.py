"""What the tests of the scripts in ``tools/`` share: importing a script by its path (the
folder is not a package), and a walker that moves at random."""

from __future__ import annotations

import importlib.util
from types import ModuleType

import numpy as np

from visgail import paths
from visgail.learn.evaluate import EnvPolicy


def load_tool(name: str) -> ModuleType:
    """The module ``tools/<name>.py``, imported from its file."""
    spec = importlib.util.spec_from_file_location(name, paths.ROOT / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class RandomMoves(EnvPolicy):
    """One of the 4 discrete moves, uniformly at random (seed 0), for every world."""

    def __init__(self) -> None:
        self.rng = np.random.default_rng(0)

    def act(self, env, index):
        return self.rng.integers(0, 4, len(index))
