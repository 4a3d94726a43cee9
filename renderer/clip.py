"""Primitive setup: homogeneous clipping, projection to the pixel grid, culling.

Each input triangle becomes zero or more *screen triangles*. Clipping runs in
clip space against the near plane (eye depth d >= near) and a guard band
(|x| <= g_x w, |y| <= g_y w) far outside the image, so a triangle crossing the
camera plane renders its visible part. Every screen-triangle vertex carries
its barycentric coordinates in the *original* triangle, so shading always
interpolates the original vertex attributes.

Screen coordinates snap to 1/SUBPIXEL pixel. With the guard band that keeps
them below 2^22 sub-pixel units, edge functions are exact in float64, which
makes the top-left fill rule exact on shared edges.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from . import config as C
from .threads import N_THREADS, parallel_for

_SUB = C.SUBPIXEL
_MAXV = 9  # a triangle clipped by 5 planes has at most 3 + 5 vertices; one spare


@njit(**C.JIT)
def _plane(p, x, y, w, d, near, gx, gy):
    # Signed distance to clip plane p (>= 0 inside).
    if p == 0:
        return d - near
    if p == 1:
        return gx * w - x
    if p == 2:
        return gx * w + x
    if p == 3:
        return gy * w - y
    return gy * w + y


@njit(**C.JIT)
def _emit(poly, scratch, iscratch, n, t, vp, base, write, out):
    """Fan-triangulate a clipped polygon; return how many screen triangles it gives."""
    count = 0
    xs = scratch[0]
    ys = scratch[1]
    vid = iscratch
    for k in range(1, n - 1):
        vid[0] = 0
        vid[1] = k
        vid[2] = k + 1
        for j in range(3):
            v = vid[j]
            inv_w = 1.0 / poly[v, 3]
            # NDC → pixels, row 0 on top; snap to the sub-pixel grid.
            xs[j] = math.floor((poly[v, 0] * inv_w + 1.0) * 0.5 * vp.width * _SUB + 0.5) / _SUB
            ys[j] = math.floor((1.0 - poly[v, 1] * inv_w) * 0.5 * vp.height * _SUB + 0.5) / _SUB
        area = (xs[1] - xs[0]) * (ys[2] - ys[0]) - (ys[1] - ys[0]) * (xs[2] - xs[0])
        if area == 0.0:
            continue
        if area < 0.0:
            # Front-facing (counter-clockwise in NDC, y up): reorder to positive area.
            vid[1], vid[2] = vid[2], vid[1]
            xs[1], xs[2] = xs[2], xs[1]
            ys[1], ys[2] = ys[2], ys[1]
        elif vp.cull:
            continue
        # Samples of pixel i lie in [i, i + 1).
        bx0 = max(math.floor(min(xs[0], min(xs[1], xs[2]))), 0)
        bx1 = min(math.floor(max(xs[0], max(xs[1], xs[2]))), vp.width - 1)
        by0 = max(math.floor(min(ys[0], min(ys[1], ys[2]))), 0)
        by1 = min(math.floor(max(ys[0], max(ys[1], ys[2]))), vp.height - 1)
        if bx0 > bx1 or by0 > by1:
            continue
        if write:
            s = base + count
            for j in range(3):
                v = vid[j]
                out.xy[s, 2 * j] = xs[j]
                out.xy[s, 2 * j + 1] = ys[j]
                out.inv_w[s, j] = 1.0 / poly[v, 3]
                out.depth[s, j] = poly[v, 4]
                for c in range(3):
                    out.bary[s, 3 * j + c] = poly[v, 5 + c]
            out.tri[s] = t
            out.box[s, 0] = bx0
            out.box[s, 1] = by0
            out.box[s, 2] = bx1
            out.box[s, 3] = by1
        count += 1
    return count


@njit(**C.JIT)
def _setup_one(t, clip, depth, tris, vp, base, write, scratch, iscratch, out):
    # Trivial reject: all three vertices outside one frustum plane (homogeneous, so
    # valid whatever the sign of w), or all beyond the far distance.
    n_far = 0
    n_px = 0
    n_nx = 0
    n_py = 0
    n_ny = 0
    for j in range(3):
        v = tris[t, j]
        w = clip[v, 3]
        n_far += depth[v] > vp.far
        n_px += clip[v, 0] > w
        n_nx += clip[v, 0] < -w
        n_py += clip[v, 1] > w
        n_ny += clip[v, 1] < -w
    if n_far == 3 or n_px == 3 or n_nx == 3 or n_py == 3 or n_ny == 3:
        return 0
    poly = scratch[0]
    n = np.int64(3)  # not a literal: _emit compiles for one signature
    needs_clip = False
    for j in range(3):
        v = tris[t, j]
        for c in range(4):
            poly[j, c] = clip[v, c]
        poly[j, 4] = depth[v]
        for c in range(3):
            poly[j, 5 + c] = 1.0 if c == j else 0.0
        for p in range(5):
            if _plane(p, poly[j, 0], poly[j, 1], poly[j, 3], poly[j, 4], vp.near, vp.gx,
                      vp.gy) < 0.0:
                needs_clip = True
    if needs_clip:
        # Sutherland–Hodgman against each plane; attributes are linear in clip space.
        buf = scratch[1]
        for p in range(5):
            m = 0
            for a in range(n):
                b = a + 1 if a + 1 < n else 0
                da = _plane(p, poly[a, 0], poly[a, 1], poly[a, 3], poly[a, 4], vp.near, vp.gx,
                            vp.gy)
                db = _plane(p, poly[b, 0], poly[b, 1], poly[b, 3], poly[b, 4], vp.near, vp.gx,
                            vp.gy)
                if m >= _MAXV - 1:  # cannot happen for a convex polygon; never overrun
                    break
                if da >= 0.0:
                    for c in range(8):
                        buf[m, c] = poly[a, c]
                    m += 1
                if (da >= 0.0) != (db >= 0.0):
                    f = da / (da - db)
                    for c in range(8):
                        buf[m, c] = poly[a, c] + f * (poly[b, c] - poly[a, c])
                    m += 1
            n = m
            if n < 3:
                return 0
            for a in range(n):
                for c in range(8):
                    poly[a, c] = buf[a, c]
    return _emit(poly, scratch[2], iscratch, n, t, vp, base, write, out)


@njit(**C.KERNEL)
def _setup_range(start, step, clip, depth, tris, vp, scratch, iscratch, write, counts, offsets,
                 out):
    # Pass 1 (write=False) counts the screen triangles of each input triangle,
    # pass 2 writes them at the offsets of the counts' prefix sum.
    for t in range(start, tris.shape[0], step):
        if write and counts[t] == 0:
            continue
        n = _setup_one(t, clip, depth, tris, vp, offsets[t], write, scratch[start],
                       iscratch[start], out)
        if not write:
            counts[t] = n


class Viewport(NamedTuple):
    """What clipping and projection need of a camera and an image: its size in pixels,
    the near and far distances, the guard band in units of w and back-face culling."""

    width: int
    height: int
    near: float
    far: float
    gx: float
    gy: float
    cull: bool


class ScreenTriangles(NamedTuple):
    """The set-up triangles of one camera at one resolution (see module docs): per screen
    triangle its snapped pixel coordinates, 1/w and eye depth per vertex, its vertices'
    barycentrics in the original triangle, that triangle, and its pixel box."""

    xy: np.ndarray  # (S, 6) float64
    inv_w: np.ndarray  # (S, 3) float32
    depth: np.ndarray  # (S, 3) float32
    bary: np.ndarray  # (S, 9) float32
    tri: np.ndarray  # (S,) int32
    box: np.ndarray  # (S, 4) int32: x0, y0, x1, y1
    width: int
    height: int

    @property
    def count(self) -> int:
        """How many screen triangles there are."""
        return len(self.tri)


def setup_triangles(
    clip: np.ndarray,
    depth: np.ndarray,
    triangles: np.ndarray,
    width: int,
    height: int,
    near: float,
    far: float,
    cull_back: bool,
) -> ScreenTriangles:
    """Clip, project and cull triangles for a ``width`` × ``height`` image.

    Parameters
    ----------
    clip : float64 (V, 4)
        Clip-space vertex positions.
    depth : float64 (V,)
        Eye-space depth of each vertex (distance along the forward axis).
    triangles : int32 (T, 3)
        Vertex indices, counter-clockwise = front.
    width, height : int
        Image size in pixels.
    near, far : float
        Clip distances.
    cull_back : bool
        Drop back-facing triangles.
    """
    vp = Viewport(int(width), int(height), float(near), float(far),
                  C.GUARD_BAND_PX / (0.5 * width) + 1.0, C.GUARD_BAND_PX / (0.5 * height) + 1.0,
                  bool(cull_back))  # fmt: skip
    clip = np.ascontiguousarray(clip, np.float64)
    depth = np.ascontiguousarray(depth, np.float64)
    triangles = np.ascontiguousarray(triangles, np.int32).reshape(-1, 3)
    scratch = np.zeros((N_THREADS, 3, _MAXV, 8))  # polygon, clip buffer, screen xy
    iscratch = np.zeros((N_THREADS, 3), np.int64)
    n = len(triangles)
    counts = np.zeros(n, np.int64)
    offsets = np.zeros(n, np.int64)
    # Pass 1 counts each triangle's screen triangles, pass 2 writes them.
    parallel_for(_setup_range, n, clip, depth, triangles, vp, scratch, iscratch, False, counts,
                 offsets, ScreenTriangles(*empty_triangles(0), vp.width, vp.height))
    np.cumsum(counts[:-1], out=offsets[1:])
    out = ScreenTriangles(*empty_triangles(int(counts.sum())), vp.width, vp.height)
    parallel_for(_setup_range, n, clip, depth, triangles, vp, scratch, iscratch, True, counts,
                 offsets, out)
    return out


def empty_triangles(n: int) -> tuple:
    """The arrays of :class:`ScreenTriangles` (xy … box) for ``n`` triangles, uninitialised."""
    return (
        np.empty((n, 6)),
        np.empty((n, 3), np.float32),
        np.empty((n, 3), np.float32),
        np.empty((n, 9), np.float32),
        np.empty(n, np.int32),
        np.empty((n, 4), np.int32),
    )
