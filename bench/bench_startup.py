"""Whole-process start-up of ``crystal-studio render crystal-sphere``: cold and warm.

Cold = an empty Numba cache (every kernel compiles); warm = the cache that run
left behind. Each is a fresh process, timed from exec to exit, rendering the
default preset at its full size (800×800, 4 samples).
Goals (issue 2): cold ≤ 30 s, warm ≤ 3 s.

Usage: ``.venv/bin/python bench/bench_startup.py [--warm-runs 3]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CLI = Path(sys.executable).with_name("crystal-studio")


def run(cache: str, out: Path) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    t0 = time.perf_counter()
    subprocess.run(
        [str(CLI), "render", "crystal-sphere", "-o", str(out), "--quiet"], env=env, check=True
    )
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warm-runs", type=int, default=3)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        cache, out = os.path.join(tmp, "numba"), Path(tmp) / "cs.png"
        cold = run(cache, out)
        warm = [run(cache, out) for _ in range(args.warm_runs)]
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    bare = time.perf_counter() - t0
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import numpy, numba, pydantic, PIL"], check=True)
    imports = time.perf_counter() - t0
    print(f"cold start (empty Numba cache): {cold:6.2f} s   goal ≤ 30 s")
    print(f"warm start (median of {len(warm)}):    {statistics.median(warm):6.2f} s   goal ≤ 3 s")
    print(f"peers: bare python {bare:.2f} s, importing numpy+numba+pydantic+PIL {imports:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
