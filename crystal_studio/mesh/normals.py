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


#: A vertex with more faces than this in one smoothing class that needs creasing gets
#: per-polygon normals there instead of a pairwise comparison (k² work and memory).
MAX_PAIRWISE = 512


def _dense(key: np.ndarray, limit: int) -> tuple[np.ndarray, int]:
    """Ids in 0..n-1 for the distinct values of ``key``: the key itself when it is below
    ``limit`` (no sort), else from a sort."""
    if len(key) == 0 or (key.min() >= 0 and key.max() < limit):
        return key, int(limit)
    uniq, inv = np.unique(key, return_inverse=True)
    return inv.reshape(-1), len(uniq)


def _sums(ids: np.ndarray, n: int, weighted: np.ndarray) -> np.ndarray:
    """Per row, the sum of ``weighted`` over the rows with the same id."""
    acc = np.empty_like(weighted)
    for c in range(3):
        acc[:, c] = np.bincount(ids, weights=weighted[:, c], minlength=n)[ids]
    return acc


def _pair_sums(rows: np.ndarray, group: np.ndarray, unit_face: np.ndarray,
               weighted: np.ndarray, poly: np.ndarray, cos_limit: float) -> np.ndarray:
    """For the corners ``rows`` (sorted by ``group``): the sum over the corners of their
    group whose face is within the crease angle (or of the same polygon)."""
    starts = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
    lengths = np.diff(np.r_[starts, len(group)])
    run = np.repeat(np.arange(len(starts)), lengths)
    k = lengths[run]
    left = np.repeat(np.arange(len(rows)), k)
    right = starts[run[left]] + (np.arange(len(left)) - np.repeat(np.cumsum(k) - k, k))
    a, b = rows[left], rows[right]
    fa, fb = a // 3, b // 3
    keep = (np.einsum("ij,ij->i", unit_face[fa], unit_face[fb]) >= cos_limit) | (
        poly[fa] == poly[fb])
    acc = np.empty((len(rows), 3))
    for c in range(3):
        acc[:, c] = np.bincount(left[keep], weights=weighted[b[keep], c], minlength=len(rows))
    return acc


def creased_normals(positions, triangles, smooth_class, cos_limit=None, faces=None, *,
                    return_ids: bool = False):
    """Corner normals that stay smooth within smoothing groups and crease elsewhere.

    A corner of triangle f at vertex v gets n = normalize(Σ_g α_g,v n_g) over the
    triangles g at v that belong to f's polygon, or share f's smoothing class and, with
    ``cos_limit``, meet it at an angle below the crease (n_f · n_g ≥ cos_limit); α and
    n as in :func:`vertex_normals`.

    Work stays near linear: flat corners sum over their polygon, and a vertex's class
    whose faces all lie within half the crease angle of their mean (so within the angle
    of each other) sums over all of them; only the rest compare faces pairwise, and a
    vertex with more than :data:`MAX_PAIRWISE` such faces gets its polygons' normals.

    Parameters
    ----------
    positions : array_like, (N, 3)
        Vertex positions.
    triangles : array_like, (M, 3) int
        Vertex indices (shared by position).
    smooth_class : array_like, (M,) int
        The triangle's smoothing class: triangles of one class >= 0 are smoothed
        together; -1 is flat (each polygon alone).
    cos_limit : float, optional
        Cosine of the crease angle; None for no angle limit.
    faces : array_like, (M,) int, optional
        The polygon each triangle came from: a polygon's triangles always smooth
        together (default: each triangle is its own polygon).
    return_ids : bool
        Also return an id per corner: corners with one id share one normal (they may
        weld); different ids may still hold equal normals.

    Returns
    -------
    ndarray, (M, 3, 3) float32
        Unit normal of each corner; a corner whose sum is zero gets its triangle's
        normal, or (0, 0, 1) on a degenerate triangle.
    ndarray, (3 M,) int64
        With ``return_ids``: the corners' ids, in 0..max.
    """
    p = np.asarray(positions, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    cls = np.asarray(smooth_class, dtype=np.int64).reshape(-1)
    poly = np.arange(len(t)) if faces is None else np.asarray(faces, np.int64).reshape(-1)
    unit = _normalize(_cross(p, t), fallback=(0.0, 0.0, 0.0))
    weighted = (_corner_angles(p, t)[:, :, None] * unit[:, None, :]).reshape(-1, 3)
    vert = t.ravel()
    tri = np.repeat(np.arange(len(t)), 3)
    n_v = max(len(p), 1)
    acc = np.empty_like(weighted)
    ids = np.empty(len(vert), np.int64)
    base = 0  # ids of each kind of corner follow those of the kinds before
    flat = cls[tri] < 0
    if flat.any():  # a flat corner: its polygon's triangles at the vertex
        g, n = _dense(vert[flat] + n_v * poly[tri[flat]], 0)
        acc[flat] = _sums(g, n, weighted[flat])
        # Coplanar polygons meeting at a vertex share its normal: one id per
        # (vertex, unit normal in float32).
        unit32 = _normalize(acc[flat], fallback=(0.0, 0.0, 0.0)).astype(np.float32)
        key = np.concatenate([vert[flat, None], unit32.view(np.int32).astype(np.int64)], 1)
        _, inv = np.unique(key, axis=0, return_inverse=True)
        ids[flat], base = inv.reshape(-1), int(inv.max()) + 1
    smooth = np.flatnonzero(~flat)
    if len(smooth):
        # Groups (vertex, class): dense ids without a sort when there are few classes.
        sc = cls[tri[smooth]]
        rank, n_cls = (sc - sc.min(), int(sc.max() - sc.min()) + 1)
        if n_cls * n_v > 4 * len(vert) + n_v:
            rank, n_cls = _dense(sc, 0)
        g, n = _dense(vert[smooth] + n_v * rank, n_v * n_cls)
        sums = _sums(g, n, weighted[smooth])
        ids[smooth] = base + g
        if cos_limit is None:
            acc[smooth] = sums
        else:
            mean = _normalize(sums, fallback=(0.0, 0.0, 0.0))
            half = np.cos(0.5 * np.arccos(np.clip(cos_limit, -1.0, 1.0)))
            off = np.einsum("ij,ij->i", unit[tri[smooth]], mean) < half
            hard = (np.bincount(g, weights=off.astype(np.float64), minlength=n) > 0)[g]
            acc[smooth[~hard]] = sums[~hard]
            size = np.bincount(g, minlength=n)[g]
            huge = hard & (size > MAX_PAIRWISE)
            hard &= ~huge
            if hard.any():
                # A group with a face beyond half the angle: compare its faces pairwise.
                order = np.argsort(g[hard], kind="stable")
                rows, grp = smooth[hard][order], g[hard][order]
                acc[rows] = pair = _pair_sums(rows, grp, unit, weighted, poly, cos_limit)
                # Corners with equal sums (bit for bit) share an id.
                bits = np.ascontiguousarray(pair).view(np.int64)
                key = np.concatenate([grp[:, None], bits], axis=1)
                _, inv = np.unique(key, axis=0, return_inverse=True)
                ids[rows] = base + n + inv.reshape(-1)
                base += n + int(inv.max()) + 1
            else:
                base += n
            if huge.any():
                # Too many faces at one vertex to compare pairwise (a fan of a huge
                # polygon, a cone's apex): each polygon's own normal there.
                rows = smooth[huge]
                pg, pn = _dense(vert[rows] + n_v * poly[tri[rows]], 0)
                acc[rows] = _sums(pg, pn, weighted[rows])
                ids[rows] = base + pg
    face = unit[tri]
    length = np.sqrt(np.einsum("ij,ij->i", acc, acc))
    out = np.where(length[:, None] > 0, acc / np.maximum(length, 1e-300)[:, None], face)
    out[np.einsum("ij,ij->i", out, out) == 0] = FALLBACK_NORMAL
    out = out.reshape(-1, 3, 3).astype(np.float32)
    return (out, ids) if return_ids else out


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
