"""Does a Game 2 agent read the order it is given? The goal it steps on first.

    python tools/first_goal.py runs/08_all_games_from_pixels_and_text/runs/full/film_discrete/seed0/bc.pt [...]
        [--n 200] [--expert [--action-type continuous]]

Game 2's mission names three goals in order ("Go to Goal2, then Goal0, then Goal1"). On
``--n`` fresh layouts (the evaluation layouts of notebook 08, ``visgail.studies.all_games.
layout_seeds`` from ``EVAL_SEED``, held-out orders excluded) each policy runs one episode
with sampled actions (seed 0, the 300-step cap), and the first of the three goal cells it
stands on is recorded. Printed per policy: the share of episodes whose first goal is the
one the mission names first (chance is about a third), and how many episodes touched no
goal. ``--expert`` adds the noisy expert (which sometimes crosses another goal on its way)
with ``--action-type``'s moves (default discrete). Each path is a ``bc.pt`` or ``dagger.pt``
that ``run_all_games(..., save_dir=...)`` wrote; it runs with the moves it was trained on.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from visgail.env.constants import ACTION_TYPES
from visgail.env.games import Layout
from visgail.learn.evaluate import EnvPolicy, evaluate, expert_policy
from visgail.learn.mission_env import MissionEnvPolicy
from visgail.studies.all_games import EVAL_SEED, load_mission_policy
from visgail.studies.all_games_data import layout_seeds

sys.path.insert(0, str(Path(__file__).resolve().parent))  # detours.py, a script beside this one
from detours import PathRecorder  # noqa: E402

GAME = 2


def first_goal(layout: Layout, path: list[tuple[int, int]]) -> int:
    """Which of Game 2's goals ``path`` (cells ``(x, y)`` stood on before each move,
    ``detours.PathRecorder``'s) reaches first: 0 for the goal the mission names first, 1
    or 2 for the second or third, -1 for none (the episode's last cell is not in ``path``;
    that cell is the third goal, reached after the other two)."""
    ys, xs = np.nonzero(layout.region)
    if len(xs) != 1:
        raise ValueError(f"game {GAME}'s final region is one cell; got {len(xs)}")
    goals = [tuple(int(v) for v in wp) for wp in layout.waypoints] + [(int(xs[0]), int(ys[0]))]
    return next((goals.index(cell) for cell in path if cell in goals), -1)


def first_goal_shares(policy: EnvPolicy, n: int = 200, *, action_type: str = "discrete") -> dict[str, float | int]:
    """On ``n`` fresh Game 2 layouts with ``action_type`` moves (``"discrete"`` or
    ``"continuous"``): ``named_first`` (the share of episodes whose first goal stood on is
    the mission's first), ``no_goal`` (episodes that touched none), ``n``, ``success`` (the
    share that finished)."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    if action_type not in ACTION_TYPES:
        raise ValueError(f"unknown action_type {action_type!r}: choose one of {list(ACTION_TYPES)}")
    probe = PathRecorder(policy, n)
    seeds = layout_seeds(GAME, n, start=EVAL_SEED, heldout=False)
    res = evaluate(probe, GAME, n, obs_type="image", action_type=action_type, seed=seeds)
    first = np.array([first_goal(layout, path) for layout, path in zip(probe.layouts, probe.paths)])
    return {
        "named_first": float(np.mean(first == 0)),
        "no_goal": int(np.sum(first < 0)),
        "n": n,
        "success": res.success_rate,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("weights", type=Path, nargs="*", help="bc.pt or dagger.pt files of notebook 08's runs")
    parser.add_argument("--n", type=int, default=200, help="fresh Game 2 layouts (default 200)")
    parser.add_argument("--expert", action="store_true", help="also the noisy expert")
    parser.add_argument(
        "--action-type", choices=ACTION_TYPES, default="discrete", help="the expert's moves (default discrete)"
    )
    args = parser.parse_args(argv)
    if not args.weights and not args.expert:
        parser.error("give at least one weights file or --expert")
    if args.n < 1:
        parser.error(f"--n must be a positive integer, got {args.n}")
    rows = [("expert", expert_policy(seed=0), args.action_type)] if args.expert else []
    for path in args.weights:
        if not path.is_file():
            parser.error(f"{path} is not a file")
        policy = load_mission_policy(path)
        rows.append((str(path), MissionEnvPolicy(policy, seed=0), "discrete" if policy.discrete else "continuous"))
    for name, policy, action_type in rows:
        s = first_goal_shares(policy, args.n, action_type=action_type)
        print(f"{name} ({action_type}): named goal first {100 * s['named_first']:.1f}%, "
              f"no goal {s['no_goal']} of {s['n']}, success {100 * s['success']:.1f}%")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
