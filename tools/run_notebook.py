"""Run one notebook headlessly through papermill at its default settings.

    python tools/run_notebook.py 01_environment_rendering [-p quick true] [-p seed 1]
    python tools/run_notebook.py 04_generalization_quiver --budget paper

The executed copy goes to build/notebooks/ (ignored by git); the notebook itself writes
its figures into figures/ and its numbers into results/. ``--budget paper`` sets the
notebook's ``budget`` parameter (``visgail.budgets``): the paper's sizes, written to
figures/paper/, results/paper/ and runs/paper/ (executed copy: build/notebooks/paper/);
a notebook that trains nothing (01) has no such parameter and runs as it is. Prints the
wall time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from visgail import paths  # noqa: E402
from visgail.budgets import BUDGETS, budget_subdir, check_budget  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("name", help="notebook name without .ipynb, e.g. 01_environment_rendering")
    parser.add_argument(
        "-p",
        "--parameter",
        nargs=2,
        action="append",
        default=[],
        metavar=("KEY", "VALUE"),
        help="papermill parameter; VALUE is parsed as JSON when it can be",
    )
    parser.add_argument(
        "--timeout",
        type=int,
        default=None,
        help="per-cell timeout in seconds, a guard against a hung kernel (default: 86400 at the cpu budget, "
        "where notebook 08's one sweep cell holds about 28,200 CPU-s of runs from an empty cache, about 4 hours "
        "on 2 cores and longer beside another notebook; 172800 at the paper budget, whose training cells run "
        "for hours)",
    )
    parser.add_argument(
        "--budget", default="cpu", help=f"budget profile, one of {list(BUDGETS)} (default cpu; see visgail.budgets)"
    )
    args = parser.parse_args(argv)
    try:
        check_budget(args.budget)
    except ValueError as err:
        parser.error(str(err))
    import papermill

    src = paths.NOTEBOOKS / f"{args.name}.ipynb"
    if not src.is_file():
        known = sorted(p.stem for p in paths.NOTEBOOKS.glob("*.ipynb"))
        parser.error(f"no notebook {args.name!r}: choose one of {known}")
    params = {}
    for key, value in args.parameter:
        try:
            params[key] = json.loads(value)
        except json.JSONDecodeError:
            params[key] = value
    if "budget" in papermill.inspect_notebook(str(src)):
        params.setdefault("budget", args.budget)
    elif args.budget != "cpu":
        print(f"{args.name} trains nothing and has no budget parameter: run as it is", flush=True)
    out = paths.BUILD / "notebooks" / budget_subdir(params.get("budget", "cpu")) / src.name
    out.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    papermill.execute_notebook(
        str(src),
        str(out),
        parameters=params,
        kernel_name="python3",
        cwd=str(paths.NOTEBOOKS),
        progress_bar=False,
        execution_timeout=args.timeout or (86400 if params.get("budget", "cpu") == "cpu" else 172800),
        start_timeout=60,
    )
    print(f"{args.name}: {time.perf_counter() - start:.1f} s wall", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
