"""Topology of a triangle mesh in position space: seams, boundaries, manifoldness.

A welded mesh splits a vertex wherever its normal or uv is discontinuous, so
index-space edges say little about the surface. Here vertices are first grouped
by exact position; a *position edge* joins two position classes, and the
triangles around it are counted through their corners' classes:

* boundary edge: one triangle; non-manifold edge: more than two;
* UV seam: two or more triangles whose corners at the edge's ends carry
  different uvs (shared in position space, split in UV space);
* inconsistently oriented edge: two triangles traversing it the same way
  (their windings disagree, one of them is flipped);
* duplicate vertex: one whose position, normal and uv all equal another's
  (it should have been welded).

Everything is sorting and segment reductions in NumPy: O(n log n), about a
second for a million triangles.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .model import Mesh

_MIX = np.uint64(0x9E3779B97F4A7C15)  # 2^64 / golden ratio, an odd multiplier


def _row_ids(rows: np.ndarray) -> tuple[np.ndarray, int]:
    """Class id of every row of a float32 array (equal bytes, -0.0 == 0.0) and the count.

    Rows are hashed to 64 bits and grouped by hash (a fast integer sort); the
    groups are then checked row by row, and only a hash collision falls back to
    sorting the rows themselves, so the classes are exact.
    """
    a = np.ascontiguousarray(rows, dtype=np.float32) + np.float32(0.0)  # -0.0 + 0.0 = +0.0
    if len(a) == 0:
        return np.zeros(0, dtype=np.int64), 0
    bits = a.view(np.uint32).astype(np.uint64)
    h = np.zeros(len(a), dtype=np.uint64)
    with np.errstate(over="ignore"):
        for col in bits.T:  # h = (h ^ x) · MIX, then fold the high bits down
            h = (h ^ col) * _MIX
            h ^= h >> np.uint64(29)
    _, first, inv = np.unique(h, return_index=True, return_inverse=True)
    inv = inv.ravel()
    if not np.array_equal(a, a[first[inv]]):  # a collision: sort the rows exactly
        void = a.view(np.dtype((np.void, a.dtype.itemsize * a.shape[1]))).ravel()
        _, inv = np.unique(void, return_inverse=True)
        inv = inv.ravel()
    return inv.astype(np.int64), int(inv.max()) + 1


def position_classes(positions) -> tuple[np.ndarray, int]:
    """Group vertices by exact position.

    Parameters
    ----------
    positions : array_like, (N, 3)

    Returns
    -------
    ids : ndarray, (N,) int64
        The position class of every vertex (0..count-1).
    count : int
        Number of distinct positions.
    """
    return _row_ids(np.asarray(positions).reshape(-1, 3))


class HalfEdges(NamedTuple):
    """Every triangle's half-edges, corner k → k+1, in position space (see :func:`half_edges`).

    Attributes
    ----------
    va, vb : ndarray, (3M,) int64
        Start and end vertex of each half-edge (triangle-major, corner order).
    real : ndarray, (3M,) bool
        False where both ends are at one position (a collapsed edge: not an edge).
    forward : ndarray, (3M,) bool
        The half-edge goes from the lower position class to the higher.
    key : ndarray, (3M,) int64
        One integer per unordered position edge (lo · count + hi).
    """

    va: np.ndarray
    vb: np.ndarray
    real: np.ndarray
    forward: np.ndarray
    key: np.ndarray


def half_edges(mesh: Mesh) -> HalfEdges:
    """The half-edges of ``mesh`` keyed by their position edge (vertices grouped by exact
    position, :func:`position_classes`): what the seam, boundary and winding counts group."""
    pid, _ = position_classes(mesh.positions)
    tri = mesh.triangles.astype(np.int64)
    va = tri.ravel()
    vb = tri[:, [1, 2, 0]].ravel()
    a, b = pid[va], pid[vb]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    return HalfEdges(va, vb, a != b, a < b, lo * (int(pid.max(initial=0)) + 1) + hi)


def topology_stats(mesh: Mesh) -> dict:
    """Seam, boundary and manifold counts of a mesh in position space.

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    dict
        Plain Python values: ``edge_count`` (position edges), ``boundary_edges``,
        ``non_manifold_edges``, ``inconsistent_edges`` (two triangles that wind
        the same way along a shared edge), ``uv_seam_edges`` (None without uvs),
        ``duplicate_vertices`` (vertex count minus distinct (position, normal,
        uv) rows) and ``watertight`` (at least one triangle, no boundary and no
        non-manifold edge). Edges of a triangle whose two ends are at one
        position (a collapsed edge) are not edges and are left out.
    """
    h = half_edges(mesh)
    va, vb, forward, key = h.va[h.real], h.vb[h.real], h.forward[h.real], h.key[h.real]
    order = np.argsort(key)
    key = key[order]
    n = len(key)
    starts = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]])) if n else (
        np.zeros(0, dtype=np.int64))
    counts = np.diff(np.append(starts, n))
    # Two triangles that both go lo -> hi (or both hi -> lo) disagree in winding.
    two = starts[counts == 2]
    fwd = forward[order]
    inconsistent = int(np.count_nonzero(fwd[two] == fwd[two + 1]))

    uv_seams = None
    if mesh.uvs is not None and n:
        uv = mesh.uvs
        v_lo = np.where(forward, va, vb)[order]  # the vertex at the edge's lo end
        v_hi = np.where(forward, vb, va)[order]
        ends = np.concatenate([uv[v_lo], uv[v_hi]], axis=1)  # (n, 4)
        first = np.repeat(starts, counts)
        differs = np.any(ends != ends[first], axis=1)
        split = np.logical_or.reduceat(differs, starts)
        uv_seams = int(np.count_nonzero(split & (counts >= 2)))
    elif mesh.uvs is not None:
        uv_seams = 0

    attrs = [mesh.positions, mesh.normals] + ([] if mesh.uvs is None else [mesh.uvs])
    _, distinct = _row_ids(np.concatenate(attrs, axis=1))
    boundary = int(np.count_nonzero(counts == 1))
    non_manifold = int(np.count_nonzero(counts > 2))
    return {
        "edge_count": int(len(starts)),
        "boundary_edges": boundary,
        "non_manifold_edges": non_manifold,
        "inconsistent_edges": inconsistent,
        "uv_seam_edges": uv_seams,
        "duplicate_vertices": int(mesh.vertex_count - distinct),
        "watertight": bool(mesh.triangle_count > 0 and boundary == 0 and non_manifold == 0),
    }
