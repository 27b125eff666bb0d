"""The report's section on one policy for all 11 games from pixels and the mission text
(notebook 08, issue 10): per-game success and steps over seeds with 95% bootstrap intervals,
without and with DAgger, held-out missions, the ablations; the targets' verdicts are
computed here from the per-game seed means."""

from __future__ import annotations

from report_beyond import ci
from report_core import Report, guarded

SUCCESS, RATIO, HELDOUT = 0.95, 1.2, 0.90
"""Issue 10's targets: success on every game, steps relative to the expert on every game,
success on the held-out missions (seed means)."""


def _verdict(games: list[str]) -> str:
    return "met" if not games else f"not met (game{'s' if len(games) > 1 else ''} {', '.join(games)})"


def _moves(action_types) -> str:
    """``("continuous",)`` -> "continuous moves"; two types joined by "and"."""
    return " and ".join(f"{a} moves" for a in action_types)


@guarded("Beyond · All 11 games from pixels and the mission text (issue 10)", "08_all_games_from_pixels_and_text")
def section_08(rep: Report, res: dict) -> None:
    seeds = res["seeds"]
    # per action type, the games in numeric order (JSON holds their numbers as strings: 1, 10, 11, 2, ...)
    tables = {a: {g: t[g] for g in sorted(t, key=int)} for a, t in res["per_game_by_action_type"].items()}
    budget = res["config"]["budget"]
    images = "images under the square's 8 symmetries" if budget.get("transpose") else "mirror images"
    repeat = budget["bc"].get("repeat_states", 0.0)
    paces = (
        f" (each demonstrated state shown 1-3 extra times with probability {repeat:g}, the copies masked out of "
        "the loss, so that the memory sees each episode at varied paces)"
        if repeat
        else ""
    )
    shown = "all of them every epoch" if budget.get("every_renaming") else "one drawn per epoch"
    rename = (
        "; Game 2's under the renamings of its three goals (recoloured in the frames, renamed in the mission, the "
        f"held-out order kept out), {shown}"
        if budget.get("rename_goals")
        else ""
    )
    dart = (
        f"; with {_moves(budget['dart'])} the demonstrations are DART's (the expert "
        f"rolled out at noise std {budget['dart_noise_std']:g}, each visited state labelled with its noise-free move)"
        if budget.get("dart")
        else ""
    )
    swap = (
        f"; with {_moves(budget['swap_cues'])} Games 3 and 9 are also shown with their "
        "cue swapped (the indicator's colour with the two goals, or the tile types with the mission's word)"
        if budget.get("swap_cues")
        else ""
    )
    decay = budget["bc"].get("ema_decay", 0.0)
    average = f", ending at the moving average of the weights (decay {decay:g})" if decay else ""
    rep.add(
        "",
        f"Not a claim of the paper (it trains one image network per game). One recurrent policy reads the frame, "
        f"the mission string and its own memory; {budget['n_demos']} demonstrations per game with their {images} "
        f"(the mission text transformed with them){rename}{dart}{swap}, BC for {budget['bc']['epochs']} epochs at "
        f"{budget['bc']['batch_episodes']} episodes a step{paces}{average}, "
        f"{len(seeds)} seeds, {res['n_eval']} fresh layouts per game and seed, sampled actions.",
    )
    rep.figure("08_per_game.png", "Success and steps relative to the expert per game, without and with DAgger")
    for a, t in tables.items():
        rep.add("", f"**{a}**", "", "| Game | BC success | BC ratio | DAgger success | DAgger ratio |",
                "|---|---|---|---|---|")  # fmt: skip
        for g, e in t.items():
            rep.add(
                f"| {g} | {ci(e['bc']['success'], 1, True)} | {ci(e['bc']['ratio'], 2)} | "
                f"{ci(e['dagger']['success'], 1, True)} | {ci(e['dagger']['ratio'], 2)} |"
            )
    rep.table()
    for a, t in tables.items():
        low = [g for g, e in t.items() if e["bc"]["success"]["mean"] < SUCCESS]
        slow = [g for g, e in t.items() if e["bc"]["ratio"]["mean"] > RATIO]
        held = {g: e["heldout"]["success"] for g, e in t.items() if "heldout" in e}
        worst = min(t.values(), key=lambda e: e["bc"]["success"]["mean"])["bc"]["success"]["mean"]
        rep.row(f"{a}: at least {SUCCESS:.0%} success on each of the 11 games, no DAgger", "(our target)",
                f"{11 - len(low)} of 11 games; lowest game mean {worst:.1%}", _verdict(low))  # fmt: skip
        rep.row(f"{a}: at most {RATIO}x the expert's steps on each game, no DAgger", "(our target)",
                f"{11 - len(slow)} of 11 games", _verdict(slow))  # fmt: skip
        rep.row(
            f"{a}: at least {HELDOUT:.0%} success on the held-out missions",
            "(our target)",
            "; ".join(f"game {g} {ci(r, 1, True)}" for g, r in held.items()),
            _verdict([g for g, r in held.items() if r["mean"] < HELDOUT]),
        )
    rep.figure("08_heldout.png", "Success on the held-out missions")
    rep.add("", f"### Ablations (discrete, BC, seeds {res['ablation_seeds']})")
    rep.figure("08_ablations.png", "Success per game of the agent and its ablations")
    rep.add(
        "",
        "Success and steps relative to the expert (seed means); success alone flatters a policy that tours the "
        "grid until it happens on the target, so read the ratio beside it.",
        "",
        "| Game | " + " | ".join(res["ablations"]) + " |",
        "|---" * (len(res["ablations"]) + 1) + "|",
    )
    for g in tables["discrete"]:
        cells = [f"{v[g]['success']['mean']:.1%}, {v[g]['ratio']['mean']:.2f}x" for v in res["ablations"].values()]
        rep.add(f"| {g} | " + " | ".join(cells) + " |")
    rep.figure("08_gallery.png", "One rollout per game of seed 0's discrete agent")
    if "continuous" in tables:
        rep.figure("08_gallery_continuous.png", "One rollout per game of seed 0's continuous agent")
