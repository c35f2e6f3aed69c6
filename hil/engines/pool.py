"""Independent lockstep runs on worker processes (the studies and ``hil batch``), locally or on a dask cluster.

Locally: a process pool on this machine. With ``scheduler="tcp://HOST:PORT"``: chunks of consecutive runs
submitted to a dask.distributed scheduler (the ``[dask]`` extra), whose workers need the same installation of
``tcc-hil`` (and any plan, config or model file at the same path). Either way the results come back in the
order of the jobs, and a run is deterministic (lockstep), so they are the same numbers wherever they ran.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor

from hil.core.config_loader import ConfigError
from hil.core.extras import require
from hil.core.progress import Progress

SCHEDULER_SCHEMES = ("tcp://", "tls://")
CONNECT_TIMEOUT_S = 10.0  # a scheduler that does not answer within this is a bad address (exit 2)
WORKERS_TIMEOUT_S = 60.0  # a scheduler with no worker after this cannot run anything
CHUNKS_PER_WORKER_THREAD = 4  # enough chunks to balance uneven runs, few enough to keep the overhead small


def map_runs(fn: Callable, jobs: Sequence, max_workers: int | None = None,
             scheduler: str | None = None, progress_label: str | None = None) -> tuple[list, int]:
    """``[fn(job) for job in jobs]`` on up to ``max_workers`` processes (default: CPU count), in order; with
    ``scheduler`` on that dask cluster's workers instead (``max_workers`` ignored).

    ``fn`` must be a module-level function (it is pickled). One local worker runs in this process. Returns the
    results and the number of workers used (a cluster's: its worker threads). ``progress_label``: show the
    local runs' progress with an ETA on stderr (``hil.core.progress``; silent for work done within 2 s).
    """
    if scheduler:
        return map_runs_on_cluster(fn, jobs, scheduler)
    workers = max(1, min(max_workers or os.cpu_count() or 1, len(jobs)))
    progress = Progress(len(jobs), progress_label or "", quiet=progress_label is None, delay_s=2.0)
    results = []
    with progress:
        if workers == 1:
            for job in jobs:
                results.append(fn(job))
                progress.advance()
            return results, 1
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for result in pool.map(fn, jobs):  # in order: a line counts the runs done up to the first still running
                results.append(result)
                progress.advance()
        return results, workers


def chunks_of(jobs: Sequence, n_chunks: int) -> list[list]:
    """``jobs`` cut into at most ``n_chunks`` runs of consecutive jobs, sizes differing by at most one."""
    n = max(1, min(n_chunks, len(jobs)))
    size, extra = divmod(len(jobs), n)
    out, start = [], 0
    for i in range(n):
        stop = start + size + (1 if i < extra else 0)
        out.append(list(jobs[start:stop]))
        start = stop
    return [c for c in out if c]


def run_chunk(fn: Callable, chunk: list) -> list:
    """One dask task: the runs of a chunk, in order (top level: a worker unpickles it)."""
    return [fn(job) for job in chunk]


def check_scheduler_address(scheduler: str) -> None:
    """``ConfigError`` unless ``scheduler`` looks like ``tcp://HOST:PORT`` (or ``tls://``)."""
    host_port = scheduler.split("://", 1)[-1]
    if not scheduler.startswith(SCHEDULER_SCHEMES) or ":" not in host_port or not host_port.rsplit(":", 1)[1].isdigit():
        raise ConfigError(f"--scheduler {scheduler}: expected tcp://HOST:PORT (a dask scheduler's address)")


def map_runs_on_cluster(fn: Callable, jobs: Sequence, scheduler: str) -> tuple[list, int]:
    """``[fn(job) for job in jobs]`` on the dask cluster at ``scheduler``, in chunks, in order. A scheduler that
    cannot be reached, or has no worker, is a ``ConfigError`` (one line, exit 2)."""
    check_scheduler_address(scheduler)
    require("distributed", "--scheduler")
    # optional extra [dask], heavy (tornado, msgpack...; ~0.5 s): imported only when a cluster is asked for
    import distributed

    try:
        client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"--scheduler {scheduler}: no dask scheduler answered within {CONNECT_TIMEOUT_S:g} s "
                          f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'no reply'})") from None
    with client:
        try:
            client.wait_for_workers(1, timeout=WORKERS_TIMEOUT_S)
        except (OSError, TimeoutError):
            raise ConfigError(f"--scheduler {scheduler}: the scheduler has no worker (none joined within "
                              f"{WORKERS_TIMEOUT_S:g} s; start one with 'dask worker {scheduler}')") from None
        threads = sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()) or 1
        chunks = chunks_of(jobs, threads * CHUNKS_PER_WORKER_THREAD)
        futures = client.map(run_chunk, [fn] * len(chunks), chunks, pure=False)
        results = client.gather(futures)
    return [result for chunk in results for result in chunk], threads
