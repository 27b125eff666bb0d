"""Env-step throughput of ``MazeVectorEnv`` on one CPU core, and Farama Minigrid's for scale.

Run ``python benchmarks/bench_env.py`` (``make bench``). For each batch size ``N`` it builds
``gymnasium.make_vec(GAMES[game], num_envs=N, vectorization_mode="vector_entry_point",
obs_type=..., action_type="continuous")``, and times whole ``env.step`` calls: validation,
dynamics, same-step auto-reset and the returned observation (for images: the rendered
``(N, 53, 53, 3)`` uint8 frames, a fresh array each step). Actions are uniform in
``[-1, 1]^2``, drawn before the timed loop. Each measurement is a warm-up (which also sizes a
repeat to last about ``--repeat-seconds``), then ``--repeats`` timed repeats; the median is
reported, with min and max. ``frames/s = N * steps/s``: one frame is one world's observation.

Minigrid (``minigrid==3.2.0``, ``RGBImgObsWrapper``: full-grid RGB frames at 8 px a tile)
runs in its own virtualenv (gymnasium pins differ from ours in general), as a subprocess of
this same file in ``--minigrid-worker`` mode, pinned to the same core. The env is reset on
``terminated or truncated`` inside the timed loop, so both sides pay for their resets. A
missing venv is reported and recorded as ``null``; ``--setup-minigrid`` creates it from
``benchmarks/requirements-minigrid.txt``.

The one-core setting is made before numpy is imported: ``OMP/OPENBLAS/MKL_NUM_THREADS=1``
and ``os.sched_setaffinity`` to one CPU (``--cpu``, default the first allowed one).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import json
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
MINIGRID_VENV = ROOT / "build" / "venv-minigrid"
"""Minigrid's own virtualenv (``build/`` is ignored by git)."""
MINIGRID_REQUIREMENTS = HERE / "requirements-minigrid.txt"
DEFAULT_OUT = HERE / "results" / "env.json"
TARGET_FRAMES_PER_S = 200_000
"""Issue 2: frames/s at batch 1024 with image observations on one core."""
TARGET_RATIO = 100.0
"""Issue 2: our frames/s at batch 1024 over Minigrid's (RGB wrapper) steps/s."""
MINIGRID_ENVS: dict[str, tuple[str, dict]] = {
    "empty_8x8": ("MiniGrid-Empty-8x8-v0", {}),
    "empty_10x10": ("MiniGrid-Empty-8x8-v0", {"size": 10, "max_steps": 300}),
}
"""Minigrid envs timed: the registered 8x8 room (6x6 free cells, 64x64 frames; the ratio's
reference, being the faster one) and the same class at ``size=10`` with our 300-step cap
(8x8 free cells inside the walls, 80x80 frames)."""


def pin_to_one_cpu(cpu: int | None) -> int:
    """Restrict this process (and its children) to one CPU; returns the CPU used."""
    allowed = sorted(os.sched_getaffinity(0))
    chosen = allowed[0] if cpu is None else cpu
    if chosen not in allowed:
        raise ValueError(f"--cpu {chosen} is not allowed for this process: choose one of {allowed}")
    os.sched_setaffinity(0, {chosen})
    return chosen


def time_repeats(
    step: Callable[[object], object],
    make_inputs: Callable[[int], Sequence],
    *,
    warmup_s: float,
    repeat_s: float,
    repeats: int,
    min_steps: int,
) -> tuple[int, list[float], list[float]]:
    """Time ``step(x)`` over pre-generated inputs ``x``.

    Warm up for at least ``warmup_s`` seconds and ``min_steps`` calls, cycling through
    ``make_inputs(min_steps)``; size a repeat from the warm-up rate to last about
    ``repeat_s``; draw that many fresh inputs (outside the timing) and time ``repeats``
    passes over them. Returns the steps in a repeat and each repeat's steps per second by
    the wall clock and by this process's CPU time (user + system, which leaves out the
    time other processes held the core)."""
    pool = make_inputs(min_steps)
    calls, start = 0, time.perf_counter()
    while calls < min_steps or time.perf_counter() - start < warmup_s:
        step(pool[calls % min_steps])
        calls += 1
    n_steps = max(min_steps, int(calls / (time.perf_counter() - start) * repeat_s))
    inputs = make_inputs(n_steps)
    wall, cpu = [], []
    for _ in range(repeats):
        begin, begin_cpu = time.perf_counter(), time.process_time()
        for x in inputs:
            step(x)
        cpu.append(n_steps / max(time.process_time() - begin_cpu, 1e-9))
        wall.append(n_steps / (time.perf_counter() - begin))
    return n_steps, wall, cpu


def summarise(wall: list[float], cpu: list[float], batch: int, n_steps: int) -> dict:
    """Median / min / max of wall-clock steps/s and frames/s (``batch`` frames per step),
    and the median by CPU time."""
    return {
        "batch": batch,
        "steps_per_repeat": n_steps,
        "repeats": len(wall),
        "steps_per_s": statistics.median(wall),
        "frames_per_s": statistics.median(wall) * batch,
        "frames_per_s_min": min(wall) * batch,
        "frames_per_s_max": max(wall) * batch,
        "frames_per_s_cpu_time": statistics.median(cpu) * batch,
    }


def bench_visgail(game: int, batch: int, obs_type: str, args: argparse.Namespace) -> dict:
    """Time ``MazeVectorEnv.step`` with ``batch`` worlds, continuous uniform actions."""
    import gymnasium as gym

    import visgail

    env = gym.make_vec(
        visgail.GAMES[game],
        num_envs=batch,
        vectorization_mode="vector_entry_point",
        obs_type=obs_type,
        action_type="continuous",
    )
    env.reset(seed=args.seed)
    rng = np.random.default_rng(args.seed)
    n_steps, wall, cpu = time_repeats(
        env.step,
        lambda n: rng.uniform(-1.0, 1.0, (n, batch, 2)).astype(np.float32),
        warmup_s=args.warmup_seconds,
        repeat_s=args.repeat_seconds,
        repeats=args.repeats,
        min_steps=args.min_steps,
    )
    env.close()
    return summarise(wall, cpu, batch, n_steps)


def minigrid_worker(name: str, args: argparse.Namespace) -> dict:
    """Run inside Minigrid's venv: time ``RGBImgObsWrapper(gym.make(...))`` single steps with
    uniform random actions over its ``Discrete(7)`` space, resetting on episode end."""
    import gymnasium as gym
    import minigrid
    from minigrid.wrappers import RGBImgObsWrapper

    env_id, kwargs = MINIGRID_ENVS[name]
    env = RGBImgObsWrapper(gym.make(env_id, **kwargs))
    obs, _ = env.reset(seed=args.seed)
    rng = np.random.default_rng(args.seed)

    def step(action: int) -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    n_steps, wall, cpu = time_repeats(
        step,
        lambda n: rng.integers(0, env.action_space.n, n),
        warmup_s=args.warmup_seconds,
        repeat_s=args.repeat_seconds,
        repeats=args.repeats,
        min_steps=args.min_steps,
    )
    result = summarise(wall, cpu, 1, n_steps)
    result.update(env_id=env_id, kwargs=kwargs, image_shape=list(obs["image"].shape), version=minigrid.__version__)
    return result


def run_minigrid(python: Path, cpu: int, args: argparse.Namespace) -> dict[str, dict | None]:
    """Time each of ``MINIGRID_ENVS`` in a subprocess of ``python``; ``None`` when unavailable."""
    if not python.exists():
        print(
            f"minigrid: no venv at {python.parent.parent}; create it with\n"
            f"  python3 -m venv {MINIGRID_VENV} && {MINIGRID_VENV}/bin/pip install -r {MINIGRID_REQUIREMENTS}\n"
            f"or run this script with --setup-minigrid. Recording null."
        )
        return {name: None for name in MINIGRID_ENVS}
    results: dict[str, dict | None] = {}
    for name in MINIGRID_ENVS:
        cmd = [
            str(python),
            str(Path(__file__).resolve()),
            "--minigrid-worker",
            name,
            "--cpu",
            str(cpu),
            "--seed",
            str(args.seed),
            "--repeats",
            str(args.repeats),
            "--min-steps",
            str(args.min_steps),
            "--warmup-seconds",
            str(args.warmup_seconds),
            "--repeat-seconds",
            str(args.repeat_seconds),
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        if proc.returncode != 0:
            print(f"minigrid {name}: the worker failed (exit {proc.returncode}); recording null.")
            print(proc.stderr[-2000:])
            results[name] = None
        else:
            results[name] = json.loads(proc.stdout.strip().splitlines()[-1])
    return results


def setup_minigrid() -> None:
    """Create Minigrid's venv from the pinned requirements (about 10 s here)."""
    subprocess.run([sys.executable, "-m", "venv", str(MINIGRID_VENV)], check=True)
    pip = MINIGRID_VENV / "bin" / "pip"
    subprocess.run([str(pip), "install", "-q", "-r", str(MINIGRID_REQUIREMENTS)], check=True)


def machine_info(cpu: int) -> dict:
    """What the numbers were measured on."""
    model = ""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        model = next(
            (
                line.split(":", 1)[1].strip()
                for line in cpuinfo.read_text().splitlines()
                if line.startswith("model name")
            ),
            "",
        )
    return {
        "cpu_model": model,
        "cpu_pinned": cpu,
        "cpus_online": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
        "loadavg_1min": os.getloadavg()[0],
    }


def print_table(title: str, rows: list[dict]) -> None:
    print(f"\n{title}")
    print(
        f"{'batch':>6} {'steps/repeat':>12} {'steps/s':>12} {'frames/s':>12} {'min..max frames/s':>24} "
        f"{'frames/s (CPU time)':>20}"
    )
    for r in rows:
        span = f"{r['frames_per_s_min']:,.0f}..{r['frames_per_s_max']:,.0f}"
        print(
            f"{r['batch']:>6} {r['steps_per_repeat']:>12,} {r['steps_per_s']:>12,.0f} {r['frames_per_s']:>12,.0f} "
            f"{span:>24} {r['frames_per_s_cpu_time']:>20,.0f}"
        )


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--batches", type=int, nargs="+", default=[1, 64, 1024], help="numbers of worlds")
    p.add_argument("--game", type=int, default=1, help="paper's game number (1..11)")
    p.add_argument("--repeats", type=int, default=5, help="timed repeats; the median is reported")
    p.add_argument("--repeat-seconds", type=float, default=1.0, help="approximate length of one repeat")
    p.add_argument("--warmup-seconds", type=float, default=0.5, help="warm-up before timing")
    p.add_argument("--min-steps", type=int, default=20, help="fewest steps in a warm-up or a repeat")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--cpu", type=int, default=None, help="CPU to pin to (default: the first allowed)")
    p.add_argument("--no-manyhot", action="store_true", help="skip the many-hot observation timings")
    p.add_argument("--no-minigrid", action="store_true", help="skip Minigrid (recorded as null)")
    p.add_argument("--minigrid-python", type=Path, default=MINIGRID_VENV / "bin" / "python")
    p.add_argument("--setup-minigrid", action="store_true", help=f"create {MINIGRID_VENV} first")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="JSON results file")
    p.add_argument("--check", action="store_true", help="exit 1 when a target of issue 2 is missed")
    p.add_argument("--minigrid-worker", choices=list(MINIGRID_ENVS), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    for name in ("repeats", "min_steps"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if any(b < 1 for b in args.batches):
        p.error(f"--batches must be positive integers, got {args.batches}")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    cpu = pin_to_one_cpu(args.cpu)
    if args.minigrid_worker:
        print(json.dumps(minigrid_worker(args.minigrid_worker, args)))
        return 0
    if args.setup_minigrid:
        setup_minigrid()
    image = [bench_visgail(args.game, b, "image", args) for b in args.batches]
    print_table(f"visgail game {args.game}, image obs (53x53x3 uint8), continuous actions, one core (CPU {cpu})", image)
    manyhot = [] if args.no_manyhot else [bench_visgail(args.game, b, "manyhot", args) for b in args.batches]
    if manyhot:
        print_table(f"visgail game {args.game}, many-hot obs (10x10xO uint8), continuous actions", manyhot)
    minigrid = {n: None for n in MINIGRID_ENVS} if args.no_minigrid else run_minigrid(args.minigrid_python, cpu, args)
    ours = max(image, key=lambda r: r["batch"])
    ratios = {n: None if m is None else ours["frames_per_s"] / m["frames_per_s"] for n, m in minigrid.items()}
    ratios_cpu = {
        n: None if m is None else ours["frames_per_s_cpu_time"] / m["frames_per_s_cpu_time"]
        for n, m in minigrid.items()
    }
    print_minigrid(minigrid, ratios, ratios_cpu, ours["batch"])
    met_rate, met_ratio = print_targets(ours, ratios["empty_8x8"])
    record = {
        "frames_per_s": {str(r["batch"]): r["frames_per_s"] for r in image},
        "image": image,
        "manyhot": manyhot,
        "minigrid": minigrid,
        "ratio_vs_minigrid": ratios,
        "ratio_vs_minigrid_cpu_time": ratios_cpu,
        "targets": {
            "frames_per_s_at_1024": TARGET_FRAMES_PER_S,
            "met": met_rate,
            "ratio_vs_minigrid_empty_8x8": TARGET_RATIO,
            "ratio_met": met_ratio,
        },
        "settings": {
            "game": args.game,
            "obs": "image",
            "action_type": "continuous",
            "repeats": args.repeats,
            "repeat_seconds": args.repeat_seconds,
            "warmup_seconds": args.warmup_seconds,
            "seed": args.seed,
        },
        "machine": machine_info(cpu),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(record, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 1 if args.check and (not met_rate or met_ratio is False) else 0


def print_minigrid(minigrid: dict, ratios: dict, ratios_cpu: dict, batch: int) -> None:
    print("\nMinigrid 3.2.0, RGBImgObsWrapper, one env (frames/s = steps/s)")
    for name, m in minigrid.items():
        if m is None:
            print(f"  {name:<12} null (not measured)")
            continue
        print(
            f"  {name:<12} {m['env_id']} {m['kwargs'] or ''} frames {m['image_shape']}: "
            f"{m['frames_per_s']:,.0f} frames/s ({m['frames_per_s_cpu_time']:,.0f} by CPU time); "
            f"visgail batch {batch} / this = {ratios[name]:,.0f}x ({ratios_cpu[name]:,.0f}x by CPU time)"
        )


def print_targets(ours: dict, ratio: float | None) -> tuple[bool, bool | None]:
    """Print and return whether issue 2's targets are met (``None``: not measured)."""
    met_rate = ours["batch"] >= 1024 and ours["frames_per_s"] >= TARGET_FRAMES_PER_S
    met_ratio = None if ratio is None else ratio > TARGET_RATIO
    print(
        f"\ntarget {TARGET_FRAMES_PER_S:,} frames/s at batch 1024: {'met' if met_rate else 'NOT met'} "
        f"({ours['frames_per_s']:,.0f} at batch {ours['batch']})"
    )
    verdict = "not measured" if ratio is None else f"{'met' if met_ratio else 'NOT met'} ({ratio:,.0f}x)"
    print(f"target >{TARGET_RATIO:.0f}x Minigrid Empty-8x8: {verdict}")
    return met_rate, met_ratio


if __name__ == "__main__":
    sys.exit(main())
