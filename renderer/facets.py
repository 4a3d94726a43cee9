"""Solid (3D) Voronoi facets in object space, evaluated per sample.

Space is cut into unit cells (object coordinates divided by the cell size);
cell c holds one feature point f_c = c + 0.5 + 0.8 (h_c - 0.5) with h_c a hash
in [0, 1)³. A sample at q belongs to the cell of its nearest feature point a
(distance F1); b is the second nearest. Its distance to the facet edge is the
distance to the bisector plane of a and b:

    e = ((a + b)/2 - q) · (b - a) / |b - a|

Each cell has a random direction d_c (uniform in the unit ball). The facet
normal leans the shading normal toward d_c's part tangent to the surface:
n' = normalize(n + tan(tilt) (d - (d·n) n)), with d taken to world space by the
normal matrix, so facets stick to the object when it moves. Within the bevel
band (e < w) the normal rounds toward the neighbouring facet's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import config as C

_0 = np.float32(0.0)
_1 = np.float32(1.0)
#: How far a feature point may sit from its cell's centre (per axis, times 0.5).
JITTER = 0.8


@njit(**C.INLINE)
def _hash(x, y, z, seed, k):
    # 32-bit integer mix of a cell, a seed and a channel k.
    h = (x * 73856093) ^ (y * 19349663) ^ (z * 83492791) ^ (seed * 2654435761) ^ (k * 40503)
    h &= 0xFFFFFFFF
    h ^= h >> 16
    h = (h * 0x7FEB352D) & 0xFFFFFFFF
    h ^= h >> 15
    h = (h * 0x846CA68B) & 0xFFFFFFFF
    h ^= h >> 16
    return h


@njit(**C.INLINE)
def _unit3(h):
    # Three 10-bit fractions of one 32-bit hash, each in [0, 1).
    k = np.float32(1.0 / 1024.0)
    return (
        np.float32(h & 1023) * k,
        np.float32((h >> 10) & 1023) * k,
        np.float32((h >> 20) & 1023) * k,
    )


@njit(**C.INLINE)
def _point(x, y, z, seed):
    j = np.float32(JITTER)
    h = np.float32(0.5)
    ux, uy, uz = _unit3(_hash(x, y, z, seed, 0))
    return x + h + j * (ux - h), y + h + j * (uy - h), z + h + j * (uz - h)


@njit(**C.INLINE)
def cell_direction(x, y, z, seed):
    """The random direction of cell (x, y, z), in the unit ball (cube points pulled inside)."""
    ux, uy, uz = _unit3(_hash(x, y, z, seed, 1))
    dx, dy, dz = 2 * ux - _1, 2 * uy - _1, 2 * uz - _1
    d2 = dx * dx + dy * dy + dz * dz
    if d2 > _1:
        k = _1 / math.sqrt(d2)
        dx, dy, dz = dx * k, dy * k, dz * k
    return dx, dy, dz


#: The 3×3×3 neighbourhood, nearest first: the cell itself, 6 faces, 12 edges, 8 corners.
#: Searched in this order the second-nearest distance tightens early, so most of the
#: far cells are skipped by the bound test.
_ORDER = np.array(
    sorted(
        ((i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)),
        key=lambda c: abs(c[0]) + abs(c[1]) + abs(c[2]),
    ),
    dtype=np.int64,
)


@njit(**C.INLINE)
def worley(qx, qy, qz, seed):
    """Nearest cell (ix, iy, iz), second nearest cell, and the distance e to their bisector.

    Searches the 3×3×3 block around q's cell, nearest cells first, skipping cells
    whose feature points cannot beat the current second distance.
    """
    cx, cy, cz = int(math.floor(qx)), int(math.floor(qy)), int(math.floor(qz))
    big = np.float32(1e30)
    d1 = big
    d2 = big
    a = (0, 0, 0)
    b = (0, 0, 0)
    ax = ay = az = bx = by = bz = _0
    lo = np.float32(0.5 - 0.5 * JITTER)  # feature points lie in [lo, 1 - lo] of their cell
    fx, fy, fz = qx - cx, qy - cy, qz - cz
    for n in range(27):
        i, j, k = _ORDER[n, 0], _ORDER[n, 1], _ORDER[n, 2]
        # Lower bound of the distance to any point of cell (i, j, k), per axis: the
        # cell below has its points at most at 1 - lo, i.e. f + lo away; above, 1 + lo - f.
        gx = _0 if i == 0 else (fx + lo if i < 0 else _1 + lo - fx)
        gy = _0 if j == 0 else (fy + lo if j < 0 else _1 + lo - fy)
        gz = _0 if k == 0 else (fz + lo if k < 0 else _1 + lo - fz)
        if gx * gx + gy * gy + gz * gz >= d2:
            continue
        px, py, pz = _point(cx + i, cy + j, cz + k, seed)
        ex, ey, ez = px - qx, py - qy, pz - qz
        dd = ex * ex + ey * ey + ez * ez
        if dd < d1:
            d2, b, bx, by, bz = d1, a, ax, ay, az
            d1, a, ax, ay, az = dd, (cx + i, cy + j, cz + k), px, py, pz
        elif dd < d2:
            d2, b, bx, by, bz = dd, (cx + i, cy + j, cz + k), px, py, pz
    # Distance from q to the bisector plane of a and b.
    ux, uy, uz = bx - ax, by - ay, bz - az
    ul = math.sqrt(ux * ux + uy * uy + uz * uz)
    e = _0
    if ul > 0:
        mx, my, mz = 0.5 * (ax + bx) - qx, 0.5 * (ay + by) - qy, 0.5 * (az + bz) - qz
        e = np.float32((mx * ux + my * uy + mz * uz) / ul)
    return a, b, e


@njit(**C.JIT)
def worley_many(q, seed):
    """:func:`worley` at many points q (N, 3): cells a, b (N, 3) int64 and e (N,). For tests."""
    n = q.shape[0]
    a = np.empty((n, 3), np.int64)
    b = np.empty((n, 3), np.int64)
    e = np.empty(n, np.float32)
    for m in range(n):
        ca, cb, ee = worley(np.float32(q[m, 0]), np.float32(q[m, 1]), np.float32(q[m, 2]), seed)
        a[m, 0], a[m, 1], a[m, 2] = ca
        b[m, 0], b[m, 1], b[m, 2] = cb
        e[m] = ee
    return a, b, e


@njit(**C.INLINE)
def _lean(nx, ny, nz, dx, dy, dz, k):
    # n + k (d - (d·n) n), normalised.
    dn = dx * nx + dy * ny + dz * nz
    rx = nx + k * (dx - dn * nx)
    ry = ny + k * (dy - dn * ny)
    rz = nz + k * (dz - dn * nz)
    s = _1 / math.sqrt(rx * rx + ry * ry + rz * rz)
    return rx * s, ry * s, rz * s


@njit(**C.INLINE)
def solid_facet(px, py, pz, nx, ny, nz, xf, o, inv_cell, tan_tilt, seed, bevel, darkening):
    """Facet the unit normal n at world point p of object o.

    ``xf[o]`` is the world → object affine map as 12 numbers (rows of [A | t]).
    Returns (n', cell id hash in [0, 1), brightness factor for edge darkening).
    """
    # Object-space point in cell units.
    qx = (xf[o, 0] * px + xf[o, 1] * py + xf[o, 2] * pz + xf[o, 3]) * inv_cell
    qy = (xf[o, 4] * px + xf[o, 5] * py + xf[o, 6] * pz + xf[o, 7]) * inv_cell
    qz = (xf[o, 8] * px + xf[o, 9] * py + xf[o, 10] * pz + xf[o, 11]) * inv_cell
    a, b, e = worley(qx, qy, qz, seed)
    # Directions to world space with the normal matrix Aᵀ (A = world → object).
    ox, oy, oz = cell_direction(a[0], a[1], a[2], seed)
    dx = xf[o, 0] * ox + xf[o, 4] * oy + xf[o, 8] * oz
    dy = xf[o, 1] * ox + xf[o, 5] * oy + xf[o, 9] * oz
    dz = xf[o, 2] * ox + xf[o, 6] * oy + xf[o, 10] * oz
    rx, ry, rz = _lean(nx, ny, nz, dx, dy, dz, tan_tilt)
    shade = _1
    if bevel > 0 and e < bevel:
        # Round toward the halfway normal between this facet and its neighbour.
        ox, oy, oz = cell_direction(b[0], b[1], b[2], seed)
        ex = xf[o, 0] * ox + xf[o, 4] * oy + xf[o, 8] * oz
        ey = xf[o, 1] * ox + xf[o, 5] * oy + xf[o, 9] * oz
        ez = xf[o, 2] * ox + xf[o, 6] * oy + xf[o, 10] * oz
        sx, sy, sz = _lean(nx, ny, nz, ex, ey, ez, tan_tilt)
        t = np.float32(0.5) * (_1 - e / bevel)  # 0 at the band's inner side, 1/2 on the edge
        t = t * t * (3 - 2 * t) if t > 0 else _0
        hx, hy, hz = rx + t * (sx - rx), ry + t * (sy - ry), rz + t * (sz - rz)
        hl = math.sqrt(hx * hx + hy * hy + hz * hz)
        if hl > 0:
            rx, ry, rz = hx / hl, hy / hl, hz / hl
        m = _1 - e / bevel
        shade = _1 - darkening * m * m
    return rx, ry, rz, _unit3(_hash(a[0], a[1], a[2], seed, 2))[0], shade
