"""Slow pure-Python / NumPy references the tangent kernels are checked against."""

from __future__ import annotations

import math
import sys

import numpy as np

F32 = np.float32
FLT_MIN = float(np.finfo(np.float32).tiny)


def face_derivatives(pos, uv, tri, uv_eps):
    """dP/du, dP/dv per triangle by solving the 2x2 system with numpy.linalg."""
    p = np.asarray(pos, np.float64)[tri]
    q = np.asarray(uv, np.float64)[tri]
    dpdu = np.zeros((len(tri), 3))
    dpdv = np.zeros((len(tri), 3))
    deg = np.zeros(len(tri), bool)
    for f in range(len(tri)):
        e = np.stack([p[f, 1] - p[f, 0], p[f, 2] - p[f, 0]], 1)  # 3 x 2
        d = np.stack([q[f, 1] - q[f, 0], q[f, 2] - q[f, 0]], 1)  # 2 x 2: columns (du, dv)
        if abs(np.linalg.det(d)) <= uv_eps or np.linalg.norm(np.cross(e[:, 0], e[:, 1])) == 0:
            deg[f] = True
            continue
        j = e @ np.linalg.inv(d)  # [dP/du dP/dv]
        dpdu[f], dpdv[f] = j[:, 0], j[:, 1]
    return dpdu, dpdv, deg


def seed_vertex_frames(normals, tri, dpdu, dpdv, deg):
    """The seed method with a vertex -> faces map, as the student project wrote it."""
    n = len(normals)
    faces_of = [[] for _ in range(n)]
    for f, t in enumerate(tri):
        for v in t:
            faces_of[v].append(f)
    tangents = np.zeros((n, 3))
    signs = np.ones(n)
    fallback = np.zeros(n, bool)
    for v in range(n):
        good = [f for f in faces_of[v] if not deg[f]
                and np.linalg.norm(dpdu[f]) > 0 and np.linalg.norm(dpdv[f]) > 0]
        t = sum((dpdu[f] / np.linalg.norm(dpdu[f]) for f in good), np.zeros(3))
        b = sum((dpdv[f] / np.linalg.norm(dpdv[f]) for f in good), np.zeros(3))
        nv = normals[v]
        t = t - nv * np.dot(nv, t)
        if not np.linalg.norm(t) > 1e-12:
            fallback[v] = True
            continue
        t /= np.linalg.norm(t)
        tangents[v] = t
        signs[v] = -1.0 if np.dot(np.cross(nv, t), b) < 0 else 1.0
    return tangents, signs, fallback


def mikktspace(pos, nrm, uv, tri):
    """MikkTSpace per corner, straight from its description: dicts and recursion.

    Returns (tangents (3M, 3), signs (3M,), ok (3M,)) with ok False where no group
    reached the corner.
    """
    pos = np.asarray(pos, F32)
    nrm = np.asarray(nrm, F32)
    uv = np.asarray(uv, F32)
    m = len(tri)

    def key(v):  # + 0.0 turns -0.0 into 0.0
        return tuple(float(x) + 0.0 for x in (*pos[v], *nrm[v], *uv[v]))

    first: dict = {}
    wid = [first.setdefault(key(v), v) for v in range(len(pos))]
    w = [[wid[v] for v in t] for t in tri]
    degen = [len({tuple(pos[v]) for v in t}) < 3 for t in tri]
    orient, gwa, vos = [False] * m, [True] * m, [np.zeros(3)] * m
    for f, (i0, i1, i2) in enumerate(tri):
        if degen[f]:
            continue
        t21x, t21y = F32(uv[i1, 0] - uv[i0, 0]), F32(uv[i1, 1] - uv[i0, 1])
        t31x, t31y = F32(uv[i2, 0] - uv[i0, 0]), F32(uv[i2, 1] - uv[i0, 1])
        area = F32(F32(t21x * t31y) - F32(t21y * t31x))
        d1, d2 = pos[i1] - pos[i0], pos[i2] - pos[i0]
        o_s = t31y * d1 - t21y * d2
        o_t = t21x * d2 - t31x * d1
        orient[f] = bool(area > 0)
        if abs(area) > FLT_MIN:
            ls, lt = np.linalg.norm(o_s), np.linalg.norm(o_t)
            s = 1.0 if orient[f] else -1.0
            if ls > FLT_MIN:
                vos[f] = s * o_s.astype(np.float64) / ls
            if ls / abs(area) > FLT_MIN and lt / abs(area) > FLT_MIN:
                gwa[f] = False
    good = [f for f in range(m) if not degen[f]]
    # neighbours: directed edge lists per welded key, in triangle order
    directed: dict = {}
    for f in good:
        for i in range(3):
            directed.setdefault((w[f][i], w[f][(i + 1) % 3]), []).append((f, i))
    nb = [[-1, -1, -1] for _ in range(m)]
    for f in good:
        for i in range(3):
            if nb[f][i] != -1:
                continue
            for t, e in directed.get((w[f][(i + 1) % 3], w[f][i]), []):
                if t > f and nb[t][e] == -1:
                    nb[f][i], nb[t][e] = t, f
                    break
    assigned = [[-1, -1, -1] for _ in range(m)]
    groups = []  # (rep, orient)

    def assign(t, g):
        rep, o = groups[g]
        j = w[t].index(rep)
        if assigned[t][j] != -1:
            return
        if gwa[t] and assigned[t] == [-1, -1, -1]:
            orient[t] = o
        if orient[t] != o:
            return
        assigned[t][j] = g
        for u in (nb[t][j], nb[t][(j + 2) % 3]):
            if u >= 0:
                assign(u, g)

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 20 * m + 100))
    try:
        for f in good:
            if gwa[f]:
                continue
            for i in range(3):
                if assigned[f][i] != -1:
                    continue
                groups.append((w[f][i], orient[f]))
                g = len(groups) - 1
                assigned[f][i] = g
                for u in (nb[f][i], nb[f][(i + 2) % 3]):
                    if u >= 0:
                        assign(u, g)
    finally:
        sys.setrecursionlimit(limit)

    def unit(v):
        return v / np.linalg.norm(v) if np.any(np.abs(v) > FLT_MIN) else v

    acc = [np.zeros(3) for _ in groups]
    for f in good:
        if gwa[f]:
            continue
        for i in range(3):
            g = assigned[f][i]
            if g < 0:
                continue
            v, vp, vn = tri[f][i], tri[f][(i + 2) % 3], tri[f][(i + 1) % 3]
            n = nrm[v].astype(np.float64)

            def proj(x, n=n):
                return unit(x - n * np.dot(n, x))

            a = proj(pos[vp].astype(np.float64) - pos[v])
            b = proj(pos[vn].astype(np.float64) - pos[v])
            angle = math.acos(min(1.0, max(-1.0, float(np.dot(a, b)))))
            acc[g] = acc[g] + angle * proj(vos[f])
    acc = [unit(a) for a in acc]
    ct = np.zeros((3 * m, 3))
    cs = np.ones(3 * m)
    ok = np.zeros(3 * m, bool)
    first_good = {}
    for f in good:
        for i in range(3):
            first_good.setdefault(w[f][i], (f, i))
    for f in range(m):
        for i in range(3):
            src = (f, i) if not degen[f] else first_good.get(w[f][i])
            g = assigned[src[0]][src[1]] if src else -1
            if g >= 0:
                c = 3 * f + i
                ct[c], cs[c], ok[c] = acc[g], (1.0 if groups[g][1] else -1.0), True
    return ct, cs, ok


def islands(tri_welded, winding):
    """UV islands by breadth-first search over shared edges of equal winding."""
    m = len(tri_welded)
    edge_faces: dict = {}
    for f, t in enumerate(tri_welded):
        if winding[f] == 0:
            continue
        for i in range(3):
            edge_faces.setdefault(frozenset((t[i], t[(i + 1) % 3])), []).append(f)
    label = [-1] * m
    count = 0
    for f in range(m):
        if winding[f] == 0 or label[f] >= 0:
            continue
        label[f] = count
        todo = [f]
        while todo:
            g = todo.pop()
            t = tri_welded[g]
            for i in range(3):
                for h in edge_faces[frozenset((t[i], t[(i + 1) % 3]))]:
                    if label[h] < 0 and winding[h] == winding[g]:
                        label[h] = count
                        todo.append(h)
        count += 1
    return label, count
