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


def creased_normals(positions, triangles, smooth_class, cos_limit=None, faces=None):
    """Corner normals that stay smooth within smoothing groups and crease elsewhere.

    A corner of triangle f at vertex v gets n = normalize(Σ_g α_g,v n_g) over the
    triangles g at v that are f itself or share f's smoothing class and, with
    ``cos_limit``, meet it at an angle below the crease (n_f · n_g ≥ cos_limit); α and
    n as in :func:`vertex_normals`. Corners with the same set of such triangles get
    bit-identical normals (the sums run in the same order), so they weld.

    Parameters
    ----------
    positions : array_like, (N, 3)
        Vertex positions.
    triangles : array_like, (M, 3) int
        Vertex indices (shared by position).
    smooth_class : array_like, (M,) int
        The triangle's smoothing class: triangles of one class >= 0 are smoothed
        together; -1 is flat (each triangle alone).
    cos_limit : float, optional
        Cosine of the crease angle; None for no angle limit.
    faces : array_like, (M,) int, optional
        The polygon each triangle came from: a polygon's triangles always smooth
        together (default: each triangle is its own polygon).

    Returns
    -------
    ndarray, (M, 3, 3) float32
        Unit normal of each corner; a corner whose sum is zero gets its triangle's
        normal, or (0, 0, 1) on a degenerate triangle.
    """
    p = np.asarray(positions, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    cls = np.asarray(smooth_class, dtype=np.int64).reshape(-1)
    poly = np.arange(len(t)) if faces is None else np.asarray(faces, np.int64).reshape(-1)
    unit = _normalize(_cross(p, t), fallback=(0.0, 0.0, 0.0))
    weighted = (_corner_angles(p, t)[:, :, None] * unit[:, None, :]).reshape(-1, 3)
    vert = t.ravel()
    # Corners sorted by vertex: each vertex's corners form a run of length k, and its
    # k² (corner, corner) pairs are enumerated run by run.
    order = np.argsort(vert, kind="stable")
    sv = vert[order]
    starts = np.flatnonzero(np.r_[True, sv[1:] != sv[:-1]])
    lengths = np.diff(np.r_[starts, len(sv)])
    run = np.repeat(np.arange(len(starts)), lengths)  # run of each sorted corner
    k = lengths[run]
    left = np.repeat(np.arange(len(sv)), k)
    within = np.arange(len(left)) - np.repeat(np.cumsum(k) - k, k)
    right = starts[run[left]] + within
    a, b = order[left], order[right]  # corner ids
    fa, fb = a // 3, b // 3
    same = poly[fa] == poly[fb]
    keep = (cls[fa] == cls[fb]) & (cls[fa] >= 0)
    if cos_limit is not None:
        keep &= np.einsum("ij,ij->i", unit[fa], unit[fb]) >= cos_limit
    keep |= same
    a, b = a[keep], b[keep]
    acc = np.empty((len(vert), 3), dtype=np.float64)
    for c in range(3):
        acc[:, c] = np.bincount(a, weights=weighted[b, c], minlength=len(vert))
    face = np.repeat(unit, 3, axis=0)
    length = np.sqrt(np.einsum("ij,ij->i", acc, acc))
    out = np.where(length[:, None] > 0, acc / np.maximum(length, 1e-300)[:, None], face)
    flat0 = np.einsum("ij,ij->i", out, out) == 0
    out[flat0] = FALLBACK_NORMAL
    return out.reshape(-1, 3, 3).astype(np.float32)


def crease(mesh, angle_deg: float):
    """``mesh`` with its normals computed again, creased at ``angle_deg``.

    Vertices are shared by position for the smoothing (a UV seam does not crease) and
    split where a corner's normal differs; stored tangent frames are dropped (they
    belonged to the old normals).

    Parameters
    ----------
    mesh : Mesh
        Any mesh.
    angle_deg : float
        Faces meeting at more than this angle get separate normals (180: all smooth).

    Returns
    -------
    Mesh
    """
    from dataclasses import replace

    p = mesh.positions
    shared, at = np.unique(p, axis=0, return_inverse=True)
    cn = creased_normals(shared, at.reshape(-1)[mesh.triangles], np.zeros(len(mesh.triangles)),
                         float(np.cos(np.radians(angle_deg))))
    # A new vertex per (old vertex, normal) pair.
    old = mesh.triangles.reshape(-1).astype(np.int64)
    bits = np.ascontiguousarray(cn.reshape(-1, 3)).view(np.int32)
    key = np.concatenate([old[:, None], bits.astype(np.int64)], axis=1)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    first = np.zeros(len(uniq), np.int64)
    first[inv.reshape(-1)] = np.arange(len(old))
    src = uniq[:, 0]
    return replace(
        mesh,
        positions=p[src],
        normals=cn.reshape(-1, 3)[first],
        uvs=None if mesh.uvs is None else mesh.uvs[src],
        triangles=inv.reshape(-1, 3),
        normals_from_file=False,
        tangents=None, bitangents=None, tangent_signs=None,
    )
