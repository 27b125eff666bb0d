"""The report's sections on the paper's own claims (notebooks 01-05)."""

from __future__ import annotations

from report_core import (
    AGENTS,
    CHANCE_DROP,
    GENERALISES_COS,
    LEARNED_COS,
    MEAN_REL_TOL,
    NAMES,
    NEAR_PERFECT_ACC,
    PEAKED_FRAC,
    SATISFACTORY_SUCCESS,
    SEPARATED,
    WHY_ACC,
    WHY_EXPERT,
    WHY_INFOGAIL,
    WHY_RANDOM,
    WHY_TRAINED,
    WHY_TRAINED_PAPER,
    Report,
    guarded,
    load,
    mean_verdict,
    pm,
)

NB_04 = "04_generalization_quiver"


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


@guarded("4.2 · Generalisation (Figs. 5-7)", NB_04)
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
    _generalisation_rows(rep, res, "")
    paper_budget = load(rep.results / "paper", NB_04) if rep.results is not None else None
    if paper_budget is not None and rep.results.name != "paper":
        _generalisation_rows(rep, paper_budget, ", at the paper's budget")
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
    budget = res["parameters"].get("budget", "cpu")
    rep.add(
        "",
        f"Settings changed from the paper / InfoGAIL at the {budget} budget: "
        + (", ".join(f"{k} {v['ours']} (was {v['reference']})" for k, v in sorted(changed.items())) or "none")
        + ".",
    )


def _generalisation_rows(rep: Report, res: dict, where: str) -> None:
    """The Fig. 6 and Fig. 7 verdict rows of one notebook-04 run (``where`` names its budget)."""
    agree = res["agreement"]
    for key, fig, what in (
        ("infogail", "Fig. 6", f"InfoGAIL after {res['infogail']['iterations']:d} iterations"),
        ("bc", "Fig. 7", "BC"),
    ):
        vis, unv = agree[key]["visited"]["mean_cos"], agree[key]["unvisited"]["mean_cos"]
        learned = "learned the expert's cells" if vis >= LEARNED_COS else "did not fully learn the expert's cells"
        bc_vis = agree["bc"]["visited"]["mean_cos"]
        if key == "infogail" and vis < bc_vis:
            learned += f" (it started from BC's {bc_vis:+.2f} there and ended at {vis:+.2f})"
        verdict = "reproduced: no generalisation" if unv < GENERALISES_COS else "differs: it generalises"
        rep.row(
            f"{fig}: {what} acts about randomly off the expert's cells{where}",
            "no generalisation (picture)",
            f"mean cos {unv:+.2f} unvisited, {vis:+.2f} visited",
            f"{verdict}; {learned}",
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
    trained = WHY_TRAINED_PAPER if res["parameters"].get("budget") == "paper" else WHY_TRAINED
    for name in AGENTS:
        ours, fx, pp = res[name], fixed[name], paper[name]
        closer = "fixed-goal" if abs(fx["mean"] - pp["mean"]) < abs(ours["mean"] - pp["mean"]) else "random"
        why = {
            "expert": WHY_EXPERT,
            "random": WHY_RANDOM,
            "bc": trained,
            "infogail": f"{trained}; {WHY_INFOGAIL}",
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
