"""Surfaces of revolution about the Y axis: the lathe, the cylinder and the bottle.

A profile is a polyline of (r, y) points. Revolving it with longitude φ
(d(φ) = (-sin φ, 0, -cos φ), the spheres' convention) gives p = (r d(φ), y); a
profile segment with direction (dr, dy) has the outward 2D normal (dy, -dr), which
revolves to n = (n_r d(φ), n_y). UVs are u = φ / 2π around and v = arc length
along the profile / its total length.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import MeshError
from ..model import Mesh
from ._common import grid_triangles, new_mesh
from .torus import circle


def _bottle_profile() -> tuple[tuple[float, float], ...]:
    """A wine bottle 2 tall (y -1..1), radius 0.42, closed at both ends (watertight)."""
    pts = [(0.0, -1.0), (0.33, -1.0), (0.39, -0.985), (0.415, -0.955), (0.42, -0.92)]
    pts += [(0.42, y) for y in np.linspace(-0.8, 0.2, 6)]
    # Shoulder: r eases from 0.42 to 0.13 with a smoothstep in y from 0.2 to 0.62.
    for t in np.linspace(0.0, 1.0, 13)[1:]:
        ease = t * t * (3.0 - 2.0 * t)
        pts.append((0.42 - 0.29 * ease, 0.2 + 0.42 * t))
    pts += [(0.13, 0.74), (0.13, 0.86)]
    # Lip: a bead, a half circle of radius 0.035 around (0.13, 0.93), then the flat top.
    for a in np.linspace(-0.5 * math.pi, 0.5 * math.pi, 7):
        pts.append((0.13 + 0.035 * math.cos(a), 0.93 + 0.035 * math.sin(a)))
    pts += [(0.13, 1.0), (0.0, 1.0)]
    return tuple((round(float(r), 6), round(float(y), 6)) for r, y in pts)


#: Bundled profiles, usable as ``{"primitive": "lathe", "profile": NAME}``.
PROFILES: dict[str, tuple[tuple[float, float], ...]] = {"bottle": _bottle_profile()}


def _clean(points: np.ndarray, src: str) -> np.ndarray:
    """Drop repeated consecutive points and orient the profile outward.

    The profile closed along the axis, (0, y_0), p_0 .. p_n, (0, y_n), is
    counter-clockwise in the (r, y) plane when (dy, -dr) points away from the
    axis; a clockwise one is reversed (shoelace area < 0).
    """
    keep = np.concatenate([[True], np.any(np.diff(points, axis=0) != 0, axis=1)])
    p = points[keep]
    if len(p) < 2:
        raise MeshError("parameter 'profile': expected at least 2 distinct points",
                        source=src)
    ring = np.concatenate([[(0.0, p[0, 1])], p, [(0.0, p[-1, 1])]])
    r, y = ring[:, 0], ring[:, 1]
    area2 = float(np.sum(r * np.roll(y, -1) - np.roll(r, -1) * y))
    return p[::-1].copy() if area2 < 0 else p


def _rows(p: np.ndarray, crease_deg: float):
    """Profile rows (r, y, n_r, n_y, v) and, per segment, its start and end row.

    A corner whose segment normals turn by more than ``crease_deg`` gets two rows
    (one normal per side); a smoother one gets one row with the mean normal.
    """
    d = np.diff(p, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    seg_n = np.stack([d[:, 1], -d[:, 0]], axis=1) / length[:, None]
    v = np.concatenate([[0.0], np.cumsum(length)]) / length.sum()
    cos_crease = math.cos(math.radians(crease_deg))
    rows, start, end = [], [], []
    nseg = len(d)
    for k in range(len(p)):
        before = seg_n[k - 1] if k > 0 else None
        after = seg_n[k] if k < nseg else None
        if before is None or after is None:
            normals = [before if after is None else after]
        elif float(before @ after) >= cos_crease:
            m = before + after
            normals = [m / np.hypot(*m)]
        else:
            normals = [before, after]
        first = len(rows)
        for n in normals:
            rows.append((p[k, 0], p[k, 1], n[0], n[1], v[k]))
        if k > 0:
            end.append(first)
        if k < nseg:
            start.append(len(rows) - 1)
    return np.array(rows), start, end


def revolve(points, segments: int, caps: bool, crease_deg: float, name: str = "lathe",
            src: str = "primitive lathe") -> Mesh:
    """Revolve a profile of (r, y) points about the Y axis.

    Parameters
    ----------
    points : array_like, (n, 2)
        The profile; r >= 0. Either direction: it is oriented so that normals
        point away from the axis side.
    segments : int
        Divisions around the axis.
    caps : bool
        Close an end that is off the axis with a flat disc (the profile is
        extended to the axis, so v keeps following the arc length).
    crease_deg : float
        Profile corners turning by more than this get split (hard) normals.
    name, src : str
        Mesh name and the source named in errors.

    Returns
    -------
    Mesh
        Rows on the axis become poles with one vertex per segment (u at the
        middle of the segment), as on the UV sphere, so no triangle is degenerate.
    """
    p = _clean(np.asarray(points, dtype=np.float64).reshape(-1, 2), src)
    if caps:
        if p[0, 0] > 0:
            p = np.concatenate([[(0.0, p[0, 1])], p])
        if p[-1, 0] > 0:
            p = np.concatenate([p, [(0.0, p[-1, 1])]])
    rows, start, end = _rows(p, crease_deg)
    sp, cp = circle(segments)
    d = np.stack([-sp, np.zeros_like(sp), -cp], axis=1)
    mid = 2.0 * np.pi * (np.arange(segments) + 0.5) / segments
    dm = np.stack([-np.sin(mid), np.zeros(segments), -np.cos(mid)], axis=1)
    u = np.arange(segments + 1) / segments
    u_mid = (np.arange(segments) + 0.5) / segments
    pos, nrm, uvs, first = [], [], [], []
    count = 0
    for r, y, nr, ny, v in rows:
        ring = dm if r == 0 else d
        first.append(count)
        pos.append(r * ring + [0.0, y, 0.0])
        n = nr * ring + [0.0, ny, 0.0]
        nrm.append(n / np.linalg.norm(n, axis=1, keepdims=True))
        uu = u_mid if r == 0 else u
        uvs.append(np.stack([uu, np.full_like(uu, v)], axis=1))
        count += len(ring)
    j = np.arange(segments)
    tris = []
    for a, b in zip(start, end, strict=True):
        ra, rb = rows[a, 0], rows[b, 0]
        fa, fb = first[a], first[b]
        if ra > 0 and rb > 0:
            tris.append(_band(fa, fb, segments))
        elif ra == 0 and rb > 0:  # fan from a pole: (pole_j, b_{j+1}, b_j)
            tris.append(np.stack([fa + j, fb + j + 1, fb + j], axis=1))
        elif ra > 0 and rb == 0:  # fan to a pole: (a_j, a_{j+1}, pole_j)
            tris.append(np.stack([fa + j, fa + j + 1, fb + j], axis=1))
        # a segment along the axis has no area: nothing to draw
    if not tris:
        raise MeshError("parameter 'profile': expected a profile off the axis (r > 0 "
                        "somewhere), found one that revolves to nothing", source=src)
    return new_mesh(name, np.concatenate(pos), np.concatenate(nrm), np.concatenate(uvs),
                    np.concatenate(tris))


def _band(fa: int, fb: int, segments: int) -> np.ndarray:
    """Triangles between two revolved rows: quad (a_j, a_{j+1}, b_{j+1}, b_j)."""
    j = np.arange(segments)
    a, b = fa + j, fb + j
    return np.stack([a, a + 1, b + 1, a, b + 1, b], axis=1).reshape(-1, 3)


def lathe(profile, segments: int, caps: bool, crease_deg: float) -> Mesh:
    """The ``lathe`` primitive (``profile`` is a preset name or a list of points)."""
    pts = PROFILES[profile] if isinstance(profile, str) else profile
    return revolve(pts, segments, caps, crease_deg)


def bottle(segments: int) -> Mesh:
    """The ``bottle`` primitive: the bundled bottle profile, revolved."""
    return revolve(PROFILES["bottle"], segments, True, 30.0, name="bottle",
                   src="primitive bottle")


def cylinder(segments: int, rings: int, caps: bool) -> Mesh:
    """Cylinder of radius 1 from y = -1 to 1.

    The side maps to u = φ / 2π around and v = (y + 1) / 2 up (seam at -Z).
    With caps, the side takes the top half of the texture (v 0.5..1) and the
    caps are discs of radius 0.25 below it: the bottom one centred at
    (0.25, 0.25) seen from below, the top one at (0.75, 0.25) seen from above
    (u along +X, v along -Z, like the plane).
    """
    sp, cp = circle(segments)
    x, z = -sp, -cp
    y = -1.0 + 2.0 * np.arange(rings + 1) / rings
    pos = np.stack(np.broadcast_arrays(x[None], y[:, None], z[None]), axis=-1).reshape(-1, 3)
    nrm = np.stack(np.broadcast_arrays(x[None], 0.0 * y[:, None], z[None]),
                   axis=-1).reshape(-1, 3)
    u = np.arange(segments + 1) / segments
    v = (y + 1.0) / 2.0
    if caps:
        v = 0.5 + 0.5 * v
    uvs = np.stack(np.broadcast_arrays(u[None], v[:, None]), axis=-1).reshape(-1, 2)
    parts_p, parts_n, parts_t = [pos], [nrm], [uvs]
    tris = [grid_triangles(rings, segments)]
    if caps:
        k = np.arange(segments)
        base = len(pos)
        for side in (-1.0, 1.0):
            ring = np.stack([x[:-1], np.full(segments, side), z[:-1]], axis=1)
            centre = np.array([[0.0, side, 0.0]])
            parts_p.append(np.concatenate([centre, ring]))
            parts_n.append(np.tile([0.0, side, 0.0], (segments + 1, 1)))
            # Bottom seen from below: (u, v) = (x, z); top seen from above: (x, -z).
            cu = 0.25 if side < 0 else 0.75
            q = np.concatenate([[(0.0, 0.0)], np.stack([ring[:, 0], -side * ring[:, 2]], 1)])
            parts_t.append(np.array([cu, 0.25]) + 0.25 * q)
            c, a, b = base, base + 1 + k, base + 1 + (k + 1) % segments
            # Counter-clockwise seen from outside: (c, a, b) from above, (c, b, a) from below.
            tris.append(np.stack([c + 0 * k, a, b] if side > 0 else [c + 0 * k, b, a], axis=1))
            base += segments + 1
    return new_mesh("cylinder", np.concatenate(parts_p), np.concatenate(parts_n),
                    np.concatenate(parts_t), np.concatenate(tris))
