"""The report's section on adversarial imitation at real budgets (notebook 07): the targets
of issue 9 over seeds with 95% bootstrap intervals, the one-seed comparisons beside them, and
notebook 06's small-budget verdicts restated."""

from __future__ import annotations

from report_beyond import ci
from report_core import Report, guarded


@guarded(
    "Beyond · Adversarial imitation at real budgets, no expert queries (issue 9)", "07_adversarial_imitation_at_scale"
)
def section_07(rep: Report, res: dict) -> None:
    seeds, th = res["seeds"], res["thresholds"]
    rep.add(
        "",
        f"Not a claim of the paper. Game 1 on random layouts, 100 demonstrations recorded once and no expert call "
        f"after that; {res['n_eval']} fresh layouts per seed; {len(seeds)} seeds for `log D` from a BC start "
        f"({res.get('headline_env_steps_per_run', res['env_steps_per_run']):,} policy env-steps a run), one seed "
        f"(seed 0, discrete) for every comparison ({res['env_steps_per_run']:,} a run).",
    )
    rep.figure("07_budget_curves.png", f"Success and steps against policy env-steps, {len(seeds)} seeds")
    rep.add("", "| Action type | Agent | Ratio to the expert | Success | Seeds at target |", "|---|---|---|---|---|")
    recurrent = res["recurrent_bc"]
    for a in ("discrete", "continuous"):
        t = recurrent["training"][a] if "training" in recurrent else recurrent  # one setting before 2026-12-23
        agent = f"{recurrent['agent']}, {t['epochs']} epochs, {t['lr_schedule']} learning rate"
        if t.get("restarts", 1) > 1:  # results written before 2026-12-23 have no restarts
            agent += f", best of {t['restarts']} initialisations"
        rows = [r for r in res["headline"]["rows"] if r["action_type"] == a]
        mine = [r for r in recurrent["rows"] if r["action_type"] == a]
        for name, group, rk, sk in (
            ("BC start", rows, "bc_ratio", "bc_success"),
            ("log D GAIL from the BC start", rows, "ratio", "success"),
            (agent, mine, "ratio", "success"),
        ):
            rs, ss = [r[rk] for r in group], [r[sk] for r in group]
            at = sum(x <= th["ratio"] and y >= th["success"] for x, y in zip(rs, ss))
            rep.add(
                f"| {a} | {name} | {min(rs):.3f}-{max(rs):.3f} (mean {sum(rs) / len(rs):.3f}) | "
                f"{min(ss):.1%}-{max(ss):.1%} | {at} of {len(group)} |"
            )
    rep.table()
    for a, t in res["target"].items():
        rep.row(
            f"Game 1, {a}: <= {th['ratio']}x the expert's steps at >= {th['success']:.0%} success on every seed, "
            "no expert queries",
            "(our target)",
            f"{t['agent']}: ratio {ci(t['ratio'], 3)}, success {ci(t['success'], 1, True)}, "
            f"expert queries {t['expert_queries']['mean']:.0f}",
            f"{'met' if t['met'] else 'not met'}: {t['seeds_met']} of {len(t['ratio']['values'])} seeds",
        )
    for a, best in res["beats_bc_start"].items():
        for b in best.get("candidates", {best["variant"]: best}).values():  # older files: the headline only
            seeds = f", {len(b['seeds'])} seeds" if "seeds" in b else ""
            rep.row(
                f"Game 1, {a}: an adversarial learner's success interval above its BC start's ({b['variant']})",
                "(our target)",
                f"{b['variant']}{seeds}: {ci(b['success'], 1, True)} vs BC start {ci(b['bc_success'], 1, True)}",
                "met" if b["above"] else "not met (intervals touch or overlap)",
            )
            if "ratio_below" in b:
                rep.row(
                    f"Game 1, {a}: an adversarial learner's step ratio interval below its BC start's ({b['variant']})",
                    "(beside the target)",
                    f"{b['variant']}{seeds}: {ci(b['ratio'], 3)} vs BC start {ci(b['bc_ratio'], 3)}",
                    "yes" if b["ratio_below"] else "no (intervals touch or overlap)",
                )
    rep.figure("07_beats_bc_start.png", "Target 2: each adversarial learner's success against its BC start's")
    rep.add("", "### Comparisons (seed 0, discrete moves)")
    rep.figure("07_comparisons.png", "Success and discriminator accuracy per comparison")
    rep.add("", "| Run | Policy env-steps | Ratio | Success | BC start ratio |", "|---|---|---|---|---|")
    for r in res["comparisons"]["rows"]:
        bc = "-" if r["bc_ratio"] is None else f"{r['bc_ratio']:.3f}"
        steps = r.get("env_steps", res["env_steps_per_run"])
        rep.add(f"| {r['run']} | {steps:,} | {r['ratio']:.3f} | {r['success']:.1%} | {bc} |")
    rep.figure("07_reward_fields.png", "The learned reward over one layout's grid")
    rep.add("", "### Notebook 06's small budget (2,560 steps a run) beside this one")
    rep.add("", "| Variant | 06: success (5 seeds) | 07: success (seed 0) | 07: ratio (seed 0) |", "|---|---|---|---|")
    for r in res["small_budget_restated"]:
        small = "-" if r["small_budget_success"] is None else ci(r["small_budget_success"], 1, True)
        rep.add(f"| {r['variant']} | {small} | {r['success']:.1%} | {r['ratio']:.3f} |")
