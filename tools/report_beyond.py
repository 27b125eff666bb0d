"""The report's section on what lies beyond the paper (notebook 06): seed means with
95% bootstrap intervals, and verdicts that hold only where the intervals are apart."""

from __future__ import annotations

from report_core import (
    GENERALISES_COS,
    Report,
    guarded,
)


def ci(row: dict, digits: int = 2, percent: bool = False) -> str:
    """``mean [lo, hi]`` of a ``visgail.studies.stats`` row (``percent``: rates as %)."""
    k = 100.0 if percent else 1.0
    unit = "%" if percent else ""
    return (
        f"{row['mean'] * k:.{digits}f}{unit} [{row['lo'] * k:.{digits}f}, {row['hi'] * k:.{digits}f}] (n = {row['n']})"
    )


def by_key(rows: list[dict], key: str = "variant") -> dict:
    return {r[key]: r for r in rows}


def compare(a: dict, b: dict, name_a: str, name_b: str, higher_is: str) -> str:
    """Whether ``a``'s mean is above ``b``'s with non-overlapping 95% intervals."""
    if a["lo"] > b["hi"]:
        return f"{name_a} {higher_is} {name_b} (intervals do not overlap)"
    if a["hi"] < b["lo"]:
        return f"{name_b} {higher_is} {name_a} (intervals do not overlap)"
    return f"{name_a} and {name_b} are not separable at {a['n']} seeds (intervals overlap)"


@guarded("Beyond · Why GAIL fails here, and what fixes it (issue 5)", "06_beyond_the_dagger_problem")
def section_06(rep: Report, res: dict) -> None:
    seeds = res["seeds"]
    rep.add(
        "",
        f"Not a claim of the paper: our answer to its open question, every number over {len(seeds)} seeds "
        "with 95% percentile-bootstrap intervals of the seed mean (with 5 seeds these are narrower than exact "
        "95% intervals).",
    )
    rep.add("", "### Reward bias (Game 1 images, GAIL from one BC start per seed)")
    rep.figure("06_reward_ablation.png", "Success and steps per reward form")
    succ, steps = by_key(res["reward_bias"]["ci"]["success_rate"]), by_key(res["reward_bias"]["ci"]["steps"])
    rep.add("", "| Variant | Success | Steps to Goal0 |", "|---|---|---|")
    for name in succ:
        rep.add(f"| {name} | {ci(succ[name], 1, True)} | {ci(steps[name], 1)} |")
    rep.table()
    start, base = succ["BC start"], succ["infogail"]
    rep.row(
        "GAIL with InfoGAIL's reward keeps BC's success",
        "(open question)",
        f"BC start {ci(start, 1, True)}, infogail {ci(base, 1, True)}",
        compare(start, base, "the BC start", "infogail", "succeeds more often than"),
    )
    for name in ("log_d", "infogail+absorbing", "airl"):
        if name in succ:
            rep.row(
                f"{name} against InfoGAIL's reward",
                "(open question)",
                f"{ci(succ[name], 1, True)} vs {ci(base, 1, True)}",
                compare(succ[name], base, name, "infogail", "succeeds more often than"),
            )
    if "infogail+detached" in succ and "infogail+absorbing" in succ:
        rep.row(
            "absorbing states beyond the detached-critic control",
            "(open question)",
            f"{ci(succ['infogail+absorbing'], 1, True)} vs {ci(succ['infogail+detached'], 1, True)}",
            compare(
                succ["infogail+absorbing"],
                succ["infogail+detached"],
                "infogail+absorbing",
                "infogail+detached",
                "succeeds more often than",
            ),
        )

    rep.add("", "### Coverage (Section 4.2's setup, the paper's CNN)")
    rep.figure("06_coverage_quivers.png", "Mean actions per cell after each coverage remedy")
    cs, cst = by_key(res["coverage"]["ci"]["success_rate"]), by_key(res["coverage"]["ci"]["steps"])
    cos = by_key(res["coverage"]["ci"]["cos_unvisited"])
    labels = by_key(res["coverage"]["ci"]["expert_labels"])
    rep.add("", "| Variant | Success | Steps | Cosine on unvisited cells | Expert labels |", "|---|---|---|---|---|")
    for name in cs:
        extra = f"{ci(cos[name], 3)} | {labels[name]['mean']:.0f}" if name in cos else "- | -"
        rep.add(f"| {name} | {ci(cs[name], 1, True)} | {ci(cst[name], 1)} | {extra} |")
    rep.table()
    for name in ("dart", "spawn_anywhere", "dagger"):
        if name in cos:
            ok = cos[name]["lo"] >= GENERALISES_COS
            rep.row(
                f"{name}: acts like the expert on cells the radius-3 expert never visits",
                "(open question)",
                f"mean cosine {ci(cos[name], 3)} (bc: {ci(cos['bc'], 3)})",
                f"{'yes' if ok else 'no'}: threshold {GENERALISES_COS} on the interval's lower end",
            )

    rep.add("", "### What the representation encodes (linear probes, Game 1)")
    rep.figure("06_probes.png", "Probe R² and exact cell read-out per encoder")
    r2a, r2g = by_key(res["probes"]["ci"]["r2_agent"], "encoder"), by_key(res["probes"]["ci"]["r2_goal"], "encoder")
    acc = by_key(res["probes"]["ci"]["cell_acc_agent"], "encoder")
    rep.add("", "| Encoder | R² agent | R² Goal0 | Agent cell exact |", "|---|---|---|---|")
    for name in r2a:
        rep.add(f"| {name} | {ci(r2a[name], 3)} | {ci(r2g[name], 3)} | {ci(acc[name], 3)} |")
    cnn = [n for n in r2a if n.startswith("CNN")]
    if cnn:
        low = min(cnn, key=lambda n: r2a[n]["mean"])
        rep.table()
        rep.row(
            "The paper's CNN keeps the agent's position (linearly decodable)",
            "(open question)",
            f"lowest CNN probe: {low}, R² {ci(r2a[low], 3)}",
            "yes: R² >= 0.9" if r2a[low]["lo"] >= 0.9 else "no: R² < 0.9 somewhere",
        )

    rep.add("", "### The headline target: an image agent from 100 demonstrations, random Game 1 layouts")
    rep.figure("06_target_agent.png", "Steps relative to the expert and success")
    t = res["targets"]
    th = t["thresholds"]
    rep.table()
    for a, g in t["game1"].items():
        met = g["ratio"]["mean"] <= th["ratio"] and g["success_rate"]["mean"] >= th["success"]
        labels_row = by_key(res["target"]["ci"]["expert_labels"], "action_type")[a]
        rep.row(
            f"Game 1, {a}: <= {th['ratio']}x the expert's steps at >= {th['success']:.0%} success",
            "(our target)",
            f"ratio {ci(g['ratio'], 3)}, success {ci(g['success_rate'], 1, True)}, "
            f"{labels_row['mean']:.0f} expert labels (100 demonstrations + DAgger)",
            f"{'met' if met else 'not met'} on the seed mean; met on {g['seeds_met']} of {g['n_seeds']} seeds",
        )

    rep.add("", "### One network for all 11 games")
    rep.figure("06_multitask.png", "Success per game")
    mt_s = {r["game"]: r for r in res["multitask"]["ci"]["success_rate"] if r["variant"] == "multi-task agent"}
    mt_t = {r["game"]: r for r in res["multitask"]["ci"]["steps"] if r["variant"] == "multi-task agent"}
    ex_t = {r["game"]: r for r in res["multitask"]["ci"]["steps"] if r["variant"] == "expert"}
    rep.add("", "| Game | Success | Steps | Expert steps |", "|---|---|---|---|")
    for g in sorted(mt_s):
        rep.add(f"| {g} | {ci(mt_s[g], 1, True)} | {ci(mt_t[g], 1)} | {ci(ex_t[g], 1)} |")
    rep.table()
    short = [g for g in sorted(mt_s) if g not in t["games_at_95"]]
    rep.row(
        f"At least {th['per_game_success']:.0%} success on each of the 11 games",
        "(our target)",
        f"{len(t['games_at_95'])} of {len(mt_s)} games" + (f"; short: games {short}" if short else ""),
        "met" if not short else "not met",
    )
