"""Resumable sweeps over (variant, seed) jobs, spread over worker processes.

``run_sweep(fn, jobs, cache_dir=..., workers=2)`` calls ``fn(**job)`` for every job and
returns the results in the order of ``jobs``. It exists so that the experiment notebooks
can run their >= 5 seeds per variant on both cores and survive interruption:

- each job runs in a worker process (``spawn`` start method: no torch state is forked)
  with one torch thread, so ``workers`` jobs use ``workers`` cores;
- a job's result depends only on its arguments (every random stream is seeded from
  them), so which worker runs it, and in which order, changes nothing;
- every finished job's result is written at once, atomically, to
  ``cache_dir/<fn name>-<hash of the arguments>.json``; a rerun (after a crash, a
  KeyboardInterrupt, or a changed later cell) reads finished jobs back instead of
  recomputing them. Delete the folder to recompute. The file also stores the function
  name and the arguments, and a file whose stored arguments differ is recomputed.

``fn`` must be importable by its module path (a library function, not a notebook
lambda), take JSON-serialisable keyword arguments and return a JSON-serialisable dict.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from visgail.atomic import atomic_write
from visgail.studies.ray_executor import ray_map, resolve_address

FORMAT = "visgail-sweep-result"
EXECUTORS: tuple[str, ...] = ("local", "ray")


def job_key(fn: Callable, job: dict[str, Any], context: dict[str, Any] | None = None) -> str:
    """``<fn name>-<12 hex digits>``: the cache file stem of ``fn(**job)`` (and of
    ``context``, when given: see ``run_sweep``)."""
    key = {"fn": f"{fn.__module__}.{fn.__qualname__}", "job": job} | ({} if context is None else {"context": context})
    text = json.dumps(key, sort_keys=True)
    return f"{fn.__name__}-{hashlib.sha256(text.encode()).hexdigest()[:12]}"


def _read(path: Path, fn: Callable, job: dict[str, Any], context: dict[str, Any] | None = None) -> dict | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None  # missing or half-written by a killed process: recompute
    ok = (
        isinstance(data, dict)
        and data.get("format") == FORMAT
        and data.get("fn") == f"{fn.__module__}.{fn.__qualname__}"
        and data.get("job") == json.loads(json.dumps(job))
        and data.get("context") == json.loads(json.dumps(context))
    )
    return data["result"] if ok else None


def _serialise(fn: Callable, job: dict[str, Any], result: dict, context: dict[str, Any] | None = None) -> str:
    payload = {"format": FORMAT, "fn": f"{fn.__module__}.{fn.__qualname__}", "job": job, "result": result}
    if context is not None:
        payload["context"] = context
    return json.dumps(payload, sort_keys=True, allow_nan=False)


def _init_worker() -> None:
    os.environ["OMP_NUM_THREADS"] = "1"
    import torch

    torch.set_num_threads(1)


def _call(fn: Callable, job: dict[str, Any]) -> dict:
    return fn(**job)


def run_sweep(
    fn: Callable[..., dict],
    jobs: Sequence[dict[str, Any]],
    *,
    cache_dir: str | Path | None,
    workers: int = 2,
    desc: str | None = None,
    progress: bool = True,
    executor: str | None = None,
    address: str | None = None,
    connect_timeout: float = 30.0,
    context: dict[str, Any] | None = None,
) -> list[dict]:
    """``[fn(**job) for job in jobs]``, computed on ``workers`` processes (1: in this
    process) and cached per job in ``cache_dir`` (None: no cache).

    ``executor``: ``"local"`` (this machine's process pool) or ``"ray"`` (one Ray task a
    job, ``visgail.studies.ray_executor``; ``workers`` is then the cluster's business);
    None picks ``"ray"`` when ``address`` or ``$VISGAIL_RAY_ADDRESS`` names a head node,
    else ``"local"``. Either way the results, and the cache files, are the same.

    ``context``: JSON-ready values that the jobs' results depend on but their arguments do
    not name, typically the values of the budget a job names (``budget="full"``). They
    join each cache key and file, so changing a budget's definition recomputes its jobs
    instead of reading results of the old one."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if executor is None:
        executor = "ray" if resolve_address(address) else "local"
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}: choose one of {list(EXECUTORS)}")
    jobs = [dict(job) for job in jobs]
    for job in jobs:
        json.dumps(job)  # fail early, naming nothing half-done, on arguments a cache cannot key
    json.dumps(context)
    cache = Path(cache_dir) if cache_dir is not None else None
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    paths = [cache / f"{job_key(fn, job, context)}.json" if cache is not None else None for job in jobs]
    results: list[dict | None] = [_read(p, fn, job, context) if p is not None else None for p, job in zip(paths, jobs)]
    todo = [i for i, r in enumerate(results) if r is None]
    bar = tqdm(
        total=len(jobs), initial=len(jobs) - len(todo), desc=desc or fn.__name__, unit="run", disable=not progress
    )

    def done(i: int, result: dict) -> None:
        if not isinstance(result, dict):
            raise TypeError(f"{fn.__name__} returned {type(result).__name__}, expected a dict")
        text = _serialise(fn, jobs[i], result, context)
        if paths[i] is not None:
            with atomic_write(paths[i]) as f:
                f.write(text.encode())
        results[i] = json.loads(text)["result"]  # the same object a cache hit gives
        bar.update(1)

    try:
        if executor == "ray" and todo:
            ray_map(fn, [jobs[i] for i in todo], lambda k, result: done(todo[k], result), address=address,
                    connect_timeout=connect_timeout)  # fmt: skip
        elif workers == 1 or len(todo) <= 1:
            for i in todo:
                done(i, fn(**jobs[i]))
        else:
            pool = ProcessPoolExecutor(
                min(workers, len(todo)), mp_context=get_context("spawn"), initializer=_init_worker
            )
            try:
                futures = {pool.submit(_call, fn, jobs[i]): i for i in todo}
                for future in as_completed(futures):
                    done(futures[future], future.result())
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)  # finished jobs are cached already
                raise
            pool.shutdown()
    finally:
        bar.close()
    return [r for r in results if r is not None]  # every job is done here
