"""visgail.studies.sweep: results in job order, equal across worker counts, cached and resumed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from sweep_jobs import torch_threads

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


def saved_mean(seed: int, save_dir: str) -> dict:
    """A job that writes into a folder its arguments name (as a run's weights)."""
    CALLS.append(seed)
    Path(save_dir).mkdir(parents=True, exist_ok=True)
    (Path(save_dir) / "weights.txt").write_text(str(seed))
    return {"seed": seed}


def test_a_moved_checkout_keeps_its_cache_and_a_moved_run_folder_does_not(tmp_path):
    """Absolute paths among a job's arguments are keyed relative to the cache folder:
    a tree of cache and run folders moved together is read back, not recomputed; a job
    whose folder lies elsewhere relative to the cache is a new job."""
    old, new = tmp_path / "old", tmp_path / "new"

    def jobs(root):
        return [{"seed": s, "save_dir": str(root / "runs" / f"seed{s}")} for s in (0, 1)]

    first = run_sweep(saved_mean, jobs(old), cache_dir=old / "sweeps", workers=1, progress=False)
    old.rename(new)
    CALLS.clear()
    again = run_sweep(saved_mean, jobs(new), cache_dir=new / "sweeps", workers=1, progress=False)
    assert CALLS == [] and again == first
    assert (new / "runs" / "seed1" / "weights.txt").read_text() == "1"
    stored = json.loads(next((new / "sweeps").glob("saved_mean-*.json")).read_text())
    assert stored["job"]["save_dir"] in ("../runs/seed0", "../runs/seed1")
    run_sweep(saved_mean, jobs(tmp_path / "elsewhere"), cache_dir=new / "sweeps", workers=1, progress=False)
    assert sorted(CALLS) == [0, 1]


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


def test_results_of_other_code_are_not_read(tmp_path, monkeypatch):
    """The cache key covers the library's source: after an edit (here a different
    ``code_version``) every job is recomputed; back on the old code the old files are read."""
    import visgail.studies.sweep as sweep

    first = run_sweep(noisy_mean, JOBS[:2], cache_dir=tmp_path, workers=1, progress=False)
    stored = json.loads((tmp_path / f"{job_key(noisy_mean, JOBS[0])}.json").read_text())
    assert stored["code"] == sweep.code_version()
    monkeypatch.setattr(sweep, "code_version", lambda: "0123456789abcdef")
    CALLS.clear()
    assert run_sweep(noisy_mean, JOBS[:2], cache_dir=tmp_path, workers=1, progress=False) == first
    assert sorted(CALLS) == [1, 3] and len(list(tmp_path.glob("noisy_mean-*.json"))) == 4
    monkeypatch.undo()
    CALLS.clear()
    run_sweep(noisy_mean, JOBS[:2], cache_dir=tmp_path, workers=1, progress=False)
    assert CALLS == []


def test_code_version_follows_the_source_but_not_the_plots(tmp_path):
    from pathlib import Path

    import visgail
    from visgail.studies.sweep import code_version

    (tmp_path / "learn").mkdir()
    (tmp_path / "plots").mkdir()
    (tmp_path / "learn" / "a.py").write_text("X = 1\n")
    (tmp_path / "plots" / "p.py").write_text("COLOUR = 'red'\n")
    (tmp_path / "notes.txt").write_text("not source")
    before = code_version(str(tmp_path))
    (tmp_path / "plots" / "p.py").write_text("COLOUR = 'blue'\n")
    (tmp_path / "notes.txt").write_text("still not source")
    assert code_version.__wrapped__(str(tmp_path)) == before
    (tmp_path / "learn" / "a.py").write_text("X = 2\n")
    assert code_version.__wrapped__(str(tmp_path)) != before
    assert code_version() == code_version.__wrapped__(Path(visgail.__file__).parent)
    assert len(before) == 16 and int(before, 16) >= 0


def test_the_worker_pool_is_kept_between_sweeps_and_dropped_after_a_failure(tmp_path):
    import visgail.studies.sweep as sweep

    run_sweep(noisy_mean, JOBS[:2], cache_dir=None, workers=2, progress=False)
    pool = sweep._POOLS[2]
    run_sweep(noisy_mean, JOBS[2:], cache_dir=None, workers=2, progress=False)
    assert sweep._POOLS[2] is pool
    with pytest.raises(RuntimeError, match="seed 2 fails"):
        run_sweep(failing, [{"seed": s} for s in range(4)], cache_dir=tmp_path, workers=2, progress=False)
    assert 2 not in sweep._POOLS
    assert run_sweep(noisy_mean, JOBS, cache_dir=None, workers=2, progress=False) == run_sweep(
        noisy_mean, JOBS, cache_dir=None, workers=1, progress=False
    )
    assert sweep._POOLS[2] is not pool


def test_each_worker_runs_torch_on_one_thread_and_imports_it_only_for_a_job_that_does():
    import visgail.studies.sweep as sweep

    sweep._drop_pool(2)  # fresh workers: each one's first job finds torch not yet loaded
    rows = run_sweep(torch_threads, [{"seed": s} for s in range(4)], cache_dir=None, workers=2, progress=False)
    assert [r["threads"] for r in rows] == [1, 1, 1, 1]
    assert not rows[0]["loaded_before"]


def test_idle_workers_leave_quietly_on_an_interrupt_and_the_next_sweep_gets_fresh_ones(capfd):
    """Jupyter signals a kernel's whole process group on an interrupt or a shutdown: the
    kept, idle workers exit without a traceback, and the next sweep still gives every result."""
    import os
    import signal
    import time

    import visgail.studies.sweep as sweep

    expected = run_sweep(noisy_mean, JOBS, cache_dir=None, workers=1, progress=False)
    run_sweep(noisy_mean, JOBS[:2], cache_dir=None, workers=2, progress=False)
    pool = sweep._POOLS[2]
    pids = list(pool._processes)
    for pid in pids:
        os.kill(pid, signal.SIGINT)
    deadline = time.monotonic() + 30
    while any(p.is_alive() for p in pool._processes.values()) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert run_sweep(noisy_mean, JOBS, cache_dir=None, workers=2, progress=False) == expected
    assert sweep._POOLS[2] is not pool and not set(sweep._POOLS[2]._processes) & set(pids)
    assert "Traceback" not in capfd.readouterr().err


def _running(pid: int) -> bool:
    """Whether process ``pid`` exists and has not exited (a zombie, exited but not yet
    reaped by whoever adopted it, counts as exited)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads process states from /proc")
def test_a_worker_whose_sweep_process_is_killed_stops_instead_of_computing_on(tmp_path):
    """A sweep killed by a signal to its pid alone (``kill PID``, ``pkill -f``) leaves no
    worker running its job for nobody."""
    import os
    import signal
    import subprocess
    import sys
    import time

    jobs = [{"seed": s, "marker_dir": str(tmp_path)} for s in (0, 1)]
    code = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from sweep_jobs import mark_and_sleep\n"
        "from visgail.studies.sweep import run_sweep\n"
        f"run_sweep(mark_and_sleep, {jobs!r}, cache_dir=None, workers=2, progress=False)\n"
    )
    sweep = subprocess.Popen([sys.executable, "-c", code])
    markers, deadline = [tmp_path / f"{s}.pid" for s in (0, 1)], time.monotonic() + 120
    while not all(m.exists() for m in markers) and time.monotonic() < deadline and sweep.poll() is None:
        time.sleep(0.1)
    assert all(m.exists() for m in markers), "the workers never started their jobs"
    time.sleep(0.1)  # the pids are written in full
    workers = [int(m.read_text()) for m in markers]
    assert sweep.pid not in workers and all(_running(w) for w in workers)  # the jobs run in workers
    os.kill(sweep.pid, signal.SIGKILL)
    sweep.wait()
    deadline = time.monotonic() + 30
    while any(_running(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_running(w) for w in workers), "an orphaned worker is still running its job"


def test_no_module_outside_the_plots_imports_them():
    """``code_version`` leaves ``visgail/plots`` out: that is sound only while no module
    a result can come from imports it."""
    import ast
    from pathlib import Path

    import visgail

    root = Path(visgail.__file__).parent
    offenders = []
    for path in root.rglob("*.py"):
        if path.relative_to(root).parts[0] == "plots":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            if any(n == "visgail.plots" or n.startswith("visgail.plots.") for n in names):
                offenders.append(str(path.relative_to(root)))
    assert not offenders
