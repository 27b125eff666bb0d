"""Notebook 08's agent with some budget or network fields changed: a probe, resumable, per seed.

    python tools/probe_all_games.py --set bc.tbptt=64 --seeds 0 1
        [--variant film] [--action-type discrete] [--budget full] [--games 2 4] [--workers 2] [--out DIR]
        [--data-dir DIR] [--save-weights]

Runs ``visgail.studies.all_games.run_all_games(variant, seed, action_type=..., budget=B)``
for each seed, where ``B`` is ``BUDGETS[--budget]`` with each ``--set`` applied:
``bc.FIELD=VALUE`` sets a ``MissionBCConfig`` field of its ``bc``, ``FIELD=VALUE`` an
``AllGamesBudget`` field; ``policy.FIELD=VALUE`` a ``MissionPolicyConfig`` field of the
variant's network (``run_all_games(..., policy_config=...)``). VALUE is read as JSON
where it parses (``64``, ``0.5``, ``false``, ``["continuous"]``, a list becoming a
tuple), else as a string. Without ``--set`` it is notebook 08's own run of that variant
and seed (the baseline a probe is read against: notebook 08 runs seed ``s`` with
``run_all_games(variant, s, ...)``, so the same code on the same CPU gives the same
numbers). With ``--games``, the agent trains and is evaluated on those games alone
(``run_all_games(..., games=...)``): a cheaper probe of a change aimed at a few games,
read against the same command without the change.

The runs go through ``visgail.studies.sweep.run_sweep`` on ``--workers`` processes (one
torch thread each, as notebook 08's), cached under ``--out`` (default
``runs/probes/all_games``): an interrupted probe resumes, and a finished one prints again
without recomputing. Printed per seed: every game's success and steps over the noisy
expert's after BC (and after DAgger for ``film``), the held-out missions, the final BC
training loss and the run's CPU time. With ``--save-weights`` each run also keeps its
weights (``weights_dir``), and their paths are printed, for ``tools/detours.py`` and
``tools/first_goal.py``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from dataclasses import asdict, fields, replace
from pathlib import Path

from visgail.env.constants import ACTION_TYPES
from visgail.learn.mission_bc import MissionBCConfig
from visgail.learn.mission_policy import MissionPolicyConfig
from visgail.paths import RUNS
from visgail.studies.all_games import ALL_GAMES, BUDGETS, VARIANTS, AllGamesBudget, run_all_games
from visgail.studies.sweep import run_sweep


def parse_value(text: str):
    """``text`` as JSON where it parses (a list as a tuple), else the string itself."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        return text
    return tuple(value) if isinstance(value, list) else value


SCOPES: tuple[str, ...] = ("bc.", "policy.")
"""Prefixes of ``--set`` names: a ``MissionBCConfig`` or a ``MissionPolicyConfig`` field;
no prefix: an ``AllGamesBudget`` field."""


def _scoped(settings: list[str], scope: str) -> dict[str, object]:
    """``{FIELD: VALUE}`` of the settings in ``scope`` (``""``, or one of ``SCOPES``), the
    last one winning; a malformed setting raises a ``ValueError``."""
    out = {}
    for setting in settings:
        name, sep, text = setting.partition("=")
        if not sep or not name:
            raise ValueError(f"--set takes FIELD=VALUE, bc.FIELD=VALUE or policy.FIELD=VALUE, got {setting!r}")
        if next((p for p in SCOPES if name.startswith(p)), "") == scope:
            out[name[len(scope) :]] = parse_value(text)
    return out


def _known(changes: dict[str, object], cls, hint: str = "") -> dict[str, object]:
    """``changes`` if each names a field of dataclass ``cls``, else a ``ValueError`` naming it."""
    allowed = {f.name for f in fields(cls)} - {"bc"}  # AllGamesBudget.bc is set field by field, as bc.FIELD
    for name in changes:
        if name not in allowed:
            raise ValueError(f"unknown {cls.__name__} field {name!r}: choose one of {sorted(allowed)}{hint}")
    return changes


def apply_settings(budget: AllGamesBudget, settings: list[str]) -> AllGamesBudget:
    """``budget`` with each ``"[bc.]FIELD=VALUE"`` of ``settings`` applied (see the module
    docstring; ``policy.`` settings are ``policy_config``'s), all at once, since a dataclass
    checks some fields together; an unknown field or a malformed setting raises a
    ``ValueError`` naming it and the allowed fields, and a bad value the dataclass's own
    ``ValueError``."""
    top = _known(_scoped(settings, ""), AllGamesBudget, ", or bc.<field> or policy.<field>")
    inner = _known(_scoped(settings, "bc."), MissionBCConfig)
    return replace(budget, **top, bc=replace(budget.bc, **inner)) if top or inner else budget


def policy_config(variant: str, settings: list[str]) -> MissionPolicyConfig | None:
    """``VARIANTS[variant]`` with each ``"policy.FIELD=VALUE"`` of ``settings`` applied (at
    once, as ``apply_settings``); None when there is none (the variant's own network).
    Errors as ``apply_settings``'s."""
    changes = _known(_scoped(settings, "policy."), MissionPolicyConfig)
    return replace(VARIANTS[variant], **changes) if changes else None


def probe(
    variant: str,
    seed: int,
    action_type: str,
    base: str,
    settings: list[str],
    data_dir: str | None = None,
    save_dir: str | None = None,
    games: list[int] | None = None,
) -> dict:
    """One probe run (a sweep job: its arguments are its cache key); with ``save_dir``, the
    agent's weights go there as ``run_all_games(save_dir=...)`` writes them; ``games``: the
    games trained and evaluated (None: all 11)."""
    import torch

    torch.set_num_threads(1)
    budget = apply_settings(BUDGETS[base], settings)
    config = policy_config(variant, settings)
    return run_all_games(variant, seed, action_type=action_type, budget=budget, data_dir=data_dir, policy_config=config,
                         save_dir=save_dir, games=ALL_GAMES if games is None else tuple(games))  # fmt: skip


def weights_dir(
    out: Path, variant: str, action_type: str, base: str, settings: list[str], seed: int, games: list[int] | None = None
) -> Path:
    """Where ``--save-weights`` puts one run's ``bc.pt`` (and ``dagger.pt``): under ``out``,
    one folder per variant, action type and set of settings (named by a digest of the
    budget, the settings and ``--games`` if given), one per seed."""
    digest = hashlib.sha256(json.dumps([base, settings] + ([] if games is None else [games])).encode()).hexdigest()[:10]
    return out / "weights" / f"{variant}_{action_type}-{digest}" / f"seed{seed}"


def summary(result: dict) -> str:
    """The lines ``main`` prints for one run."""
    bc_loss = [h["train_loss"] for h in result["history"] if h["phase"] == "bc"][-1]
    head = f"seed {result['seed']}: final BC loss {bc_loss:.3f} nats a step, {result['cpu_s']:.0f} CPU-s"
    if "restarts" in result:
        r = result["restarts"]
        losses = ", ".join(f"{x:.3f}" for x in r["losses"])
        head += f"; initialisation {r['chosen']} of {len(r['losses'])} (tried losses {losses})"
    lines = [head]
    for row in ("bc", "dagger", "heldout", "dagger_heldout"):
        if row in result:
            cells = ", ".join(f"{g} {100 * v['success_rate']:.1f}% {v['ratio']:.2f}x" for g, v in result[row].items())
            lines.append(f"  {row}: {cells}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="[bc.|policy.]FIELD=VALUE",
        help="change a budget field (bc.FIELD: a MissionBCConfig field; policy.FIELD: the network's "
        "MissionPolicyConfig field); repeat for several",
    )
    p.add_argument("--seeds", type=int, nargs="+", default=[0], help="notebook 08's seeds to run (default: 0)")
    p.add_argument("--variant", default="film", help=f"one of {list(VARIANTS)}")
    p.add_argument("--action-type", default="discrete", help=f"one of {list(ACTION_TYPES)}")
    p.add_argument("--budget", default="full", help=f"the budget changed, one of {sorted(BUDGETS)}")
    p.add_argument("--games", type=int, nargs="+", default=None, help=f"train and evaluate on these games alone, "
                   f"of {list(ALL_GAMES)} (default: all)")  # fmt: skip
    p.add_argument("--workers", type=int, default=2, help="processes, one run and one torch thread each")
    p.add_argument("--out", type=Path, default=RUNS / "probes" / "all_games", help="the sweep cache")
    p.add_argument("--data-dir", default=None, help="the expert demonstrations' cache (default: data/)")
    p.add_argument("--save-weights", action="store_true", help="also keep each run's weights under --out/weights/ "
                   "(for tools/detours.py and tools/first_goal.py); keyed apart from the runs without")  # fmt: skip
    args = p.parse_args(argv)
    if args.variant not in VARIANTS:
        p.error(f"unknown --variant {args.variant!r}: choose one of {list(VARIANTS)}")
    if args.action_type not in ACTION_TYPES:
        p.error(f"unknown --action-type {args.action_type!r}: choose one of {list(ACTION_TYPES)}")
    if args.workers < 1:
        p.error(f"--workers must be >= 1, got {args.workers}")
    if args.games is not None and (not args.games or any(g not in ALL_GAMES for g in args.games)):
        p.error(f"unknown --games {args.games}: choose among {list(ALL_GAMES)}")
    if args.budget not in BUDGETS:
        p.error(f"unknown --budget {args.budget!r}: choose one of {sorted(BUDGETS)}")
    try:
        budget = apply_settings(BUDGETS[args.budget], args.settings)
        config = policy_config(args.variant, args.settings)
    except (TypeError, ValueError) as e:
        p.error(str(e))
    data_dir = None if args.data_dir is None else str(Path(args.data_dir).resolve())
    jobs = [dict(variant=args.variant, seed=s, action_type=args.action_type, base=args.budget, settings=args.settings,
                 data_dir=data_dir) | ({} if args.games is None else {"games": args.games})
            for s in args.seeds]  # fmt: skip
    if args.save_weights:
        for job in jobs:
            parts = (args.variant, args.action_type, args.budget, args.settings, job["seed"], args.games)
            where = weights_dir(args.out.resolve(), *parts)
            job["save_dir"] = str(where)
    desc = f"{args.variant} {args.action_type} {' '.join(args.settings) or '(as notebook 08)'}"
    if args.games is not None:
        desc += f" games {' '.join(map(str, args.games))}"
    context = {"budget": asdict(budget)} | ({} if config is None else {"policy": asdict(config)})
    results = run_sweep(probe, jobs, cache_dir=args.out, workers=args.workers, desc=desc, context=context)
    print(desc)
    for job, r in zip(jobs, results):
        print(summary(r))
        if "save_dir" in job:
            print(f"  weights: {Path(job['save_dir']) / 'bc.pt'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
