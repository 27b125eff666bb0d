"""Cost of one GAIL iteration on Game 1 images, against this machine's float32 matmul rate.

Run ``python benchmarks/bench_train.py`` (``--help`` for options). It builds the paper's
model at ``GAILConfig()``'s defaults (10 layouts x 32 steps = 320 frames an iteration,
WGAN critic with a shared CNN, TRPO with Fisher products on a 10% subsample) and 100
expert trajectories of Game 1, then times ``visgail.learn.gail.gail_iteration``:

- iteration 0 once (the critic's warm-up: 120 steps);
- ``--repeats`` post-warm-up iterations (``iteration = 6, 7, ...``: 10 critic steps
  each). Iterations 1-5 are skipped unless ``--full-warmup``: an iteration's cost
  depends on its index only through the critic-step count, and on the weights only
  through the line search's tries, the CG's early exit and how many episodes ended.

Each timed iteration is split into the phases ``gail_iteration`` times (``rollout_s``,
``critic_s``, ``reward_s``, ``policy_s``), the policy phase further into ``values``
(the baseline's forward for GAE), ``trpo`` (``trpo_step``) and ``value_fit``
(``value_step``), by wrapping those functions in ``visgail.learn.gail`` / ``visgail.learn.onpolicy``
for the duration of the run; the wrappers record wall time, this process's CPU time and,
in a second pass, FLOPs.

FLOPs are counted, not estimated: after the timed run the models (weights, optimizer
moments) are restored from a snapshot and the same iteration runs again under
``torch.utils.flop_counter.FlopCounterMode``; every random stream of an iteration is
seeded by ``(seed, iteration)``, so the counted pass performs the same computation
(the script checks that its metrics equal the timed pass's). The counter sees every
matmul and convolution, forward and backward (the Fisher products' ``jvp`` and ``vjp``
included); elementwise ops, optimizer updates and the env are not counted (they are
memory-bound, and the floor is a compute floor). ``analytic`` in the output gives the
per-frame forward FLOPs of each network from its layer shapes, as a cross-check.

The kernel floor (issue 12, ``kernel_floor.py``) prices each layer's FLOPs at the best
forward + backward rate torch reaches for that layer alone on this machine, at any of a few
batch sizes and, for convolutions, in either memory format. Each row gives
``kernel_floor_s``, ``kernel_ratio = iteration_s / kernel_floor_s`` (target 1.5) and, per
layer, its GFLOP, best rate, batch size and format (``kernel_layers``). The layer rates
are measured twice per thread count, after the first timed iteration and after the last,
and the better of the two is kept (``measurements`` in each layer's entry).

The floor is ``FLOPs / rate``, ``rate`` the median of timed 2048x2048 float32 matmuls run
with the same thread count just before each timed iteration (so a busy machine slows
both alike; ``matmul_gflop_s_after`` is one more measurement after the last).
``ratio = iteration_s / floor_s``; the target (issue 3) is 2. On a shared machine also
read ``cpu_s`` (user + system time of this process, all threads), ``ratio_cpu`` (the same
comparison in CPU seconds: ``cpu_s`` against FLOPs over the matmul's FLOP per CPU second)
and the 1-minute load averages recorded beside each measurement.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import dataclasses
import json
import os
import platform
import resource
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

import keypoint_ppo  # noqa: E402 (beside this file)
from kernel_floor import LayerRates, LayerRecorder, kernel_floor, reprice  # noqa: E402 (beside this file)

import visgail.learn.gail as gail_mod  # noqa: E402
import visgail.learn.onpolicy as loop_mod  # noqa: E402
from visgail.env.datasets import generate_dataset  # noqa: E402
from visgail.learn.allocator import reuse_freed_memory  # noqa: E402
from visgail.learn.gail import GAILConfig, build_models, gail_iteration, make_env  # noqa: E402

DEFAULT_OUT = HERE / "results" / "train.json"
TARGET_RATIO = 2.0
"""Issue 3: an iteration within 2x of its compute floor."""
TARGET_KERNEL_RATIO = 1.5
"""Issue 12: an iteration within 1.5x of its kernel floor (``kernel_floor.py``)."""
TARGET_BF16_SPEEDUP = 2.5
"""Issue 12: a ``precision="bf16"`` iteration at least 2.5x faster than the float32 one..."""
TARGET_BF16_KERNEL_RATIO = 2.0
"""... and within 2x of its own (bfloat16) kernel floor."""
PHASES: dict[str, tuple[object, str]] = {
    "rollout": (gail_mod, "collect_rollout"),
    "critic": (gail_mod, "train_discriminator"),
    "reward": (gail_mod, "discriminator_reward"),
    "values": (loop_mod, "batch_values"),
    "trpo": (loop_mod, "trpo_step"),
    "value_fit": (loop_mod, "value_step"),
}
"""Phase name -> (module, function name) wrapped to measure it; ``values + trpo +
value_fit`` make up ``gail_iteration``'s ``policy_s``."""


def matmul_rate(seconds: float = 0.5, n: int = 2048) -> tuple[float, float]:
    """Float32 ``n x n`` matmul rates over calls filling ``seconds``: ``(FLOP per wall
    second, median over calls; FLOP per CPU second, all threads' CPU time summed)``."""
    a, b = torch.randn(n, n), torch.randn(n, n)
    a @ b
    times: list[float] = []
    cpu0, end = time.process_time(), time.perf_counter() + seconds
    while time.perf_counter() < end or len(times) < 3:
        t = time.perf_counter()
        a @ b
        times.append(time.perf_counter() - t)
    return 2 * n**3 / statistics.median(times), 2 * n**3 * len(times) / (time.process_time() - cpu0)


def net_flops_per_frame(module: nn.Module, obs: torch.Tensor, *args: torch.Tensor) -> float:
    """Forward FLOPs per frame of ``module`` from its conv/linear layer shapes (2 per MAC)."""
    total = 0

    def hook(layer: nn.Module, _inp, out: torch.Tensor) -> None:
        nonlocal total
        if isinstance(layer, nn.Conv2d):
            k = layer.in_channels // layer.groups * int(np.prod(layer.kernel_size))
            total += 2 * k * out[0].numel()
        elif isinstance(layer, nn.Linear):
            total += 2 * layer.in_features * layer.out_features

    handles = [m.register_forward_hook(hook) for m in module.modules() if isinstance(m, (nn.Conv2d, nn.Linear))]
    with torch.no_grad():
        module(obs[:1], *(a[:1] for a in args))
    for h in handles:
        h.remove()
    return float(total)


class PhaseMeter:
    """Wraps the functions of ``PHASES`` while active; sums wall time, CPU time and (with
    ``count_flops``) FLOPs per phase."""

    def __init__(self, count_flops: bool) -> None:
        self.count_flops = count_flops
        self.totals = {p: {"wall_s": 0.0, "cpu_s": 0.0, "flops": 0.0} for p in PHASES}

    def _wrap(self, phase: str, fn):
        def wrapped(*args, **kwargs):
            counter = FlopCounterMode(display=False) if self.count_flops else contextlib.nullcontext()
            w, c = time.perf_counter(), time.process_time()
            with counter:
                out = fn(*args, **kwargs)
            tot = self.totals[phase]
            tot["wall_s"] += time.perf_counter() - w
            tot["cpu_s"] += time.process_time() - c
            if self.count_flops:
                tot["flops"] += counter.get_total_flops()
            return out

        return wrapped

    @contextlib.contextmanager
    def active(self):
        saved = {p: getattr(mod, name) for p, (mod, name) in PHASES.items()}
        try:
            for p, (mod, name) in PHASES.items():
                setattr(mod, name, self._wrap(p, saved[p]))
            yield self
        finally:
            for p, (mod, name) in PHASES.items():
                setattr(mod, name, saved[p])


def run_iteration(models, venv, expert, config: GAILConfig, iteration: int, seed: int, count_flops: bool):
    """One ``gail_iteration`` under a ``PhaseMeter``; returns ``(row, meter, usage)`` with
    ``usage`` the wall, CPU and system time and the minor page faults it took."""
    meter = PhaseMeter(count_flops)
    with meter.active():
        r0, w, c = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter(), time.process_time()
        row = gail_iteration(models, venv, expert, config, iteration=iteration, seed=seed)
        wall, cpu, r1 = time.perf_counter() - w, time.process_time() - c, resource.getrusage(resource.RUSAGE_SELF)
    usage = {
        "wall_s": wall,
        "cpu_s": cpu,
        "system_s": r1.ru_stime - r0.ru_stime,
        "minor_page_faults": r1.ru_minflt - r0.ru_minflt,
    }
    return row, meter, usage


def warm_up(models, venv, expert, config: GAILConfig, seed: int) -> None:
    """One untimed iteration, then the models as they were: the first call of each op at
    each shape pays one-time costs (oneDNN primitive creation, first-touch allocation)."""
    snapshot = copy.deepcopy(models.state())
    gail_iteration(models, venv, expert, config, iteration=6, seed=seed)
    models.load(snapshot)


def layer_flops(models, venv, expert, config: GAILConfig, iteration: int, seed: int) -> LayerRecorder:
    """Replay iteration ``iteration`` from ``models`` as they are (restored after) under a
    ``LayerRecorder``: its FLOPs by layer."""
    snapshot = copy.deepcopy(models.state())
    recorder = LayerRecorder([*models.policy.modules(), *models.disc.modules(), *models.value.modules()])
    with recorder:
        gail_iteration(models, venv, expert, config, iteration=iteration, seed=seed)
    models.load(snapshot)
    return recorder


def measure(
    models, venv, expert, config: GAILConfig, iteration: int, seed: int, threads: int, rates: LayerRates | None = None
) -> dict:
    """Time iteration ``iteration`` (with the matmul rate just before), then replay it from
    a snapshot of ``models`` under the FLOP counter, and once more by layer for the kernel
    floor (each layer's best rate measured once per thread count, kept in ``rates``).
    Returns one result row."""
    load_before = os.getloadavg()[0]
    rate, cpu_rate = matmul_rate()
    snapshot = copy.deepcopy(models.state())
    row, meter, usage = run_iteration(models, venv, expert, config, iteration, seed, count_flops=False)
    wall, cpu = usage["wall_s"], usage["cpu_s"]
    load_after = os.getloadavg()[0]
    after = copy.deepcopy(models.state())
    models.load(snapshot)
    recorder = layer_flops(models, venv, expert, config, iteration, seed)
    counted_row, counted, _ = run_iteration(models, venv, expert, config, iteration, seed, count_flops=True)
    models.load(after)
    floor = kernel_floor(recorder, rate / 1e9, rates=rates)
    same = {k: v for k, v in row.items() if not k.endswith("_s")} == {
        k: v for k, v in counted_row.items() if not k.endswith("_s")
    }
    flops = sum(t["flops"] for t in counted.totals.values())
    phases = {
        p: {"wall_s": t["wall_s"], "cpu_s": t["cpu_s"], "gflop": c["flops"] / 1e9, "floor_s": c["flops"] / rate}
        for (p, t), c in zip(meter.totals.items(), counted.totals.values())
    }
    for p in phases.values():
        p["ratio"] = p["wall_s"] / p["floor_s"] if p["floor_s"] > 0 else None
        p["ratio_cpu"] = p["cpu_s"] / (p["gflop"] * 1e9 / cpu_rate) if p["gflop"] > 0 else None
    frames = config.num_envs * config.n_steps
    return {
        "iteration": iteration,
        "critic_steps": row["disc_steps"],
        "iteration_s": wall,
        "cpu_s": cpu,
        "cpu_utilisation": cpu / (wall * threads),
        "matmul_gflop_per_cpu_s": cpu_rate / 1e9,
        "floor_cpu_s": flops / cpu_rate,
        "ratio_cpu": cpu / (flops / cpu_rate),
        "system_s": usage["system_s"],
        "minor_page_faults": usage["minor_page_faults"],
        "gflop": flops / 1e9,
        "matmul_gflop_s": rate / 1e9,
        "floor_s": flops / rate,
        "ratio": wall / (flops / rate),
        "kernel_floor_s": floor["floor_s"],
        "kernel_ratio": wall / floor["floor_s"],
        "kernel_layers": floor["layers"],
        "layer_flops_match_counter": abs(sum(recorder.flops.values()) - flops) <= 1e-6 * max(flops, 1.0),
        "frames_per_s": frames / wall,
        "gail_phases_s": {k: row[k] for k in ("rollout_s", "critic_s", "reward_s", "policy_s")},
        "phases": phases,
        "line_search_fraction": row.get("step_fraction"),
        "episodes_ended": row["episodes"],
        "flop_pass_matches_timed_pass": same,
        "load_1min": [load_before, load_after],
    }


def analytic(models, expert) -> dict[str, float]:
    """Per-frame forward MFLOP of each network, from layer shapes."""
    obs = torch.from_numpy(expert.observations[:1])
    act = torch.from_numpy(expert.actions[:1].astype(np.float32))
    return {
        "encoder_mflop": net_flops_per_frame(models.policy.encoder, obs) / 1e6,
        "policy_mflop": net_flops_per_frame(models.policy, obs) / 1e6,
        "discriminator_mflop": net_flops_per_frame(models.disc, obs, act) / 1e6,
        "value_mflop": net_flops_per_frame(models.value, obs) / 1e6,
    }


def summary(rows: list[dict]) -> dict:
    """Medians over the post-warm-up repeats (by iteration wall time)."""
    med = sorted(rows, key=lambda r: r["iteration_s"])[len(rows) // 2]
    return {
        "iteration_s": statistics.median(r["iteration_s"] for r in rows),
        "iteration_s_min": min(r["iteration_s"] for r in rows),
        "floor_s": statistics.median(r["floor_s"] for r in rows),
        "ratio": statistics.median(r["ratio"] for r in rows),
        "kernel_floor_s": statistics.median(r["kernel_floor_s"] for r in rows),
        "kernel_ratio": statistics.median(r["kernel_ratio"] for r in rows),
        "kernel_layers": med["kernel_layers"],
        "cpu_s": statistics.median(r["cpu_s"] for r in rows),
        "ratio_cpu": statistics.median(r["ratio_cpu"] for r in rows),
        "frames_per_s": statistics.median(r["frames_per_s"] for r in rows),
        "gflop": statistics.median(r["gflop"] for r in rows),
        "matmul_gflop_s": statistics.median(r["matmul_gflop_s"] for r in rows),
        "split": med["phases"],
    }


def bf16_summary(rows: list[dict], rows16: list[dict]) -> dict:
    """The bfloat16 keys (issue 12) from the float32 and bfloat16 repeats of one run:
    ``bf16_speedup`` is the float32 median over the bfloat16 median; the bfloat16 kernel
    floor prices its bfloat16 passes at bfloat16 rates and its float32 ones at float32 rates."""
    if not rows16:
        return {}
    it16 = statistics.median(r["iteration_s"] for r in rows16)
    floor16 = statistics.median(r["kernel_floor_s"] for r in rows16)
    med = sorted(rows16, key=lambda r: r["iteration_s"])[len(rows16) // 2]
    speedup = statistics.median(r["iteration_s"] for r in rows) / it16
    return {
        "bf16_iteration_s": it16,
        "bf16_speedup": speedup,
        "bf16_speedups": [a["iteration_s"] / b["iteration_s"] for a, b in zip(rows, rows16)],
        "bf16_kernel_floor_s": floor16,
        "bf16_kernel_ratio": it16 / floor16,
        "bf16_kernel_layers": med["kernel_layers"],
        "bf16_repeats": rows16,
        "bf16_target_met": speedup >= TARGET_BF16_SPEEDUP and it16 / floor16 <= TARGET_BF16_KERNEL_RATIO,
    }


def bf16_units() -> list[str]:
    """This CPU's bfloat16 flags (``amx_bf16``, ``avx512_bf16``) from ``/proc/cpuinfo``; empty
    where it has none, and its bfloat16 kernels are emulated."""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return sorted(f for f in line.split(":", 1)[1].split() if f in ("amx_bf16", "avx512_bf16"))
    return []


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--threads",
        type=int,
        nargs="+",
        default=[torch.get_num_threads()],
        help="torch thread counts, each measured in turn; the first gives the top-level keys "
        "(default: torch's own, the number of cores)",
    )
    p.add_argument("--repeats", type=int, default=3, help="post-warm-up iterations timed")
    p.add_argument("--full-warmup", action="store_true", help="also run (and record) iterations 1-5")
    p.add_argument("--no-iteration-0", action="store_true", help="skip timing iteration 0 (120 critic steps)")
    p.add_argument("--expert-trajectories", type=int, default=100, help="Game 1 expert trajectories (paper: 100)")
    p.add_argument("--num-envs", type=int, default=GAILConfig.num_envs, help="layouts per iteration")
    p.add_argument("--n-steps", type=int, default=GAILConfig.n_steps, help="steps per layout per iteration")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--kernel-seconds", type=float, default=0.3, help="timing per layer configuration (kernel floor)")
    p.add_argument("--kernel-max-batch", type=int, default=None, help="largest batch tried for the kernel floor")
    p.add_argument("--no-bf16", action="store_true", help='skip the precision="bf16" iterations')
    p.add_argument(
        "--glibc-default-malloc",
        action="store_true",
        help="leave glibc's mmap threshold as it is (train_gail raises it: visgail.learn.allocator)",
    )
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    p.add_argument("--check", action="store_true", help=f"exit 1 if the ratio is above {TARGET_RATIO}")
    p.add_argument(
        "--ppo-minibatches",
        type=int,
        nargs="+",
        default=[],
        metavar="N",
        help="also time the keypoint GAIL+PPO row with these PPO minibatch sizes (notebook 07: 256), on the first "
        "thread count, under keypoint_ppo_by_minibatch: what fewer, larger updates would buy (not the issue's row)",
    )
    p.add_argument(
        "--only-keypoint-ppo",
        action="store_true",
        help="measure only the keypoint GAIL+PPO row (benchmarks/keypoint_ppo.py) and update its keys in --out",
    )
    args = p.parse_args(argv)
    for size in args.ppo_minibatches:  # before any work starts
        try:
            keypoint_ppo.with_minibatch(size)
        except ValueError as e:
            p.error(f"--ppo-minibatches: {e}")
    return args


def bench_threads(threads: int, expert, args: argparse.Namespace) -> dict:
    """All measurements at one thread count, on fresh models built from ``args.seed``;
    unless ``--no-bf16``, the same iterations again at ``precision="bf16"`` (fresh models
    from the same seed), the two precisions alternating iteration by iteration so that a
    change in the machine's load touches both alike."""
    torch.set_num_threads(threads)
    config = GAILConfig(num_envs=args.num_envs, n_steps=args.n_steps)
    config16 = dataclasses.replace(config, precision="bf16")
    venv = make_env(config)
    models = build_models(config, venv.single_observation_space.shape, seed=args.seed)
    models16 = None if args.no_bf16 else build_models(config16, venv.single_observation_space.shape, seed=args.seed)
    warmup_rows, rows, rows16 = [], [], []
    rates = LayerRates(args.kernel_seconds, args.kernel_max_batch)
    try:
        warm_up(models, venv, expert, config, args.seed)
        if models16 is not None:
            warm_up(models16, venv, expert, config16, args.seed)
        first = [] if args.no_iteration_0 else [0]
        for i in first + (list(range(1, 6)) if args.full_warmup else []):
            warmup_rows.append(measure(models, venv, expert, config, i, args.seed, threads, rates))
            print(f"[{threads} thread(s)] " + _line(warmup_rows[-1]), flush=True)
        for i in range(6, 6 + args.repeats):
            rows.append(measure(models, venv, expert, config, i, args.seed, threads, rates))
            print(f"[{threads} thread(s)] " + _line(rows[-1]), flush=True)
            if models16 is not None:
                rows16.append(measure(models16, venv, expert, config16, i, args.seed, threads, rates))
                print(f"[{threads} thread(s), bf16] " + _line(rows16[-1]), flush=True)
        rates.remeasure()  # each layer's rate: the better of two measurements
        for r in warmup_rows + rows + rows16:
            r.update(reprice(r, rates))
        final_rate = matmul_rate()[0] / 1e9
    finally:
        venv.close()
    return (
        summary(rows)
        | bf16_summary(rows, rows16)
        | {
            "torch_threads": threads,
            "target_met": statistics.median(r["ratio"] for r in rows) <= TARGET_RATIO,
            "kernel_target_met": statistics.median(r["kernel_ratio"] for r in rows) <= TARGET_KERNEL_RATIO,
            "iteration_0": next((r for r in warmup_rows if r["iteration"] == 0), None),
            "warmup": [r for r in warmup_rows if r["iteration"] != 0],
            "repeats": rows,
            "matmul_gflop_s_after": final_rate,
            "analytic": analytic(models, expert),
            "frames_per_iteration": config.num_envs * config.n_steps,
        }
    )


def keypoint_ppo_keys(args: argparse.Namespace) -> dict:
    """``keypoint_ppo_steps_per_s`` (one run, at the first thread count) and the rows behind
    it, and ``keypoint_ppo_side_by_side``: one single-thread run per core at once, the rate
    at which the studies' sweeps consume policy env-steps on this machine."""
    demos = args.expert_trajectories
    rows = {str(t): keypoint_ppo.measure(t, args.repeats + 2, seed=args.seed, expert_trajectories=demos)
            | {"cpu": cpu_model()} for t in args.threads}  # fmt: skip
    for r in rows.values():
        print(keypoint_ppo.line(r), flush=True)
    cores = len(os.sched_getaffinity(0))  # the cores this process may use (os.cpu_count counts the host's)
    side = keypoint_ppo.measure_side_by_side(cores, args.repeats + 2, seed=args.seed, expert_trajectories=demos)
    side |= {"cpu": cpu_model()}
    print(
        f"keypoint GAIL+PPO, {side['processes']} runs side by side, one thread each: {side['steps_per_s']:.0f} policy "
        f"steps/s on the machine (each run {', '.join(f'{v:.0f}' for v in side['per_run_steps_per_s'])})",
        flush=True,
    )
    by_minibatch = {}
    for size in args.ppo_minibatches:
        row = keypoint_ppo.measure(args.threads[0], args.repeats + 2, seed=args.seed, expert_trajectories=demos,
                                   minibatch_size=size) | {"cpu": cpu_model()}  # fmt: skip
        print(f"PPO minibatch {size}: " + keypoint_ppo.line(row), flush=True)
        by_minibatch[str(size)] = row
    return {
        "keypoint_ppo_steps_per_s": rows[str(args.threads[0])]["steps_per_s"],  # one run, the row
        "keypoint_ppo": rows,
        "keypoint_ppo_side_by_side": side,
    } | ({"keypoint_ppo_by_minibatch": by_minibatch} if by_minibatch else {})


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    reused = False if args.glibc_default_malloc else reuse_freed_memory()  # as train_gail does
    if args.only_keypoint_ppo:
        old = json.loads(args.out.read_text()) if args.out.is_file() else {}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(old | keypoint_ppo_keys(args), indent=2) + "\n")
        print(f"wrote {args.out}")
        return 0
    expert = generate_dataset(1, args.expert_trajectories, obs_type="image", action_type="continuous", seed=args.seed)
    by_threads = {str(t): bench_threads(t, expert, args) for t in args.threads}
    main_result = by_threads[str(args.threads[0])]
    result = (
        main_result
        | {
            "target_ratio": TARGET_RATIO,
            "target_kernel_ratio": TARGET_KERNEL_RATIO,
            "target_bf16_speedup": TARGET_BF16_SPEEDUP,
            "target_bf16_kernel_ratio": TARGET_BF16_KERNEL_RATIO,
            "expert_frames": int(len(expert.observations)),
            "by_threads": {k: v for k, v in by_threads.items() if k != str(args.threads[0])},
            "machine": {
                "cpu": cpu_model(),
                "logical_cpus": os.cpu_count(),
                "torch": torch.__version__,
                "python": platform.python_version(),
                "load_1min_end": os.getloadavg()[0],
                "ld_preload": os.environ.get("LD_PRELOAD"),
                "reuse_freed_memory": reused,
                "bf16_units": bf16_units(),
            },
            "flops_counted_with": "torch.utils.flop_counter.FlopCounterMode (matmuls and convolutions, fwd + bwd)",
        }
        | keypoint_ppo_keys(args)
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    for k, r in by_threads.items():
        print(
            f"{k} thread(s), post-warm-up iteration: {r['iteration_s']:.2f} s (floor {r['floor_s']:.2f} s at "
            f"{r['matmul_gflop_s']:.0f} GFLOP/s, {r['gflop']:.0f} GFLOP), ratio {r['ratio']:.1f} "
            f"(CPU time: {r['ratio_cpu']:.1f}): "
            f"target {TARGET_RATIO:g}x {'met' if r['target_met'] else 'NOT met'}; kernel floor "
            f"{r['kernel_floor_s']:.2f} s, ratio {r['kernel_ratio']:.2f}: target {TARGET_KERNEL_RATIO:g}x "
            f"{'met' if r['kernel_target_met'] else 'NOT met'}"
        )
        if "bf16_iteration_s" in r:
            print(
                f"{k} thread(s), bf16: {r['bf16_iteration_s']:.2f} s, speed-up {r['bf16_speedup']:.2f}x (target "
                f"{TARGET_BF16_SPEEDUP:g}x); bf16 kernel floor {r['bf16_kernel_floor_s']:.2f} s, ratio "
                f"{r['bf16_kernel_ratio']:.2f} (target {TARGET_BF16_KERNEL_RATIO:g}x): "
                f"{'met' if r['bf16_target_met'] else 'NOT met'}; bfloat16 units: {bf16_units() or 'none'}"
            )
    print(f"wrote {args.out}")
    return 1 if args.check and not result["target_met"] else 0


def _line(r: dict) -> str:
    split = ", ".join(f"{p} {v['wall_s']:.2f}s/{v['ratio'] or 0:.1f}x" for p, v in r["phases"].items())
    return (
        f"iteration {r['iteration']} ({r['critic_steps']:.0f} critic steps): {r['iteration_s']:.2f} s wall, "
        f"{r['cpu_s']:.2f} s CPU, {r['gflop']:.0f} GFLOP, floor {r['floor_s']:.2f} s at "
        f"{r['matmul_gflop_s']:.0f} GFLOP/s, ratio {r['ratio']:.1f} (CPU time: {r['ratio_cpu']:.1f}), "
        f"load {r['load_1min'][0]:.1f}; {split}"
    )


def cpu_model() -> str:
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor()


if __name__ == "__main__":
    raise SystemExit(main())
