"""run_sweep on a local Ray instance (ray.init(num_cpus=2)): the same results and cache
files as the local process pool; a task whose worker is killed is retried and nothing is
lost or written twice; an unreachable head node fails fast, naming its address."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
import sweep_jobs

from visgail.studies.sweep import run_sweep

HERE = Path(__file__).resolve().parent
JOBS = [{"seed": s, "n": 100} for s in (3, 1, 2, 0)]


@pytest.fixture(scope="module")
def local_ray():
    import ray

    for attempt in range(3):
        try:
            ray.init(
                num_cpus=2,
                include_dashboard=False,
                log_to_driver=False,
                runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join([str(HERE), str(HERE.parent)])}},
            )
            break
        except Exception:
            # Ray waits a fixed 30 s for its raylet to register; on a machine whose cores are
            # busy (a CI run beside a training run) that can run out. Start it again.
            ray.shutdown()
            if attempt == 2:
                raise
    yield ray
    ray.shutdown()


def test_ray_gives_the_local_pools_results_and_cache_files(local_ray, tmp_path):
    pool = run_sweep(sweep_jobs.noisy_mean, JOBS, cache_dir=tmp_path / "pool", workers=2, progress=False)
    ray = run_sweep(sweep_jobs.noisy_mean, JOBS, cache_dir=tmp_path / "ray", executor="ray", progress=False)
    assert ray == pool and [r["seed"] for r in ray] == [3, 1, 2, 0]
    a, b = sorted((tmp_path / "pool").iterdir()), sorted((tmp_path / "ray").iterdir())
    assert [p.name for p in a] == [p.name for p in b] and len(a) == len(JOBS)
    assert all(x.read_bytes() == y.read_bytes() for x, y in zip(a, b))
    jobs = [{"seed": 0}, {"seed": 1}]
    threads = run_sweep(sweep_jobs.torch_threads, jobs, cache_dir=None, executor="ray", progress=False)
    assert [r["threads"] for r in threads] == [1, 1]  # a task's torch runs on one thread


def test_a_killed_task_is_retried_and_nothing_is_lost_or_written_twice(local_ray, tmp_path):
    markers = tmp_path / "markers"
    markers.mkdir()
    jobs = [{"seed": s, "marker_dir": str(markers)} for s in range(3)]
    cache = tmp_path / "cache"
    results = run_sweep(sweep_jobs.die_once, jobs, cache_dir=cache, executor="ray", progress=False)
    assert [r["seed"] for r in results] == [0, 1, 2]
    assert all(r["pid"] != r["first_pid"] for r in results)  # each ran again in a new worker
    assert len(list(cache.iterdir())) == 3
    before = {p.name: p.stat().st_mtime_ns for p in cache.iterdir()}
    assert run_sweep(sweep_jobs.die_once, jobs, cache_dir=cache, executor="ray", progress=False) == results
    assert {p.name: p.stat().st_mtime_ns for p in cache.iterdir()} == before  # read back, not rewritten


def test_an_unreachable_address_fails_fast_naming_it():
    start = time.perf_counter()
    with pytest.raises(ConnectionError, match="no Ray head node answers at '127.0.0.1:1'"):
        run_sweep(sweep_jobs.noisy_mean, JOBS, cache_dir=None, address="127.0.0.1:1", connect_timeout=3, progress=False)
    assert time.perf_counter() - start < 10


def test_bad_executor_and_address_are_named(tmp_path):
    with pytest.raises(ValueError, match="unknown executor 'dask': choose one of \\['local', 'ray'\\]"):
        run_sweep(sweep_jobs.noisy_mean, JOBS, cache_dir=None, executor="dask", progress=False)
    with pytest.raises(ValueError, match="must be 'host:port'"):
        run_sweep(sweep_jobs.noisy_mean, JOBS, cache_dir=None, address="head-node", progress=False)
