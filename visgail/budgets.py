"""The two budget profiles every training notebook takes: ``"cpu"`` and ``"paper"``.

``"cpu"`` (the default) is each notebook's own parameters cell: the sizes that fit this
2-core machine, each cut from the paper's with its reason stated in the notebook.
``"paper"`` replaces those sizes by the paper's and InfoGAIL's (``../shared/ANCHORS.md``;
they are also the defaults of ``GAILConfig``, ``WGANConfig``, ``TRPOConfig`` and
``BCConfig``, except the rollout length: ``GAILConfig.n_steps`` is 32): a critic batch of
500, 10 critic steps an iteration after a warm-up of 120, 100, ..., 20 steps over 6
iterations, 1000 BC iterations on batches of 1600 at Adam 1e-4, 150 GAIL iterations for
Section 4.2, and InfoGAIL's rollouts of 10 paths run to the 300-step cap. Notebooks 06-08
go beyond the paper: their ``"paper"`` profile runs the GAIL parts of their studies at
the same InfoGAIL sizes, and otherwise the sizes their issues asked for where the CPU
profile cuts them (07: 1,000,000 policy steps for every run, not only the headline
runs; 08 sets its 5 ablation seeds and continuous moves, the values its CPU profile has
run since 2026-12-21, so that the paper profile keeps them should the CPU one be cut).

A ``"paper"`` run writes to ``figures/paper/``, ``results/paper/`` and ``runs/paper/``
(``visgail.paths.output_dirs``), so the committed CPU results stay as they are.

    >>> budget_parameters("03_image_model_training", "paper")["critic_batch_size"]
    500
    >>> budget_parameters("03_image_model_training", "cpu")
    {}
"""

from __future__ import annotations

from typing import Any

BUDGETS: tuple[str, ...] = ("cpu", "paper")
"""Budget profile names; ``"cpu"`` is the default of every notebook."""

INFOGAIL_ROLLOUT: dict[str, int] = {"num_envs": 10, "n_steps": 300}
"""InfoGAIL collects 10 paths an iteration and runs each to its end, at most 300 steps
(``models.py``). Here: 10 layouts x 300 steps; a layout whose episode ends early starts
another, so a late iteration, whose paths end in a few steps, sees more than 10 episodes
(InfoGAIL would collect 10 short ones), an early one, whose paths run to the cap, the
same 3,000 steps."""

INFOGAIL_CRITIC: dict[str, int] = {"critic_iters": 10, "warmup_iters": 120, "warmup_decrement": 20}
"""InfoGAIL's critic schedule: 120 - 20 i steps in warm-up iteration i, then 10 an iteration."""

PAPER: dict[str, dict[str, Any]] = {
    "02_manyhot_baseline": {
        "iterations": 75,  # the paper's Fig. 4 is taken after 75 iterations
        **INFOGAIL_ROLLOUT,
        "critic_batch_size": 500,
        **INFOGAIL_CRITIC,
    },
    "03_image_model_training": {
        "iterations": 75,  # Fig. 4 again (Section 4.2's 150 is notebook 04's run)
        **INFOGAIL_ROLLOUT,
        "critic_batch_size": 500,
        **INFOGAIL_CRITIC,
        "eval_layouts": 1000,
    },
    "04_generalization_quiver": {
        "bc_epochs": 1000,
        "bc_batch_size": 1600,
        "bc_lr": 1e-4,
        "gail_iterations": 150,
        **INFOGAIL_ROLLOUT,
        "critic_batch": 500,
        **INFOGAIL_CRITIC,
        "warmup_iterations": 6,
        "value_epochs": 5,
        "cg_iters": 10,
        "n_eval": 1000,
    },
    "05_step_count_comparison": {"n_fixed_layouts": 1000},
    "06_beyond_the_dagger_problem": {},
    "07_adversarial_imitation_at_scale": {"yardstick_seeds": 5},
    "08_all_games_from_pixels_and_text": {"n_ablation_seeds": 5, "continuous": True},
}
"""Per notebook, the parameters that ``budget="paper"`` sets (the others keep their
values). Notebooks 06 and 07 also choose their studies' ``"paper"`` budgets
(``study_budget``); 07 runs its many-hot yardstick on 5 seeds there."""


def check_budget(budget: Any) -> str:
    """``budget`` when it names a profile; otherwise a ``ValueError`` listing the choices."""
    if not isinstance(budget, str) or budget not in BUDGETS:
        raise ValueError(f"unknown budget {budget!r}: choose one of {list(BUDGETS)}")
    return budget


def budget_parameters(notebook: str, budget: str, quick: bool = False) -> dict[str, Any]:
    """The parameters ``budget`` sets in ``notebook`` (a name such as
    ``"04_generalization_quiver"``): ``{}`` for ``"cpu"``, ``PAPER[notebook]`` for
    ``"paper"``, and ``{}`` whenever ``quick`` (the tests' tiny sizes win; a quick
    ``"paper"`` run still writes into the ``paper/`` folders). A notebook that trains
    nothing (01) has no entry."""
    check_budget(budget)
    if notebook not in PAPER:
        raise ValueError(f"notebook {notebook!r} has no budget profile: choose one of {list(PAPER)}")
    return {} if budget == "cpu" or quick else dict(PAPER[notebook])


def study_budget(budget: str, quick: bool = False) -> str:
    """The name of a study's budget (``visgail.studies.*`` tables: ``"full"``, ``"paper"``,
    ``"quick"``) for a notebook's ``budget`` profile; ``quick`` wins (the tests' sizes)."""
    check_budget(budget)
    if quick:
        return "quick"
    return {"cpu": "full", "paper": "paper"}[budget]


def budget_subdir(budget: str) -> str:
    """The folder a profile's outputs go into under ``figures/``, ``results/`` and
    ``runs/``: ``""`` (the folders themselves) for ``"cpu"``, ``"paper"`` for ``"paper"``."""
    return "" if check_budget(budget) == "cpu" else budget
