"""Spheres: a latitude / longitude one and a subdivided icosahedron, radius 1.

Sphere UVs use one convention: u = longitude / 2π with u = 0.5 facing +Z (the
default camera) and u growing towards +X there, v = latitude from 0 at the south
pole (-Y) to 1 at the north pole (+Y). With that, a point at longitude φ and
latitude θ is (-sin φ cos θ, sin θ, -cos φ cos θ).
"""

from __future__ import annotations

import math

import numpy as np

from ..model import Mesh
from ._common import new_mesh as _mesh


def uv_sphere(segments: int, rings: int) -> Mesh:
    """Latitude / longitude sphere with a duplicated seam column and split poles."""
    s, r = segments, rings
    # Longitudes of the ring columns; the last column repeats the first exactly (seam).
    phi = 2.0 * np.pi * np.arange(s + 1) / s
    sin_p, cos_p = np.sin(phi), np.cos(phi)
    sin_p[-1], cos_p[-1] = sin_p[0], cos_p[0]
    lat = -0.5 * np.pi + np.pi * np.arange(1, r) / r  # inner rings, south to north
    cl, sl = np.cos(lat)[:, None], np.sin(lat)[:, None]
    x, y, z = -sin_p[None, :] * cl, np.repeat(sl, s + 1, axis=1), -cos_p[None, :] * cl
    ring_pos = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    u = np.arange(s + 1) / s
    v = np.arange(1, r) / r
    ring_uv = np.stack(np.broadcast_arrays(u[None, :], v[:, None]), axis=-1).reshape(-1, 2)
    # One vertex per segment at each pole, with u in the middle of its segment.
    pole_u = (np.arange(s) + 0.5) / s
    south = np.tile([0.0, -1.0, 0.0], (s, 1))
    north = np.tile([0.0, 1.0, 0.0], (s, 1))
    positions = np.concatenate([south, ring_pos, north])
    uvs = np.concatenate([
        np.stack([pole_u, np.zeros(s)], 1), ring_uv, np.stack([pole_u, np.ones(s)], 1)
    ])

    def ring(i, j):  # vertex of inner ring i (1..r-1), column j (0..s)
        return s + (i - 1) * (s + 1) + j

    j = np.arange(s)
    tris = [np.stack([j, ring(1, j + 1), ring(1, j)], 1)]
    if r > 2:
        i = np.arange(1, r - 1)[:, None]
        a, b = ring(i, j), ring(i, j + 1)
        c, d = ring(i + 1, j + 1), ring(i + 1, j)
        # Quad a b c d is counter-clockwise in (u, v), which maps to outside unmirrored.
        quads = np.stack([a, b, c, a, c, d], axis=-1).reshape(-1, 3)
        tris.append(quads)
    north_start = s + (r - 1) * (s + 1)
    tris.append(np.stack([ring(r - 1, j), ring(r - 1, j + 1), north_start + j], 1))
    return _mesh("uv_sphere", positions, positions, uvs, np.concatenate(tris))


_ICOSAHEDRON_FACES = [
    (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
    (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
    (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
]


def _subdivide(pos: np.ndarray, tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split every triangle into four at its edge midpoints (pushed onto the sphere)."""
    n = len(pos)
    edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    key = edges.min(1) * n + edges.max(1)
    uniq, inv = np.unique(key, return_inverse=True)
    a, b = np.divmod(uniq, n)
    mid = pos[a] + pos[b]
    mid /= np.linalg.norm(mid, axis=1, keepdims=True)
    m = n + inv.reshape(3, -1)  # midpoint ids of edges ab, bc, ca per triangle
    ab, bc, ca = m
    t0, t1, t2 = tri.T
    new = np.concatenate([
        np.stack([t0, ab, ca], 1), np.stack([t1, bc, ab], 1),
        np.stack([t2, ca, bc], 1), np.stack([ab, bc, ca], 1),
    ])
    return np.concatenate([pos, mid]), new


def sphere_uv(p: np.ndarray) -> np.ndarray:
    """Spherical texture coordinates of unit vectors (the module's convention).

    Parameters
    ----------
    p : ndarray, (N, 3)
        Unit vectors.

    Returns
    -------
    ndarray, (N, 2)
        u = longitude / 2π in [0, 1) with u = 0 at -Z and 0.5 at +Z;
        v = latitude / π + 0.5 (0 at the south pole, 1 at the north pole).
    """
    u = np.mod(np.arctan2(-p[:, 0], -p[:, 2]) / (2.0 * np.pi), 1.0)
    v = np.arcsin(np.clip(p[:, 1], -1.0, 1.0)) / np.pi + 0.5
    return np.stack([u, v], axis=1)


def icosphere(subdivisions: int) -> Mesh:
    """Subdivided icosahedron; seam-crossing and pole triangles get their own UVs."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    pos = np.array([
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
        (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1),
    ], dtype=np.float64)
    pos /= np.linalg.norm(pos, axis=1, keepdims=True)
    tri = np.array(_ICOSAHEDRON_FACES, dtype=np.int64)
    for _ in range(subdivisions):
        pos, tri = _subdivide(pos, tri)
    # Counter-clockwise from outside: (p1 - p0) × (p2 - p0) points away from the centre.
    p = pos[tri]
    out = np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p.sum(1))
    tri[out < 0] = tri[out < 0][:, ::-1]

    uv = sphere_uv(pos)[tri]  # (M, 3, 2) per corner
    pole = np.abs(pos[tri][:, :, 1]) > 1.0 - 1e-12
    u = uv[:, :, 0]
    # A triangle whose u spans more than half the circle crosses the seam: lift small u by 1.
    u_lo = np.where(pole, np.inf, u).min(1)
    u_hi = np.where(pole, -np.inf, u).max(1)
    lift = ((u_hi - u_lo) > 0.5)[:, None] & (u < 0.5) & ~pole
    u = u + lift
    # A pole's u is undefined: use the mean of the triangle's other corners.
    others = np.where(pole, 0.0, u).sum(1) / np.maximum((~pole).sum(1), 1)
    u = np.where(pole, others[:, None], u)
    uv[:, :, 0] = u
    # Weld corners by (vertex, u): only seam and pole vertices split.
    uq = np.round(uv[:, :, 0] * (1 << 22)).astype(np.int64)
    key = (tri << 24) + uq
    uniq, first, inv = np.unique(key.ravel(), return_index=True, return_inverse=True)
    vid = uniq >> 24
    positions = pos[vid]
    uvs = uv.reshape(-1, 2)[first]
    return _mesh("icosphere", positions, positions, uvs, inv.reshape(-1, 3))
