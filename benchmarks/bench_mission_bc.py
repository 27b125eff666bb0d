"""Notebook 08's BC step with repeated states: each state through the network once, or once per showing.

With ``MissionBCConfig.repeat_states`` (notebook 08's budget: 0.25), a batch shows some
demonstrated states 1 to 3 extra times. ``Episodes.batch`` stores each state once and
``MissionPolicy.unroll(..., steps=...)`` runs the per-frame layers (cells, FiLM, score maps,
summaries) once per state; only the memory GRU steps through the copies. This script
times that against the same batches shown frame by frame (each step's frame gathered
beforehand, ``EpisodeBatch.steps=None``: what training cost before 2026-12-21), in
alternating blocks of Adam steps in one process, and prints the ratio.

Setting: notebook 08's agent (``VARIANTS["film"]``, discrete actions), one seed's training
set (``--demos`` demonstrations of each of the 11 games, 8 symmetries each), notebook 08's
``BUDGETS["full"].bc`` (16 episodes a batch since run d, 32-step truncation, ``repeat_states``
0.25), one torch thread (notebook 08's workers run one each). Times are this process's CPU
time, so other processes on a shared machine slow them less than the wall clock. Writes
``benchmarks/results/mission_bc.json``.

With ``--profile N``, ``N`` more batches (stored once) run under ``torch.profiler`` and the
script prints where their CPU time goes: the operators (forward and backward) by self time,
each with the trailing shape of its largest input (all but the batch dimension), and the same
time summed by that shape alone, which names the tensor family
(``(4, 16, 100)``: the nearest-instance summaries' anchors x maps x cells; ``(16, 100)``: the
score maps; ``(100, 32)``: the per-cell features). The JSON then holds ``profile``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from visgail.atomic import atomic_write
from visgail.learn.mission_bc import EpisodeBatch, Episodes, _batches, episode_loss
from visgail.learn.mission_policy import MissionPolicy, distinct_states
from visgail.studies.all_games import ALL_GAMES, BUDGETS, VARIANTS
from visgail.studies.all_games_data import demonstrations

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "results" / "mission_bc.json"


def stored_frames(batch: EpisodeBatch) -> int:
    """Frames ``batch`` sends through the per-frame layers when stored once."""
    if batch.steps is None:
        return int(batch.mask.numel())
    return len(distinct_states(batch.steps, batch.cells.shape[1])[0])


def measure(demos: int, blocks: int, block: int, seed: int = 0, profile: int = 0) -> dict:
    """``blocks`` alternating pairs of ``block`` batches each way; medians of ms per batch;
    with ``profile`` > 0 also ``"profile"``: ``profile_batches`` of that many more batches."""
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    bc = BUDGETS["full"].bc
    policy = MissionPolicy(VARIANTS["film"], discrete=True)
    data = Episodes.concat(
        [demonstrations(g, demos, action_type="discrete", seed=seed, policy=policy, mirror=True, transpose=True)
         for g in ALL_GAMES]
    )  # fmt: skip
    rng = np.random.default_rng(seed)
    order = _batches(data.lengths, bc.batch_episodes, rng)
    batches = [data.batch(order[i % len(order)], repeat=bc.repeat_states, rng=rng) for i in range(block)]
    opt = torch.optim.Adam(policy.parameters(), lr=bc.lr)
    ways = {"once": lambda b: b, "framewise": EpisodeBatch.framewise}
    times: dict[str, list[float]] = {w: [] for w in ways}
    for b in batches[:4]:  # warm-up: allocator and autograd
        episode_loss(policy, b, bc.tbptt, opt)
    for _ in range(blocks):
        for way, view in ways.items():
            views = [view(b) for b in batches]
            start = time.process_time()
            for b in views:
                episode_loss(policy, b, bc.tbptt, opt)
            times[way].append((time.process_time() - start) / block * 1e3)
    shown = sum(int(b.mask.numel()) for b in batches) / block
    stored = sum(stored_frames(b) for b in batches) / block
    once, each = statistics.median(times["once"]), statistics.median(times["framewise"])
    extra = {}
    if profile:
        more = [data.batch(order[(block + i) % len(order)], repeat=bc.repeat_states, rng=rng) for i in range(profile)]
        extra["profile"] = profile_batches(policy, opt, more, bc.tbptt)
    return {
        "ms_per_batch_once": once,
        "ms_per_batch_framewise": each,
        "speedup": each / once,
        "ms_per_batch": times,
        "frames_through_network_per_batch": {"once": stored, "framewise": shown},
        "batches_per_epoch": len(order),
        "setting": {"demos_per_game": demos, "games": len(ALL_GAMES), "symmetries": 8, "batch_episodes":
                    bc.batch_episodes, "tbptt": bc.tbptt, "repeat_states": bc.repeat_states, "torch_threads": 1},
        "cpu": platform.processor() or platform.machine(),
        "load_1min": os.getloadavg()[0],
        **extra,
    }  # fmt: skip


def _family(shapes: list) -> tuple:
    """The trailing dimensions (all but the first) of the largest of an operator's input shapes."""
    dims = [tuple(x) for x in shapes if isinstance(x, list) and x and all(isinstance(d, int) for d in x)]
    return max(dims, key=lambda d: (int(np.prod(d)), len(d)))[1:] if dims else ()


def profile_batches(policy, opt, batches: list[EpisodeBatch], tbptt: int, top: int = 15) -> dict:
    """Self CPU time of ``batches``' Adam steps under ``torch.profiler``: ``total_ms``, the
    ``top`` rows by operator and tensor family (``_family``) and the ``top`` families, each with
    ``ms`` and ``share`` of the total, largest first."""
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CPU], record_shapes=True) as prof:
        for b in batches:
            episode_loss(policy, b, tbptt, opt)
    rows: dict[tuple, float] = {}  # (operator, family) -> ms
    for e in prof.key_averages(group_by_input_shape=True):
        key = (e.key, _family(e.input_shapes))
        rows[key] = rows.get(key, 0.0) + e.self_cpu_time_total / 1e3
    families: dict[tuple, float] = {}
    for (_, fam), ms in rows.items():
        families[fam] = families.get(fam, 0.0) + ms
    total = sum(rows.values())

    def listed(d: dict, n: int) -> list[dict]:
        items = sorted(d.items(), key=lambda kv: -kv[1])[:n]
        return [{"key": str(k), "ms": v, "share": v / total} for k, v in items]

    return {"batches": len(batches), "total_ms": total, "ops": listed(rows, top), "families": listed(families, top)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--demos", type=int, default=100, help="demonstrations per game (notebook 08: 100)")
    p.add_argument("--blocks", type=int, default=3, help="alternating pairs of timed blocks")
    p.add_argument("--block", type=int, default=100, help="batches (Adam steps on notebook 08's 16 episodes) per block")
    p.add_argument("--profile", type=int, default=0, metavar="N", help="then profile N batches (0: no profile)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = p.parse_args(argv)
    for name in ("demos", "blocks", "block"):
        if getattr(args, name) < 1:
            p.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    if args.profile < 0:
        p.error(f"--profile must be >= 0, got {args.profile}")
    r = measure(args.demos, args.blocks, args.block, profile=args.profile)
    f = r["frames_through_network_per_batch"]
    print(
        f"notebook 08 BC, 1 thread: {r['ms_per_batch_once']:.1f} ms a batch with each state through the network "
        f"once ({f['once']:.0f} frames), {r['ms_per_batch_framewise']:.1f} ms once per showing ({f['framewise']:.0f}"
        f" frames): {r['speedup']:.2f}x; {r['batches_per_epoch']} batches an epoch; load {r['load_1min']:.1f}"
    )
    if "profile" in r:
        prof = r["profile"]
        print(f"profile of {prof['batches']} batches, {prof['total_ms']:.0f} ms of self CPU time:")
        for title, part in (
            ("operators (largest input's shape after the batch)", "ops"),
            ("by tensor family", "families"),
        ):
            print(f"  {title}:")
            for row in prof[part]:
                print(f"    {row['share'] * 100:5.1f}%  {row['ms']:8.1f} ms  {row['key']}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(args.out, "w") as f:
        f.write(json.dumps(r, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
