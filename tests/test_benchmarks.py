"""The benchmark scripts run and write what their readers expect (timings are not
asserted here: they belong to benchmarks/, on a quiet machine)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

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
        "1",
        "--repeats",
        "1",
        "--no-iteration-0",
        "--kernel-seconds",
        "0",
        "--kernel-max-batch",
        "16",
        "--ppo-minibatches",
        "1024",
        "--out",
        str(out),
    ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    data = json.loads(out.read_text())
    assert data["iteration_s"] > 0 and data["floor_s"] > 0
    assert abs(data["ratio"] - data["iteration_s"] / data["floor_s"]) < 1e-6
    assert data["repeats"][0]["flop_pass_matches_timed_pass"] is True
    # the kernel floor: every FLOP the counter saw is priced by layer, each layer at a rate measured here
    row = data["repeats"][0]
    assert row["layer_flops_match_counter"] is True
    layers = data["kernel_layers"]
    assert {"conv 32x3x5x5 fwd", "conv 32x3x5x5 bwd", "conv 64x32x3x3 bwd+input", "linear 256x9216 fwd"} <= set(layers)
    assert "conv 32x3x5x5 bwd+input" not in layers  # the frame needs no gradient
    assert abs(sum(v["gflop"] for v in layers.values()) - row["gflop"]) < 1e-6 * row["gflop"]
    assert all(v["gflop_s"] > 0 and v["floor_s"] >= 0 for v in layers.values())
    assert all(v["measurements"] == 2 for k, v in layers.items() if k != "other")  # the better of two kept
    assert all(abs(v["floor_s"] - v["gflop"] / v["gflop_s"]) < 1e-9 for v in layers.values())
    assert data["machine"]["reuse_freed_memory"] is True  # as train_gail runs
    assert abs(data["kernel_floor_s"] - sum(v["floor_s"] for v in layers.values())) < 1e-9
    assert abs(data["kernel_ratio"] - data["iteration_s"] / data["kernel_floor_s"]) < 1e-6
    # bf16: the same iterations at precision="bf16", side by side, priced at bfloat16 rates where they ran in it
    assert data["bf16_iteration_s"] == data["bf16_repeats"][0]["iteration_s"] > 0
    assert abs(data["bf16_speedup"] - data["iteration_s"] / data["bf16_iteration_s"]) < 1e-9
    row16 = data["bf16_repeats"][0]
    assert row16["layer_flops_match_counter"] is True and row16["flop_pass_matches_timed_pass"] is True
    layers16 = data["bf16_kernel_layers"]
    assert {"conv 32x3x5x5 fwd-bf16", "conv 64x32x3x3 bwd+input-bf16", "linear 256x9216 fwd-bf16"} <= set(layers16)
    assert any(k.endswith(("fwd", "bwd+input")) for k in layers16)  # TRPO's Fisher products stay float32
    assert abs(data["bf16_kernel_floor_s"] - sum(v["floor_s"] for v in layers16.values())) < 1e-9
    assert abs(data["bf16_kernel_ratio"] - data["bf16_iteration_s"] / data["bf16_kernel_floor_s"]) < 1e-6
    assert isinstance(data["machine"]["bf16_units"], list)
    row = data["keypoint_ppo"]["1"]
    assert data["keypoint_ppo_steps_per_s"] == row["steps_per_s"] > 0
    assert row["steps_per_s"] == row["steps_per_iteration"] / row["iteration_s"]
    assert row["ppo_minibatch_size"] == 256  # notebook 07's
    larger = data["keypoint_ppo_by_minibatch"]["1024"]  # what fewer, larger updates would buy, beside it
    assert larger["ppo_minibatch_size"] == 1024 and larger["steps_per_s"] > 0 and larger["torch_threads"] == 1
    side = data["keypoint_ppo_side_by_side"]  # one single-thread run per core, timed together
    assert side["processes"] == len(os.sched_getaffinity(0)) == len(side["per_run_steps_per_s"])
    assert side["steps_per_s"] > 0 and all(v > 0 for v in side["per_run_steps_per_s"])
    assert side["target_met"] == (side["steps_per_s"] >= side["target_steps_per_s"])


def test_bench_mission_bc_writes_its_json(tmp_path):
    out = tmp_path / "mission_bc.json"
    cmd = [sys.executable, str(ROOT / "benchmarks" / "bench_mission_bc.py"), "--demos", "5", "--blocks", "1",
           "--block", "4", "--profile", "2", "--out", str(out)]  # fmt: skip
    printed = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=300).stdout
    data = json.loads(out.read_text())
    prof = data["profile"]
    assert prof["batches"] == 2 and prof["total_ms"] > 0 and "by tensor family" in printed
    for part in ("ops", "families"):
        shares = [row["share"] for row in prof[part]]
        assert shares == sorted(shares, reverse=True) and 0 < sum(shares) <= 1 + 1e-9
    # the nearest-instance summaries' (B, anchors, maps, cells) tensors are one of the families
    assert "(4, 16, 100)" in [row["key"] for row in prof["families"]]
    frames = data["frames_through_network_per_batch"]
    assert 0 < frames["once"] < frames["framewise"]  # repeated states are computed once
    assert data["speedup"] > 0 and len(data["ms_per_batch"]["once"]) == 1
    assert data["setting"]["repeat_states"] == 0.25


def test_bench_budget_builds_the_paper_configs_and_its_json_adds_up():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import bench_budget

    from visgail.budgets import PAPER

    c04 = bench_budget.gail_config("04_generalization_quiver", goal_pos=(5, 5))
    p04 = PAPER["04_generalization_quiver"]
    assert (c04.iterations, c04.num_envs, c04.n_steps) == (p04["gail_iterations"], 10, 300)
    assert (c04.wgan.batch_size, c04.wgan.warmup_iters, c04.wgan.critic_iters) == (500, 120, 10)
    assert c04.trpo.value_epochs == p04["value_epochs"] and c04.goal_pos == (5, 5)
    assert bench_budget.WARMUP_STEPS == [120, 100, 80, 60, 40, 20]
    data = json.loads((ROOT / "benchmarks" / "results" / "budget.json").read_text())
    units, notebooks = data["units"], data["notebooks"]
    gail = units["04 image GAIL from BC"]
    assert gail["run_cpu_s"] == gail["iterations"] * gail["iteration_cpu_s"] + gail["warmup_extra_cpu_s"]
    expected = (gail["run_cpu_s"] + units["04 BC"]["run_cpu_s"]) / 3600
    assert abs(notebooks["04_generalization_quiver"]["cpu_hours"] - expected) < 1e-9
    for row in notebooks.values():
        walls = row["wall_hours_on_workers"]
        assert row["cpu_hours"] > 0 and all(0 < w <= row["cpu_hours"] + 1e-12 for w in walls.values())


@pytest.mark.parametrize("size,match", [("300", "must divide the 2048 policy steps"), ("0", "positive integer")])
def test_bench_train_rejects_a_bad_minibatch_size_before_any_work(tmp_path, size, match):
    out = tmp_path / "train.json"
    cmd = [sys.executable, str(ROOT / "benchmarks" / "bench_train.py"), "--ppo-minibatches", size, "--out", str(out)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and match in res.stderr and not out.exists()
