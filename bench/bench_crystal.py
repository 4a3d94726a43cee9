"""The default crystal look: crystal-sphere at 800×800, 4 AA samples, full refinement, warm.

Prints the whole progressive render (preview → full → AA waves) and its first coarse
preview, median of several runs; the same render with every AA sample's shadow looked up
(``shadow_reuse=False``); and the cost of each crystal feature at 1 sample.
Goals (issue 5): whole render ≤ 250 ms, preview ≤ 30 ms.

Peer, measured in the same run in alternating blocks: pyvista offscreen (VTK on Mesa
llvmpipe) drawing the same sphere mesh at the same size with smooth Phong shading and
4× supersampling (SSAA), render + read-back. VTK draws no facets, Fresnel or
environment, so the ratio is a yardstick of the machine's speed at the moment (this
host's speed drifts by ±50 % over a day), not a like-for-like race.

Usage: ``.venv/bin/python bench/bench_crystal.py [--repeat 8]``
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

from _common import vtk_light_and_camera, warm_all

import crystal_studio as cs
import renderer
from crystal_studio.compile import compile_scene
from renderer import layout as L


def vtk_sphere(scene, inputs, size: int):
    """A pyvista offscreen plotter with the scene's world mesh, first light and camera, 4× SSAA."""
    import numpy as np
    import pyvista as pv

    faces = np.column_stack([np.full(len(inputs.triangles), 3), inputs.triangles]).ravel()
    poly = pv.PolyData(inputs.positions.astype(np.float64), faces)
    poly.point_data["Normals"] = inputs.normals
    poly.point_data.active_normals_name = "Normals"
    pl = pv.Plotter(off_screen=True, window_size=(size, size), lighting="none")
    pl.add_mesh(poly, color=(0.1, 0.2, 0.6), smooth_shading=True, specular=0.9,
                specular_power=100)
    vtk_light_and_camera(pl, scene)
    pl.enable_anti_aliasing("ssaa")
    pl.show(auto_close=False)
    return pl


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=8)
    args = ap.parse_args(argv)
    warm_all()
    scene = cs.load_scene("crystal-sphere")
    inputs = compile_scene(scene)

    def whole_render(reuse=True):
        # One whole progressive render: (seconds to the first preview, seconds in all).
        t0 = time.perf_counter()
        first = None
        for f in renderer.render_progressive(inputs, 800, 800, 4, shadow_reuse=reuse):
            if f.pass_name == "preview":
                first = time.perf_counter() - t0
        return first, time.perf_counter() - t0

    try:
        pl = vtk_sphere(scene, inputs, 800)

        def vtk_frame():
            t0 = time.perf_counter()
            pl.render()
            pl.screenshot(return_img=True)
            return time.perf_counter() - t0
    except Exception as e:  # no VTK / no GL here: ours still stands
        print(f"VTK peer unavailable: {e.__class__.__name__}: {e}")
        pl = None
    # Ours and the peer in alternating blocks of two, so both meet the same noise; each
    # block's first call is not timed.
    whole, preview, peer, lookup = [], [], [], []
    for _ in range(max(1, args.repeat // 2)):
        whole_render()
        for _ in range(2):
            p, w = whole_render()
            preview.append(p)
            whole.append(w)
        whole_render(False)
        lookup += [whole_render(False)[1], whole_render(False)[1]]
        if pl is not None:
            vtk_frame()
            peer += [vtk_frame(), vtk_frame()]
    w, p = statistics.median(whole) * 1e3, statistics.median(preview) * 1e3
    print(f"crystal-sphere 800x800 4 spp: median {w:7.1f} ms (best {min(whole) * 1e3:.1f})"
          f"   goal ≤ 250 ms: {'met' if w <= 250 else 'NOT met'}")
    print(f"  the same, every AA sample's shadow looked up (no reuse): median "
          f"{statistics.median(lookup) * 1e3:.1f} ms")
    print(f"first preview:               median {p:7.1f} ms"
          f"   goal ≤ 30 ms: {'met' if p <= 30 else 'NOT met'}")
    if pl is not None:
        pl.close()
        v = statistics.median(peer) * 1e3
        print(f"peer, same minutes: VTK llvmpipe smooth Phong 4x SSAA {v:.1f} ms: "
              f"ratio ours / VTK {w / v:.2f}x")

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
          f"{one(without(L.FLAG_SOLID_FACETS)):.1f}; without crystal "
          f"{one(without(L.FLAG_CRYSTAL)):.1f}; plain Blinn-Phong "
          f"{one(without(L.FLAG_SOLID_FACETS, L.FLAG_CRYSTAL)):.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
