"""Run a nogil kernel on every core: each thread takes an interleaved share.

The kernels are plain serial ``@njit(nogil=True)`` functions whose first two
arguments are ``(start, step)``: thread k of n processes items k, k + n, k + 2n …
(rows, tiles or triangles). Interleaving balances the load without a scheduler,
outputs are disjoint, so the result never depends on timing. Serial kernels
also compile several times faster than ``prange`` ones, which keeps the cold
start short.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

#: Worker threads used per kernel call (the calling thread is one of them).
N_THREADS = max(1, int(os.environ.get("CRYSTAL_STUDIO_THREADS", os.cpu_count() or 1)))
_pool = (
    ThreadPoolExecutor(max_workers=max(1, N_THREADS - 1), thread_name_prefix="cs-kernel")
    if N_THREADS > 1
    else None
)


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
    n = max(1, min(N_THREADS, int(n_items)))
    if n == 1 or _pool is None:
        kernel(0, 1, *args)
        return
    futures = [_pool.submit(kernel, k, n, *args) for k in range(1, n)]
    kernel(0, n, *args)
    for f in futures:
        f.result()
