"""The all-games study (issue 10, notebook 08): one ``MissionPolicy`` for the 11 games,
trained on 100 demonstrations per game with some missions held out, evaluated per game.

Held-out missions (``HELDOUT``): no demonstration has one, nor any of its mirror or
transposed images; every evaluation reports them apart. Game 8: 20 of the 100 target
cells, two in every row and every column (so every digit is still read in both places in
training); Game 6: 8 of the 36 offsets ``(dx, dy)``, ``(+-1, +-2)`` and ``(+-2, +-1)``;
Game 2: the order Goal2, Goal0, Goal1 (one of six).
``mission_key`` reads a layout's key from its structured fields.

``run_all_games(variant, seed, action_type, budget)`` trains one agent (``VARIANTS``:
the full agent and the three ablations; ``"film"`` also runs the DAgger rounds after
its BC, as a row of its own) and returns per game its success and steps against the
noisy expert on the same layouts.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from itertools import permutations
from pathlib import Path

import numpy as np
import torch
from gymnasium.utils import seeding
from tqdm.auto import tqdm

from visgail.env.constants import ACTION_TYPES, MAX_STEPS, Obj
from visgail.env.datasets import expert_dataset
from visgail.env.games import GAME_CLASSES, Layout, get_game
from visgail.learn.augment import CUE_SWAPS, RENAMEABLE_GAMES, mirror_augment, rename_goals, swap_cues, symmetry_count
from visgail.learn.checkpoint import config_from_dict, load_checkpoint, save_checkpoint
from visgail.learn.evaluate import EVAL_SEED, evaluate, expert_policy
from visgail.learn.mission_bc import Episodes, MissionBCConfig, MissionEnvPolicy, dagger_episodes, train_bc
from visgail.learn.mission_policy import MissionPolicy, MissionPolicyConfig
from visgail.studies.results import choose_budget

ALL_GAMES: tuple[int, ...] = tuple(sorted(GAME_CLASSES))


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
DAGGER_SEED: int = 700_000
"""Seed of the first DAgger layout."""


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
    episodes). With ``dart_noise_std``, DART demonstrations: the expert rolled out with that
    noise and labelled with its noise-free moves (``generate_dataset(clean_labels=True)``),
    with ``dart_keep_shortening`` only where its own move did not bring it nearer its target
    (``generate_dataset(keep_shortening=True)``, discrete moves).
    With ``swap`` (games in ``visgail.learn.augment.CUE_SWAPS``, else ignored), each episode
    also with its cue swapped (``swap_cues``: Game 3's indicator and goals, Game 9's tile
    types), ungrouped: twice the game's episodes."""
    if every_renaming and not rename:
        raise ValueError("every_renaming=True needs rename=True: there are no renamings to show")
    copies = symmetry_count(mirror=mirror, transpose=transpose)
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
    rename = rename and game in RENAMEABLE_GAMES
    if mirror:
        ds, keep = mirror_augment(ds, transpose=transpose), [k * draw + i for k in range(copies) for i in keep]
    if swap and game in CUE_SWAPS:
        return Episodes.concat([Episodes.from_dataset(d, keep, policy) for d in (ds, swap_cues(ds))])
    if not rename:
        return Episodes.from_dataset(ds, keep, policy)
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
        parts.append(Episodes.from_dataset(rename_goals(ds, renames), keep, policy))
    return Episodes.concat(parts, groups=None if every_renaming else np.tile(np.arange(len(keep)), alternatives))


@dataclass(frozen=True)
class AllGamesBudget:
    """Sizes of one ``run_all_games`` run."""

    n_demos: int = 100
    """Demonstrations per game (the paper's count)."""
    n_eval: int = 500
    """Fresh layouts per game (and held-out layouts per game that has some)."""
    eval_max_steps: int = MAX_STEPS
    """Step cap of the evaluation episodes (the paper's 300; the quick budget's is short)."""
    mirror: bool = True
    """Train on every demonstration and its three mirror images (missions mirrored too)."""
    transpose: bool = True
    """With ``mirror``: and on the transposes of all four, every symmetry of the square."""
    rename_goals: bool = False
    """Game 2's demonstrations under renamings of their goals, one drawn per epoch
    (``demonstrations(rename=True)``), so that which goal comes first is learnt from the
    mission, not from the layout."""
    every_renaming: bool = False
    """With ``rename_goals``: every epoch shows each of Game 2's demonstrations under all of
    its renamings (``demonstrations(every_renaming=True)``: 4,000 of Game 2's episodes an
    epoch, not 800), not one drawn per epoch. Game 2's episodes are the longest, so an epoch
    of notebook 08's full budget then holds about 1.9x the states (139,000-141,000, not
    73,000) and costs about twice the CPU time; the README's notebook 08 section has what
    it measured."""
    dart: tuple[str, ...] = ()
    """Action types whose demonstrations are DART's (Laskey et al. 2017): the expert is
    rolled out with noise ``dart_noise_std`` and every state it visits is labelled with its
    noise-free move (``demonstrations(dart_noise_std=...)``), so that BC sees the states
    just off the expert's path and how to get back. The others get the noisy expert's own
    moves (noise ``visgail.env.expert.DEFAULT_NOISE_STD``)."""
    dart_noise_std: float = 0.3
    """The DART rollouts' noise std per action component (the expert's own: 0.1)."""
    dart_games: tuple[int, ...] = ALL_GAMES
    """The games whose demonstrations are DART's for the action types in ``dart``; the
    others keep the noisy expert's own moves (``dart_kwargs``)."""
    dart_keep_shortening: bool = False
    """Discrete DART: a move the noisy expert took that brought it nearer its target keeps
    its label, only the others get the noise-free move (``demonstrations(dart_keep_shortening
    =True)``): labels that agree with the rollout's moves (at noise 0.3, 72-80% of the
    noise-free ones do; kept, 99%: tools/dart_labels.py). Continuous DART keeps its noise-free labels."""
    swap_cues: tuple[str, ...] = ()
    """Action types whose Games 3 and 9 are also shown with their cue swapped
    (``demonstrations(swap=True)``): every demonstration again with the other indicator
    colour and the goals exchanged (Game 3), or the tile types and the mission's word
    exchanged (Game 9), with the same moves, so that the cue is the only difference."""
    bc: MissionBCConfig = MissionBCConfig()

    def __post_init__(self) -> None:
        symmetry_count(mirror=self.mirror, transpose=self.transpose)
        if self.every_renaming and not self.rename_goals:
            raise ValueError("every_renaming=True needs rename_goals=True: there are no renamings to show")
        if isinstance(self.dart, str) or not set(self.dart) <= set(ACTION_TYPES):
            raise ValueError(f"dart must be a tuple of action types from {list(ACTION_TYPES)}, got {self.dart!r}")
        if isinstance(self.swap_cues, str) or not set(self.swap_cues) <= set(ACTION_TYPES):
            allowed = list(ACTION_TYPES)
            raise ValueError(f"swap_cues must be a tuple of action types from {allowed}, got {self.swap_cues!r}")
        if not (np.isfinite(self.dart_noise_std) and self.dart_noise_std > 0):
            raise ValueError(f"dart_noise_std must be a finite number > 0, got {self.dart_noise_std!r}")
        if isinstance(self.dart_games, (str, int)) or not set(self.dart_games) <= set(ALL_GAMES):
            raise ValueError(f"dart_games must be a tuple of games from {list(ALL_GAMES)}, got {self.dart_games!r}")

    def dart_kwargs(self, game: int, action_type: str) -> dict:
        """``demonstrations``' DART arguments for ``game``'s demonstrations in
        ``action_type``: none where they are the noisy expert's own."""
        if action_type not in self.dart or game not in self.dart_games:
            return {}
        keep = self.dart_keep_shortening and action_type == "discrete"
        return dict(dart_noise_std=self.dart_noise_std, dart_keep_shortening=keep)


BUDGETS: dict[str, AllGamesBudget] = {
    # 8 symmetries at 20 epochs: at 10 the loss was still falling and Games 2 and 4 stayed
    # below 95% (88.2%, 89.6%); a one-seed probe at 20 put every game at >= 95%. 2 DAgger
    # epochs over the larger set. Each demonstrated state is shown 1-3 extra times with
    # probability 0.25 (MissionBCConfig.repeat_states), so the memory cannot count goals by time.
    # Game 2's goals renamed (rename_goals): trained on Game 2 alone (seed 0, 20 epochs, 200
    # fresh layouts) 100% success at 1.92x the expert's steps, from 98.0% at 2.61x. Weights
    # averaged (ema_decay 0.999) against the end point's swings between reruns. Together
    # (2026-12-21, 5 seeds): Game 2 2.42x from 3.21x, Game 4 1.50x from 1.85x, Game 6 1.00x
    # from 1.62x, every game and seed at 98.0% success or more. Then every renaming every
    # epoch (every_renaming) at 16 episodes a step: in a BC-only probe (seeds 0 and 1,
    # 2026-12-21) Game 2 1.33x and 1.51x from 2.29x and 2.52x, the first step on the named
    # goal on 73.5% and 64% of fresh layouts from 36% and 33%, at about twice the CPU time
    # (the README's notebook 08 section). Continuous moves: DART demonstrations (noise 0.3,
    # noise-free labels): in a BC-only probe (seeds 0 and 1, 200 fresh layouts, 2026-12-21)
    # every game at >= 97.5% success, Game 2 at 2.40x and 2.52x (from 10.50x and 10.37x at
    # 65% success), Game 3 at 1.20x and 1.04x (the README's notebook 08 section). Then
    # Games 3 and 9 with their cue swapped too (swap_cues): in a BC-only probe (seeds 2 and 4,
    # 200 fresh layouts, 2026-12-21) Game 3 at 1.29x and 1.30x (from 4.83x and 1.76x on 500),
    # Game 9 at 1.16x and 1.12x (from 5.68x and 1.23x): seed 2 had not learnt to read the
    # colour cues (its teacher-forced NLL on its own Game 9 demonstrations -0.24 nats a step,
    # seed 1's -1.44)
    "full": AllGamesBudget(
        rename_goals=True,
        every_renaming=True,
        dart=("continuous",),
        swap_cues=("continuous",),
        bc=MissionBCConfig(epochs=20, batch_episodes=16, dagger_epochs=2, repeat_states=0.25, ema_decay=0.999),
    ),
    "quick": AllGamesBudget(
        n_demos=5,
        n_eval=8,
        eval_max_steps=20,
        mirror=False,  # the symmetries have tests of their own; here they would triple the time
        transpose=False,
        rename_goals=True,
        every_renaming=True,
        dart=("continuous",),
        swap_cues=("continuous",),
        bc=MissionBCConfig(epochs=1, dagger_rounds=1, dagger_envs=2, dagger_steps=6, dagger_epochs=1, ema_decay=0.9),
    ),
}
BUDGETS["paper"] = BUDGETS["full"]  # the paper fixes no size for this study; notebook 08's "paper"
# profile adds seeds and the continuous runs instead (visgail.budgets.PAPER)

VARIANTS: dict[str, MissionPolicyConfig] = {
    "film": MissionPolicyConfig(),
    "no_memory": MissionPolicyConfig(memory=0),
    "concat": MissionPolicyConfig(conditioning="concat", frame_context=False),
    "image_only": MissionPolicyConfig(conditioning="none", frame_context=False),
}
"""The agent (FiLM + memory) and its ablations; ``"film"`` also gets the DAgger row."""


def _expert_eval(game: int, seeds: tuple[int, ...], action_type: str, seed: int, max_steps: int, cache: dict) -> dict:
    key = (game, seeds, action_type, seed, max_steps)
    if key not in cache:
        kw = dict(obs_type="image", action_type=action_type, seed=list(seeds), max_steps=max_steps)
        cache[key] = evaluate(expert_policy(seed=seed), game, len(seeds), **kw).to_dict()
    return cache[key]


def evaluate_games(
    policy: MissionPolicy,
    games,
    n: int,
    *,
    seed: int,
    action_type: str,
    heldout: bool = False,
    max_steps: int = MAX_STEPS,
    expert_cache: dict | None = None,
) -> dict[str, dict]:
    """Per game (key: the game number as a string), the policy's ``EvalResult.to_dict`` on
    ``n`` fresh layouts (seeds from ``EVAL_SEED`` whose missions are held out if
    ``heldout``, else not; only the games with held-out missions when ``heldout``), with
    ``expert`` (the noisy expert's on the same layouts, kept in ``expert_cache`` if given)
    and ``ratio``: the policy's mean steps over the expert's. Actions are sampled, from
    generators seeded by ``seed``; episodes end at ``max_steps``."""
    cache = {} if expert_cache is None else expert_cache
    out = {}
    for g in games:
        if heldout and g not in HELDOUT:
            continue
        seeds = tuple(layout_seeds(g, n, start=EVAL_SEED, heldout=heldout))
        res = evaluate(MissionEnvPolicy(policy, seed=seed), g, n, obs_type="image", action_type=action_type,
                       seed=list(seeds), max_steps=max_steps).to_dict()  # fmt: skip
        exp = _expert_eval(g, seeds, action_type, seed, max_steps, cache)
        out[str(g)] = {**res, "ratio": res["mean"] / exp["mean"], "expert": exp}
    return out


def run_all_games(
    variant: str,
    seed: int,
    *,
    action_type: str = "discrete",
    budget: str | AllGamesBudget = "full",
    games=ALL_GAMES,
    data_dir: str | None = None,
    save_dir: str | None = None,
    progress: bool = False,
    policy_config: MissionPolicyConfig | None = None,
) -> dict:
    """Train one agent of ``variant`` on every game's demonstrations and evaluate it.

    Returns ``variant``, ``seed``, ``action_type``, ``config`` and ``budget`` (dicts),
    ``bc`` (``evaluate_games`` after BC), ``heldout`` (the same on held-out missions), for
    ``"film"`` also ``dagger`` and ``dagger_heldout`` (after the DAgger rounds) and
    ``expert_queries`` (DAgger's labels; 0 for the others); ``history`` (per epoch) and
    ``cpu_s``. With ``save_dir``, the BC policy's weights go to ``save_dir/bc.pt`` (and
    the DAgger policy's to ``dagger.pt``), readable by ``load_mission_policy``. With
    ``policy_config``, the network is that instead of ``VARIANTS[variant]`` (a probe's
    change, ``tools/probe_all_games.py --set policy.FIELD=VALUE``; ``variant`` still
    decides the DAgger row); notebook 08 leaves it None."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}: choose one of {list(VARIANTS)}")
    if action_type not in ACTION_TYPES:
        raise ValueError(f"unknown action_type {action_type!r}: choose one of {list(ACTION_TYPES)}")
    if policy_config is not None and not isinstance(policy_config, MissionPolicyConfig):
        raise ValueError(f"policy_config must be a MissionPolicyConfig or None, got {type(policy_config).__name__}")
    b = choose_budget(budget, BUDGETS)
    games = tuple(games)
    bad = [g for g in games if g not in GAME_CLASSES]
    if bad or not games:
        raise ValueError(f"unknown games {bad or games!r}: choose a non-empty subset of {list(ALL_GAMES)}")
    start = time.process_time()
    torch.manual_seed(seed)
    rng, gen = np.random.default_rng([seed, 8]), torch.Generator().manual_seed(seed)
    config = VARIANTS[variant] if policy_config is None else policy_config
    policy = MissionPolicy(config, discrete=action_type == "discrete")
    data = Episodes.concat(
        [demonstrations(g, b.n_demos, action_type=action_type, seed=seed, policy=policy, mirror=b.mirror,
                        transpose=b.transpose, rename=b.rename_goals, every_renaming=b.every_renaming,
                        **b.dart_kwargs(g, action_type),
                        swap=action_type in b.swap_cues, data_dir=data_dir) for g in games]
    )  # fmt: skip
    experts: dict = {}
    kw = dict(seed=seed, action_type=action_type, max_steps=b.eval_max_steps, expert_cache=experts)
    opt = torch.optim.Adam(policy.parameters(), lr=b.bc.lr)
    history: list[dict] = []
    dagger = variant == "film"
    total = b.bc.epochs + (b.bc.dagger_rounds * b.bc.dagger_epochs if dagger else 0)
    with tqdm(total=total, desc=f"{variant} {action_type} seed {seed}", unit="epoch", disable=not progress) as bar:
        train_bc(policy, data, b.bc, epochs=b.bc.epochs, opt=opt, rng=rng, history=history, phase="bc", bar=bar)
        _save(policy, config, save_dir, "bc")
        out = {
            "bc": evaluate_games(policy, games, b.n_eval, **kw),
            "heldout": evaluate_games(policy, games, b.n_eval, heldout=True, **kw),
            "expert_queries": 0,
        }
        if dagger:
            demos = len(data.actions)
            for r in range(b.bc.dagger_rounds):
                new = [dagger_episodes(policy, g, b.bc, seed=DAGGER_SEED + 10_000 * r + 1_000 * g + seed, gen=gen,
                                       exclude=lambda lay, g=g: is_heldout(g, lay)) for g in games]  # fmt: skip
                data = Episodes.concat([data, *new])
                train_bc(policy, data, b.bc, epochs=b.bc.dagger_epochs, opt=opt, rng=rng, history=history,
                         phase=f"dagger{r + 1}", bar=bar)  # fmt: skip
            _save(policy, config, save_dir, "dagger")
            out["dagger"] = evaluate_games(policy, games, b.n_eval, **kw)
            out["dagger_heldout"] = evaluate_games(policy, games, b.n_eval, heldout=True, **kw)
            out["expert_queries"] = int(len(data.actions) - demos)
    return {
        "variant": variant,
        "seed": seed,
        "action_type": action_type,
        "config": asdict(config),
        "budget": asdict(b),
        **out,
        "history": history,
        "cpu_s": time.process_time() - start,
    }


def _save(policy: MissionPolicy, config: MissionPolicyConfig, save_dir: str | None, name: str) -> None:
    if save_dir is not None:
        Path(save_dir).mkdir(parents=True, exist_ok=True)
        state = {"state_dict": policy.state_dict(), "discrete": policy.discrete}
        save_checkpoint(Path(save_dir) / f"{name}.pt", kind="mission_policy", state=state, config=config)


LEGACY_CONFIG: dict = {"nearest_gain": 1.0, "frame_context": False}
"""``MissionPolicyConfig`` fields added after weights were first saved, at the values those
weights were trained with (``load_mission_policy`` fills a file's missing fields from it)."""
REMOVED_FIELDS: dict = {"visited_trace": False}
"""``MissionPolicyConfig`` fields since removed, at the only value the network still
builds (files saved with another value cannot be loaded)."""


def load_mission_policy(path: str | Path) -> MissionPolicy:
    """The policy ``run_all_games(..., save_dir=...)`` saved at ``path`` (weights-only
    loading; ``visgail.learn.checkpoint.CheckpointError`` for a foreign or damaged file)."""
    ckpt = load_checkpoint(path, expect_kind="mission_policy")
    config = LEGACY_CONFIG | ckpt.config  # files from before a field were trained without it
    for name, value in REMOVED_FIELDS.items():
        saved = config.pop(name, value)
        if saved != value:
            raise ValueError(f"{path}: saved with {name}={saved!r}, a field removed since: only {name}={value!r} loads")
    policy = MissionPolicy(config_from_dict(MissionPolicyConfig, config), discrete=bool(ckpt.state["discrete"]))
    policy.load_state_dict(ckpt.state["state_dict"])
    return policy.eval()


def all_games_jobs(seeds, *, budget: str, variants=tuple(VARIANTS), action_types=ACTION_TYPES,
                   run_root: str | None = None) -> list[dict]:  # fmt: skip
    """``run_all_games`` keyword sets, one per (variant, action type, seed), weights saved
    under ``run_root/<budget>/<variant>_<action type>/seed<s>`` if ``run_root``."""
    return [
        dict(variant=v, seed=s, action_type=a, budget=budget,
             save_dir=None if run_root is None else str(Path(run_root) / budget / f"{v}_{a}" / f"seed{s}"))
        for v in variants for a in action_types for s in seeds
    ]  # fmt: skip
