"""Tangent-frame statistics for ``crystal-studio mesh inspect`` and the UI."""

from __future__ import annotations

import numpy as np
from numba import njit

from renderer.config import JIT

from .fallback import unit_normals
from .mikktspace import weld_rows


@njit(**JIT)
def _find(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]  # path halving
        a = parent[a]
    return a


@njit(**JIT)
def _island_kernel(w, winding):
    """Label triangles by UV island: edge-adjacent (welded ids ``w``) with the same winding.

    ``winding`` is +1 / -1, or 0 for zero-area UV triangles (left out, label -1).
    Returns (labels (M,), island count).
    """
    m = w.shape[0]
    nv = 0
    for f in range(m):
        for i in range(3):
            nv = max(nv, w[f, i] + 1)
    # corners per welded vertex (CSR), to find the triangles across each edge
    start = np.zeros(nv + 1, dtype=np.int64)
    for f in range(m):
        if winding[f] != 0:
            for i in range(3):
                start[w[f, i] + 1] += 1
    for v in range(nv):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    corners = np.empty(start[nv], dtype=np.int64)
    for f in range(m):
        if winding[f] != 0:
            for i in range(3):
                corners[fill[w[f, i]]] = 3 * f + i
                fill[w[f, i]] += 1
    parent = np.arange(m)
    for f in range(m):
        if winding[f] == 0:
            continue
        for i in range(3):
            a, b = w[f, i], w[f, (i + 1) % 3]
            for k in range(start[a], start[a + 1]):
                t = corners[k] // 3
                if t <= f or winding[t] != winding[f]:
                    continue
                j = corners[k] % 3
                if w[t, (j + 1) % 3] == b or w[t, (j + 2) % 3] == b:
                    ra, rb = _find(parent, f), _find(parent, t)
                    if ra != rb:
                        parent[max(ra, rb)] = min(ra, rb)
    labels = np.full(m, -1, dtype=np.int64)
    count = 0
    for f in range(m):
        if winding[f] == 0:
            continue
        r = _find(parent, f)
        if labels[r] < 0:
            labels[r] = count
            count += 1
        labels[f] = labels[r]
    return labels, count


def uv_winding(mesh) -> np.ndarray:
    """Per triangle: +1 where the UV winding agrees with the 3D winding, -1 where it is
    mirrored, 0 for zero-area UV triangles (all 0 without UVs).

    Returns
    -------
    ndarray, (M,) int8
    """
    from .seed import uv_epsilon

    if mesh.uvs is None:
        return np.zeros(mesh.triangle_count, dtype=np.int8)
    q = mesh.uvs.astype(np.float64)[mesh.triangles]
    a, b, c = q[:, 0], q[:, 1], q[:, 2]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    out = np.sign(det).astype(np.int8)
    out[np.abs(det) <= uv_epsilon(mesh.uvs)] = 0
    return out


def uv_islands(mesh) -> tuple[np.ndarray, np.ndarray]:
    """UV islands: triangles joined through edges whose ends agree in position and UV,
    and whose UV winding agrees (so a chart folded onto itself counts twice).

    Returns
    -------
    labels : ndarray, (M,) int64
        Island of each triangle, -1 for zero-area UV triangles.
    winding : ndarray, (count,) int8
        +1 or -1 per island (-1 = mirrored).
    """
    winding = uv_winding(mesh)
    if mesh.uvs is None or mesh.triangle_count == 0:
        return np.full(mesh.triangle_count, -1, dtype=np.int64), np.zeros(0, dtype=np.int8)
    rep = weld_rows(mesh.positions, mesh.uvs)
    labels, count = _island_kernel(np.ascontiguousarray(rep[mesh.triangles]), winding)
    island_winding = np.zeros(count, dtype=np.int8)
    ok = labels >= 0
    island_winding[labels[ok]] = winding[ok]
    return labels, island_winding


def tangent_stats(mesh, frames) -> dict:
    """Handedness and quality figures of a mesh's tangent frames.

    Parameters
    ----------
    mesh : Mesh
        The mesh as loaded.
    frames : TangentFrames
        Its frames (from :func:`tangent_frames`).

    Returns
    -------
    dict
        Plain Python values:

        ``tangent_mode``
            ``frames.mode``.
        ``handedness_flips``
            Triangles whose frame is left-handed (the majority of their corner
            signs is -1), i.e. whose UVs are mirrored.
        ``mirrored_uv_islands``
            UV islands (see :func:`uv_islands`) with mirrored winding; None
            without UVs.
        ``uv_islands``
            All UV islands; None without UVs.
        ``max_abs_t_dot_n``
            max |T·N| (0 for perfectly orthogonal frames).
        ``min_tangent_length``
            min |T| (1 for unit tangents); None for a mesh without vertices.
        ``tangent_fallback_count``
            Vertices whose frame came from the normal alone.
        ``tangent_split_vertices``
            Vertices added by splitting (``frames.mesh`` minus ``mesh``).
    """
    fm = frames.mesh
    t = frames.tangents.astype(np.float64)
    n = unit_normals(fm.normals)
    corner_signs = frames.signs[fm.triangles]
    flips = int(np.count_nonzero(corner_signs.sum(axis=1) < 0)) if len(fm.triangles) else 0
    islands = mirrored = None
    if mesh.uvs is not None:
        _, winding = uv_islands(mesh)
        islands, mirrored = int(len(winding)), int(np.count_nonzero(winding < 0))
    have = len(t) > 0
    return {
        "tangent_mode": frames.mode,
        "handedness_flips": flips,
        "mirrored_uv_islands": mirrored,
        "uv_islands": islands,
        "max_abs_t_dot_n": float(np.abs(np.einsum("ij,ij->i", t, n)).max()) if have else 0.0,
        "min_tangent_length": float(np.linalg.norm(t, axis=1).min()) if have else None,
        "tangent_fallback_count": int(frames.fallback_count),
        "tangent_split_vertices": int(fm.vertex_count - mesh.vertex_count),
    }
