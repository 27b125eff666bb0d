"""Resumable sweeps over (variant, seed) jobs, spread over worker processes.

``run_sweep(fn, jobs, cache_dir=..., workers=2)`` calls ``fn(**job)`` for every job and
returns the results in the order of ``jobs``. It exists so that the experiment notebooks
can run their >= 5 seeds per variant on both cores and survive interruption:

- each job runs in a worker process (``spawn`` start method: no torch state is forked)
  with one torch thread, so ``workers`` jobs use ``workers`` cores; the workers stay up
  for the process's next sweep;
- a job's result depends only on its arguments (every random stream is seeded from
  them), so which worker runs it, and in which order, changes nothing;
- every finished job's result is written at once, atomically, to
  ``cache_dir/<fn name>-<hash of the arguments>.json``; a rerun (after a crash, a
  KeyboardInterrupt, or a changed later cell) reads finished jobs back instead of
  recomputing them. Delete the folder to recompute. The file also stores the function
  name and the arguments, and a file whose stored arguments differ is recomputed;
- an argument that is an absolute path (a run's weights folder) is keyed relative to
  ``cache_dir`` (``portable_job``), so a checkout moved or copied elsewhere with its
  ``runs/`` keeps its cache;
- the hash also covers ``code_version()``, a digest of the library's source, so a rerun
  after an edit of ``visgail`` recomputes every job (and a notebook that derives a
  checkpoint folder from ``job_key`` starts a fresh one) instead of reading results the
  old code made. Results made by older code stay on disk, unread: delete ``runs/`` to
  reclaim the space. It covers the CPU kernels asked of torch too
  (``visgail.kernels.requested_kernels``): AVX2 and AVX-512 kernels give other numbers;
- a worker whose sweep process is gone (killed alone, by a signal to its pid rather than
  its process group) exits within about ``ORPHAN_POLL_S``, its running job unfinished,
  instead of computing on for nobody.

``fn`` must be importable by its module path (a library function, not a notebook
lambda), take JSON-serialisable keyword arguments and return a JSON-serialisable dict.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import signal
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from visgail.atomic import atomic_write
from visgail.kernels import requested_kernels
from visgail.studies.ray_executor import ray_map, resolve_address
from visgail.studies.threads import use_one_torch_thread

FORMAT = "visgail-sweep-result"
EXECUTORS: tuple[str, ...] = ("local", "ray")
FIGURE_ONLY: tuple[str, ...] = ("plots",)
"""Sub-packages of ``visgail`` that draw figures and compute no result: ``code_version``
leaves them out, so that restyling a plot does not recompute hours of runs."""


@functools.cache
def code_version(root: str | Path | None = None) -> str:
    """16 hex digits of SHA-256 over the library's source: every ``*.py`` under ``root``
    (default: the installed ``visgail`` package) except ``FIGURE_ONLY``, by relative
    path and content. Any edit of a file a result can depend on changes it. Computed once
    per process, as the modules are imported once: restart a notebook's kernel after
    editing the library, so that it and its sweep workers load the new code."""
    base = Path(root) if root is not None else Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(base.rglob("*.py")):
        rel = path.relative_to(base)
        if rel.parts[0] in FIGURE_ONLY:
            continue
        digest.update(rel.as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def job_key(fn: Callable, job: dict[str, Any], context: dict[str, Any] | None = None) -> str:
    """``<fn name>-<12 hex digits>``: the cache file stem of ``fn(**job)`` under this
    ``code_version()`` and the kernels asked of torch (``requested_kernels``), and of
    ``context``, when given (see ``run_sweep``). ``run_sweep``
    keys ``portable_job(job, cache_dir)``, which is ``job`` itself unless an argument is
    an absolute path."""
    key = {"fn": f"{fn.__module__}.{fn.__qualname__}", "job": job, "code": code_version()}
    key |= {"kernels": requested_kernels()}  # AVX2 and AVX-512 kernels round differently (visgail.kernels)
    key |= {} if context is None else {"context": context}
    text = json.dumps(key, sort_keys=True)
    return f"{fn.__name__}-{hashlib.sha256(text.encode()).hexdigest()[:12]}"


def portable_job(job: dict[str, Any], cache_dir: str | Path) -> dict[str, Any]:
    """``job`` as its cache key and file hold it: each value that is an absolute path
    string written relative to ``cache_dir`` (``os.path.relpath``, POSIX separators), the
    other values as they are. Keyed so, ``/a/runs/x`` with its cache in ``/a/sweeps`` and
    ``/b/runs/x`` with its cache in ``/b/sweeps`` are one job: moving the tree moves both."""
    base = Path(cache_dir).resolve()
    return {
        k: Path(os.path.relpath(Path(v).resolve(), base)).as_posix() if isinstance(v, str) and os.path.isabs(v) else v
        for k, v in job.items()
    }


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
        and data.get("code") == code_version()
    )
    return data["result"] if ok else None


def _serialise(fn: Callable, job: dict[str, Any], result: dict, context: dict[str, Any] | None = None) -> str:
    payload = {"format": FORMAT, "fn": f"{fn.__module__}.{fn.__qualname__}", "job": job, "result": result,
               "code": code_version(), "kernels": requested_kernels()}  # fmt: skip
    if context is not None:
        payload["context"] = context
    return json.dumps(payload, sort_keys=True, allow_nan=False)


_BUSY = False
"""In a worker: whether it is running a job (``_call``)."""


def _on_interrupt(signum: int, frame: Any) -> None:
    # Jupyter interrupts (and shuts down) a kernel by signalling its process group, workers
    # included: a busy worker stops its job as before, an idle one (kept between sweeps)
    # leaves quietly instead of printing a KeyboardInterrupt traceback
    if _BUSY:
        raise KeyboardInterrupt
    os._exit(130)


ORPHAN_POLL_S: float = 1.0
"""Seconds between a worker's checks that the process that started it is still there."""


def _leave_when_orphaned(parent: int) -> None:
    # A sweep killed from outside (a SIGTERM or SIGKILL to its process alone, not its group)
    # would leave its spawned workers computing jobs whose results nobody can receive: the
    # worker's parent changes (to a reaper) when its own dies, and the worker then exits
    while os.getppid() == parent:
        time.sleep(ORPHAN_POLL_S)
    os._exit(1)


def _init_worker() -> None:
    use_one_torch_thread()
    signal.signal(signal.SIGINT, _on_interrupt)
    threading.Thread(target=_leave_when_orphaned, args=(os.getppid(),), daemon=True, name="orphan-watch").start()


def _call(fn: Callable, job: dict[str, Any]) -> dict:
    global _BUSY
    _BUSY = True
    try:
        return fn(**job)
    finally:
        _BUSY = False


_POOLS: dict[int, ProcessPoolExecutor] = {}


def _pool(workers: int) -> ProcessPoolExecutor:
    """This process's pool of ``workers`` spawned workers, started by the first sweep that
    needs it and kept for the next (each worker's start, importing torch, takes seconds;
    a notebook runs several sweeps)."""
    if workers not in _POOLS:  # a broken one was dropped by _run_on_pool
        _POOLS[workers] = ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=_init_worker)
    return _POOLS[workers]


def _drop_pool(workers: int) -> None:
    """Stop the kept pool (after a failure or an interrupt): the next sweep starts afresh."""
    pool = _POOLS.pop(workers, None)
    if pool is not None:
        pool.shutdown(wait=False, cancel_futures=True)


def _run_on_pool(fn: Callable, jobs: list[dict[str, Any]], todo: list[int], workers: int, done: Callable) -> None:
    """Run ``jobs[i]`` for ``i`` in ``todo`` on the kept pool, ``done(i, result)`` as each
    finishes. A pool whose idle workers were stopped (an interrupt between two sweeps)
    breaks (its next submit, or a job's result, raises ``BrokenProcessPool``): the jobs not
    yet done then run once more on a fresh pool."""
    left = list(todo)
    for attempt in range(2):
        pool = _pool(workers)
        try:
            futures = {pool.submit(_call, fn, jobs[i]): i for i in left}
            for future in as_completed(futures):
                done(futures[future], future.result())
                left.remove(futures[future])
            return
        except BrokenProcessPool:
            _drop_pool(workers)
            if attempt == 1:
                raise
        except BaseException:
            _drop_pool(workers)  # finished jobs are cached already
            raise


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
    keyed = [portable_job(job, cache) if cache is not None else job for job in jobs]
    paths = [cache / f"{job_key(fn, job, context)}.json" if cache is not None else None for job in keyed]
    results: list[dict | None] = [_read(p, fn, job, context) if p is not None else None for p, job in zip(paths, keyed)]
    todo = [i for i, r in enumerate(results) if r is None]
    bar = tqdm(
        total=len(jobs), initial=len(jobs) - len(todo), desc=desc or fn.__name__, unit="run", disable=not progress
    )

    def done(i: int, result: dict) -> None:
        if not isinstance(result, dict):
            raise TypeError(f"{fn.__name__} returned {type(result).__name__}, expected a dict")
        text = _serialise(fn, keyed[i], result, context)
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
            _run_on_pool(fn, jobs, todo, workers, done)
    finally:
        bar.close()
    return [r for r in results if r is not None]  # every job is done here
