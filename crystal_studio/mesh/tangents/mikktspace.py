"""MikkTSpace-compatible tangent frames (Mikkelsen 2008, "Simulation of Wrinkled
Surfaces Revisited"; the rules of the public ``mikktspace.h``), written from the
description, in Numba kernels.

The steps, for a triangle mesh:

1. **Weld corners by value.** Corners whose position, normal and UV are equal
   (float ``==``) are one vertex, whatever the input's indexing.
2. **Per triangle**, with d1 = p1 - p0, d2 = p2 - p0 and UV deltas (s1, t1), (s2, t2):
   twice the signed UV area A = s1·t2 - t1·s2 (float32, as mikktspace), the
   orientation (A > 0 = orientation preserving), and the unnormalised
   ``vOs = t2·d1 - t1·d2`` (dP/du · A), scaled to unit length times sign(A).
   A triangle whose three positions are not distinct is *degenerate*; one whose
   |A| or |vOs| is zero (not above FLT_MIN) *groups with anything* (GWA).
3. **Neighbours**: triangles sharing an edge of welded vertices in opposite
   directions (paired first come, first served in triangle order).
4. **Groups** (the "four rules"): for every corner of a non-GWA triangle not yet
   grouped, a new group at its welded vertex collects, depth first through the
   two edges at that vertex, the triangles around it with the same orientation.
   A GWA triangle joins the first group that reaches it and takes its orientation;
   so mirrored UV islands never merge and degenerate UVs borrow from neighbours.
5. **Group tangent**: the sum over the group's non-GWA triangles of vOs projected
   onto the plane of the vertex normal and normalised, weighted by the corner
   angle between the two edges (also projected), then normalised. The sign is
   +1 for orientation preserving groups, else -1: B = sign · (N × T).
   A corner angle below :data:`MIN_CORNER_ANGLE` weighs 0. MikkTSpace computes the
   angle in float32, where the cosine of any angle below about 2·10⁻⁴ rounds to 1
   and the angle to 0; so the end corners of a straight triangle (three distinct
   but collinear positions, as merged vertices make) add nothing, and a group made
   of such corners keeps the zero tangent. In float64 those angles are rounding
   noise around 0 (≈ 10⁻⁸ or exactly 0, by the last bit of a dot product), which
   decided whether such a group's tangent cancelled.
6. **Degenerate triangles** copy, per corner, the frame of the first good corner
   at the same welded vertex. Corners left with no group get the normal-only
   fallback frame (mikktspace itself leaves its default (1, 0, 0) there).
7. The tangent is orthogonalised against the unit normal and normalised, and a
   mesh vertex whose corners got different frames is split.

Not reproduced: the angular-threshold sub-grouping inside a group (with the
default 180° threshold it only separates exactly opposite tangents) and quads
(our meshes hold triangles only).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from renderer.config import JIT

ORIENT = np.int8(1)  # orientation preserving (UV winding agrees with 3D winding)
GWA = np.int8(2)  # "group with anything": zero UV area or zero tangent
DEGEN = np.int8(4)  # two corners at the same position
#: mikktspace's NotZero(): |x| > FLT_MIN.
FLT_MIN = np.float32(1.17549435e-38)
#: Corner angles (radians) below this weigh nothing in a group tangent: MikkTSpace's
#: float32 angle of them is 0 (see step 5), and ours is rounding noise around 0.
MIN_CORNER_ANGLE = 1e-4


@njit(**JIT)
def _mix(h):
    """splitmix64 finaliser: spreads the bits of a uint64."""
    h ^= h >> np.uint64(30)
    h *= np.uint64(0xBF58476D1CE4E5B9)
    h ^= h >> np.uint64(27)
    h *= np.uint64(0x94D049BB133111EB)
    h ^= h >> np.uint64(31)
    return h


@njit(**JIT)
def _weld_kernel(keys):
    """For rows of ``keys`` (N, K) uint32: the first row index with equal content."""
    n, width = keys.shape
    size = 2
    while size < 2 * n:
        size *= 2
    mask = np.uint64(size - 1)
    table = np.full(size, -1, dtype=np.int64)
    rep = np.empty(n, dtype=np.int32)
    for v in range(n):
        h = np.uint64(0x9E3779B97F4A7C15)
        for k in range(width):
            h = _mix(h ^ np.uint64(keys[v, k]))
        slot = h & mask
        while True:
            e = table[slot]
            if e < 0:
                table[slot] = v
                rep[v] = v
                break
            same = True
            for k in range(width):
                if keys[e, k] != keys[v, k]:
                    same = False
                    break
            if same:
                rep[v] = e
                break
            slot = (slot + np.uint64(1)) & mask
    return rep


@njit(**JIT)
def _triangle_kernel(pos, uv, tri, flags, vos):
    """Flags (ORIENT, GWA, DEGEN) and the unit, sign-scaled vOs per triangle.

    The flag arithmetic is float32, like mikktspace's, so borderline UV areas
    are classified the same way.
    """
    zero = np.float32(0.0)
    for f in range(tri.shape[0]):
        i0, i1, i2 = tri[f, 0], tri[f, 1], tri[f, 2]
        vos[f, 0] = 0.0
        vos[f, 1] = 0.0
        vos[f, 2] = 0.0
        same01 = pos[i0, 0] == pos[i1, 0] and pos[i0, 1] == pos[i1, 1] and pos[i0, 2] == pos[i1, 2]
        same02 = pos[i0, 0] == pos[i2, 0] and pos[i0, 1] == pos[i2, 1] and pos[i0, 2] == pos[i2, 2]
        same12 = pos[i1, 0] == pos[i2, 0] and pos[i1, 1] == pos[i2, 1] and pos[i1, 2] == pos[i2, 2]
        if same01 or same02 or same12:
            flags[f] = DEGEN
            continue
        t21x = uv[i1, 0] - uv[i0, 0]
        t21y = uv[i1, 1] - uv[i0, 1]
        t31x = uv[i2, 0] - uv[i0, 0]
        t31y = uv[i2, 1] - uv[i0, 1]
        area = t21x * t31y - t21y * t31x  # twice the signed UV area
        fl = GWA
        if area > zero:
            fl |= ORIENT
        if abs(area) > FLT_MIN:
            # vOs = t31y·d1 - t21y·d2  (= dP/du · area)
            sx = t31y * (pos[i1, 0] - pos[i0, 0]) - t21y * (pos[i2, 0] - pos[i0, 0])
            sy = t31y * (pos[i1, 1] - pos[i0, 1]) - t21y * (pos[i2, 1] - pos[i0, 1])
            sz = t31y * (pos[i1, 2] - pos[i0, 2]) - t21y * (pos[i2, 2] - pos[i0, 2])
            tx = t21x * (pos[i2, 0] - pos[i0, 0]) - t31x * (pos[i1, 0] - pos[i0, 0])
            ty = t21x * (pos[i2, 1] - pos[i0, 1]) - t31x * (pos[i1, 1] - pos[i0, 1])
            tz = t21x * (pos[i2, 2] - pos[i0, 2]) - t31x * (pos[i1, 2] - pos[i0, 2])
            len_s = np.sqrt(np.float32(sx * sx + sy * sy + sz * sz))
            len_t = np.sqrt(np.float32(tx * tx + ty * ty + tz * tz))
            sign = 1.0 if area > zero else -1.0
            if len_s > FLT_MIN:
                vos[f, 0] = sign * sx / len_s
                vos[f, 1] = sign * sy / len_s
                vos[f, 2] = sign * sz / len_s
            mag_s = len_s / abs(area)
            mag_t = len_t / abs(area)
            if mag_s > FLT_MIN and mag_t > FLT_MIN:
                fl &= ~GWA
        flags[f] = fl


@njit(**JIT)
def _corner_lists(w, flags, nv):
    """CSR lists of the corners (3·f + i) at each welded vertex, good triangles only."""
    m = w.shape[0]
    start = np.zeros(nv + 1, dtype=np.int64)
    for f in range(m):
        if flags[f] & DEGEN:
            continue
        for i in range(3):
            start[w[f, i] + 1] += 1
    for v in range(nv):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    corners = np.empty(start[nv], dtype=np.int64)
    for f in range(m):
        if flags[f] & DEGEN:
            continue
        for i in range(3):
            v = w[f, i]
            corners[fill[v]] = 3 * f + i
            fill[v] += 1
    return start, corners


@njit(**JIT)
def _neighbour_kernel(w, flags, start, corners, nb):
    """nb[f, i] = the good triangle across edge i (corner i to i+1) of f, or -1.

    An edge a→b pairs with the first later triangle holding b→a whose edge is
    still free, as mikktspace pairs its sorted edge list.
    """
    for f in range(w.shape[0]):
        if flags[f] & DEGEN:
            continue
        for i in range(3):
            if nb[f, i] != -1:
                continue
            a = w[f, i]
            b = w[f, (i + 1) % 3]
            for k in range(start[a], start[a + 1]):
                t = corners[k] // 3
                if t <= f:
                    continue
                e = (corners[k] % 3 + 2) % 3  # edge of t that ends at a
                if w[t, e] == b and nb[t, e] == -1:
                    nb[f, i] = t
                    nb[t, e] = f
                    break


@njit(**JIT)
def _group_kernel(w, flags, nb, assigned, group_rep, group_orient):
    """Build the groups; ``assigned[3f + i]`` = group of the corner or -1. Returns the count.

    Depth first, left edge (i → i+1) before right edge (i-1 → i), as the
    recursion of mikktspace's AssignRecur; the order only matters for which
    group first reaches (and orients) a GWA triangle.
    """
    m = w.shape[0]
    ng = 0
    stack = np.empty(64, dtype=np.int64)
    for f in range(m):
        if flags[f] & (DEGEN | GWA):
            continue
        for i in range(3):
            if assigned[3 * f + i] != -1:
                continue
            g = ng
            ng += 1
            rep = w[f, i]
            orient = (flags[f] & ORIENT) != 0
            group_rep[g] = rep
            group_orient[g] = orient
            assigned[3 * f + i] = g
            sp = 0
            # push right then left, so left is visited first
            for t in (nb[f, (i + 2) % 3], nb[f, i]):
                if t >= 0:
                    stack[sp] = t
                    sp += 1
            while sp > 0:
                sp -= 1
                t = stack[sp]
                j = 0 if w[t, 0] == rep else (1 if w[t, 1] == rep else 2)
                if assigned[3 * t + j] != -1:
                    continue
                if flags[t] & GWA and assigned[3 * t] == -1 and assigned[3 * t + 1] == -1 \
                        and assigned[3 * t + 2] == -1:
                    # The first group to reach a GWA triangle gives it its orientation.
                    flags[t] = (flags[t] & ~ORIENT) | (ORIENT if orient else np.int8(0))
                if ((flags[t] & ORIENT) != 0) != orient:
                    continue
                assigned[3 * t + j] = g
                if sp + 2 > stack.shape[0]:
                    bigger = np.empty(2 * stack.shape[0], dtype=np.int64)
                    bigger[:sp] = stack[:sp]
                    stack = bigger
                for u in (nb[t, (j + 2) % 3], nb[t, j]):
                    if u >= 0:
                        stack[sp] = u
                        sp += 1
    return ng


@njit(**JIT)
def _normalize3(x, y, z):
    """(x, y, z) / |(x, y, z)| unless every component is zero (mikktspace's VNotZero)."""
    if abs(x) > FLT_MIN or abs(y) > FLT_MIN or abs(z) > FLT_MIN:
        r = math.sqrt(x * x + y * y + z * z)
        if r > 0.0:
            return x / r, y / r, z / r
    return x, y, z


@njit(**JIT)
def _group_tangent_kernel(pos, nrm, tri, flags, vos, assigned, ng):
    """Angle-weighted sum of projected face tangents per group, normalised: (ng, 3)."""
    acc = np.zeros((ng, 3))
    for f in range(tri.shape[0]):
        if flags[f] & (DEGEN | GWA):
            continue
        for i in range(3):
            g = assigned[3 * f + i]
            if g < 0:
                continue
            v = tri[f, i]
            vp = tri[f, (i + 2) % 3]
            vn = tri[f, (i + 1) % 3]
            nx, ny, nz = np.float64(nrm[v, 0]), np.float64(nrm[v, 1]), np.float64(nrm[v, 2])
            # the face tangent projected onto the vertex's tangent plane
            d = vos[f, 0] * nx + vos[f, 1] * ny + vos[f, 2] * nz
            sx, sy, sz = _normalize3(vos[f, 0] - d * nx, vos[f, 1] - d * ny, vos[f, 2] - d * nz)
            # the corner angle between the two edges, both projected
            ax = np.float64(pos[vp, 0]) - np.float64(pos[v, 0])
            ay = np.float64(pos[vp, 1]) - np.float64(pos[v, 1])
            az = np.float64(pos[vp, 2]) - np.float64(pos[v, 2])
            d = ax * nx + ay * ny + az * nz
            ax, ay, az = _normalize3(ax - d * nx, ay - d * ny, az - d * nz)
            bx = np.float64(pos[vn, 0]) - np.float64(pos[v, 0])
            by = np.float64(pos[vn, 1]) - np.float64(pos[v, 1])
            bz = np.float64(pos[vn, 2]) - np.float64(pos[v, 2])
            d = bx * nx + by * ny + bz * nz
            bx, by, bz = _normalize3(bx - d * nx, by - d * ny, bz - d * nz)
            c = min(1.0, max(-1.0, ax * bx + ay * by + az * bz))
            angle = math.acos(c)
            if angle < MIN_CORNER_ANGLE:
                continue  # a straight corner: float32 MikkTSpace weighs it 0
            acc[g, 0] += angle * sx
            acc[g, 1] += angle * sy
            acc[g, 2] += angle * sz
    for g in range(ng):
        acc[g, 0], acc[g, 1], acc[g, 2] = _normalize3(acc[g, 0], acc[g, 1], acc[g, 2])
    return acc


@njit(**JIT)
def _corner_kernel(tri, w, flags, assigned, start, corners, ng):
    """The frame id of every corner: its group, or ``ng + v`` for "the default at
    mesh vertex v" where no group reached it.

    A corner of a degenerate triangle takes the frame of the first good corner at
    the same welded vertex, if there is one.
    """
    m = w.shape[0]
    cid = np.empty(3 * m, dtype=np.int64)
    for f in range(m):
        for i in range(3):
            c = 3 * f + i
            src = c
            if flags[f] & DEGEN:
                a = w[f, i]
                src = corners[start[a]] if start[a + 1] > start[a] else -1
            g = assigned[src] if src >= 0 else -1
            cid[c] = g if g >= 0 else ng + tri[f, i]
    return cid


def weld_rows(*arrays) -> np.ndarray:
    """For each row, the first row whose float32 values are all equal to its own.

    The arrays (N, k_i) are compared together; -0.0 counts as 0.0 (float ``==``,
    as mikktspace compares). For example ``weld_rows(positions, normals, uvs)``
    welds vertices by value, whatever the mesh's indexing.

    Returns
    -------
    ndarray, (N,) int32
    """
    keys = np.concatenate(
        [np.ascontiguousarray(a, dtype=np.float32) for a in arrays], axis=1
    ).view(np.uint32)
    keys = np.where(keys == np.uint32(0x80000000), np.uint32(0), keys)
    return _weld_kernel(np.ascontiguousarray(keys))


def mikktspace_groups(positions, normals, uvs, triangles):
    """MikkTSpace's groups and the group of every corner.

    Parameters
    ----------
    positions, normals : ndarray, (N, 3) float32
        Normals as the mesh stores them (unit).
    uvs : ndarray, (N, 2) float32
    triangles : ndarray, (M, 3) int32

    Returns
    -------
    corner_frame : ndarray, (3M,) int64
        Corner 3f + i's frame: a group id g < G, or G + v where no group reached
        the corner (MikkTSpace's default frame at mesh vertex v).
    group_tangent : ndarray, (G, 3) float64
        Unit tangent of each group in the plane of its vertex normal (zero
        where every contribution vanished).
    group_sign : ndarray, (G,) float64
        +1 (orientation preserving) or -1.
    group_vertex : ndarray, (G,) int32
        A mesh vertex of each group (whose normal the tangent is perpendicular to).
    """
    m = len(triangles)
    rep = weld_rows(positions, normals, uvs)
    w = np.ascontiguousarray(rep[triangles])
    flags = np.empty(m, dtype=np.int8)
    vos = np.empty((m, 3))
    _triangle_kernel(positions, uvs, triangles, flags, vos)
    start, corners = _corner_lists(w, flags, len(positions))
    nb = np.full((m, 3), -1, dtype=np.int32)
    _neighbour_kernel(w, flags, start, corners, nb)
    assigned = np.full(3 * m, -1, dtype=np.int32)
    group_rep = np.empty(3 * m, dtype=np.int32)
    group_orient = np.empty(3 * m, dtype=np.bool_)
    ng = _group_kernel(w, flags, nb, assigned, group_rep, group_orient)
    group_t = _group_tangent_kernel(positions, normals, triangles, flags, vos, assigned, ng)
    cid = _corner_kernel(triangles, w, flags, assigned, start, corners, ng)
    return cid, group_t, np.where(group_orient[:ng], 1.0, -1.0), group_rep[:ng].copy()


@njit(**JIT)
def _split_kernel(tri, nv, cid):
    """Give every distinct frame id ``cid`` (per corner) at a vertex its own vertex.

    Returns ``new_tri`` (M, 3), ``src`` (N',) the input vertex of each output
    vertex and ``rep`` (N',) one corner of it (-1 for a vertex no triangle uses).
    Output vertices follow the input order; a vertex's variants follow the order
    its corners first appear.
    """
    m = tri.shape[0]
    start = np.zeros(nv + 1, dtype=np.int64)
    for f in range(m):
        for i in range(3):
            start[tri[f, i] + 1] += 1
    for v in range(nv):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    order = np.empty(3 * m, dtype=np.int64)
    for c in range(3 * m):
        v = tri[c // 3, c % 3]
        order[fill[v]] = c
        fill[v] += 1
    variant = np.empty(3 * m, dtype=np.int64)  # local variant number of each corner
    nvar = np.ones(nv, dtype=np.int64)
    firsts = np.empty(3 * m, dtype=np.int64)  # per vertex: the first corner of each variant
    for v in range(nv):
        k0 = start[v]
        count = 0
        for k in range(start[v], start[v + 1]):
            c = order[k]
            found = -1
            for q in range(count):
                r = firsts[k0 + q]
                if cid[r] == cid[c]:
                    found = q
                    break
            if found < 0:
                firsts[k0 + count] = c
                found = count
                count += 1
            variant[c] = found
        nvar[v] = max(count, 1)
    base = np.zeros(nv + 1, dtype=np.int64)
    for v in range(nv):
        base[v + 1] = base[v] + nvar[v]
    total = base[nv]
    src = np.empty(total, dtype=np.int32)
    rep = np.full(total, -1, dtype=np.int64)
    for v in range(nv):
        for q in range(nvar[v]):
            src[base[v] + q] = v
        for q in range(min(nvar[v], start[v + 1] - start[v])):
            rep[base[v] + q] = firsts[start[v] + q]
    new_tri = np.empty((m, 3), dtype=np.int32)
    for c in range(3 * m):
        f, i = c // 3, c % 3
        new_tri[f, i] = base[tri[f, i]] + variant[c]
    return new_tri, src, rep


def split_vertices(triangles, vertex_count, corner_frame):
    """Split vertices whose corners carry different frames (see :func:`_split_kernel`).

    Parameters
    ----------
    triangles : ndarray, (M, 3) int32
    vertex_count : int
    corner_frame : ndarray, (3M,) int64
        A frame id per corner; corners of a vertex with equal ids share a vertex.

    Returns
    -------
    new_triangles : ndarray, (M, 3) int32
    source_vertex : ndarray, (N',) int32
    corner_of_vertex : ndarray, (N',) int64
        A corner of each output vertex, -1 where no triangle uses it.
    """
    return _split_kernel(triangles, int(vertex_count), corner_frame)
