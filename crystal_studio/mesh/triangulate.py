"""Polygon triangulation for mesh readers: fan for convex, ear clipping for concave.

Polygons are projected onto their best-fit plane (Newell normal); an ear is a
convex corner whose triangle contains no other corner. Many small polygons are
clipped at once, vectorised over the polygons; a polygon with more corners than
:data:`_MANY_LIMIT` goes to ``mapbox_earcut`` (ear clipping in C++ with a z-order
hash of the corners). That is near-linear on ordinary outlines (100 000 corners of a
smooth or lobed outline: 0.02 s) but not on every shape: with long thin spikes each
ear's box holds many corners (100 000 corners, 50 000 spikes reaching halfway to
the centre: 2.3 s; spikes of random depth: 5.5 s; the ear clipper this replaces
needed about half an hour, from 52 s at 16 000 corners). Convex polygons are fanned
in O(n), and a polygon that does not turn once (a tangle, e.g. a point cloud written
as one face) is fanned without asking earcut, which would spend O(n²) failing on it.

Readers refuse polygons with more than
:data:`crystal_studio.mesh.limits.MAX_POLYGON_CORNERS` corners, which bounds the spiky
cases (at 65 536 corners: 1 s and 4 s; timings on 2 loaded cores).
"""

from __future__ import annotations

import mapbox_earcut
import numpy as np


def _newell(pts: np.ndarray) -> np.ndarray:
    """Newell normal of polygons (..., c, 3): sum of (p_i - o) × (p_{i+1} - o) = 2·area·n."""
    q = pts - pts.mean(axis=-2, keepdims=True)
    return np.cross(q, np.roll(q, -1, axis=-2)).sum(axis=-2)


def _turn(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """z of (b - a) × (p - a) for 2D points: > 0 when p is left of a → b."""
    return (b[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (
        p[..., 0] - a[..., 0])


def _plane_coords(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Polygons (m, c, 3) in 2D coordinates of their best-fit (Newell) planes.

    Returns (q (m, c, 2), eps (m,), flat (m,) bool: no plane, i.e. zero area). The
    basis (u, w) has u × w = n, so counter-clockwise about n stays so in 2D.
    """
    normal = _newell(pts)
    length = np.linalg.norm(normal, axis=-1)
    flat = length == 0
    nn = normal / np.where(flat, 1.0, length)[:, None]
    axis = np.eye(3)[np.argmin(np.abs(nn), axis=-1)]
    u = np.cross(axis, nn)
    u /= np.maximum(np.linalg.norm(u, axis=-1), 1e-300)[:, None]
    w = np.cross(nn, u)
    q = np.stack([np.einsum("mck,mk->mc", pts, u), np.einsum("mck,mk->mc", pts, w)], axis=-1)
    span = np.ptp(q, axis=1).max(axis=-1)
    return q, 1e-12 * span * span, flat


def _neighbours(alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Previous and next alive corner of every corner (cyclic), (m, c) each."""
    m, c = alive.shape
    i = np.arange(c)
    prv = np.full((m, c), -1, dtype=np.int64)
    nxt = np.full((m, c), -1, dtype=np.int64)
    for d in range(1, c):
        for out, j in ((nxt, (i + d) % c), (prv, (i - d) % c)):
            hit = (out < 0) & alive[:, j]
            out[hit] = np.broadcast_to(j, (m, c))[hit]
    return prv, nxt


def _ear_clip_many(pts: np.ndarray) -> np.ndarray:
    """Ear clipping of m simple polygons (m, c, 3) at once, in their best-fit planes.

    Each step clips, in every polygon, the most convex corner whose triangle holds
    no other corner (on its edges counts, coincident corners don't); when none
    qualifies (degenerate input) the most convex corner anyway. Triangles keep
    the polygon's winding. Returns (m, c - 2, 3) corner numbers.
    """
    m, c, _ = pts.shape
    q, eps, flat = _plane_coords(pts)
    rows = np.arange(m)
    alive = np.ones((m, c), dtype=bool)
    out = np.empty((m, c - 2, 3), dtype=np.int64)
    j = np.arange(c)
    e = eps[:, None, None]
    for step in range(c - 3):
        prv, nxt = _neighbours(alive)
        a, b, d = q[rows[:, None], prv], q, q[rows[:, None], nxt]  # (m, c, 2)
        convex = _turn(a, b, d)
        # Point j against the ear at corner i: tensors (m, i, j).
        p, a4, b4, d4 = q[:, None], a[:, :, None], b[:, :, None], d[:, :, None]
        inside = (_turn(a4, b4, p) >= -e) & (_turn(b4, d4, p) >= -e) & (_turn(d4, a4, p) >= -e)
        other = alive[:, None, :] & (j != prv[:, :, None]) & (j != nxt[:, :, None])
        other &= j[None, None, :] != j[None, :, None]
        same = (p == a4).all(-1) | (p == b4).all(-1) | (p == d4).all(-1)
        ear = alive & (convex > eps[:, None]) & ~(inside & other & ~same).any(axis=2)
        k = np.where(ear.any(axis=1), np.argmax(np.where(ear, convex, -np.inf), axis=1),
                     np.argmax(np.where(alive, convex, -np.inf), axis=1))
        out[:, step] = np.stack([prv[rows, k], k, nxt[rows, k]], axis=1)
        alive[rows, k] = False
    out[:, c - 3] = np.nonzero(alive)[1].reshape(m, 3)
    if flat.any():  # no plane to work in: keep the fan
        out[flat] = np.stack([np.zeros(c - 2, np.int64), np.arange(1, c - 1),
                              np.arange(2, c)], axis=1)
    return out


def _ear_clip(pts: np.ndarray) -> list[tuple[int, int, int]]:
    """Ear clipping of one polygon (c, 3); the same rules as _ear_clip_many.

    O(c²) with a Python step per ear: the tests' reference for the vectorised clipper,
    not used on files (large polygons go to :func:`_earcut`).
    """
    c = len(pts)
    q, eps, flat = _plane_coords(pts[None])
    q, eps = q[0], eps[0]
    if flat[0]:
        return [(0, i, i + 1) for i in range(1, c - 1)]
    idx = list(range(c))
    tris = []
    while len(idx) > 3:
        ring = np.asarray(idx)
        prev, nxt = np.roll(ring, 1), np.roll(ring, -1)
        convex = _turn(q[prev], q[ring], q[nxt])
        k = int(np.argmax(convex))  # numerically stuck: the most convex corner anyway
        for cand in np.argsort(-convex, kind="stable"):
            if convex[cand] <= eps:
                break
            a, b, d = prev[cand], ring[cand], nxt[cand]
            p = q[ring[(ring != a) & (ring != b) & (ring != d)]]
            same = (p == q[a]).all(1) | (p == q[b]).all(1) | (p == q[d]).all(1)
            inside = (_turn(q[a], q[b], p) >= -eps) & (_turn(q[b], q[d], p) >= -eps) & (
                _turn(q[d], q[a], p) >= -eps) & ~same
            if not inside.any():
                k = int(cand)
                break
        tris.append((int(prev[k]), int(ring[k]), int(nxt[k])))
        idx.pop(k)
    tris.append((idx[0], idx[1], idx[2]))
    return tris


def _fan(c: int) -> np.ndarray:
    return np.stack([np.zeros(c - 2, np.int64), np.arange(1, c - 1), np.arange(2, c)], axis=1)


def _earcut(pts: np.ndarray) -> np.ndarray:
    """Triangles (c - 2, 3) of one polygon (c, 3) by mapbox earcut in its best-fit plane.

    Earcut drops corners that repeat the next one or lie on the line through their
    neighbours; each run of dropped corners v1..vk between kept corners a and b gets
    the zero-area fan (a, v1, v2) ... (a, vk, b), which closes the edge a → b that
    earcut's triangles use, so every polygon edge stays a mesh edge and the count is
    c - 2. Anything else (no plane, a polygon that does not turn once, one earcut
    cannot finish) falls back to the fan. Triangles keep the polygon's winding.
    """
    c = len(pts)
    q, _, flat = _plane_coords(pts[None] - pts.mean(axis=0))
    if flat[0]:
        return _fan(c)
    q = q[0]
    # A simple polygon turns once (+1: the plane basis makes it counter-clockwise); a
    # tangle (a point cloud written as one face) does not, and earcut would spend O(c²)
    # failing on it. Doubling-back edges (±π) can shift the sum by a half turn each.
    e = np.roll(q, -1, axis=0) - q
    ep = np.roll(e, 1, axis=0)
    turns = np.arctan2(ep[:, 0] * e[:, 1] - ep[:, 1] * e[:, 0], (ep * e).sum(axis=1)).sum()
    if abs(turns / (2 * np.pi) - 1) > 0.5:
        return _fan(c)
    tri = np.asarray(mapbox_earcut.triangulate_float64(
        np.ascontiguousarray(q), np.array([c], dtype=np.uint32)), dtype=np.int64).reshape(-1, 3)
    if len(tri) == 0:
        return _fan(c)
    a, b, d = q[tri[:, 0]], q[tri[:, 1]], q[tri[:, 2]]
    if _turn(a, b, d).sum() < 0:  # the plane basis makes the polygon counter-clockwise
        tri = tri[:, [0, 2, 1]]
    if len(tri) != c - 2:
        used = np.zeros(c, dtype=bool)
        used[tri.ravel()] = True
        dropped = np.flatnonzero(~used)
        # The kept corner before each dropped one (cyclically).
        last = np.maximum.accumulate(np.where(used, np.arange(c), -1))
        before = np.where(last >= 0, last, np.flatnonzero(used)[-1])[dropped]
        tri = np.concatenate([tri, np.stack([before, dropped, (dropped + 1) % c], axis=1)])
        if len(tri) != c - 2:
            return _fan(c)
    return tri


#: Polygons with more corners than this are triangulated one at a time by earcut.
_MANY_LIMIT = 32


def triangulate(positions: np.ndarray, vidx: np.ndarray) -> np.ndarray:
    """Triangles of n polygons with c corners each (c - 2 per polygon).

    Parameters
    ----------
    positions : (Nv, 3) float64
    vidx : (n, c) int64 position index of every corner.

    Returns
    -------
    (n, c - 2, 3) int64
        Corner numbers 0..c-1 of each triangle, winding kept: a fan from corner 0
        for convex polygons, ear clipping for concave ones (see the module
        docstring for the cost of a large concave one).
    """
    n, c = vidx.shape
    fan = _fan(c)
    if c == 3:
        return np.broadcast_to(fan, (n, 1, 3))
    p = positions[vidx]  # (n, c, 3)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    xn, yn, zn = (np.roll(a, -1, axis=1) for a in (x, y, z))
    # Newell normal: N = Σ ((y_i - y_j)(z_i + z_j), (z_i - z_j)(x_i + x_j), (x_i - x_j)(y_i + y_j)).
    nx = ((y - yn) * (z + zn)).sum(1, keepdims=True)
    ny = ((z - zn) * (x + xn)).sum(1, keepdims=True)
    nz = ((x - xn) * (y + yn)).sum(1, keepdims=True)
    ex, ey, ez = xn - x, yn - y, zn - z  # edge i: corner i -> i + 1
    px, py, pz = (np.roll(a, 1, axis=1) for a in (ex, ey, ez))  # edge i - 1
    # Convex when every corner turns the way the polygon winds: (e_{i-1} × e_i)·N >= 0
    # (both sides scale like area², hence the tolerance relative to |N|²).
    turn = (py * ez - pz * ey) * nx + (pz * ex - px * ez) * ny + (px * ey - py * ex) * nz
    concave = np.flatnonzero((turn < -1e-9 * (nx * nx + ny * ny + nz * nz)).any(axis=1))
    local = np.broadcast_to(fan, (n, c - 2, 3))
    if len(concave):
        local = local.copy()
        if c <= _MANY_LIMIT:
            chunk = max(1, 1_000_000 // (c * c))  # bounds the (m, c, c) temporaries
            for s in range(0, len(concave), chunk):
                f = concave[s : s + chunk]
                local[f] = _ear_clip_many(p[f])
        else:
            for f in concave.tolist():
                local[f] = _earcut(p[f])
    return local


# --------------------------------------------------------------------------- welding
