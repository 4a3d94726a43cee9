"""Face and vertex normals.

Vertex normals are angle weighted, as Blender computes them: each face adds its
unit normal times the face's corner angle at the vertex, so a vertex normal does
not depend on how a polygon was split into triangles, and tangent frames match
those of tools that bake normal maps (MikkTSpace takes the normals as given).
Degenerate (zero-area) triangles contribute nothing.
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


def _corner_angles(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(M, 3) interior angles at each triangle's corners: atan2(|e1 × e2|, e1 · e2)."""
    out = np.empty(t.shape, dtype=np.float64)
    for k in range(3):
        a, b, c = p[t[:, k]], p[t[:, (k + 1) % 3]], p[t[:, (k + 2) % 3]]
        e1, e2 = b - a, c - a
        out[:, k] = np.arctan2(np.linalg.norm(np.cross(e1, e2), axis=1), (e1 * e2).sum(axis=1))
    return out


def vertex_normals(positions, triangles) -> np.ndarray:
    """Smooth, angle-weighted vertex normals.

    Vertices are shared by index: n_v = normalize(Σ over faces f at v of α_f,v n_f)
    with n_f the unit face normal and α_f,v the face's interior angle at v.
    Degenerate triangles contribute nothing; a vertex whose sum is zero (unused,
    or only on degenerate faces) gets (0, 0, 1).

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
    p = np.asarray(positions, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    unit = _normalize(_cross(p, t), fallback=(0.0, 0.0, 0.0))
    angles = _corner_angles(p, t)
    idx = t.ravel()
    acc = np.empty((len(p), 3), dtype=np.float64)
    for k in range(3):
        # bincount scatter-adds the per-corner contributions α n_f[k] onto the vertices.
        w = (angles * unit[:, k, None]).ravel()
        acc[:, k] = np.bincount(idx, weights=w, minlength=len(p))[: len(p)]
    return _normalize(acc).astype(np.float32)
