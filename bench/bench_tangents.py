"""Time tangent_frames in every mode on a ~1 M-triangle UV sphere (warm kernels).

Run: ``python bench/bench_tangents.py [--triangles N] [--repeat R]``. Prints
figures (goal: at most 1 s a mode); asserts nothing.
"""

from __future__ import annotations

import argparse
import time

from _common import best_of

from crystal_studio.mesh import make_primitive
from crystal_studio.mesh.tangents import MODES, clear_tangent_cache, face_tangents, tangent_frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--triangles", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    segments = 1000
    rings = max(3, round(args.triangles / (2 * segments)) + 1)
    mesh = make_primitive({"primitive": "uv_sphere", "segments": segments, "rings": rings})
    print(f"uv_sphere {segments}x{rings}: {mesh.triangle_count:,} triangles, "
          f"{mesh.vertex_count:,} vertices")
    small = make_primitive({"primitive": "uv_sphere", "segments": 8, "rings": 4})
    t0 = time.perf_counter()
    for mode in MODES:  # compile or load the cached kernels
        tangent_frames(small, mode)
    face_tangents(small)
    print(f"warm-up (kernel compile or cache load): {time.perf_counter() - t0:.2f} s")
    t, _ = best_of(lambda: face_tangents(mesh), args.repeat, clear_tangent_cache)
    print(f"  face_tangents  {t:6.3f} s best of {args.repeat}")
    for mode in MODES:
        t, frames = best_of(
            lambda m=mode: tangent_frames(mesh, m), args.repeat, clear_tangent_cache
        )
        print(f"  {mode:13s}  {t:6.3f} s best of {args.repeat}  "
              f"({frames.mesh.vertex_count:,} vertices, fallback {frames.fallback_count})")


if __name__ == "__main__":
    main()
