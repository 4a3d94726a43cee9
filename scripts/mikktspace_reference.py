"""Make the MikkTSpace reference data in tests/data/mikktspace/ (a dev tool, not run by CI).

Two steps, two interpreters:

1. ``python scripts/mikktspace_reference.py objs`` (the project's venv) writes the
   test meshes as OBJ files (v / vt / vn per vertex, triangles) into
   ``tests/data/mikktspace/``.
2. ``BPY_PYTHON scripts/mikktspace_reference.py dump [EXTRA.obj ...]`` (a Python
   with Blender as a module: ``pip install "bpy==4.2.*"`` in a throwaway venv)
   imports every OBJ there (and the extra ones) with Blender's OBJ importer,
   axes kept (forward +Y, up +Z), computes ``mesh.calc_tangents()`` and writes
   ``NAME.npz`` per mesh with, per loop (triangle f, corner i, in file order):
   ``triangle``, ``corner``, ``position`` (float32), ``uv`` (float32),
   ``tangent`` (float32), ``sign`` (int8, Blender's bitangent_sign) and
   ``blender_version``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE.parent / "tests" / "data" / "mikktspace"


# ----------------------------------------------------------------- step 1: meshes


def write_obj(path: Path, positions, uvs, normals, triangles) -> None:
    """One v / vt / vn per vertex (9 significant digits: float32 exact), 1-based faces."""
    lines = ["# Crystal Studio MikkTSpace test mesh"]
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in np.asarray(positions, np.float32)]
    lines += [f"vt {u:.9g} {v:.9g}" for u, v in np.asarray(uvs, np.float32)]
    lines += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in np.asarray(normals, np.float32)]
    lines.append("s 1")
    lines += ["f " + " ".join(f"{i}/{i}/{i}" for i in (t + 1)) for t in triangles]
    path.write_text("\n".join(lines) + "\n")


def _grid(nu: int, nv: int):
    """Vertex ids and the two triangles of each cell of an (nu+1) × (nv+1) grid."""
    def vid(i, j):
        return j * (nu + 1) + i

    ii, jj = np.meshgrid(np.arange(nu), np.arange(nv))
    a, b, c, d = vid(ii, jj), vid(ii + 1, jj), vid(ii + 1, jj + 1), vid(ii, jj + 1)
    return np.stack([a, b, c, a, c, d], axis=-1).reshape(-1, 3)


def torus(nu=32, nv=16, big=1.0, small=0.35):
    """A torus with a seam in both directions and a slight UV shear."""
    u, v = np.meshgrid(np.arange(nu + 1) / nu, np.arange(nv + 1) / nv)
    u, v = u.ravel(), v.ravel()
    a, b = 2 * np.pi * u, 2 * np.pi * v
    ring = big + small * np.cos(b)
    pos = np.stack([ring * np.cos(a), small * np.sin(b), -ring * np.sin(a)], 1)
    nrm = np.stack([np.cos(b) * np.cos(a), np.sin(b), -np.cos(b) * np.sin(a)], 1)
    uv = np.stack([2 * u + 0.1 * v, v], 1)
    return pos, uv, nrm, _grid(nu, nv)


def mirrored_plane(n=8):
    """A plane in XZ facing +Y whose left half has u mirrored (u = |x|)."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1))
    x, z = (2.0 * i.ravel() / n - 1.0), (1.0 - 2.0 * j.ravel() / n)
    pos = np.stack([x, np.zeros_like(x), z], 1)
    uv = np.stack([np.abs(x), (1 - z) / 2], 1)
    nrm = np.tile([0.0, 1.0, 0.0], (len(x), 1))
    return pos, uv, nrm, _grid(n, n)


def bumpy_grid(n=12, seed=3):
    """A wavy sheet with jittered UVs: some triangles flip, some UVs collapse."""
    rng = np.random.default_rng(seed)
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1))
    x, z = 2.0 * i.ravel() / n - 1.0, 1.0 - 2.0 * j.ravel() / n
    y = 0.2 * np.sin(3 * x) * np.cos(2 * z)
    pos = np.stack([x, y, z], 1)
    # normals of the height field y(x, z)
    dydx, dydz = 0.6 * np.cos(3 * x) * np.cos(2 * z), -0.4 * np.sin(3 * x) * np.sin(2 * z)
    nrm = np.stack([-dydx, np.ones_like(x), -dydz], 1)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    uv = np.stack([(x + 1) / 2, (1 - z) / 2], 1) + rng.normal(0, 0.04, (len(x), 2))
    tri = _grid(n, n)
    # three cells with all-equal UVs (zero UV area: "group with anything")
    for v in tri[[20, 21, 70]].ravel():
        uv[v] = uv[tri[20, 0]]
    return pos, uv, nrm, tri


def objs() -> None:
    from crystal_studio.mesh import make_primitive

    OUT.mkdir(parents=True, exist_ok=True)
    meshes = {
        "uv_sphere": make_primitive({"primitive": "uv_sphere", "segments": 24, "rings": 12}),
        "icosphere": make_primitive({"primitive": "icosphere", "subdivisions": 2}),
        "cube": make_primitive({"primitive": "cube"}),
    }
    for name, m in meshes.items():
        write_obj(OUT / f"{name}.obj", m.positions, m.uvs, m.normals, m.triangles)
    for name, build in (("torus", torus), ("mirrored_plane", mirrored_plane),
                        ("bumpy_grid", bumpy_grid)):
        write_obj(OUT / f"{name}.obj", *build())
    print(f"wrote OBJ files to {OUT}")


# ----------------------------------------------------------------- step 2: Blender


def blender_tangents(path: Path) -> dict:
    """Import an OBJ with Blender (axes kept) and return its MikkTSpace tangents per loop."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.obj_import(filepath=str(path), forward_axis="Y", up_axis="Z")
    obj = next(o for o in bpy.context.scene.objects if o.type == "MESH")
    me = obj.data
    if any(len(p.vertices) != 3 for p in me.polygons):
        raise SystemExit(f"{path}: expected triangles only")
    me.calc_tangents()
    n = len(me.loops)
    tangent = np.empty(3 * n, np.float32)
    sign = np.empty(n, np.float32)
    vert = np.empty(n, np.int32)
    me.loops.foreach_get("tangent", tangent)
    me.loops.foreach_get("bitangent_sign", sign)
    me.loops.foreach_get("vertex_index", vert)
    co = np.empty(3 * len(me.vertices), np.float32)
    me.vertices.foreach_get("co", co)
    uv = np.empty(2 * n, np.float32)
    me.uv_layers.active.data.foreach_get("uv", uv)
    loop_start = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_start", loop_start)
    tri = np.repeat(np.arange(len(me.polygons), dtype=np.int32), 3)
    return {
        "triangle": tri,
        "corner": (np.arange(n) - loop_start[tri]).astype(np.int8),
        "position": co.reshape(-1, 3)[vert],
        "uv": uv.reshape(-1, 2),
        "tangent": tangent.reshape(-1, 3),
        "sign": sign.astype(np.int8),
        "blender_version": np.array(bpy.app.version_string),
    }


def dump(extra: list[str]) -> None:
    for path in sorted(OUT.glob("*.obj")) + [Path(p) for p in extra]:
        ref = blender_tangents(path)
        np.savez_compressed(OUT / f"{path.stem}.npz", **ref)
        print(f"{path.name}: {ref['triangle'][-1] + 1} triangles, {len(ref['sign'])} loops")


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in ("objs", "dump"):
        raise SystemExit(__doc__)
    objs() if sys.argv[1] == "objs" else dump(sys.argv[2:])
