"""Where does an agent's extra walking go? Its steps beyond the fewest, leg by leg.

    python tools/detours.py runs/08_all_games_from_pixels_and_text/runs/full/film_discrete/seed0/bc.pt [...]
        [--games 2 4] [--n 500] [--layouts fresh|train --seed S] [--greedy] [--expert]

Every game's target is an ordered list of waypoints, then a region (``visgail.env.games``).
On each layout a policy runs one episode (the 300-step cap, sampled actions from seed 0, and
with ``--greedy`` also the most likely action); its path is cut where it first stands on
each waypoint in turn, and each *leg* (start to waypoint 1, ..., last waypoint to the
region) is measured against that leg's fewest discrete moves (the Manhattan distance;
``Layout.optimal_moves`` is their sum). Printed per policy and game: success, mean steps,
the fewest moves, and per leg its mean extra moves and the share of episodes with more than
``DETOUR`` extra (failed episodes count up to the leg they did not finish), and the failed
episodes' share of all the steps. Game 4 (the indicator: red means the far corner first) is
also split by the indicator's colour, with the red episodes that stepped on Goal0 before the
corner (the wrong plan, repaired by walking on), and those that went to another corner first
(off the shortest way to the far one), apart for Goal0 on one of the grid's two middle rows
or columns (``central``: there the far corner turns on one cell of Goal0's place) and
elsewhere, with their success, and its failed episodes by kind (``FAILURE_KINDS``) with the
share of their steps spent on Goal0 or next to it. For games with waypoints a second line
says how concentrated the extra moves are (the worst 10% of episodes' share) and how often
the episodes more than ``DETOUR`` over the fewest stood on a target before its turn or came
back onto one already passed (``order_errors``).

``--layouts fresh``: notebook 08's evaluation layouts (``layout_seeds`` from
``EVAL_SEED``, held-out missions excluded); ``--layouts train``: the layouts of seed
``--seed``'s demonstrations (the first ``--n``, at most 100, of ``demonstrations``'s draw).
``--expert``: the noisy expert on the same layouts, the yardstick of notebook 08's ratios.
Each path is a ``bc.pt`` or ``dagger.pt`` that ``run_all_games(..., save_dir=...)`` wrote;
it runs with the moves it was trained on.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from visgail.env.constants import ACTION_TYPES, GRID_SIZE, Obj
from visgail.env.expert import find_world
from visgail.env.games import CORNERS, GAME_CLASSES, Layout, get_game
from visgail.env.world import cell_of
from visgail.learn.evaluate import EnvPolicy, evaluate, expert_policy
from visgail.learn.mission_env import MissionEnvPolicy
from visgail.studies.all_games import EVAL_SEED, load_mission_policy
from visgail.studies.all_games_data import DEMO_SEED_STRIDE, layout_seeds

DETOUR: int = 4
"""Extra moves on a leg above which it counts as a detour."""
LAYOUTS: tuple[str, ...] = ("fresh", "train")


class PathRecorder(EnvPolicy):
    """Wraps an ``EnvPolicy`` and records, per world, the layout it started from and the
    cells its agent stood on before each move (so the last cell, in the region, is not
    seen: the episode ended on it)."""

    def __init__(self, policy: EnvPolicy, n: int) -> None:
        self.policy = policy
        self.layouts: list[Layout | None] = [None] * n
        self.paths: list[list[tuple[int, int]]] = [[] for _ in range(n)]

    def act(self, env: Any, index: np.ndarray) -> np.ndarray:
        world = find_world(env)
        for i, cell in zip(index, cell_of(world.agent[index])):
            if self.layouts[i] is None:  # the batch resets a finished world at once: keep the first
                self.layouts[i] = world.layouts[i]
            self.paths[i].append((int(cell[0]), int(cell[1])))
        return self.policy.act(env, index)


def _manhattan(a, b) -> int:
    return abs(int(a[0]) - int(b[0])) + abs(int(a[1]) - int(b[1]))


def leg_extras(layout: Layout, path: list[tuple[int, int]], steps: int, success: bool) -> list[int | None]:
    """Extra moves of each leg (one per waypoint, then the region's): the moves it took
    minus its fewest; None for legs a failed episode did not finish."""
    ys, xs = np.nonzero(layout.region)
    region = list(zip(xs.tolist(), ys.tolist()))
    out: list[int | None] = []
    t, here = 0, layout.agent
    for wp in layout.waypoints:
        arrive = next((j for j in range(t, len(path)) if path[j] == tuple(wp)), None)
        if arrive is None:
            return out + [None] * (len(layout.waypoints) + 1 - len(out))
        out.append(arrive - t - _manhattan(here, wp))
        t, here = arrive, wp
    out.append(steps - t - min(_manhattan(here, c) for c in region) if success else None)
    return out


def order_errors(layout: Layout, path: list[tuple[int, int]]) -> tuple[bool, bool]:
    """Whether ``path`` stood on a target before its turn (``early``: a later waypoint, or the
    region's cell of a one-cell region, before the ones named before it), and whether it
    came back onto a waypoint already passed, other than the one it just left (``back``)."""
    ys, xs = np.nonzero(layout.region)
    targets = [tuple(wp) for wp in layout.waypoints] + ([(int(xs[0]), int(ys[0]))] if len(xs) == 1 else [])
    k, early, back = 0, False, False
    for cell in path:
        if k < len(targets) and cell == targets[k]:
            k += 1
        elif cell in targets[k + 1 :]:
            early = True
        elif cell in targets[: max(k - 1, 0)]:
            back = True
    return early, back


def _order(layouts: list[Layout], paths: list, extra: np.ndarray) -> dict[str, Any]:
    """How concentrated the extra moves are, and the order errors of the episodes with more
    than ``DETOUR`` of them against the others'."""
    worst = np.sort(extra)[::-1]
    errors = np.array([order_errors(lay, path) for lay, path in zip(layouts, paths)], dtype=bool).reshape(-1, 2)
    bad = extra > DETOUR
    share = lambda rows, col: float(errors[rows, col].mean()) if rows.any() else None  # noqa: E731
    return {
        "worst_tenth": float(worst[: max(len(worst) // 10, 1)].sum() / worst.sum()) if worst.sum() > 0 else None,
        "detoured": float(bad.mean()),
        "early": share(bad, 0),
        "back": share(bad, 1),
        "early_others": share(~bad, 0),
    }


def detours(policy: EnvPolicy, game: int, seeds: list[int], *, action_type: str) -> dict[str, Any]:
    """``policy`` for one episode on each layout ``seeds`` of ``game``: ``success``,
    ``steps`` and ``fewest`` (means), ``legs`` (per leg: ``extra``, its mean over the
    episodes that finished it, and ``detours``, the share of those with more than
    ``DETOUR``), ``failures`` (see ``failures``), and for Game 4 ``red`` / ``green`` (the
    same by the indicator's colour) with ``red_goal_first`` (red episodes that stood on Goal0
    before the corner) and ``red_other_corner`` (``"central"`` and ``"elsewhere"``, by Goal0's
    place: ``n`` red episodes, ``other`` of them at another corner first, their ``success``); for games
    with waypoints, ``order``: ``worst_tenth`` (the share of all extra moves in the worst 10%
    of episodes), ``detoured`` (the share of episodes more than ``DETOUR`` over the fewest
    moves) and, among those, ``early`` and ``back`` (``order_errors``), with
    ``early_others`` for the rest (a shortest path may cross a later target)."""
    rec = PathRecorder(policy, len(seeds))
    res = evaluate(rec, game, len(seeds), obs_type="image", action_type=action_type, seed=seeds)
    runs = zip(rec.layouts, rec.paths, res.steps, res.successes)
    legs = [leg_extras(lay, path, int(steps), bool(ok)) for lay, path, steps, ok in runs]

    def summary(rows: list[int]) -> dict[str, Any]:
        if not rows:  # e.g. no red layout among a few
            return {"n": 0, "success": None, "steps": None, "fewest": None, "legs": []}
        per_leg = []  # legs line up only where every layout has as many waypoints (not Game 4's)
        for k in range(len(legs[rows[0]]) if rows and len({len(legs[i]) for i in rows}) == 1 else 0):
            done = [legs[i][k] for i in rows if legs[i][k] is not None]
            per_leg.append({"extra": float(np.mean(done)) if done else None,
                            "detours": float(np.mean(np.array(done) > DETOUR)) if done else None})  # fmt: skip
        return {
            "n": len(rows),
            "success": float(res.successes[rows].mean()),
            "steps": float(res.steps[rows].mean()),
            "fewest": float(np.mean([rec.layouts[i].optimal_moves() for i in rows])),
            "legs": per_leg,
        }

    out = summary(list(range(len(seeds))))
    out["failures"] = failures(game, rec.layouts, rec.paths, res.steps, res.successes)
    if get_game(game).max_waypoints:
        extra = res.steps - np.array([lay.optimal_moves() for lay in rec.layouts])
        out["order"] = _order(rec.layouts, rec.paths, extra.astype(float))
    if game == 4:
        red = [i for i, lay in enumerate(rec.layouts) if any(o is Obj.INDICATOR_RED for o, _, _ in lay.objects)]
        green = sorted(set(range(len(seeds))) - set(red))
        out["red"], out["green"] = summary(red), summary(green)
        out["red_goal_first"] = sum(_goal_before_corner(rec.layouts[i], rec.paths[i]) for i in red)
        out["red_other_corner"] = {}
        for part in ("central", "elsewhere"):
            rows = [i for i in red if central_goal(rec.layouts[i]) == (part == "central")]
            other = [i for i in rows if other_corner_first(rec.layouts[i], rec.paths[i])]
            ok = float(res.successes[other].mean()) if other else None
            out["red_other_corner"][part] = {"n": len(rows), "other": len(other), "success": ok}
    return out


FAILURE_KINDS: tuple[str, ...] = ("other_corner", "near_miss", "other")
"""Game 4's failed episodes with a corner to visit, by what went wrong before the cap: at
another corner first (``other_corner_first``), else next to the far corner without standing
on it (``near_miss``), else ``other`` (green layouts' failures count as ``other``)."""


def failure_kind(layout: Layout, path: list[tuple[int, int]]) -> str:
    """The ``FAILURE_KINDS`` entry of a failed Game 4 episode's ``path``."""
    if not layout.waypoints:
        return "other"
    far = tuple(layout.waypoints[0])
    if other_corner_first(layout, path):
        return "other_corner"
    if far not in path and any(_manhattan(c, far) == 1 for c in path):
        return "near_miss"
    return "other"


def failures(game: int, layouts: list[Layout], paths: list, steps: np.ndarray, successes: np.ndarray) -> dict[str, Any]:
    """The failed episodes (those that reached the cap): ``n``, and ``steps_share``, their
    share of all the steps taken (each counts its steps, the cap, in the mean steps); for
    Game 4 also ``kinds`` (``FAILURE_KINDS`` to counts) and ``near_goal0``, the share of the
    failed episodes' steps taken on Goal0 or next to it (None without a failure)."""
    bad = [i for i, ok in enumerate(successes) if not ok]
    out: dict[str, Any] = {"n": len(bad), "steps_share": float(steps[bad].sum() / steps.sum()) if bad else 0.0}
    if game == 4:
        kinds = [failure_kind(layouts[i], paths[i]) for i in bad]
        out["kinds"] = {k: kinds.count(k) for k in FAILURE_KINDS}
        cells = [(c, _goal0(layouts[i])) for i in bad for c in paths[i]]
        out["near_goal0"] = float(np.mean([_manhattan(c, g) <= 1 for c, g in cells])) if cells else None
    return out


CENTRE: tuple[int, int] = (GRID_SIZE // 2 - 1, GRID_SIZE // 2)
"""The grid's two middle rows (and columns): Goal0 on one of them has its far corner one cell
from changing."""


def central_goal(layout: Layout) -> bool:
    """Whether ``layout``'s Goal0 stands on one of the grid's two middle rows or columns."""
    x, y = _goal0(layout)
    return x in CENTRE or y in CENTRE


def other_corner_first(layout: Layout, path: list[tuple[int, int]]) -> bool:
    """Whether a Game 4 ``path`` with a corner to visit stood on another corner before it,
    off every shortest way from the start to it (the cell after ``j`` moves is on one when
    ``j`` plus its distance to the corner is the start's distance)."""
    far = tuple(layout.waypoints[0])
    corners = set(CORNERS.values()) - {far}
    direct = _manhattan(layout.agent, far)
    return any(c in corners and j + _manhattan(c, far) > direct for j, c in enumerate(_before_corner(layout, path)))


def _goal0(layout: Layout) -> tuple[int, int]:
    return next((x, y) for o, x, y in layout.objects if o is Obj.GOAL0)


def _before_corner(layout: Layout, path: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The cells of a Game 4 ``path`` with a corner to visit before it first stands there."""
    corner = tuple(layout.waypoints[0])
    return path[: path.index(corner)] if corner in path else path


def _goal_before_corner(layout: Layout, path: list[tuple[int, int]]) -> bool:
    return _goal0(layout) in _before_corner(layout, path)


def layout_list(game: int, n: int, layouts: str, seed: int) -> list[int]:
    """The layout seeds of ``--layouts`` (see the module docstring)."""
    if layouts == "train":
        return layout_seeds(game, min(n, 100), start=seed * DEMO_SEED_STRIDE, heldout=False)
    return layout_seeds(game, n, start=EVAL_SEED, heldout=False)


def _line(name: str, s: dict[str, Any]) -> str:
    if not s["n"]:
        return f"{name}: no layout"
    legs = (
        ", ".join(
            "-" if leg["extra"] is None else f"{leg['extra']:+.2f} ({100 * leg['detours']:.0f}%)" for leg in s["legs"]
        )
        or "by colour below"
    )
    return (f"{name}: n {s['n']}, success {100 * s['success']:.1f}%, {s['steps']:.2f} steps (fewest "
            f"{s['fewest']:.2f}); extra moves per leg (share over {DETOUR}): {legs}")  # fmt: skip


def _corner_line(c: dict[str, dict[str, Any]]) -> str:
    def part(d: dict[str, Any]) -> str:
        return f"{d['other']} of {d['n']}" + ("" if d["success"] is None else f" (success {100 * d['success']:.0f}%)")

    return (f"red episodes at another corner first: {part(c['central'])} with Goal0 on a middle row or "
            f"column, {part(c['elsewhere'])} elsewhere")  # fmt: skip


def _failure_line(f: dict[str, Any]) -> str:
    line = f"failed episodes (the cap): {f['n']}, {100 * f['steps_share']:.0f}% of all the steps"
    if "kinds" in f:
        kinds = ", ".join(f"{k.replace('_', ' ')} {n}" for k, n in f["kinds"].items())
        near = "" if f["near_goal0"] is None else f"; {100 * f['near_goal0']:.0f}% of their steps on or next to Goal0"
        line += f" ({kinds}){near}"
    return line


def _order_line(o: dict[str, Any]) -> str:
    pct = lambda v: "-" if v is None else f"{100 * v:.0f}%"  # noqa: E731
    return (f"worst 10% of episodes: {pct(o['worst_tenth'])} of the extra moves; {pct(o['detoured'])} over "
            f"{DETOUR} extra, of which on a target before its turn {pct(o['early'])}, back on a passed one "
            f"{pct(o['back'])} (the others before its turn: {pct(o['early_others'])})")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("weights", type=Path, nargs="*", help="bc.pt or dagger.pt files of notebook 08's runs")
    parser.add_argument("--games", type=int, nargs="+", default=[2, 4], help="games (default 2 4)")
    parser.add_argument("--n", type=int, default=500, help="layouts per game (default 500; train: at most 100)")
    parser.add_argument("--layouts", choices=LAYOUTS, default="fresh", help="fresh layouts or a seed's demonstrations'")
    parser.add_argument("--seed", type=int, default=0, help="with --layouts train: whose demonstrations (default 0)")
    parser.add_argument("--greedy", action="store_true", help="also with the most likely action instead of a sample")
    parser.add_argument("--expert", action="store_true", help="also the noisy expert")
    parser.add_argument("--action-type", choices=ACTION_TYPES, default="discrete", help="the expert's moves")
    args = parser.parse_args(argv)
    if not args.weights and not args.expert:
        parser.error("give at least one weights file or --expert")
    if args.n < 1:
        parser.error(f"--n must be a positive integer, got {args.n}")
    bad = [g for g in args.games if g not in GAME_CLASSES]
    if bad:
        parser.error(f"unknown games {bad}: choose from {sorted(GAME_CLASSES)}")
    if args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    rows = [("expert", lambda: expert_policy(seed=0), args.action_type)] if args.expert else []
    for path in args.weights:
        if not path.is_file():
            parser.error(f"{path} is not a file")
        policy = load_mission_policy(path)
        kind = "discrete" if policy.discrete else "continuous"
        rows.append((str(path), lambda p=policy: MissionEnvPolicy(p, seed=0), kind))
        if args.greedy:
            greedy = lambda p=policy: MissionEnvPolicy(p, deterministic=True)  # noqa: E731
            rows.append((f"{path} (most likely action)", greedy, kind))
    for game in args.games:
        seeds = layout_list(game, args.n, args.layouts, args.seed)
        print(f"Game {game}, {args.layouts} layouts" + (f" of seed {args.seed}" if args.layouts == "train" else ""))
        for name, make, action_type in rows:
            s = detours(make(), game, seeds, action_type=action_type)
            print("  " + _line(f"{name} ({action_type})", s))
            print("    " + _failure_line(s["failures"]))
            if "order" in s:
                print("    " + _order_line(s["order"]))
            if game == 4:
                for colour in ("red", "green"):
                    print("    " + _line(colour, s[colour]))
                print(f"    red episodes on Goal0 before the corner: {s['red_goal_first']} of {s['red']['n']}")
                print("    " + _corner_line(s["red_other_corner"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
