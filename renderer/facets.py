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


@njit(**C.FAST_HELPER)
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


@njit(**C.FAST_HELPER)
def _unit3(h):
    # Three 10-bit fractions of one 32-bit hash, each in [0, 1).
    k = np.float32(1.0 / 1024.0)
    return (
        np.float32(h & 1023) * k,
        np.float32((h >> 10) & 1023) * k,
        np.float32((h >> 20) & 1023) * k,
    )


@njit(**C.FAST_HELPER)
def _point(x, y, z, seed):
    j = np.float32(JITTER)
    h = np.float32(0.5)
    ux, uy, uz = _unit3(_hash(x, y, z, seed, 0))
    return x + h + j * (ux - h), y + h + j * (uy - h), z + h + j * (uz - h)


@njit(**C.FAST_HELPER)
def cell_direction(x, y, z, seed):
    """The random direction of cell (x, y, z), in the unit ball (cube points pulled inside)."""
    ux, uy, uz = _unit3(_hash(x, y, z, seed, 1))
    dx, dy, dz = 2 * ux - _1, 2 * uy - _1, 2 * uz - _1
    d2 = dx * dx + dy * dy + dz * dz
    if d2 > _1:
        k = _1 / math.sqrt(d2)
        dx, dy, dz = dx * k, dy * k, dz * k
    return dx, dy, dz


#: The 3×3×3 neighbourhood in search order, for a point q in the upper half of its cell
#: on every axis (a component +1 is the near side, -1 the far side; the search mirrors
#: each axis where q is in the lower half). Sorted by a typical lower bound of the
#: distance (near side 0.35, far side 0.85 per axis): the cell itself, then the 2×2×2
#: block toward q, then the cells across the far faces. The nearest distances tighten
#: early, so most far cells are skipped by the bound test.
_ORDER = np.array(
    sorted(
        ((i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)),
        key=lambda c: sum(0.0 if t == 0 else (0.35 if t > 0 else 0.85) ** 2 for t in c),
    ),
    dtype=np.int64,
)


@njit(**C.FAST_HELPER)
def _search(qx, qy, qz, seed, more):
    # The three nearest feature points' cells a, b, c around q and the squared distance
    # d4 of the fourth nearest. A cell is skipped when its lower bound reaches d4 (with
    # ``more``) or d2 (without: then only a and b are sure). Keeping four instead of
    # three costs a few more cells per search and makes the hint last about twice as long.
    cx, cy, cz = int(math.floor(qx)), int(math.floor(qy)), int(math.floor(qz))
    lo = np.float32(0.5 - 0.5 * JITTER)  # feature points lie in [lo, 1 - lo] of their cell
    fx, fy, fz = qx - cx, qy - cy, qz - cz
    sx = 1 if fx >= 0.5 else -1
    sy = 1 if fy >= 0.5 else -1
    sz = 1 if fz >= 0.5 else -1
    # Lower bounds per axis of the distance to a neighbour's points: the cell above has
    # its points at least 1 + lo - f away, the cell below f + lo.
    up_x, up_y, up_z = _1 + lo - fx, _1 + lo - fy, _1 + lo - fz
    dn_x, dn_y, dn_z = fx + lo, fy + lo, fz + lo
    near_x, far_x = (up_x, dn_x) if sx > 0 else (dn_x, up_x)
    near_y, far_y = (up_y, dn_y) if sy > 0 else (dn_y, up_y)
    near_z, far_z = (up_z, dn_z) if sz > 0 else (dn_z, up_z)
    big = np.float32(1e30)
    d1 = big
    d2 = big
    d3 = big
    d4 = big
    n1 = 0
    n2 = 0
    n3 = 0
    for n in range(27):
        i, j, k = _ORDER[n, 0], _ORDER[n, 1], _ORDER[n, 2]
        gx = _0 if i == 0 else (near_x if i > 0 else far_x)
        gy = _0 if j == 0 else (near_y if j > 0 else far_y)
        gz = _0 if k == 0 else (near_z if k > 0 else far_z)
        if gx * gx + gy * gy + gz * gz >= (d4 if more else d2):
            continue
        px, py, pz = _point(cx + i * sx, cy + j * sy, cz + k * sz, seed)
        ex, ey, ez = px - qx, py - qy, pz - qz
        dd = ex * ex + ey * ey + ez * ez
        if dd < d1:
            d4, d3, n3, d2, n2, d1, n1 = d3, d2, n2, d1, n1, dd, n
        elif dd < d2:
            d4, d3, n3, d2, n2 = d3, d2, n2, dd, n
        elif dd < d3:
            d4, d3, n3 = d3, dd, n
        elif dd < d4:
            d4 = dd
    a = (cx + _ORDER[n1, 0] * sx, cy + _ORDER[n1, 1] * sy, cz + _ORDER[n1, 2] * sz)
    b = (cx + _ORDER[n2, 0] * sx, cy + _ORDER[n2, 1] * sy, cz + _ORDER[n2, 2] * sz)
    c = (cx + _ORDER[n3, 0] * sx, cy + _ORDER[n3, 1] * sy, cz + _ORDER[n3, 2] * sz)
    # Points beyond the 3×3×3 block lie at least 1 + lo + min(f, 1 - f) away on some
    # axis (the cell two over starts a cell past the neighbour): no distance bound may
    # exceed that.
    out = _1 + lo + min(min(fx, _1 - fx), min(fy, _1 - fy), min(fz, _1 - fz))
    return a, b, c, min(d4, out * out)


@njit(**C.FAST_HELPER)
def _edge_distance(ax, ay, az, bx, by, bz, qx, qy, qz):
    # Distance from q to the bisector plane of the points a and b:
    # e = ((a + b)/2 - q) · (b - a) / |b - a|.
    ux, uy, uz = bx - ax, by - ay, bz - az
    ul = math.sqrt(ux * ux + uy * uy + uz * uz)
    e = _0
    if ul > 0:
        mx, my, mz = 0.5 * (ax + bx) - qx, 0.5 * (ay + by) - qy, 0.5 * (az + bz) - qz
        e = np.float32((mx * ux + my * uy + mz * uz) / ul)
    return e


@njit(**C.FAST_HELPER)
def worley(qx, qy, qz, seed):
    """Nearest cell (ix, iy, iz), second nearest cell, and the distance e to their bisector.

    Searches the 3×3×3 block around q's cell, nearest cells first, skipping cells
    whose feature points cannot beat the current second distance.
    """
    a, b, _, _ = _search(qx, qy, qz, seed, False)
    return a, b, _cells_edge(a, b, qx, qy, qz, seed)


@njit(**C.FAST_HELPER)
def _cells_edge(a, b, qx, qy, qz, seed):
    # The bisector distance of the feature points of cells a and b.
    ax, ay, az = _point(a[0], a[1], a[2], seed)
    bx, by, bz = _point(b[0], b[1], b[2], seed)
    return _edge_distance(ax, ay, az, bx, by, bz, qx, qy, qz)


# The hints are tuples of fixed types (int64 cells, float64 points and directions), so
# that the helpers that take them compile once: a literal 0 or -1 in an empty hint would
# give them a signature of its own.


@njit(**C.INLINE)
def no_cells():
    """An empty :func:`worley_near` hint (object -1: no search to reuse)."""
    i = np.int64(0)
    z = (i, i, i)
    p = (0.0, 0.0, 0.0)
    return np.int64(-1), _0, _0, _0, _0, z, z, z, p, p, p


@njit(**C.INLINE)
def no_hint():
    """An empty :func:`solid_facet` hint: no search to reuse, no facet remembered."""
    i = np.int64(0)
    return no_cells(), (np.int64(-1), (i, i, i), 0.0, 0.0, 0.0, _0)


@njit(**C.FAST_HELPER)
def _nearest_two(ha, hb, pa, pb, da, db):
    # The cells and points of a and b, nearer first.
    if da <= db:
        return ha, hb, pa, pb
    return hb, ha, pb, pa


@njit(**C.INLINE)
def worley_near(qx, qy, qz, seed, o, hint):
    """:func:`worley` reusing the search of a nearby point: (a, b, e, new hint).

    ``hint`` = (object, r, L, a, b, c, and their feature points) from an earlier
    point r of the same object, with a, b, c its three nearest cells and L its
    fourth-nearest distance. Every other feature point p has |p - r| ≥ L, so
    |p - q| ≥ L - |q - r| (triangle inequality): if the two nearest to q of a's, b's
    and c's points are nearer than that, they are q's two nearest, with no search.
    Neighbouring pixels are a small fraction of a cell apart, so along a row most
    samples take this path; elsewhere (and for a new object) a full search (with the
    fourth distance) renews the hint.
    """
    ho, rx, ry, rz, lim, ha, hb, hc, pa, pb, pc = hint
    if ho == o:
        dx, dy, dz = qx - rx, qy - ry, qz - rz
        # A hair below L - |q - r|: a near-tie in float32 takes the full search.
        lim = np.float32(0.9999) * lim - np.float32(math.sqrt(dx * dx + dy * dy + dz * dz))
        if lim > 0:
            da = (pa[0] - qx) ** 2 + (pa[1] - qy) ** 2 + (pa[2] - qz) ** 2
            db = (pb[0] - qx) ** 2 + (pb[1] - qy) ** 2 + (pb[2] - qz) ** 2
            dc = (pc[0] - qx) ** 2 + (pc[1] - qy) ** 2 + (pc[2] - qz) ** 2
            # The two nearest of the three: c replaces the farther of a and b if nearer.
            if dc < max(da, db):
                if da <= db:
                    hb, pb, db = hc, pc, dc
                else:
                    ha, pa, da = hc, pc, dc
            if max(da, db) < lim * lim:
                a, b, p1, p2 = _nearest_two(ha, hb, pa, pb, da, db)
                e = _edge_distance(p1[0], p1[1], p1[2], p2[0], p2[1], p2[2], qx, qy, qz)
                return a, b, e, hint
    a, b, c, d4 = _search(qx, qy, qz, seed, True)
    pa = _point(a[0], a[1], a[2], seed)
    pb = _point(b[0], b[1], b[2], seed)
    pc = _point(c[0], c[1], c[2], seed)
    r = (np.float32(qx), np.float32(qy), np.float32(qz))
    hint = (np.int64(o), r[0], r[1], r[2], np.float32(math.sqrt(d4)), a, b, c, pa, pb, pc)
    e = _edge_distance(pa[0], pa[1], pa[2], pb[0], pb[1], pb[2], qx, qy, qz)
    return a, b, e, hint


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


@njit(**C.JIT)
def worley_rows(q, seed):
    """:func:`worley_near` along rows of points q (R, N, 3), the hint carried along each
    row as the shading pass does: cells a, b (R, N, 3) int64, e (R, N) and the number
    of full searches. For tests."""
    r, n = q.shape[0], q.shape[1]
    a = np.empty((r, n, 3), np.int64)
    b = np.empty((r, n, 3), np.int64)
    e = np.empty((r, n), np.float32)
    searches = 0
    for i in range(r):
        hint = no_cells()
        for m in range(n):
            qx, qy, qz = np.float32(q[i, m, 0]), np.float32(q[i, m, 1]), np.float32(q[i, m, 2])
            ca, cb, ee, new = worley_near(qx, qy, qz, seed, 0, hint)
            searches += new[1] != hint[1] or new[0] != hint[0]
            hint = new
            a[i, m, 0], a[i, m, 1], a[i, m, 2] = ca
            b[i, m, 0], b[i, m, 1], b[i, m, 2] = cb
            e[i, m] = ee
    return a, b, e, searches


@njit(**C.FAST_HELPER)
def _lean(nx, ny, nz, dx, dy, dz, k):
    # n + k (d - (d·n) n), normalised.
    dn = dx * nx + dy * ny + dz * nz
    rx = nx + k * (dx - dn * nx)
    ry = ny + k * (dy - dn * ny)
    rz = nz + k * (dz - dn * nz)
    s = _1 / math.sqrt(rx * rx + ry * ry + rz * rz)
    return rx * s, ry * s, rz * s


@njit(**C.INLINE)
def solid_facet(
    px, py, pz, nx, ny, nz, xf, o, inv_cell, tan_tilt, seed, bevel, darkening, hint
):
    """Facet the unit normal n at world point p of object o.

    ``xf[o]`` is the world → object affine map as 12 numbers (rows of [A | t]);
    ``hint`` is the previous sample's (:func:`no_hint` at a row's start): its
    :func:`worley_near` hint and its facet's direction and glint. Returns (n', cell id
    hash in [0, 1), brightness factor for edge darkening, the new hint).
    """
    # Object-space point in cell units.
    qx = (xf[o, 0] * px + xf[o, 1] * py + xf[o, 2] * pz + xf[o, 3]) * inv_cell
    qy = (xf[o, 4] * px + xf[o, 5] * py + xf[o, 6] * pz + xf[o, 7]) * inv_cell
    qz = (xf[o, 8] * px + xf[o, 9] * py + xf[o, 10] * pz + xf[o, 11]) * inv_cell
    cells, facet = hint
    a, b, e, cells = worley_near(qx, qy, qz, seed, o, cells)
    # The facet's direction and glint, remembered from the last sample in the same cell
    # of the same object (the seed is the object's).
    fo, fa, ox, oy, oz, glint = facet
    if not (fo == o and fa[0] == a[0] and fa[1] == a[1] and fa[2] == a[2]):
        ox, oy, oz = cell_direction(a[0], a[1], a[2], seed)
        glint = _unit3(_hash(a[0], a[1], a[2], seed, 2))[0]
        facet = (np.int64(o), a, np.float64(ox), np.float64(oy), np.float64(oz), glint)
    hint = (cells, facet)
    # Directions to world space with the normal matrix Aᵀ (A = world → object).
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
    return rx, ry, rz, glint, shade, hint
