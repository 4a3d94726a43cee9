"""Helpers shared by the benchmark scripts."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAD_DIR = ROOT.parent / "shared" / "assets" / "african_head"


def timeit(fn, repeat: int = 20, warmup: int = 3) -> tuple[float, float]:
    """Median and minimum wall time of ``fn()`` in milliseconds."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times), min(times)
