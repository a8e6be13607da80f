"""How many threads the world's compiled kernels may use.

At most numba's pool (``NUMBA_NUM_THREADS``, by default the machine's logical CPUs), lowered for the calling
thread by :func:`limit_threads` and per plume by its ``threads`` option. Monte Carlo workers fly their missions
under ``limit_threads(1)``, so that N workers on N cores do not oversubscribe them. With one thread the serial
twins of the kernels run and numba's thread pool is never started. Results do not depend on the thread count.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TypeVar

import numba

_local = threading.local()
K = TypeVar("K")


def twin(serial: K, parallel: K, threads: int) -> K:
    """The kernel to run: ``serial`` for one thread, else ``parallel`` with numba's threads for the calling thread
    set to ``threads`` (the twins of :func:`plumetrace.world._kernels.serial_and_parallel`)."""
    if threads <= 1:
        return serial
    numba.set_num_threads(threads)
    return parallel


def thread_limit() -> int:
    """Threads the calling thread's kernels may use: numba's pool, or less under :func:`limit_threads`."""
    pool = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    return min(pool, getattr(_local, "limit", pool))


@contextmanager
def limit_threads(n: int) -> Iterator[None]:
    """Within the block, the calling thread's kernels use at most ``n`` (>= 1) threads."""
    if n < 1:
        raise ValueError(f"limit_threads needs n >= 1, got {n}")
    previous = getattr(_local, "limit", None)
    _local.limit = n if previous is None else min(n, previous)
    try:
        yield
    finally:
        if previous is None:
            del _local.limit
        else:
            _local.limit = previous
