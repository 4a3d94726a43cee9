"""Time topology_stats (and the PLY / STL readers) on a 1 M-triangle sphere.

Run: ``python bench/bench_topology.py [--segments N]``. Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from crystal_studio.mesh import Mesh, make_primitive, read_ply, read_stl
from crystal_studio.mesh.topology import topology_stats


def _best(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _binary_ply(mesh: Mesh) -> bytes:
    """A little-endian binary PLY of the mesh: float x y z, uchar-counted int triangles."""
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {mesh.vertex_count}\n"
            "property float x\nproperty float y\nproperty float z\n"
            f"element face {mesh.triangle_count}\nproperty list uchar int vertex_indices\n"
            "end_header\n")
    faces = np.empty(mesh.triangle_count, dtype=[("n", "u1"), ("i", "<i4", (3,))])
    faces["n"], faces["i"] = 3, mesh.triangles
    return head.encode() + mesh.positions.astype("<f4").tobytes() + faces.tobytes()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--segments", type=int, default=1024, help="sphere segments (rings = /2)")
    args = ap.parse_args()
    mesh = make_primitive({"primitive": "uv_sphere", "segments": args.segments,
                           "rings": args.segments // 2})
    corners = mesh.positions[mesh.triangles].reshape(-1, 3)
    soup = Mesh(positions=corners, normals=mesh.normals[mesh.triangles].reshape(-1, 3),
                uvs=mesh.uvs[mesh.triangles].reshape(-1, 2),
                triangles=np.arange(len(corners)).reshape(-1, 3),
                triangle_material=np.zeros(mesh.triangle_count, dtype=np.int32))
    print(f"{mesh.triangle_count} triangles, {mesh.vertex_count} vertices")
    print(f"topology_stats, welded:       {_best(lambda: topology_stats(mesh)):.2f} s")
    print(f"topology_stats, soup (3/tri): {_best(lambda: topology_stats(soup)):.2f} s")

    from stl import mesh as stl_mesh

    with tempfile.TemporaryDirectory() as tmp:
        ply, stl = Path(tmp) / "s.ply", Path(tmp) / "s.stl"
        ply.write_bytes(_binary_ply(mesh))
        data = np.zeros(mesh.triangle_count, dtype=stl_mesh.Mesh.dtype)
        data["vectors"] = mesh.positions[mesh.triangles]
        stl_mesh.Mesh(data).save(str(stl))
        print(f"read_ply (binary):            {_best(lambda: read_ply(ply), 1):.2f} s")
        print(f"read_stl (binary):            {_best(lambda: read_stl(stl), 1):.2f} s")


if __name__ == "__main__":
    main()
