"""visgail.studies.sweep: results in job order, equal across worker counts, cached and resumed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from visgail.studies.sweep import job_key, run_sweep

CALLS: list[int] = []


def noisy_mean(seed: int, n: int) -> dict:
    """A seeded computation whose result depends only on its arguments."""
    CALLS.append(seed)
    return {"seed": seed, "mean": float(np.random.default_rng(seed).normal(size=n).mean())}


def failing(seed: int) -> dict:
    if seed == 2:
        raise RuntimeError("seed 2 fails")
    return {"seed": seed}


JOBS = [{"seed": s, "n": 100} for s in (3, 1, 2, 0)]


def test_results_come_back_in_job_order_and_equal_for_any_worker_count(tmp_path):
    one = run_sweep(noisy_mean, JOBS, cache_dir=None, workers=1, progress=False)
    two = run_sweep(noisy_mean, JOBS, cache_dir=tmp_path, workers=2, progress=False)
    assert [r["seed"] for r in one] == [3, 1, 2, 0]
    assert one == two


def test_a_rerun_reads_the_cache_instead_of_recomputing(tmp_path):
    first = run_sweep(noisy_mean, JOBS, cache_dir=tmp_path, workers=1, progress=False)
    CALLS.clear()
    again = run_sweep(noisy_mean, JOBS + [{"seed": 9, "n": 100}], cache_dir=tmp_path, workers=1, progress=False)
    assert CALLS == [9] and again[:4] == first
    assert len(list(tmp_path.glob("noisy_mean-*.json"))) == 5


def test_a_changed_context_recomputes_and_the_same_context_reads_the_cache(tmp_path):
    """A budget named by its jobs (``budget="full"``) but redefined: its values, passed as
    ``context``, key the cache, so the old results are not read as the new ones."""
    old = {"budget": {"epochs": 10}}
    run_sweep(noisy_mean, JOBS[:2], cache_dir=tmp_path, workers=1, progress=False, context=old)
    CALLS.clear()
    run_sweep(noisy_mean, JOBS[:2], cache_dir=tmp_path, workers=1, progress=False, context={"budget": {"epochs": 10}})
    assert CALLS == []
    run_sweep(noisy_mean, JOBS[:2], cache_dir=tmp_path, workers=1, progress=False, context={"budget": {"epochs": 5}})
    assert sorted(CALLS) == [1, 3]
    CALLS.clear()
    run_sweep(noisy_mean, JOBS[:2], cache_dir=tmp_path, workers=1, progress=False)  # no context: its own keys
    assert sorted(CALLS) == [1, 3] and len(list(tmp_path.glob("noisy_mean-*.json"))) == 6
    stored = json.loads((tmp_path / f"{job_key(noisy_mean, JOBS[0], old)}.json").read_text())
    assert stored["context"] == old and stored["job"] == JOBS[0]


def test_a_damaged_or_foreign_cache_file_is_recomputed(tmp_path):
    run_sweep(noisy_mean, JOBS[:2], cache_dir=tmp_path, workers=1, progress=False)
    a, b = (tmp_path / f"{job_key(noisy_mean, j)}.json" for j in JOBS[:2])
    a.write_text('{"format": "visgail-sweep-re')  # half-written
    data = json.loads(b.read_text())
    data["job"]["n"] = 5  # stored arguments disagree with the file name
    b.write_text(json.dumps(data))
    CALLS.clear()
    out = run_sweep(noisy_mean, JOBS[:2], cache_dir=tmp_path, workers=1, progress=False)
    assert sorted(CALLS) == [1, 3] and out == run_sweep(noisy_mean, JOBS[:2], cache_dir=None, workers=1, progress=False)


def test_a_failing_job_raises_and_keeps_the_finished_ones(tmp_path):
    with pytest.raises(RuntimeError, match="seed 2 fails"):
        run_sweep(failing, [{"seed": 0}, {"seed": 1}, {"seed": 2}], cache_dir=tmp_path, workers=1, progress=False)
    assert len(list(tmp_path.glob("failing-*.json"))) == 2


@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_bad_worker_count_is_refused(workers):
    with pytest.raises(ValueError, match="workers must be a positive integer"):
        run_sweep(noisy_mean, JOBS, cache_dir=None, workers=workers, progress=False)
