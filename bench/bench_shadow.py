"""Shadow maps: a 2048² map of a 1 M-triangle mesh, teapot-shadows and teapot-lamp at 800×800.

Ours: ``renderer.shadow.shadow_maps`` (the renderer's own vertex, clip and raster
stages from the light), with its scene cache emptied before each run; then the
``teapot-shadows`` preset at 800×800, 1 sample, 3×3 PCF, warm, with the map cached
(a material or camera edit) and with it rebuilt (a geometry or light edit).
Peer, in the same run: VTK (pyvista offscreen, Mesa) drawing the same 1 M-triangle
mesh into a 2048² window and reading back its depth buffer.
Goals (issue 6): map ≤ 300 ms; teapot + floor frame ≤ 60 ms.

Usage: ``.venv/bin/python bench/bench_shadow.py [--repeat 5]``
"""

from __future__ import annotations

import argparse
import os

import numpy as np
from _common import best_of, warm_all

import crystal_studio as cs
import renderer
from crystal_studio.compile import compile_scene
from renderer import shadow


def vtk_depth(mesh, size: int, direction):
    import pyvista as pv

    faces = np.column_stack([np.full(len(mesh.triangles), 3), mesh.triangles]).ravel()
    poly = pv.PolyData(mesh.positions.astype(np.float64), faces)
    pl = pv.Plotter(off_screen=True, window_size=(size, size))
    pl.add_mesh(poly)
    pl.camera.position = tuple(-3 * np.asarray(direction, float))
    pl.camera.focal_point = (0, 0, 0)
    pl.camera.parallel_projection = True
    pl.show(auto_close=False)

    def frame():
        pl.render()
        return pl.get_image_depth()

    return frame


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    warm_all()
    sphere = {"primitive": "uv_sphere", "segments": 1000, "rings": 500}
    big = cs.load_scene({
        "lights": [{"kind": "directional", "direction": [0.3, -1, 0.2], "shadows": True}],
        "objects": [{"name": "big", "mesh": sphere}],
        "shading": {"shadows": True, "shadow_map": {"resolution": 2048}},
    })
    inputs = compile_scene(big)
    shadow.shadow_maps(inputs)  # compile / page in
    t_map, sm = best_of(lambda: shadow.shadow_maps(inputs), args.repeat, shadow._cache.clear)
    cover = np.isfinite(sm.maps[0]).mean()
    print(f"machine: {os.cpu_count()} cores")
    print(f"shadow map 2048², {len(inputs.triangles):,} triangles (coverage {cover:.0%}): "
          f"{t_map * 1e3:7.1f} ms   goal ≤ 300 ms: {'met' if t_map <= 0.3 else 'NOT met'}")
    try:
        peer = vtk_depth(cs.load_mesh(sphere), 2048, (0.3, -1, 0.2))
        peer()
        t_vtk, _ = best_of(peer, args.repeat)
        print(f"VTK 2048² draw + depth read-back, same mesh: {t_vtk * 1e3:7.1f} ms   "
              f"ratio ours / VTK {t_map / t_vtk:.2f}x")
    except Exception as e:  # no VTK / no EGL: still report ours
        print(f"VTK peer unavailable: {e.__class__.__name__}: {e}")

    tea = compile_scene(cs.load_scene("teapot-shadows"))
    renderer.render(tea, 800, 800, 1)
    t_warm, _ = best_of(lambda: renderer.render(tea, 800, 800, 1), args.repeat * 3)
    t_cold, _ = best_of(lambda: renderer.render(tea, 800, 800, 1), args.repeat, shadow._cache.clear)
    print(f"teapot-shadows 800x800, 1 spp, 3x3 PCF: {t_warm * 1e3:6.1f} ms with the map cached, "
          f"{t_cold * 1e3:6.1f} ms rebuilding it   goal ≤ 60 ms: "
          f"{'met' if t_cold <= 0.06 else ('cached only' if t_warm <= 0.06 else 'NOT met')}")

    lamp = compile_scene(cs.load_scene("teapot-lamp"))  # a point light: six 1024² faces
    renderer.render(lamp, 800, 800, 1)
    l_warm, _ = best_of(lambda: renderer.render(lamp, 800, 800, 1), args.repeat * 3)
    l_cold, _ = best_of(lambda: renderer.render(lamp, 800, 800, 1), args.repeat,
                        shadow._cache.clear)
    print(f"teapot-lamp 800x800, 1 spp, point light (cube map 6x1024², Poisson PCF): "
          f"{l_warm * 1e3:6.1f} ms with the maps cached, {l_cold * 1e3:6.1f} ms rebuilding them")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
