"""The all-games study (issue 10, notebook 08): one ``MissionPolicy`` for the 11 games,
trained on 100 demonstrations per game with some missions held out, evaluated per game.

The data, the held-out missions among them, are ``visgail.studies.all_games_data``'s.
``run_all_games(variant, seed, action_type, budget)`` trains one agent (``VARIANTS``:
the full agent and the three ablations; ``"film"`` also runs the DAgger rounds after
its BC, as a row of its own) and returns per game its success and steps against the
noisy expert on the same layouts.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from visgail.env.constants import ACTION_TYPES, MAX_STEPS
from visgail.env.games import GAME_CLASSES
from visgail.learn.augment import symmetry_count
from visgail.learn.bc_restarts import fit_bc
from visgail.learn.checkpoint import config_from_dict, load_checkpoint, save_checkpoint
from visgail.learn.evaluate import EVAL_SEED, evaluate, expert_policy
from visgail.learn.mission_bc import Episodes, MissionBCConfig, train_bc
from visgail.learn.mission_env import MissionEnvPolicy, dagger_episodes
from visgail.learn.mission_policy import MissionPolicy, MissionPolicyConfig
from visgail.learn.recovery import RECOVERABLE_GAMES, check_corner_mistakes
from visgail.learn.translate import TRANSLATABLE_GAMES
from visgail.studies.all_games_data import HELDOUT, demonstrations, is_heldout, layout_seeds
from visgail.studies.results import choose_budget

ALL_GAMES: tuple[int, ...] = tuple(sorted(GAME_CLASSES))


DAGGER_SEED: int = 700_000
"""Seed of the first DAgger layout."""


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
    translate: tuple[str, ...] = ()
    """Action types (discrete only: the copies replay the moves taken) whose demonstrations
    of ``translate_games`` are also shown moved across the grid: ``translations - 1`` moved
    copies of each (``demonstrations(translations=...)``, ``visgail.learn.translate``), one
    version of each drawn per epoch, so an epoch costs the same."""
    translate_games: tuple[int, ...] = (2,)
    """With ``translate``: the games moved (a subset of ``TRANSLATABLE_GAMES``)."""
    translations: int = 8
    """With ``translate``: the versions of each demonstration, itself included."""
    recover: tuple[str, ...] = ()
    """Action types (discrete only) whose demonstrations of ``recover_games`` also come in a
    version with a mistake and its repair (``demonstrations(recover=True)``,
    ``visgail.learn.recovery``: Game 2 a detour to a goal out of turn and the walk back, Game 4
    a walk to the wrong corner and on to the far one), one version of each drawn per epoch."""
    recover_games: tuple[int, ...] = (2,)
    """With ``recover``: the games given recovery versions (a subset of ``RECOVERABLE_GAMES``)."""
    corner_mistakes: tuple[str, ...] = ("corner",)
    """With Game 4 in ``recover_games``: its mistakes, one drawn per red trajectory
    (``visgail.learn.recovery.CORNER_MISTAKES``: ``"corner"``, a wrong corner and on to the far
    one; ``"goal0"``, a wrong corner and Goal0, then back to the far one)."""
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
        if isinstance(self.translate, str) or not set(self.translate) <= {"discrete"}:
            raise ValueError(f"translate must be () or ('discrete',), got {self.translate!r}")
        if isinstance(self.translate_games, (str, int)) or not set(self.translate_games) <= set(TRANSLATABLE_GAMES):
            allowed = list(TRANSLATABLE_GAMES)
            raise ValueError(f"translate_games must be a tuple of games from {allowed}, got {self.translate_games!r}")
        if isinstance(self.recover, str) or not set(self.recover) <= {"discrete"}:
            raise ValueError(f"recover must be () or ('discrete',), got {self.recover!r}")
        if isinstance(self.recover_games, (str, int)) or not set(self.recover_games) <= set(RECOVERABLE_GAMES):
            allowed = list(RECOVERABLE_GAMES)
            raise ValueError(f"recover_games must be a tuple of games from {allowed}, got {self.recover_games!r}")
        check_corner_mistakes(self.corner_mistakes)
        if isinstance(self.translations, bool) or not isinstance(self.translations, int) or self.translations < 1:
            raise ValueError(f"translations must be an integer >= 1, got {self.translations!r}")

    def versions(self, game: int, action_type: str) -> int:
        """``demonstrations``' ``translations`` for ``game`` in ``action_type``: 1 (no moved
        copies) unless ``translate`` names it."""
        return self.translations if action_type in self.translate and game in self.translate_games else 1

    def recovers(self, game: int, action_type: str) -> bool:
        """``demonstrations``' ``recover`` for ``game`` in ``action_type``: whether ``recover``
        names the action type and ``recover_games`` the game."""
        return action_type in self.recover and game in self.recover_games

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
    ``expert_queries`` (DAgger's labels; 0 for the others); ``history`` (per epoch: the
    chosen initialisation's) and ``cpu_s``; with ``budget.bc.restarts`` > 1 BC is
    ``visgail.learn.bc_restarts.fit_bc``'s and ``restarts`` holds its ``chosen`` and ``losses``.
    With ``save_dir``, the BC policy's weights go to ``save_dir/bc.pt`` (and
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
    make = lambda: MissionPolicy(config, discrete=action_type == "discrete")  # noqa: E731
    policy = make()  # the data's policy and (one initialisation) the one trained
    data = Episodes.concat(
        [demonstrations(g, b.n_demos, action_type=action_type, seed=seed, policy=policy, mirror=b.mirror,
                        transpose=b.transpose, rename=b.rename_goals, every_renaming=b.every_renaming,
                        translations=b.versions(g, action_type), recover=b.recovers(g, action_type),
                        corner_mistakes=b.corner_mistakes,
                        **b.dart_kwargs(g, action_type),
                        swap=action_type in b.swap_cues, data_dir=data_dir) for g in games]
    )  # fmt: skip
    experts: dict = {}
    kw = dict(seed=seed, action_type=action_type, max_steps=b.eval_max_steps, expert_cache=experts)
    opt = b.bc.optimizer(policy)
    history: list[dict] = []
    dagger = variant == "film"
    tried = (b.bc.restarts - 1) * b.bc.restart_epochs if b.bc.restarts > 1 else 0
    total = tried + b.bc.epochs + (b.bc.dagger_rounds * b.bc.dagger_epochs if dagger else 0)
    with tqdm(total=total, desc=f"{variant} {action_type} seed {seed}", unit="epoch", disable=not progress) as bar:
        if b.bc.restarts > 1:  # the best of several initialisations (one: the lines below, as before)
            fit = fit_bc(make, data, b.bc, seed=seed, history=history, bar=bar)
            policy, opt, rng = fit.policy, fit.opt, fit.rng
            restarts = {"restarts": {"chosen": fit.chosen, "losses": fit.restart_losses}}
        else:
            restarts = {}
            train_bc(policy, data, b.bc, epochs=b.bc.epochs, opt=opt, rng=rng, history=history, phase="bc", bar=bar)
        _save(policy, config, save_dir, "bc")
        out = {
            "bc": evaluate_games(policy, games, b.n_eval, **kw),
            "heldout": evaluate_games(policy, games, b.n_eval, heldout=True, **kw),
            "expert_queries": 0,
            **restarts,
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
