"""A JSON-ready summary of a mesh, for ``crystal-studio mesh inspect`` and the UI."""

from __future__ import annotations

import numpy as np

from .model import Mesh
from .topology import topology_stats

#: A triangle is degenerate when twice its area is below this times the squared
#: diagonal of the bounding box (of the positions, or of the UVs for UV triangles).
DEGENERATE_TOLERANCE = 1e-10


def _twice_areas_3d(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    # |(p1 - p0) × (p2 - p0)| = 2·area
    p0 = p[tri[:, 0]]
    return np.linalg.norm(np.cross(p[tri[:, 1]] - p0, p[tri[:, 2]] - p0), axis=1)


def _twice_areas_2d(q: np.ndarray, tri: np.ndarray) -> np.ndarray:
    a, b, c = q[tri[:, 0]], q[tri[:, 1]], q[tri[:, 2]]
    return np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                  - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def _degenerate(twice_area: np.ndarray, points: np.ndarray) -> int:
    if len(twice_area) == 0:
        return 0
    diag2 = float(np.sum(np.ptp(points, axis=0) ** 2)) if len(points) else 0.0
    return int(np.count_nonzero(twice_area <= DEGENERATE_TOLERANCE * diag2))


def mesh_stats(mesh: Mesh) -> dict:
    """Counts, bounds and sanity checks of a mesh.

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    dict
        Plain Python values: ``name``, ``source``, ``vertex_count``,
        ``triangle_count``, ``bounds`` (``{"min": [x, y, z], "max": [x, y, z]}``),
        ``has_uvs``, ``has_normals`` (normals read from the file),
        ``degenerate_triangles`` (zero area in 3D, tolerance relative to the
        bounding box), ``degenerate_uv_triangles`` (zero area in UV space; None
        without UVs), ``surface_area``, ``materials`` (names) and ``content_hash``.

        Also the position-space topology of
        :func:`~crystal_studio.mesh.topology.topology_stats`: ``edge_count``,
        ``boundary_edges``, ``non_manifold_edges``, ``inconsistent_edges``,
        ``uv_seam_edges``, ``duplicate_vertices`` and ``watertight``.
    """
    p = mesh.positions.astype(np.float64)
    tri = mesh.triangles.astype(np.int64)
    lo, hi = mesh.bounds
    twice = _twice_areas_3d(p, tri)
    deg_uv = None
    if mesh.uvs is not None:
        q = mesh.uvs.astype(np.float64)
        deg_uv = _degenerate(_twice_areas_2d(q, tri), q)
    return {
        "name": mesh.name,
        "source": mesh.source,
        "vertex_count": int(mesh.vertex_count),
        "triangle_count": int(mesh.triangle_count),
        "bounds": {"min": [float(x) for x in lo], "max": [float(x) for x in hi]},
        "has_uvs": mesh.uvs is not None,
        "has_normals": bool(mesh.normals_from_file),
        "degenerate_triangles": _degenerate(twice, p),
        "degenerate_uv_triangles": deg_uv,
        "surface_area": float(twice.sum() / 2.0),
        "materials": [m.name for m in mesh.materials],
        "content_hash": mesh.content_hash,
        **topology_stats(mesh),
    }
