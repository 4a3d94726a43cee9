"""Run a nogil kernel on every core.

The kernels are plain serial ``@njit(nogil=True)`` functions, called once per
thread. Two ways to share the work:

- :func:`parallel_for`: the first two arguments are ``(start, step)`` and thread
  k of n processes items k, k + n, k + 2n … — for kernels whose output layout
  depends on which thread did what (the two-pass triangle set-up).
- :func:`parallel_items`: the first argument is an int64 counter and threads
  claim items one at a time with :func:`claim`, so a thread that the machine
  delays (a busy 2-core VM) does not hold up the frame: the others take its rows.

Either way each item writes only its own outputs, so results never depend on
timing. Serial kernels also compile several times faster than ``prange`` ones,
which keeps the cold start short.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit

from . import config as C
from .atomics import _fetch_add

#: Worker threads used per kernel call (the calling thread is one of them).
N_THREADS = max(1, int(os.environ.get("CRYSTAL_STUDIO_THREADS", os.cpu_count() or 1)))
_pool = (
    ThreadPoolExecutor(max_workers=max(1, N_THREADS - 1), thread_name_prefix="cs-kernel")
    if N_THREADS > 1
    else None
)
#: Per calling thread: at most this many threads for its kernel calls (see :func:`limit`).
_local = threading.local()


def current_threads() -> int:
    """Threads a kernel call from this thread may use: N_THREADS, or less under :func:`limit`."""
    return min(N_THREADS, getattr(_local, "limit", N_THREADS))


@contextlib.contextmanager
def limit(n: int) -> Iterator[None]:
    """Within the block, kernel calls made *from this thread* use at most ``n`` threads.

    For callers that run several renders at once in one process (a Dask worker with
    two task threads): each render keeps to its share of the cores. Results do not
    depend on the thread count.
    """
    old = getattr(_local, "limit", None)
    _local.limit = max(1, int(n))
    try:
        yield
    finally:
        if old is None:
            del _local.limit
        else:
            _local.limit = old


def parallel_for(kernel, n_items: int, *args) -> None:
    """Call ``kernel(k, n, *args)`` for k in 0 … n-1 on n threads and wait.

    Parameters
    ----------
    kernel : numba dispatcher
        Compiled with ``nogil=True``; processes items ``k, k + n, …``.
    n_items : int
        How many items there are (fewer items use fewer threads).
    *args
        Passed through.
    """
    n = max(1, min(current_threads(), int(n_items)))
    if n == 1 or _pool is None:
        kernel(0, 1, *args)
        return
    futures = [_pool.submit(kernel, k, n, *args) for k in range(1, n)]
    kernel(0, n, *args)
    for f in futures:
        f.result()


@njit(**C.INLINE)
def claim(counter):
    """The next unclaimed item index (atomically ``counter[0]++``)."""
    return _fetch_add(counter, 1)


def parallel_items(kernel, n_items: int, *args) -> None:
    """Call ``kernel(counter, *args)`` on up to :func:`current_threads` threads and wait.

    The kernel loops ``i = claim(counter)`` until ``i >= n_items``.
    """
    counter = np.zeros(1, np.int64)
    n = max(1, min(current_threads(), int(n_items)))
    if n == 1 or _pool is None:
        kernel(counter, *args)
        return
    futures = [_pool.submit(kernel, counter, *args) for _ in range(1, n)]
    kernel(counter, *args)
    for f in futures:
        f.result()
