"""How far discrete DART's rollouts leave the expert's shortest way, and how often its labels
disagree with the moves the episodes show.

    python tools/dart_labels.py [--games 2 3 4] [--n 100] [--starts 0 1000] [--noise 0.1 0.3]

For each game, layout seed ``start`` (layout ``i`` has seed ``start + i``, as notebook 08's
demonstrations of seed ``start / 1000``) and noise std, the noisy expert is rolled out once
on ``--n`` layouts with discrete moves (``visgail.env.datasets.generate_dataset``; many-hot
observations, which do not change the rollout). Printed per row: the mean moves an episode
beyond the fewest (``Layout.optimal_moves``), and the share of steps whose label is not the
move taken, for the noise-free labels (``clean_labels``, DART) and for those that keep a
move that brought the expert nearer its target (``keep_shortening``). The noisy expert's own
labels are the moves taken, so their share is 0.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from gymnasium.utils import seeding

from visgail.env.datasets import generate_dataset
from visgail.env.games import GAME_CLASSES, get_game


def label_rows(game: int, n: int, start: int, noise_std: float) -> dict[str, float]:
    """``extra_moves`` (mean an episode), ``clean_disagree`` and ``kept_disagree`` (shares of
    steps) of ``n`` discrete rollouts of ``game`` from layout seed ``start`` at ``noise_std``."""
    kw = dict(obs_type="manyhot", action_type="discrete", seed=start, noise_std=noise_std)
    taken = generate_dataset(game, n, **kw)
    clean = generate_dataset(game, n, clean_labels=True, **kw)
    kept = generate_dataset(game, n, clean_labels=True, keep_shortening=True, **kw)
    g = get_game(game)
    fewest = [g.sample(seeding.np_random(start + i)[0]).optimal_moves() for i in range(n)]
    return {
        "extra_moves": float(np.mean(np.diff(taken.episode_starts) - np.array(fewest))),
        "clean_disagree": float(np.mean(clean.actions != taken.actions)),
        "kept_disagree": float(np.mean(kept.actions != taken.actions)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--games", type=int, nargs="+", default=[2, 3, 4], help="games (default 2 3 4)")
    parser.add_argument("--n", type=int, default=100, help="layouts a row (default 100)")
    parser.add_argument("--starts", type=int, nargs="+", default=[0, 1000], help="first layout seeds (default 0 1000)")
    parser.add_argument("--noise", type=float, nargs="+", default=[0.1, 0.3], help="noise stds (default 0.1 0.3)")
    args = parser.parse_args(argv)
    bad = [g for g in args.games if g not in GAME_CLASSES]
    if bad:
        parser.error(f"unknown games {bad}: choose from {sorted(GAME_CLASSES)}")
    if args.n < 1:
        parser.error(f"--n must be a positive integer, got {args.n}")
    if any(s < 0 for s in args.starts):
        parser.error(f"--starts must be seeds >= 0, got {args.starts}")
    if not all(np.isfinite(x) and x > 0 for x in args.noise):
        parser.error(f"--noise must be finite numbers > 0, got {args.noise}")
    print("game  start  noise  extra moves/episode  noise-free labels != move  kept labels != move")
    for game in args.games:
        for start in args.starts:
            for noise in args.noise:
                r = label_rows(game, args.n, start, noise)
                print(f"{game:4d}  {start:5d}  {noise:5.2f}  {r['extra_moves']:19.2f}  "
                      f"{100 * r['clean_disagree']:24.1f}%  {100 * r['kept_disagree']:18.1f}%")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
