"""The report's machinery: its thresholds, the ``Report`` being filled, and the section
heading and guard every section of ``make_report`` uses."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path

from visgail import paths
from visgail.budgets import budget_subdir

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
        self.results: Path | None = None
        """The results folder being reported (set by ``guarded``)."""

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
WHY_TRAINED_PAPER = "the agents sample their actions (trained at the paper's budget)"
"""WHY_TRAINED for a run at ``budget = "paper"``, whose training sizes are the paper's."""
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


def results_name(results: Path | None, notebook: str) -> str:
    """The results file as the report names it: relative to the repository when it lies
    in it (``results/paper/...`` for a paper-budget report), else ``results/<notebook>.json``."""
    if results is not None:
        try:
            return (Path(results).resolve().relative_to(paths.ROOT) / f"{notebook}.json").as_posix()
        except ValueError:
            pass
    return f"results/{notebook}.json"


def heading(rep: Report, title: str, notebook: str, res: dict | None) -> bool:
    """The section heading; returns whether the section has results to report."""
    rep.section = title.split(" · ")[0]
    rep.add(
        "",
        f"## {title}",
        "",
        f"Notebook `notebooks/{notebook}.ipynb`, results `{results_name(rep.results, notebook)}`.",
    )
    if res is None:
        flag = " --budget paper" if rep.results is not None and Path(rep.results).name == budget_subdir("paper") else ""
        rep.add("", f"**{NOT_RUN}**: run `python tools/run_notebook.py {notebook}{flag}`.")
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
            rep.results = results
            if not heading(rep, title, notebook, res):
                return
            try:
                fn(rep, res)
            except (KeyError, TypeError, IndexError) as err:
                rep.add("", f"**Results file not recognised** (missing {err}); update tools/make_report.py.")
                rep.summary.append((rep.section, title.split(" · ")[1], "not recognised"))

        return section

    return wrap
