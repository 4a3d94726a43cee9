"""Face and vertex normals.

Vertex normals are area weighted: the cross product of two edges of a triangle has
length 2·area, so summing the raw cross products per vertex weighs each face by its
area, and degenerate (zero-area) triangles contribute nothing.
"""

from __future__ import annotations

import numpy as np

#: The normal given to a vertex whose accumulated normal is zero.
FALLBACK_NORMAL = (0.0, 0.0, 1.0)


def _cross(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(p1 - p0) × (p2 - p0) per triangle, float64 (length = 2·area)."""
    p = np.asarray(positions, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64)
    p0 = p[t[:, 0]]
    return np.cross(p[t[:, 1]] - p0, p[t[:, 2]] - p0)


def _normalize(v: np.ndarray, fallback=FALLBACK_NORMAL) -> np.ndarray:
    """Rows of ``v`` scaled to unit length; zero rows become ``fallback``."""
    length = np.sqrt(np.einsum("ij,ij->i", v, v))
    ok = length > 0
    out = np.empty_like(v)
    out[ok] = v[ok] / length[ok, None]
    out[~ok] = fallback
    return out


def face_normals(positions, triangles, *, normalize: bool = True) -> np.ndarray:
    """Per-triangle normals, counter-clockwise winding = front.

    Parameters
    ----------
    positions : array_like, (N, 3)
        Vertex positions.
    triangles : array_like, (M, 3) int
        Vertex indices.
    normalize : bool
        Scale to unit length (degenerate triangles give (0, 0, 0)); otherwise
        return the raw cross products, whose length is twice the area.

    Returns
    -------
    ndarray, (M, 3) float32
    """
    n = _cross(positions, triangles)
    if normalize:
        n = _normalize(n, fallback=(0.0, 0.0, 0.0))
    return n.astype(np.float32)


def accumulate(count: int, triangles, values: np.ndarray) -> np.ndarray:
    """Sum per-triangle vectors onto the triangles' vertices.

    Parameters
    ----------
    count : int
        Number of vertices.
    triangles : array_like, (M, 3) int
        Vertex indices.
    values : ndarray, (M, 3)
        One vector per triangle, added to each of its three vertices.

    Returns
    -------
    ndarray, (count, 3) float64
    """
    idx = np.asarray(triangles, dtype=np.int64).ravel()
    out = np.empty((count, 3), dtype=np.float64)
    for k in range(3):
        # bincount is a fast scatter-add: out[idx] += values repeated per corner.
        w = np.repeat(values[:, k], 3)
        out[:, k] = np.bincount(idx, weights=w, minlength=count)[:count]
    return out


def vertex_normals(positions, triangles) -> np.ndarray:
    """Smooth, area-weighted vertex normals.

    Vertices are shared by index: n_v = normalize(sum over faces f at v of
    (p1 - p0) × (p2 - p0)). Degenerate triangles contribute nothing; a vertex
    whose sum is zero (unused, or only on degenerate faces) gets (0, 0, 1).

    Parameters
    ----------
    positions : array_like, (N, 3)
        Vertex positions.
    triangles : array_like, (M, 3) int
        Vertex indices, counter-clockwise = front.

    Returns
    -------
    ndarray, (N, 3) float32
        Unit normals.
    """
    positions = np.asarray(positions)
    triangles = np.asarray(triangles).reshape(-1, 3)
    acc = accumulate(len(positions), triangles, _cross(positions, triangles))
    return _normalize(acc).astype(np.float32)
