"""Sweep jobs as Ray tasks (issue 12): ``visgail.studies.sweep.run_sweep(..., executor="ray")``.

Each ``fn(**job)`` becomes one task with ``num_cpus=1`` that runs torch on one thread,
so a cluster of N cores runs N jobs at a time; the driver (the process calling
``run_sweep``) receives every result and writes the same cache files as the local pool,
one at a time, so nothing is written twice and a crash of the driver loses only what had
not come back. A task whose worker process dies (killed, out of memory, a lost node) is
retried by Ray up to ``MAX_RETRIES`` times; an exception raised by ``fn`` is not retried
and reaches the caller.

Where to connect: an explicit ``address`` (``"host:port"`` of a running head node, from
``ray start --head``), else ``$VISGAIL_RAY_ADDRESS``, else a Ray instance this process has
already started (``ray.init(...)``), else a new local instance. An address that does not
answer within ``connect_timeout`` seconds raises ``ConnectionError`` naming it, before
anything is submitted. Ray's token authentication is left as this version sets it (on
for local instances); the README's "On a cluster" says how the token reaches the nodes.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Callable, Sequence
from typing import Any

from visgail.studies.threads import use_one_torch_thread

ADDRESS_ENV = "VISGAIL_RAY_ADDRESS"
"""Environment variable naming the head node, as ``ray start --address`` takes it."""
MAX_RETRIES = 3
"""Retries of a task whose worker died (Ray's ``max_retries``)."""


def resolve_address(address: str | None) -> str | None:
    """``address``, else ``$VISGAIL_RAY_ADDRESS`` (empty: unset), else None."""
    return address or os.environ.get(ADDRESS_ENV) or None


def check_reachable(address: str, timeout: float) -> None:
    """``ConnectionError`` naming ``address`` unless a TCP connection to it opens in time."""
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"Ray address {address!r} must be 'host:port' (as printed by `ray start --head`)")
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout):
            pass
    except OSError as err:
        raise ConnectionError(f"no Ray head node answers at {address!r} within {timeout:g} s: {err}") from None


def connect(address: str | None, *, connect_timeout: float = 30.0) -> None:
    """Join the cluster at ``address`` (module docstring), or reuse or start a local one."""
    import ray

    if address is not None:
        check_reachable(address, connect_timeout)
    if ray.is_initialized():
        return
    ray.init(address=address, log_to_driver=False, include_dashboard=False)


def _task(fn: Callable[..., dict], job: dict[str, Any]) -> dict:
    use_one_torch_thread()  # before each task: a Ray worker process runs many
    return fn(**job)


def ray_map(
    fn: Callable[..., dict],
    jobs: Sequence[dict[str, Any]],
    done: Callable[[int, dict], None],
    *,
    address: str | None = None,
    connect_timeout: float = 30.0,
) -> None:
    """Run ``fn(**jobs[i])`` for every ``i`` as a Ray task and call ``done(i, result)`` in
    this process as each one finishes (in finishing order)."""
    import ray

    connect(resolve_address(address), connect_timeout=connect_timeout)
    remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(_task)
    pending = {remote.remote(fn, dict(job)): i for i, job in enumerate(jobs)}
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            i = pending.pop(ready[0])
            done(i, ray.get(ready[0]))
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
