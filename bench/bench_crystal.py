"""The default crystal look: crystal-sphere at 800×800, 4 AA samples, full refinement, warm.

Prints the whole progressive render (preview → full → AA waves) and its first coarse
preview, median of several runs, and the cost of each crystal feature at 1 sample.
Goals (issue 5): whole render ≤ 250 ms, preview ≤ 30 ms.

Usage: ``.venv/bin/python bench/bench_crystal.py [--repeat 8]``
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import crystal_studio as cs
import renderer
from crystal_studio.compile import compile_scene
from renderer import config as C


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=8)
    args = ap.parse_args(argv)
    renderer.warm_up()
    renderer.warm.wait_all()  # no compile in a second process beside the timings
    inputs = compile_scene(cs.load_scene("crystal-sphere"))
    for _ in renderer.render_progressive(inputs, 800, 800, 4):
        pass
    whole, preview = [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        for f in renderer.render_progressive(inputs, 800, 800, 4):
            if f.pass_name == "preview":
                preview.append(time.perf_counter() - t0)
        whole.append(time.perf_counter() - t0)
    w, p = statistics.median(whole) * 1e3, statistics.median(preview) * 1e3
    print(f"crystal-sphere 800x800 4 spp: median {w:7.1f} ms (best {min(whole) * 1e3:.1f})"
          f"   goal ≤ 250 ms: {'met' if w <= 250 else 'NOT met'}")
    print(f"first preview:               median {p:7.1f} ms"
          f"   goal ≤ 30 ms: {'met' if p <= 30 else 'NOT met'}")

    def one(x):
        renderer.render(x, 800, 800, 1)
        ts = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            renderer.render(x, 800, 800, 1)
            ts.append(time.perf_counter() - t0)
        return statistics.median(ts) * 1e3

    def without(*flags):
        f = inputs.flags.copy()
        for k in flags:
            f[k] = 0
        return dataclasses.replace(inputs, flags=f)

    full = one(inputs)
    print(f"1 spp: all features {full:.1f} ms; without solid facets "
          f"{one(without(C.FLAG_SOLID_FACETS)):.1f}; without crystal "
          f"{one(without(C.FLAG_CRYSTAL)):.1f}; plain Blinn-Phong "
          f"{one(without(C.FLAG_SOLID_FACETS, C.FLAG_CRYSTAL)):.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
