"""The benchmark scripts run and write what their readers expect (timings are not
asserted here: they belong to benchmarks/, on a quiet machine)."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_bench_env_writes_its_json(tmp_path):
    out = tmp_path / "env.json"
    cmd = [
        sys.executable,
        str(ROOT / "benchmarks" / "bench_env.py"),
        "--batches",
        "1",
        "8",
        "--repeats",
        "1",
        "--repeat-seconds",
        "0.05",
        "--warmup-seconds",
        "0.05",
        "--no-manyhot",
        "--no-minigrid",
        "--out",
        str(out),
    ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    data = json.loads(out.read_text())
    assert set(data["frames_per_s"]) == {"1", "8"}
    assert all(v > 0 for v in data["frames_per_s"].values())


def test_bench_train_writes_its_json(tmp_path):
    out = tmp_path / "train.json"
    cmd = [
        sys.executable,
        str(ROOT / "benchmarks" / "bench_train.py"),
        "--threads",
        "1",
        "--num-envs",
        "2",
        "--n-steps",
        "4",
        "--expert-trajectories",
        "5",
        "--repeats",
        "1",
        "--no-iteration-0",
        "--out",
        str(out),
    ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    data = json.loads(out.read_text())
    assert data["iteration_s"] > 0 and data["floor_s"] > 0
    assert abs(data["ratio"] - data["iteration_s"] / data["floor_s"]) < 1e-6
    assert data["repeats"][0]["flop_pass_matches_timed_pass"] is True
    row = data["keypoint_ppo"]["1"]
    assert data["keypoint_ppo_steps_per_s"] == row["steps_per_s"] > 0
    assert row["steps_per_s"] == row["steps_per_iteration"] / row["iteration_s"]
