"""Where a Game 2 agent's mission pointer points, goal by goal (``film_memory`` "words" or "positions").

    python tools/pointer.py runs/probes/all_games/weights/film_discrete-<digest>/seed0/bc.pt [...]
        [--n 100] [--heldout]

Game 2's mission names three goals in order ("Go to Goal2, then Goal0, then Goal1": the
goals' digits are tokens 3, 7 and 11). A policy whose FiLM reads the memory through a
pointer (``visgail.learn.mission_policy.MissionPolicyConfig.film_memory``) weighs the
mission's tokens at every step by its state (``MissionPolicy.pointer_weights``). On ``--n``
Game 2 layouts (notebook 08's evaluation layouts, ``layout_seeds`` from ``EVAL_SEED``;
with ``--heldout`` those of the held-out order) each policy runs one episode with sampled
actions (seed 0, the 300-step cap). At every step the token with the largest weight is
counted against the goals passed so far (``World.progress``). Printed per policy and number
of goals passed: the share of steps whose pointer is on the digit of the goal due, and
the share on each token position; then the episodes' success. A pointer that reads the
mission literally sits on the goal due (tokens 3, 7, 11 in turn); one that only codes the
episode's phase may point anywhere, and then an order never trained on is not read.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from functools import cache
from pathlib import Path

import numpy as np
import torch

from visgail.env.expert import find_world
from visgail.learn.evaluate import evaluate
from visgail.learn.mission import tokenize
from visgail.learn.mission_env import MissionEnvPolicy
from visgail.learn.mission_policy import POINTERS, MissionPolicy
from visgail.studies.all_games import EVAL_SEED, load_mission_policy
from visgail.studies.all_games_data import layout_seeds

GAME = 2


@cache
def goal_digits(mission: str) -> tuple[int, ...]:
    """The token positions of ``mission``'s digits (Game 2: each goal's, in order)."""
    return tuple(k for k, token in enumerate(tokenize(mission)) if token.isdigit())


class PointerRecorder(MissionEnvPolicy):
    """``MissionEnvPolicy`` that counts, before each step of each world, the goals passed
    and the token its pointer weighs most: ``counts[(passed, position)]``, and
    ``due[passed]`` (steps on the due goal's digit) and ``steps[passed]``."""

    def __init__(self, policy: MissionPolicy, *, seed: int = 0) -> None:
        if policy.config.film_memory not in POINTERS:
            raise ValueError(f"the policy has no mission pointer: film_memory must be one of {list(POINTERS)}, "
                             f"got {policy.config.film_memory!r}")  # fmt: skip
        super().__init__(policy, seed=seed)
        self.counts: Counter = Counter()
        self.due: Counter = Counter()
        self.steps: Counter = Counter()

    @torch.no_grad()
    def act(self, env, index: np.ndarray) -> np.ndarray:
        world = find_world(env)
        if self.hidden is None or len(self.hidden) != world.num_worlds:
            self.hidden = self.policy.initial_state(world.num_worlds)
        self.hidden[index[world.steps[index] == 0]] = 0.0  # as MissionEnvPolicy.act does, before the pointer
        missions = [world.missions[i] for i in index]
        top = self.policy.pointer_weights(self.policy.read(missions), self.hidden[index]).argmax(-1).tolist()
        for mission, passed, position in zip(missions, world.progress[index].tolist(), top):
            digits = goal_digits(mission)
            self.counts[(passed, position)] += 1
            self.steps[passed] += 1
            self.due[passed] += int(passed < len(digits) and position == digits[passed])
        return super().act(env, index)


def pointer_shares(policy: MissionPolicy, n: int = 100, *, heldout: bool = False) -> dict:
    """On ``n`` Game 2 layouts (the held-out order's if ``heldout``): ``due`` (per number of
    goals passed, the share of steps whose pointer is on the due goal's digit),
    ``positions`` (per number passed, the share of steps on each token position),
    ``success`` and ``n``."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    recorder = PointerRecorder(policy)
    seeds = layout_seeds(GAME, n, start=EVAL_SEED, heldout=heldout)
    action_type = "discrete" if policy.discrete else "continuous"
    res = evaluate(recorder, GAME, n, obs_type="image", action_type=action_type, seed=seeds)
    passed = sorted(recorder.steps)
    positions = {
        p: {k: c / recorder.steps[p] for (q, k), c in sorted(recorder.counts.items()) if q == p} for p in passed
    }
    return {"due": {p: recorder.due[p] / recorder.steps[p] for p in passed}, "positions": positions,
            "success": res.success_rate, "n": n}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("weights", type=Path, nargs="+", help="bc.pt or dagger.pt files of pointer policies")
    parser.add_argument("--n", type=int, default=100, help="Game 2 layouts (default 100)")
    parser.add_argument("--heldout", action="store_true", help="the held-out order's layouts")
    args = parser.parse_args(argv)
    if args.n < 1:
        parser.error(f"--n must be a positive integer, got {args.n}")
    for path in args.weights:
        if not path.is_file():
            parser.error(f"{path} is not a file")
    for path in args.weights:
        policy = load_mission_policy(path)
        if policy.config.film_memory not in POINTERS:
            parser.error(f"{path}: film_memory is {policy.config.film_memory!r}, not a pointer {list(POINTERS)}")
        s = pointer_shares(policy, args.n, heldout=args.heldout)
        print(f"{path} ({'held-out' if args.heldout else 'trained'} orders, {s['n']} layouts): "
              f"success {100 * s['success']:.1f}%")  # fmt: skip
        for p, share in s["due"].items():
            spread = ", ".join(f"{k}: {100 * v:.0f}%" for k, v in s["positions"][p].items() if v >= 0.01)
            print(f"  {p} goals passed: on the goal due {100 * share:.0f}% of steps (by token: {spread})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
