"""Helpers shared by the benchmark scripts."""

from __future__ import annotations

import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAD_DIR = ROOT.parent / "shared" / "assets" / "african_head"


def best_of(fn, repeat: int, before=None) -> tuple[float, object]:
    """The best of ``repeat`` timings of ``fn()`` (seconds) and its last result.

    ``before()``, when given, runs untimed before each call (e.g. to empty a cache).
    """
    best, out = float("inf"), None
    for _ in range(repeat):
        if before is not None:
            before()
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out
