"""Frame time of the textured African head at 800×800, 1 sample, warm — ours vs VTK.

Ours: ``renderer.render`` on the compiled scene (diffuse + specular map, one
directional light, Blinn-Phong), and again with the tangent-space normal map
too. Peer, measured in the same run: pyvista offscreen (VTK on Mesa llvmpipe
through EGL) rendering the same mesh and diffuse texture with the same camera,
*including* reading the image back (VTK has no normal map).
Goals: ours ≤ 25 ms and ≤ 0.5× VTK (issue 2); with the normal map ≤ 30 ms and
≤ 0.6× VTK (issue 3).

Usage: ``.venv/bin/python bench/bench_render.py [--size 800] [--repeat 30]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np
from _common import HEAD_DIR, vtk_light_and_camera, warm_all

import crystal_studio as cs
import renderer
from crystal_studio.compile import compile_scene
from renderer.threads import N_THREADS


def head_scene(size: int, normal_map: bool = False) -> cs.Scene:
    maps = {"normal_map": str(HEAD_DIR / "african_head_nm_tangent.tga")} if normal_map else {}
    return cs.load_scene(
        {
            "image": {"width": size, "height": size, "background": {"color": [0.1, 0.1, 0.12]}},
            "camera": {
                "position": [0.6, 0.3, 3.2],
                "target": [0, 0, 0],
                "up": [0, 1, 0],
                "fov_y_deg": 40,
                "near": 0.1,
                "far": 100,
            },
            "lights": [
                {"kind": "directional", "direction": [-0.4, -0.3, -1], "intensity": 1.0},
                {"kind": "ambient", "intensity": 0.15},
            ],
            "objects": [
                {
                    "name": "head",
                    "mesh": {"path": str(HEAD_DIR / "african_head.obj")},
                    "material": {
                        "base_color": [1, 1, 1],
                        "diffuse": 0.9,
                        "specular": 0.4,
                        "shininess": 24,
                        "texture": str(HEAD_DIR / "african_head_diffuse.tga"),
                        "specular_map": str(HEAD_DIR / "african_head_spec.tga"),
                        **maps,
                    },
                }
            ],
            "shading": {"antialiasing": {"samples": 1}},
        }
    )


def vtk_plotter(scene: cs.Scene, size: int):
    """A pyvista offscreen plotter showing the same mesh, texture, light and camera."""
    import pyvista as pv
    from PIL import Image

    mesh = cs.load_mesh(scene.objects[0].mesh.path)
    faces = np.column_stack([np.full(len(mesh.triangles), 3), mesh.triangles]).ravel()
    poly = pv.PolyData(mesh.positions.astype(np.float64), faces)
    poly.active_texture_coordinates = mesh.uvs
    poly.point_data["Normals"] = mesh.normals
    poly.point_data.active_normals_name = "Normals"
    with Image.open(HEAD_DIR / "african_head_diffuse.tga") as im:
        # VTK's texture origin is the bottom-left corner.
        tex = pv.Texture(np.ascontiguousarray(np.asarray(im.convert("RGB"))[::-1]))
    pl = pv.Plotter(off_screen=True, window_size=(size, size), lighting="none")
    pl.add_mesh(poly, texture=tex, smooth_shading=True, specular=0.4, specular_power=24)
    vtk_light_and_camera(pl, scene)
    pl.show(auto_close=False)
    return pl


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=800)
    ap.add_argument("--repeat", type=int, default=40)
    ap.add_argument("--save", help="write our image here (PNG)")
    args = ap.parse_args(argv)
    if not (HEAD_DIR / "african_head.obj").exists():
        print(f"needs the test model in {HEAD_DIR}", file=sys.stderr)
        return 1
    warm_all()
    scene = head_scene(args.size)
    inputs = compile_scene(scene)
    n = args.size
    frame = renderer.render(inputs, n, n, 1)
    cov = (frame.aovs["object_id"] >= 0).mean()
    print(f"machine: {os.cpu_count()} cores, renderer threads {N_THREADS}")
    print(
        f"scene: African head, {len(inputs.triangles)} triangles, {n}x{n}, 1 sample, "
        f"coverage {cov:.1%}, diffuse + specular map"
    )
    if args.save:
        from crystal_studio.images import save_image

        save_image(args.save, frame.rgb)
    nm_inputs = compile_scene(head_scene(args.size, normal_map=True))
    steps = {
        "ours": lambda: renderer.render(inputs, n, n, 1),
        "ours_nm": lambda: renderer.render(nm_inputs, n, n, 1),
        "ours+compile": lambda: cs.render(scene, samples=1),
    }
    try:
        pl = vtk_plotter(scene, n)
        info = pl.ren_win.ReportCapabilities().splitlines()[:3]

        def vtk_frame():
            pl.render()
            return pl.screenshot(return_img=True)

        steps["vtk"] = vtk_frame
    except Exception as e:  # no VTK / no EGL: still report ours
        print(f"VTK peer unavailable: {e.__class__.__name__}: {e}")
    # Alternate the contenders in short blocks, so they meet the same machine noise but
    # neither runs while the other's threads (llvmpipe's) are still winding down.
    times = {k: [] for k in steps}
    block = 5
    for _ in range(max(1, args.repeat // block)):
        for k, fn in steps.items():
            fn()  # first call of a block: warm-up, not timed
            for _ in range(block):
                t0 = time.perf_counter()
                fn()
                times[k].append((time.perf_counter() - t0) * 1e3)
    med = {k: statistics.median(v) for k, v in times.items()}
    labels = {
        "ours": "ours  renderer.render      ",
        "ours_nm": "ours  + normal map         ",
        "ours+compile": "ours  cs.render (+compile) ",
        "vtk": "VTK   render + read-back   ",
    }
    for k, v in times.items():
        print(f"{labels[k]} median {med[k]:7.2f} ms   best {min(v):7.2f} ms")
    if "vtk" in med:
        print(f"      ({'; '.join(x.strip() for x in info if x.strip())})")
        pl.close()
        for k, goal in (("ours", 0.5), ("ours_nm", 0.6)):
            ratio = med[k] / med["vtk"]
            print(
                f"ratio {k:7s} / VTK (median) {ratio:6.2f}x   goal ≤ {goal}x: "
                f"{'met' if ratio <= goal else 'NOT met'}"
            )
    for k, goal in (("ours", 25), ("ours_nm", 30)):
        print(f"{k} median ≤ {goal} ms: {'met' if med[k] <= goal else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
