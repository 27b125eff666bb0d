"""Learning parity of ``precision="bf16"`` against float32 on the benchmark's task (issue 12).

    python benchmarks/bf16_parity.py [--seeds 5] [--iterations 10] [--eval-layouts 100] [--workers 2]

Trains ``visgail.studies.precision_parity.PARITY_TASK`` (``bench_train.py``'s model and
rollout on Section 4.2's layouts, the agent within 3 cells of Goal0) once per seed and
precision, scores each run on fresh layouts, and writes per-seed values, 95% bootstrap
intervals and ``overlap`` (whether the fp32 and bf16 success intervals overlap) to
``benchmarks/results/bf16_parity.json``. Each finished run is cached under
``runs/bf16_parity/`` (``visgail.studies.sweep``): an interrupted sweep goes on where it
stopped. ``seconds_ratio`` is bf16 training time over fp32's, on this machine.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import torch

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from visgail import paths  # noqa: E402
from visgail.studies.precision_parity import parity_job, parity_summary  # noqa: E402
from visgail.studies.sweep import run_sweep  # noqa: E402

DEFAULT_OUT = HERE / "results" / "bf16_parity.json"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=5, help="seeds per precision (the issue: at least 5)")
    p.add_argument("--iterations", type=int, default=10, help="GAIL iterations a run (past the 6-round warm-up)")
    p.add_argument("--eval-layouts", type=int, default=100, help="fresh layouts scored per run")
    p.add_argument("--expert-trajectories", type=int, default=100)
    p.add_argument("--workers", type=int, default=2, help="worker processes, one torch thread each")
    p.add_argument("--cache", type=Path, default=Path(paths.ROOT) / "runs" / "bf16_parity")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = p.parse_args(argv)
    if args.seeds < 2:
        p.error(f"--seeds must be at least 2 for an interval, got {args.seeds}")
    jobs = [
        {
            "seed": s,
            "precision": prec,
            "iterations": args.iterations,
            "eval_layouts": args.eval_layouts,
            "expert_trajectories": args.expert_trajectories,
        }
        for s in range(args.seeds)
        for prec in ("fp32", "bf16")
    ]
    torch.set_num_threads(1)  # as in the sweep's workers, so that --workers 1 gives the same numbers
    t0, load0 = time.perf_counter(), os.getloadavg()[0]
    results = run_sweep(parity_job, jobs, cache_dir=args.cache, workers=args.workers, desc="bf16 parity")
    summary = parity_summary(jobs, results)
    out = {
        "settings": {k: v for k, v in vars(args).items() if k not in ("cache", "out")},
        "jobs": [j | {"result": r} for j, r in zip(jobs, results)],
        **summary,
        "wall_s": time.perf_counter() - t0,
        "load_1min": [load0, os.getloadavg()[0]],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    for prec in ("fp32", "bf16"):
        s = summary[prec]["success"]
        print(f"{prec}: success {s['mean']:.3f} [{s['lo']:.3f}, {s['hi']:.3f}] over {s['n']} seeds, "
              f"training {summary[prec]['train_s']:.0f} s")  # fmt: skip
    print(f"intervals overlap: {summary['overlap']}; bf16 / fp32 training time: {summary['seconds_ratio']:.2f}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
