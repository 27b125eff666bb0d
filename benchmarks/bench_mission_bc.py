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
``BUDGETS["full"].bc`` (8 episodes a batch, 32-step truncation, ``repeat_states`` 0.25), one
torch thread (notebook 08's workers run one each). Times are this process's CPU time, so
other processes on a shared machine slow them less than the wall clock. Writes
``benchmarks/results/mission_bc.json``.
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


def measure(demos: int, blocks: int, block: int, seed: int = 0) -> dict:
    """``blocks`` alternating pairs of ``block`` batches each way; medians of ms per batch."""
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
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--demos", type=int, default=100, help="demonstrations per game (notebook 08: 100)")
    p.add_argument("--blocks", type=int, default=3, help="alternating pairs of timed blocks")
    p.add_argument("--block", type=int, default=100, help="batches (Adam steps on 8 episodes) per block")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = p.parse_args(argv)
    for name in ("demos", "blocks", "block"):
        if getattr(args, name) < 1:
            p.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    r = measure(args.demos, args.blocks, args.block)
    f = r["frames_through_network_per_batch"]
    print(
        f"notebook 08 BC, 1 thread: {r['ms_per_batch_once']:.1f} ms a batch with each state through the network "
        f"once ({f['once']:.0f} frames), {r['ms_per_batch_framewise']:.1f} ms once per showing ({f['framewise']:.0f}"
        f" frames): {r['speedup']:.2f}x; {r['batches_per_epoch']} batches an epoch; load {r['load_1min']:.1f}"
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(args.out, "w") as f:
        f.write(json.dumps(r, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
