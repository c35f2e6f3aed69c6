"""Independent lockstep runs on worker processes (the studies and ``hil batch``)."""
from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor


def map_runs(fn: Callable, jobs: Sequence, max_workers: int | None = None) -> tuple[list, int]:
    """``[fn(job) for job in jobs]`` on up to ``max_workers`` processes (default: CPU count), in order.

    ``fn`` must be a module-level function (it is pickled). One worker runs in this process. Returns the
    results and the number of workers used.
    """
    workers = max(1, min(max_workers or os.cpu_count() or 1, len(jobs)))
    if workers == 1:
        return [fn(job) for job in jobs], 1
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(fn, jobs)), workers
