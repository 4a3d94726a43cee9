"""Time the tileable Voronoi normal-map bake (issue 5 goal: 1024² warm ≤ 200 ms on 2 cores).

Warm = kernels compiled (or loaded from the Numba cache) by a first bake. Prints the
best of a few runs for 1024² and 4096², without and with the Perlin warp, plus the
8-bit encode. Asserts nothing.

Run: ``python bench/bench_voronoi.py [--repeat 5] [--cells 24]``
"""

from __future__ import annotations

import argparse
import time

from renderer.threads import N_THREADS
from renderer.voronoi import bake_voronoi_normals, encode_normals


def _best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (best is shown)")
    ap.add_argument("--cells", type=int, default=24, help="cells across the tile")
    args = ap.parse_args()
    t0 = time.perf_counter()
    bake_voronoi_normals(4, 4, 16, 16, edge_width=0.1, warp=0.1)
    print(f"first bake (compile or cache load): {time.perf_counter() - t0:.2f} s")
    print(f"threads: {N_THREADS}, cells: {args.cells}, edge width 0.04, tilt 18°")
    for size in (1024, 4096):
        repeat = args.repeat if size <= 1024 else max(1, args.repeat // 2)
        for label, warp in (("no warp", 0.0), ("warp 0.3", 0.3)):

            def bake(size=size, warp=warp):
                return bake_voronoi_normals(
                    args.cells, args.cells, size, size, edge_width=0.04, warp=warp
                )

            seconds = _best(bake, repeat)
            goal = "  (goal ≤ 200 ms)" if size == 1024 and warp == 0 else ""
            print(f"bake {size}², {label}: {seconds * 1e3:8.1f} ms{goal}")
        n = bake_voronoi_normals(args.cells, args.cells, size, size, edge_width=0.04)
        seconds = _best(lambda n=n: encode_normals(n), repeat)
        print(f"encode {size}² to 8-bit:  {seconds * 1e3:8.1f} ms")


if __name__ == "__main__":
    main()
