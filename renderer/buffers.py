"""A pool of image-sized buffers that nobody else holds any more.

A fresh 800×800 buffer costs a page fault per 4 KiB on first touch (about
4 ms per frame for the half-dozen buffers a pass uses). :func:`empty` hands
back a pooled array of the same shape and dtype when no Frame, AOV view or
caller still refers to it — judged by its reference count, so a buffer the
caller kept (``frame.rgb``) is never overwritten.
"""

from __future__ import annotations

import sys
import threading

import numpy as np

#: Buffers kept per (shape, dtype) and in all (bytes).
PER_KEY = 8
MAX_BYTES = 512 << 20

_lock = threading.Lock()
_pool: dict[tuple, list[np.ndarray]] = {}
_bytes = 0
# References to a pooled array that is otherwise free: the pool's list entry and
# getrefcount's own argument.
_FREE_REFS = 2


def empty(shape, dtype) -> np.ndarray:
    """An uninitialised array like ``np.empty(shape, dtype)``, reused when possible."""
    global _bytes
    shape = tuple(int(s) for s in (shape if isinstance(shape, tuple) else (shape,)))
    dtype = np.dtype(dtype)
    key = (shape, dtype.str)
    with _lock:
        bucket = _pool.setdefault(key, [])
        for i in range(len(bucket)):
            if sys.getrefcount(bucket[i]) == _FREE_REFS:
                return bucket[i]
        arr = np.empty(shape, dtype)
        if len(bucket) < PER_KEY and _bytes + arr.nbytes <= MAX_BYTES:
            bucket.append(arr)
            _bytes += arr.nbytes
        return arr


def clear() -> None:
    """Drop every pooled buffer (arrays still in use stay valid)."""
    global _bytes
    with _lock:
        _pool.clear()
        _bytes = 0
