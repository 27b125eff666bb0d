"""Notebook 08's data (issue 10): the held-out missions and the demonstrations each game's
training sees, with their symmetries, renamings, moved copies and swapped cues.

Held-out missions (``HELDOUT``): no demonstration has one, nor any of its mirror or
transposed images; every evaluation reports them apart. Game 8: 20 of the 100 target
cells, two in every row and every column (so every digit is still read in both places in
training); Game 6: 8 of the 36 offsets ``(dx, dy)``, ``(+-1, +-2)`` and ``(+-2, +-1)``;
Game 2: the order Goal2, Goal0, Goal1 (one of six).
``mission_key`` reads a layout's key from its structured fields.
"""

from __future__ import annotations

from dataclasses import replace
from itertools import permutations

import numpy as np
from gymnasium.utils import seeding

from visgail.env.constants import Obj
from visgail.env.datasets import expert_dataset
from visgail.env.games import Layout, get_game
from visgail.learn.augment import CUE_SWAPS, RENAMEABLE_GAMES, mirror_augment, rename_goals, swap_cues, symmetry_count
from visgail.learn.mission_bc import Episodes
from visgail.learn.mission_policy import MissionPolicy
from visgail.learn.recovery import RECOVERABLE_GAMES, recoveries
from visgail.learn.translate import translate


def _flip(c: int) -> int:
    return 9 - c


_QUADRANT = ((0, 2), (1, 4), (2, 0), (3, 3), (4, 1))
"""One cell per row and column of the top-left quarter, symmetric under the transpose."""
HELDOUT: dict[int, frozenset] = {
    2: frozenset({(2, 0, 1)}),
    6: frozenset((sx * a, sy * b) for a, b in ((1, 2), (2, 1)) for sx in (1, -1) for sy in (1, -1)),
    8: frozenset((fx(x), fy(y)) for x, y in _QUADRANT for fx in (int, _flip) for fy in (int, _flip)),
}
"""Per game, the mission keys (``mission_key``) kept out of training: each set is closed
under the flips and the transpose of ``visgail.learn.augment.mirror_augment``, so no
image of a training demonstration has a held-out mission."""
DEMO_SEED_STRIDE: int = 1_000
"""Seed ``s``'s demonstrations are drawn from layout seeds ``s * DEMO_SEED_STRIDE`` on."""


def mission_key(game: int, layout: Layout) -> tuple | None:
    """The part of ``layout``'s mission that ``HELDOUT`` selects on: Game 2's order of goal
    indices, Game 6's offset ``(dx, dy)`` of the target from Goal0, Game 8's target cell;
    None for the other games."""
    ys, xs = np.nonzero(layout.region)
    target = (int(xs[0]), int(ys[0]))
    if game == 2:
        where = {(x, y): o for o, x, y in layout.objects}
        goals = (Obj.GOAL0, Obj.GOAL1, Obj.GOAL2)
        return tuple(goals.index(where[c]) for c in (*layout.waypoints, target))
    if game == 6:
        g0 = next((x, y) for o, x, y in layout.objects if o is Obj.GOAL0)
        return (target[0] - g0[0], target[1] - g0[1])
    if game == 8:
        return target
    return None


def is_heldout(game: int, layout: Layout) -> bool:
    """Whether ``layout``'s mission is one of ``HELDOUT[game]``."""
    return game in HELDOUT and mission_key(game, layout) in HELDOUT[game]


def layout_seeds(game: int, n: int, *, start: int, heldout: bool) -> list[int]:
    """The first ``n`` seeds from ``start`` on whose layout (what ``MazeVectorEnv.reset``
    draws for that seed) is held out (``heldout=True``) or not."""
    g, seeds, s = get_game(game), [], start
    while len(seeds) < n:
        if is_heldout(game, g.sample(seeding.np_random(s)[0])) == heldout:
            seeds.append(s)
        s += 1
    return seeds


TRANSLATE_SEED: int = 11
"""Joins ``(seed, game)`` in the generator that draws the moved copies' shifts."""
RECOVER_SEED: int = 12
"""Joins ``(seed, game)`` in the generator that draws the recovery episodes' mistakes."""


def demonstrations(
    game: int,
    n: int,
    *,
    action_type: str,
    seed: int,
    policy: MissionPolicy,
    mirror: bool = False,
    transpose: bool = False,
    rename: bool = False,
    every_renaming: bool = False,
    translations: int = 1,
    recover: bool = False,
    corner_mistakes: tuple[str, ...] = ("corner",),
    dart_noise_std: float | None = None,
    dart_keep_shortening: bool = False,
    swap: bool = False,
    data_dir: str | None = None,
) -> Episodes:
    """``n`` noisy-expert demonstrations of ``game`` whose missions are not held out: the
    first ``n`` such of ``expert_dataset`` drawn from layout seed ``seed * DEMO_SEED_STRIDE``
    (its layout ``i`` has seed ``+ i``; ``n * 8 // 5`` are drawn, enough for the 20%
    held out; cached in ``data_dir``, default ``visgail.paths.DATA``); with ``mirror``,
    each with its three mirror images (``visgail.learn.augment.mirror_augment``): ``4 n``
    episodes; with ``transpose`` too, its images under all 8 symmetries: ``8 n``. With
    ``rename`` (games in ``visgail.learn.augment.RENAMEABLE_GAMES``, else ignored), each of
    those episodes under every renaming of its goals that keeps its mission out of
    ``HELDOUT`` (``visgail.learn.augment.rename_goals``; 5 of the 6 for Game 2), grouped
    (``Episodes.groups``): an epoch of ``train_bc`` shows one renaming of each, drawn anew,
    so the epoch's size stays and each layout is seen with several orders; with
    ``every_renaming`` too, ungrouped: an epoch shows every renaming of each (5x the game's
    episodes). With ``translations`` ``k > 1`` (games in
    ``visgail.learn.translate.TRANSLATABLE_GAMES``, discrete moves without DART), every
    demonstration also in ``k - 1`` copies moved across the grid (``translate``, each copy's
    shifts drawn anew from ``(seed, game, TRANSLATE_SEED)``), each copy then augmented as
    the original; each episode and its ``k - 1`` moved versions form a group (with one
    renaming drawn, its renamings too), so an epoch shows one of them and costs the same.
    With ``recover`` (games in ``visgail.learn.recovery.RECOVERABLE_GAMES``, else ignored;
    discrete moves without DART), one more version of each: the trajectory with a mistake and its
    repair (``recoveries``, drawn from ``(seed, game, RECOVER_SEED)``: Game 2 a detour to a goal
    out of turn and the walk back, Game 4 a walk to the wrong corner and on to the far one (or with
    ``corner_mistakes`` naming ``"goal0"``, on to Goal0 and back to the far one); the
    mistake shown, not trained), grouped with the others the same way.
    With ``dart_noise_std``, DART demonstrations: the expert rolled out with that
    noise and labelled with its noise-free moves (``generate_dataset(clean_labels=True)``),
    with ``dart_keep_shortening`` only where its own move did not bring it nearer its target
    (``generate_dataset(keep_shortening=True)``, discrete moves).
    With ``swap`` (games in ``visgail.learn.augment.CUE_SWAPS``, else ignored), each episode
    also with its cue swapped (``swap_cues``: Game 3's indicator and goals, Game 9's tile
    types), ungrouped: twice the game's episodes."""
    if every_renaming and not rename:
        raise ValueError("every_renaming=True needs rename=True: there are no renamings to show")
    if isinstance(translations, bool) or not isinstance(translations, int) or translations < 1:
        raise ValueError(f"translations must be an integer >= 1, got {translations!r}")
    symmetry_count(mirror=mirror, transpose=transpose)  # refuses transpose without mirror
    start = seed * DEMO_SEED_STRIDE
    draw = n if game not in HELDOUT else n * 8 // 5
    dart = {} if dart_noise_std is None else dict(noise_std=float(dart_noise_std), clean_labels=True)
    dart |= dict(keep_shortening=True) if dart_keep_shortening else {}  # without DART: generate_dataset refuses
    ds = expert_dataset(
        game, draw, obs_type="image", action_type=action_type, seed=start, directory=data_dir, progress=False, **dart
    )
    g = get_game(game)
    layouts = [g.sample(seeding.np_random(start + i)[0]) for i in range(draw)]
    keep = [i for i in range(draw) if not is_heldout(game, layouts[i])][:n]
    if len(keep) < n:
        raise RuntimeError(f"game {game}: only {len(keep)} of {draw} demonstrations are not held out, need {n}")
    augment = dict(mirror=mirror, transpose=transpose, rename=rename and game in RENAMEABLE_GAMES,
                   every_renaming=every_renaming, swap=swap and game in CUE_SWAPS)  # fmt: skip
    recover = recover and game in RECOVERABLE_GAMES
    if translations == 1 and not recover:
        return _augmented(ds, game, layouts, keep, policy, **augment)
    rng = np.random.default_rng([seed, game, TRANSLATE_SEED])
    sources = [(ds, None)] + [(translate(ds, layouts, rng), None) for _ in range(translations - 1)]
    if recover:
        sources.append(recoveries(ds, layouts, np.random.default_rng([seed, game, RECOVER_SEED]),
                                  corner_mistakes=corner_mistakes))  # fmt: skip
    versions = [_augmented(d, game, layouts, keep, policy, trained=m, **augment) for d, m in sources]
    own = [np.arange(len(v)) if v.groups is None else v.groups for v in versions]  # the same in every version
    return Episodes.concat([replace(v, groups=None) for v in versions], groups=np.concatenate(own))


def _augmented(ds, game: int, layouts: list[Layout], keep: list[int], policy: MissionPolicy, *, mirror: bool,
               transpose: bool, rename: bool, every_renaming: bool, swap: bool,
               trained: np.ndarray | None = None) -> Episodes:  # fmt: skip
    """Trajectories ``keep`` of ``ds`` (drawn from ``layouts``) under ``demonstrations``'
    symmetries, renamings and cue swaps (``rename`` and ``swap`` already limited to the games
    they apply to); ``trained``: per row of ``ds``, whether its action is trained (None: all)."""
    draw = len(layouts)
    if mirror:
        copies = symmetry_count(mirror=mirror, transpose=transpose)
        ds, keep = mirror_augment(ds, transpose=transpose), [k * draw + i for k in range(copies) for i in keep]
        trained = None if trained is None else np.tile(trained, copies)  # the copies follow one another
    if swap:
        return Episodes.concat([Episodes.from_dataset(d, keep, policy, trained) for d in (ds, swap_cues(ds))])
    if not rename:
        return Episodes.from_dataset(ds, keep, policy, trained)
    held, allowed = HELDOUT.get(game, frozenset()), {}
    for i in {j % draw for j in keep}:  # the renamings (goal k -> p[k]) that keep i's order out of held
        order = mission_key(game, layouts[i])
        allowed[i] = [p for p in permutations(range(3)) if tuple(p[k] for k in order) not in held]
    alternatives = min(len(a) for a in allowed.values())
    parts = []
    for r in range(alternatives):  # a mirror image keeps its original's mission and shares its renamings
        renames = [(0, 1, 2)] * ds.n_trajectories
        for j in keep:
            renames[j] = allowed[j % draw][r]
        parts.append(Episodes.from_dataset(rename_goals(ds, renames), keep, policy, trained))
    return Episodes.concat(parts, groups=None if every_renaming else np.tile(np.arange(len(keep)), alternatives))
