"""Depth-only rasterizer for orthographic shadow maps.

A directional light's frame encloses the bounding sphere of all geometry, so no
triangle needs clipping, and a depth map needs neither barycentrics nor triangle
ids: each triangle is projected once, binned by the bands of BAND rows its texel
centres touch, and every band is filled by one thread with a min-depth test.

Per vertex: texel coordinates x = (c_x + 1) S/2, y = (1 - c_y) S/2 of c = M [p, 1],
snapped to 1/SUBPIXEL of a texel as in :mod:`renderer.raster` (so edge functions
are exact in float64 and the same top-left fill rule makes shared edges watertight),
and the eye depth z = D·[p, 1]. A texel centre q inside the triangle (edge
functions w_i ≥ 0, E = w_0 + w_1 + w_2 > 0) gets the linear depth
(w_0 z_0 + w_1 z_1 + w_2 z_2) / E; orthographic depth is linear on the map.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import config as C
from .threads import claim, parallel_for, parallel_items

#: Rows of texels per band (the unit of work of one thread).
BAND = 16
_SUB = C.SUBPIXEL


@njit(**C.KERNEL)
def _project(start, step, pos, m, drow, size, sx, sy, sz):
    for v in range(start, pos.shape[0], step):
        x, y, z = np.float64(pos[v, 0]), np.float64(pos[v, 1]), np.float64(pos[v, 2])
        cx = m[0, 0] * x + m[0, 1] * y + m[0, 2] * z + m[0, 3]
        cy = m[1, 0] * x + m[1, 1] * y + m[1, 2] * z + m[1, 3]
        sx[v] = math.floor((cx + 1.0) * 0.5 * size * _SUB + 0.5) / _SUB
        sy[v] = math.floor((1.0 - cy) * 0.5 * size * _SUB + 0.5) / _SUB
        sz[v] = drow[0] * x + drow[1] * y + drow[2] * z + drow[3]


@njit(**C.INLINE)
def _rows(sy, tris, t, size):
    # The rows whose texel centres y + 0.5 lie within the triangle's y extent.
    a, b, c = sy[tris[t, 0]], sy[tris[t, 1]], sy[tris[t, 2]]
    lo = max(0, int(math.ceil(min(a, min(b, c)) - 0.5)))
    hi = min(size - 1, int(math.floor(max(a, max(b, c)) - 0.5)))
    return lo, hi


@njit(**C.JIT)
def _bin(sy, tris, size, n_bands):
    # Counting sort of triangles into the bands their rows touch.
    counts = np.zeros(n_bands + 1, np.int64)
    for t in range(tris.shape[0]):
        lo, hi = _rows(sy, tris, t, size)
        if lo <= hi:
            for b in range(lo // BAND, hi // BAND + 1):
                counts[b + 1] += 1
    offsets = np.cumsum(counts)
    items = np.empty(offsets[n_bands], np.int32)
    fill = offsets[:n_bands].copy()
    for t in range(tris.shape[0]):
        lo, hi = _rows(sy, tris, t, size)
        if lo <= hi:
            for b in range(lo // BAND, hi // BAND + 1):
                items[fill[b]] = t
                fill[b] += 1
    return offsets, items


@njit(**C.INLINE)
def _owns(dx, dy):
    # Top-left rule for an edge of a positive-area triangle (y down): as renderer.raster.
    return dy < 0.0 or (dy == 0.0 and dx > 0.0)


@njit(**C.KERNEL)
def _fill(counter, offsets, items, tris, sx, sy, sz, size, depth, flag):
    n_bands = offsets.shape[0] - 1
    while True:
        b = claim(counter)
        if b >= n_bands or flag[0] != 0:
            return
        r_lo, r_hi = b * BAND, min(size, (b + 1) * BAND) - 1
        for k in range(offsets[b], offsets[b + 1]):
            t = items[k]
            i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
            x0, y0, x1, y1, x2, y2 = sx[i0], sy[i0], sx[i1], sy[i1], sx[i2], sy[i2]
            z0, z1, z2 = sz[i0], sz[i1], sz[i2]
            e = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
            if e == 0.0:
                continue
            if e < 0.0:  # no culling: any face casts; make the winding positive
                x1, y1, z1, x2, y2, z2 = x2, y2, z2, x1, y1, z1
                e = -e
            # Edge functions w_i(q) of the edge opposite vertex i: linear in q.
            # w_0 = (x2 - x1)(qy - y1) - (y2 - y1)(qx - x1), and cyclically; w_i(v_i) = E.
            a0, b0 = y1 - y2, x2 - x1
            a1, b1 = y2 - y0, x0 - x2
            a2, b2 = y0 - y1, x1 - x0
            own0 = _owns(x2 - x1, y2 - y1)
            own1 = _owns(x0 - x2, y0 - y2)
            own2 = _owns(x1 - x0, y1 - y0)
            c_lo = max(0, int(math.ceil(min(x0, min(x1, x2)) - 0.5)))
            c_hi = min(size - 1, int(math.floor(max(x0, max(x1, x2)) - 0.5)))
            lo = max(r_lo, int(math.ceil(min(y0, min(y1, y2)) - 0.5)))
            hi = min(r_hi, int(math.floor(max(y0, max(y1, y2)) - 0.5)))
            inv_e = 1.0 / e
            for r in range(lo, hi + 1):
                qy = r + 0.5
                qx = c_lo + 0.5
                w0 = a0 * (qx - x1) + b0 * (qy - y1)
                w1 = a1 * (qx - x2) + b1 * (qy - y2)
                w2 = a2 * (qx - x0) + b2 * (qy - y0)
                for c in range(c_lo, c_hi + 1):
                    if ((w0 > 0.0 or (w0 == 0.0 and own0))
                            and (w1 > 0.0 or (w1 == 0.0 and own1))
                            and (w2 > 0.0 or (w2 == 0.0 and own2))):
                        z = np.float32((w0 * z0 + w1 * z1 + w2 * z2) * inv_e)
                        if z < depth[r, c]:
                            depth[r, c] = z
                    w0 += a0
                    w1 += a1
                    w2 += a2


def render_depth_ortho(positions, triangles, view, proj, size: int, flag=None) -> np.ndarray:
    """Eye depth of the nearest surface per texel (inf where none), float32 (S, S).

    For an orthographic light frame that contains every vertex (no clipping is done);
    ``flag`` is a render's cancel flag (a one-element uint8 array), polled per band.
    """
    pos = np.ascontiguousarray(positions, np.float32)
    tris = np.ascontiguousarray(triangles, np.int32)
    m = np.ascontiguousarray(proj @ view, np.float64)
    drow = np.ascontiguousarray(-view[2], np.float64)
    n = len(pos)
    sx, sy, sz = np.empty(n), np.empty(n), np.empty(n)
    parallel_for(_project, n, pos, m, drow, float(size), sx, sy, sz)
    n_bands = -(-size // BAND)
    offsets, items = _bin(sy, tris, size, n_bands)
    depth = np.full((size, size), np.inf, np.float32)
    flag = np.zeros(1, np.uint8) if flag is None else flag
    parallel_items(_fill, n_bands, offsets, items, tris, sx, sy, sz, size, depth, flag)
    return depth
