"""Tangent frames, seams and handedness flips of a mesh, for the preview's overlays.

Uses ``crystal_studio.mesh.tangents.tangent_frames`` when it exists. Until
that lands on this branch, :func:`_fallback_frames` computes simple per-vertex
frames from UV gradients — a TEMPORARY FALLBACK, to be deleted once the real
module is merged (the adapter switches over by itself).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crystal_studio.mesh import Mesh


@dataclass
class Frames:
    tangents: np.ndarray  # (N, 3)
    bitangents: np.ndarray  # (N, 3)
    normals: np.ndarray  # (N, 3)
    signs: np.ndarray  # (N,) +1 / -1 handedness
    mode: str
    fallback_count: int
    exact: bool  # False when the temporary fallback computed them


def tangent_frames(mesh: Mesh, mode: str = "mikktspace") -> Frames | None:
    """Per-vertex T, B, N and handedness signs (None for a mesh without UVs)."""
    if mesh.uvs is None:
        return None
    try:
        from crystal_studio.mesh.tangents import tangent_frames as real
    except ImportError:
        real = None
    if real is not None:
        tf = real(mesh, mode)
        return Frames(np.asarray(tf.tangents, np.float32), np.asarray(tf.bitangents, np.float32),
                      np.asarray(mesh.normals, np.float32), np.asarray(tf.signs, np.float32),
                      tf.mode, int(tf.fallback_count), True)
    return _fallback_frames(mesh, mode)


def _fallback_frames(mesh: Mesh, mode: str) -> Frames:
    # TEMPORARY FALLBACK (until crystal_studio.mesh.tangents is merged): per-face tangent
    # from UV gradients, T = (dv2·e1 − dv1·e2)/det, summed per vertex, Gram-Schmidt against N,
    # sign = sign((N × T) · B_face).
    p = mesh.positions.astype(np.float64)
    uv = mesh.uvs.astype(np.float64)
    n = mesh.normals.astype(np.float64)
    tri = mesh.triangles
    e1, e2 = p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]]
    d1, d2 = uv[tri[:, 1]] - uv[tri[:, 0]], uv[tri[:, 2]] - uv[tri[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    ok = np.abs(det) > 1e-20
    r = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)[:, None]
    ft = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r
    fb = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * r
    t = np.zeros_like(p)
    b = np.zeros_like(p)
    for k in range(3):
        np.add.at(t, tri[:, k], ft)
        np.add.at(b, tri[:, k], fb)
    t -= n * np.sum(n * t, axis=1, keepdims=True)
    length = np.linalg.norm(t, axis=1, keepdims=True)
    bad = length[:, 0] < 1e-12
    # Any unit vector perpendicular to N where the UVs give nothing.
    alt = np.cross(n, np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]]))
    t = np.where(bad[:, None], alt, t)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    sign = np.where(np.sum(np.cross(n, t) * b, axis=1) < 0.0, -1.0, 1.0)
    bt = sign[:, None] * np.cross(n, t)
    return Frames(t.astype(np.float32), bt.astype(np.float32), n.astype(np.float32),
                  sign.astype(np.float32), f"{mode} (approximate)", int(bad.sum()), False)


def uv_seam_edges(mesh: Mesh) -> np.ndarray:
    """(K, 2) vertex index pairs of UV seam edges.

    A seam edge is open in the mesh's own (UV-split) topology but shared by two
    triangles once vertices at the same position are welded.
    """
    tri = mesh.triangles.astype(np.int64)
    if len(tri) == 0:
        return np.zeros((0, 2), np.int64)
    _, weld = np.unique(np.round(mesh.positions.astype(np.float64), 6), axis=0,
                        return_inverse=True)
    weld = weld.reshape(-1)
    edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    own = np.sort(edges, axis=1)
    welded = np.sort(weld[edges], axis=1)
    _, own_inv, own_count = np.unique(own, axis=0, return_inverse=True, return_counts=True)
    _, w_inv, w_count = np.unique(welded, axis=0, return_inverse=True, return_counts=True)
    open_own = own_count[own_inv.reshape(-1)] == 1
    shared_welded = w_count[w_inv.reshape(-1)] >= 2
    not_degenerate = welded[:, 0] != welded[:, 1]
    return edges[open_own & shared_welded & not_degenerate]


def flipped_triangles(mesh: Mesh) -> np.ndarray:
    """Indices of triangles whose UV winding is mirrored relative to most of the mesh."""
    if mesh.uvs is None or len(mesh.triangles) == 0:
        return np.zeros(0, np.int64)
    uv = mesh.uvs.astype(np.float64)
    tri = mesh.triangles
    d1, d2 = uv[tri[:, 1]] - uv[tri[:, 0]], uv[tri[:, 2]] - uv[tri[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    pos, neg = np.count_nonzero(det > 0), np.count_nonzero(det < 0)
    minority = det < 0 if pos >= neg else det > 0
    return np.flatnonzero(minority)
