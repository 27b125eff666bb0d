"""Write paper/REPRODUCTION.md from results/*.json: the paper's figures and numbers beside ours.

    python tools/make_report.py [--results DIR] [--figures DIR] [--out FILE]

Every number in the report is read from a notebook's results file; every verdict is
computed here from those numbers with the thresholds below, or, for a claim the paper
makes only in words, is a short text kept beside the computed evidence it rests on. A
results file that is missing gives "not yet run"; one whose layout this script does not
know gives "not recognised" (so a changed notebook cannot silently change a verdict).
Nothing is dated, so the same results give the same bytes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from visgail import paths  # noqa: E402

MEAN_REL_TOL = 0.25
"""A mean within 25% of the paper's counts as reproduced."""
PEAKED_FRAC = 0.9
"""Fig. 5: "sharply peaked" if at least 90% of expert actions lie within 15 deg of the bearing to the goal."""
GENERALISES_COS = 0.5
"""Figs. 6-7: a policy generalises if its mean cosine with the expert on unvisited cells is at least 0.5."""
LEARNED_COS = 0.8
"""Figs. 6-7: a policy has learned the expert's cells if its mean cosine there is at least 0.8."""
SATISFACTORY_SUCCESS = 0.9
"""Section 4.1: an agent is satisfactory if it reaches the goal in at least 90% of layouts."""
NEAR_PERFECT_ACC = 0.9
"""Fig. 3a: a discriminator accuracy of at least 0.9 is "near perfect"."""
SEPARATED = 0.9
"""Fig. 4: expert and policy states are apart if at least 90% of t-SNE neighbours share a group."""
CHANCE_DROP = 0.1
"""Fig. 3b: a healthy GAN discriminator's accuracy falls by at least 0.1 and ends below 0.75."""
AGENTS = ("expert", "random", "bc", "infogail")
NAMES = {"expert": "expert", "random": "uniform random", "bc": "BC", "infogail": "InfoGAIL"}
NOT_RUN = "not yet run"


class Report:
    """Markdown lines and the summary table, filled section by section."""

    def __init__(self, figures: Path, out: Path) -> None:
        self.figures, self.out = figures, out
        self.lines: list[str] = []
        self.summary: list[tuple[str, str, str]] = []
        self.section = ""

    def add(self, *lines: str) -> None:
        self.lines.extend(lines)

    def row(self, item: str, paper: str, ours: str, verdict: str) -> None:
        """A summary-table row and the same row in the current section's table."""
        self.summary.append((self.section, item, verdict))
        self.add(f"| {item} | {paper} | {ours} | {verdict} |")

    def table(self) -> None:
        self.add("", "| Item | Paper | Ours | Verdict |", "|---|---|---|---|")

    def figure(self, name: str, caption: str) -> None:
        path = self.figures / name
        if path.is_file():
            self.add("", f"![{caption}]({Path(os.path.relpath(path, self.out.parent)).as_posix()})")
        else:
            self.add("", f"*{caption}: `{name}` not yet generated.*")


def pm(mean: float, std: float) -> str:
    return f"{mean:.2f} \u00b1 {std:.2f}"


def mean_verdict(ours: float, paper: float, why: str = "", tol: float = MEAN_REL_TOL) -> str:
    """ "reproduced" if ``ours`` is within ``tol`` (relative) of ``paper``, else how far
    off, followed by ``why`` (our reading of the difference)."""
    rel = (ours - paper) / paper
    if abs(rel) <= tol:
        return f"reproduced (mean within {tol:.0%}: {rel:+.0%})"
    return f"differs: our mean is {abs(rel):.0%} {'higher' if rel > 0 else 'lower'}" + (f"; {why}" if why else "")


# Our reading of differences that the numbers alone cannot explain (kept beside them).
WHY_EXPERT = "the paper gives no noise level for its expert (ours: std 0.1) nor how it counts a last partial step"
WHY_RANDOM = (
    "the paper does not say how its random agent moves (ours: uniform in [-1, 1]^2, continuous "
    "positions) nor where its goals lie"
)
WHY_TRAINED = "our training budgets are cut for the CPU (section 4.2 settings) and the agents sample their actions"
WHY_ACC = (
    "the paper does not say how it scores a WGAN critic's accuracy (ours: above or below the midpoint of "
    "the two mean scores), and our critic sees smaller batches (notebook 02 settings)"
)
WHY_INFOGAIL = (
    "InfoGAIL's reward 2 + 0.1 f pays for every step survived, which pushes an agent away from "
    "ending its episode at the goal"
)


def load(results: Path, name: str) -> dict | None:
    path = results / f"{name}.json"
    return json.loads(path.read_text()) if path.is_file() else None


def heading(rep: Report, title: str, notebook: str, res: dict | None) -> bool:
    """The section heading; returns whether the section has results to report."""
    rep.section = title.split(" · ")[0]
    rep.add("", f"## {title}", "", f"Notebook `notebooks/{notebook}.ipynb`, results `results/{notebook}.json`.")
    if res is None:
        rep.add("", f"**{NOT_RUN}**: run `python tools/run_notebook.py {notebook}`.")
        rep.summary.append((rep.section, title.split(" · ")[1], NOT_RUN))
        return False
    if res.get("parameters", {}).get("quick"):
        rep.add("", "**Warning: these results come from a quick-mode run (tiny budgets); they say nothing.**")
    return True


def guarded(title: str, notebook: str) -> Callable:
    """Run a section; a results file of an unknown layout gives "not recognised"."""

    def wrap(fn: Callable[[Report, dict], None]) -> Callable[[Report, Path], None]:
        def section(rep: Report, results: Path) -> None:
            res = load(results, notebook)
            if not heading(rep, title, notebook, res):
                return
            try:
                fn(rep, res)
            except (KeyError, TypeError, IndexError) as err:
                rep.add("", f"**Results file not recognised** (missing {err}); update tools/make_report.py.")
                rep.summary.append((rep.section, title.split(" · ")[1], "not recognised"))

        return section

    return wrap


# -- sections ----------------------------------------------------------------------------
@guarded("3.1 · The games and the renderer (Fig. 1b)", "01_environment_rendering")
def section_01(rep: Report, res: dict) -> None:
    rep.figure("01_game_gallery.png", "Our Fig. 1b: one layout of each game")
    rep.figure("01_expert_rollout.png", "An expert episode")
    n_games = len(res["missions"])
    solved = [r for r in res["expert"] if r["noise_std"] == 0.0]
    all_solved = all(r["success_rate"] == 1.0 for r in solved)
    g1 = next(o for o in res["game1_continuous_steps"]["ours"] if o["noise_std"] > 0)
    paper = res["game1_continuous_steps"]["paper"]
    rep.table()
    rep.row(
        "Fig. 1b: agent as a red disc, Goal0 as a navy square on a 10 x 10 grid",
        "picture",
        "picture above",
        "reproduced: drawn with the same conventions (qualitative)",
    )
    rep.row(
        "Section 3.1: 11 random 10 x 10 games",
        "11 games",
        f"{n_games} games, noiseless expert solves "
        f"{'all' if all_solved else 'not all'} layouts ({solved[0]['n_layouts']} per game)",
        "reproduced" if n_games == 11 and all_solved else "differs",
    )
    rep.row(
        "Expert steps, Game 1 (Section 4.2)",
        pm(paper["mean"], paper["std"]),
        f"{pm(g1['mean'], g1['std'])} (noise std {g1['noise_std']}, n = {g1['n_layouts']})",
        mean_verdict(g1["mean"], paper["mean"], WHY_EXPERT),
    )


@guarded("3.2-3.3 · The image model and its training", "03_image_model_training")
def section_03(rep: Report, res: dict) -> None:
    rep.figure("03_training_curves.png", "Critic and rollouts during training")
    rep.figure("03_evaluation.png", "Steps to the goal on random layouts")
    rep.figure("03_tsne.png", "t-SNE of expert vs policy frames in the image encoder")
    cfg, ev, tr = res["settings"]["gail_config"], res["evaluation"], res["training"]
    built = cfg["obs_type"] == "image" and cfg["shared_encoder"] and cfg["discriminator"] == "wgan"
    rep.table()
    rep.row(
        "Fig. 2: CNN on 53 x 53 frames shared by policy and WGAN critic, TRPO",
        "architecture",
        f"obs {cfg['obs_type']}, shared encoder {cfg['shared_encoder']}, critic {cfg['discriminator']}",
        "implemented as described" if built else "differs",
    )
    rep.row("Critic accuracy at the end of training", "no number", f"{tr['final_disc_acc']:.2f}", "no paper number")
    g, pr = ev["gail"], res["paper"]["steps"]["infogail"]
    rep.row(
        f"Steps, image GAIL without BC warm start (n = {ev['n_layouts']:d})",
        pm(pr["mean"], pr["std"]),
        f"{pm(g['mean'], g['std'])}, success {g['success_rate']:.0%}",
        mean_verdict(g["mean"], pr["mean"], WHY_INFOGAIL) + " (not the paper's warm-started agent: see 4.2)",
    )


@guarded("4.1 · Many-hot input (Figs. 3-4)", "02_manyhot_baseline")
def section_02(rep: Report, res: dict) -> None:
    rep.figure("02_fig3_discriminator.png", "Our Fig. 3: discriminator accuracy and loss, ours vs CartPole")
    rep.figure("02_fig4_tsne.png", "Our Fig. 4: t-SNE of expert vs policy states")
    rep.figure("02_evaluation.png", "Many-hot agents: steps to the goal on random layouts")
    ev, enc, cp = res["evaluation"], res["encoders"], res["cartpole"]
    rep.table()
    for key in ("1_layer", "2_layer"):
        e = ev[f"gail_{key}"]
        ok = e["success_rate"] < SATISFACTORY_SUCCESS
        rep.row(
            f"Section 4.1: {key.replace('_', '-')} encoder gives a poor agent",
            "poor, no number",
            f"{pm(e['mean'], e['std'])} steps, success {e['success_rate']:.0%}",
            "reproduced" if ok else f"differs: success at least {SATISFACTORY_SUCCESS:.0%}",
        )
    acc = enc["2_layer"]["final_disc_acc"]
    rep.row(
        "Fig. 3a: discriminator near perfect (2-layer)",
        "near 1, no number",
        f"{acc:.2f} (final)",
        "reproduced" if acc >= NEAR_PERFECT_ACC else f"differs: below {NEAR_PERFECT_ACC}; {WHY_ACC}",
    )
    fell = cp["early_disc_acc"] - cp["final_disc_acc"] >= CHANCE_DROP and cp["final_disc_acc"] < 0.75
    rep.row(
        "Fig. 3b: CartPole discriminator accuracy falls towards 0.5",
        "falls, no number",
        f"{cp['early_disc_acc']:.2f} -> {cp['final_disc_acc']:.2f}",
        "reproduced" if fell else "differs",
    )
    sep = enc["2_layer"]["tsne"]["agreement_map"]
    rep.row(
        "Fig. 4: expert and policy states apart in the t-SNE",
        "fully apart",
        f"{sep:.2f} same-group neighbours",
        "reproduced"
        if sep >= SEPARATED
        else f"differs: below {SEPARATED}; the paper gives no t-SNE settings, "
        f"and our critic tells the two sets apart less well (final accuracy {acc:.2f})",
    )


@guarded("4.2 · Generalisation (Figs. 5-7)", "04_generalization_quiver")
def section_04(rep: Report, res: dict) -> None:
    rep.figure("04_expert_distribution.png", "Our Fig. 5: the expert's state-action distribution")
    rep.figure("04_quiver_infogail.png", "Our Fig. 6: InfoGAIL's actions over the grid")
    rep.figure("04_quiver_bc.png", "Our Fig. 7: BC's actions over the grid")
    rep.figure("04_infogail_training.png", "InfoGAIL from BC: rollouts and critic per iteration")
    dist, agree, data = res["expert_distribution"], res["agreement"], res["data"]
    rep.add(
        "",
        f"Expert data: {data['n_trajectories']} trajectories, {data['n_states']} states in "
        f"{data['visited_cells']} of 100 cells. Cosines are pooled over "
        f"{res['parameters']['n_field_layouts']} layouts; a random policy scores "
        f"{agree['random']['unvisited']['mean_cos']:+.2f} on unvisited cells.",
    )
    rep.table()
    frac = dist["frac_within_15deg"]
    rep.row(
        "Fig. 5: the expert's state-action distribution is sharply peaked",
        "sketch",
        f"{frac:.0%} of actions within 15 deg of the bearing (median {dist['median_gap_deg']:.1f} deg)",
        "reproduced" if frac >= PEAKED_FRAC else f"differs: below {PEAKED_FRAC:.0%}",
    )
    for key, fig, what in (
        ("infogail", "Fig. 6", f"InfoGAIL after {res['infogail']['iterations']:d} iterations"),
        ("bc", "Fig. 7", "BC"),
    ):
        vis, unv = agree[key]["visited"]["mean_cos"], agree[key]["unvisited"]["mean_cos"]
        learned = "learned the expert's cells" if vis >= LEARNED_COS else "did not fully learn the expert's cells"
        bc_vis = agree["bc"]["visited"]["mean_cos"]
        if key == "infogail" and vis < bc_vis:
            learned += f" (it started from BC's {bc_vis:+.2f} there and lost some of it)"
        verdict = "reproduced: no generalisation" if unv < GENERALISES_COS else "differs: it generalises"
        rep.row(
            f"{fig}: {what} acts about randomly off the expert's cells",
            "no generalisation (picture)",
            f"mean cos {unv:+.2f} unvisited, {vis:+.2f} visited",
            f"{verdict}; {learned}",
        )
    rep.add(
        "",
        "Steps to the goal with Goal0 at (5, 5) (the paper gives no numbers for these layouts):",
        "",
        "| Agent | start within 3 | start anywhere |",
        "|---|---|---|",
    )
    ev = res["evaluation"]
    for name, r in ev["spawn_anywhere"].items():
        near = ev["spawn_within_3"][name]
        rep.add(
            f"| {name} | {pm(near['mean'], near['std'])} ({near['success_rate']:.0%}) | "
            f"{pm(r['mean'], r['std'])} ({r['success_rate']:.0%}) |"
        )
    changed = res["settings"]["differs_from_reference"]
    rep.add(
        "",
        "Settings changed from the paper / InfoGAIL for the CPU budget: "
        + ", ".join(f"{k} {v['ours']} (was {v['reference']})" for k, v in sorted(changed.items()))
        + ".",
    )


@guarded("4.2 · Steps to the goal (the table)", "05_step_count_comparison")
def section_05(rep: Report, res: dict) -> None:
    rep.figure("05_step_distributions.png", "Steps per episode, ours beside the paper's")
    rep.add(
        "",
        f"Our BC and InfoGAIL sample their actions; stds are population stds; layouts from seed "
        f"{res['settings']['layout_seed']}.",
    )
    paper, fixed = res["paper"], res["fixed_goal"]
    rep.add(
        "",
        "The paper does not say on which layouts it measured; the rows give both. Its BC and InfoGAIL "
        "agents, like ours, were trained with Goal0 at (5, 5).",
    )
    rep.table()
    for name in AGENTS:
        ours, fx, pp = res[name], fixed[name], paper[name]
        closer = "fixed-goal" if abs(fx["mean"] - pp["mean"]) < abs(ours["mean"] - pp["mean"]) else "random"
        why = {
            "expert": WHY_EXPERT,
            "random": WHY_RANDOM,
            "bc": WHY_TRAINED,
            "infogail": f"{WHY_TRAINED}; {WHY_INFOGAIL}",
        }[name]
        why_random = why
        if name in ("expert", "random") and fx["mean"] < ours["mean"]:
            why = (
                f"a goal in the middle of the grid is nearer a random start than a random goal is (ours: "
                f"{fx['mean']:.2f} here, {ours['mean']:.2f} on random layouts)"
            )
        if name in ("bc", "infogail") and fx["mean"] < ours["mean"]:
            why_random = (
                f"trained only with Goal0 at (5, 5), it still heads there on random layouts (its mean with "
                f"Goal0 at (5, 5) is {fx['mean']:.2f})"
            )
        rep.row(
            f"{NAMES[name]}, random layouts (n = {ours['n']})",
            pm(pp["mean"], pp["std"]),
            f"{pm(ours['mean'], ours['std'])}, success {ours['success_rate']:.0%}",
            mean_verdict(ours["mean"], pp["mean"], why_random),
        )
        rep.row(
            f"{NAMES[name]}, Goal0 at (5, 5) (n = {fx['n']})",
            pm(pp["mean"], pp["std"]),
            f"{pm(fx['mean'], fx['std'])}, success {fx['success_rate']:.0%}",
            mean_verdict(fx["mean"], pp["mean"], why) + f"; closer to the paper on {closer} layouts",
        )
    p = {n: paper[n]["mean"] for n in AGENTS}
    for label, table in (("random layouts", res), ("Goal0 at (5, 5)", fixed)):
        m = {n: table[n]["mean"] for n in AGENTS}
        worst = m["infogail"] > m["random"]
        rep.row(
            f"InfoGAIL needs more steps than random ({label})",
            f"{p['infogail']:.2f} > {p['random']:.2f}",
            f"{m['infogail']:.2f} vs {m['random']:.2f}",
            "reproduced" if worst else "differs",
        )
        order = m["expert"] < m["bc"] < m["random"]
        broken = "BC needs more steps than random" if m["bc"] >= m["random"] else "BC is faster than the expert"
        rep.row(
            f"expert < BC < random ({label})",
            f"{p['expert']:.2f} < {p['bc']:.2f} < {p['random']:.2f}",
            f"{m['expert']:.2f}, {m['bc']:.2f}, {m['random']:.2f}",
            "reproduced" if order else f"differs: {broken}",
        )
        spread = max(AGENTS, key=lambda n: table[n]["std"])
        paper_spread = max(AGENTS, key=lambda n: paper[n]["std"])
        rep.row(
            f"InfoGAIL has the largest spread ({label})",
            f"largest: {NAMES[paper_spread]} ({paper[paper_spread]['std']:.2f})",
            f"largest: {NAMES[spread]} ({table[spread]['std']:.2f})",
            "reproduced" if spread == "infogail" else "differs",
        )
    within = {
        label: sum(abs(t[n]["mean"] - paper[n]["mean"]) <= MEAN_REL_TOL * paper[n]["mean"] for n in AGENTS)
        for label, t in (("random", res), ("fixed-goal", fixed))
    }
    rep.add(
        "",
        f"Means within {MEAN_REL_TOL:.0%} of the paper's: {within['random']} of {len(AGENTS)} on random "
        f"layouts, {within['fixed-goal']} of {len(AGENTS)} with Goal0 at (5, 5)"
        + (
            " (so the paper's table may well have used the fixed-goal layouts)."
            if within["fixed-goal"] > within["random"]
            else "."
        ),
    )


# -- beyond the paper (issue 5) ------------------------------------------------------------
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


SECTIONS = (section_01, section_03, section_02, section_04, section_05, section_06)


def build_report(results: Path, figures: Path, out: Path) -> str:
    """The report's markdown for the results in ``results`` (figure links relative to ``out``)."""
    rep = Report(figures, out)
    for section in SECTIONS:
        section(rep, results)
    head = [
        "# Reproduction report",
        "",
        "Generated by `tools/make_report.py` from `results/*.json`; do not edit by hand. Verdict rules: a mean "
        f"within {MEAN_REL_TOL:.0%} of the paper's is reproduced; Fig. 5 is sharply peaked if at least "
        f"{PEAKED_FRAC:.0%} of expert actions lie within 15 deg of the bearing to the goal; a policy generalises "
        f"(Figs. 6-7) if its mean cosine with the expert on cells the expert never visits is at least "
        f"{GENERALISES_COS}; the other thresholds are stated in the script. Qualitative claims carry a short "
        "text beside the evidence.",
        "",
        "## Summary",
        "",
        "| Section | Item | Verdict |",
        "|---|---|---|",
        *(f"| {section} | {item} | {verdict} |" for section, item, verdict in rep.summary),
    ]
    return "\n".join(head + rep.lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", type=Path, default=paths.RESULTS, help="folder of the notebooks' JSON files")
    parser.add_argument("--figures", type=Path, default=paths.FIGURES, help="folder of the figures to embed")
    parser.add_argument("--out", type=Path, default=paths.PAPER / "REPRODUCTION.md", help="report to write")
    args = parser.parse_args(argv)
    text = build_report(args.results, args.figures, args.out)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(f".{args.out.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, args.out)
    print("wrote", args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
