"""Visibility-buffer rasterizer: per sample, the nearest screen triangle.

For each pixel's sample at (x + 0.5 + jx, y + 0.5 + jy) it writes the eye depth,
the screen-triangle id and the perspective-correct barycentrics (λ1, λ2) of
that screen triangle (λ0 = 1 - λ1 - λ2). Triangles are binned into tiles and
tiles rasterize in parallel; within a tile triangles go in order with a strict
depth test, so the image does not depend on thread timing.

Fill rule (top-left), for a triangle with positive area
E = (x1-x0)(y2-y0) - (y1-y0)(x2-x0) in y-down pixels: a sample exactly on an
edge a→b belongs to it when the edge is a left edge (dy < 0) or a top edge
(dy = 0, dx > 0).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from . import buffers
from . import config as C
from .aa import NO_JITTER
from .frame import cancel_flag
from .threads import claim, parallel_items


@njit(**C.JIT)
def _bin(box, tiles_x, tiles_y, tile):
    n_tiles = tiles_x * tiles_y
    counts = np.zeros(n_tiles + 1, np.int64)
    for s in range(box.shape[0]):
        for ty in range(box[s, 1] // tile, box[s, 3] // tile + 1):
            for tx in range(box[s, 0] // tile, box[s, 2] // tile + 1):
                counts[ty * tiles_x + tx + 1] += 1
    offsets = np.cumsum(counts)
    items = np.empty(offsets[n_tiles], np.int32)
    fill = offsets[:n_tiles].copy()
    for s in range(box.shape[0]):
        for ty in range(box[s, 1] // tile, box[s, 3] // tile + 1):
            for tx in range(box[s, 0] // tile, box[s, 2] // tile + 1):
                k = ty * tiles_x + tx
                items[fill[k]] = s
                fill[k] += 1
    return offsets, items


class Bins(NamedTuple):
    """Screen triangles binned into TILE × TILE tiles: tile k holds
    ``items[offsets[k]:offsets[k + 1]]``, in triangle order."""

    offsets: np.ndarray  # (tiles + 1,) int64
    items: np.ndarray  # int32 screen-triangle ids
    tiles_x: int
    tiles_y: int


def bin_triangles(tris) -> Bins:
    """Bin :class:`renderer.clip.ScreenTriangles` by the tiles their boxes touch."""
    tx = (tris.width + C.TILE - 1) // C.TILE
    ty = (tris.height + C.TILE - 1) // C.TILE
    offsets, items = _bin(tris.box, tx, ty, C.TILE)
    return Bins(offsets, items, tx, ty)


@njit(**C.JIT)
def _owns(dx, dy):
    # Top-left rule for an edge of a positive-area triangle (y down).
    return dy < 0.0 or (dy == 0.0 and dx > 0.0)


@njit(**C.INLINE)
def _span(a, ia, r, lo, hi):
    # Narrow [lo, hi] to the pixels x whose centre x + 0.5 can satisfy a (x + 0.5) + r >= 0
    # (ia = 1/a), widened by one pixel against rounding (the exact test follows).
    if a > 0.0:
        lo = max(lo, math.floor(-r * ia - 0.5) - 1.0)
    elif a < 0.0:
        hi = min(hi, math.ceil(-r * ia - 0.5) + 1.0)
    elif r < 0.0:
        return 1.0, 0.0
    return lo, hi


@njit(**C.KERNEL)
def _raster(counter, st, bins, jitter, use_jitter, far, zbuf, sbuf, l1buf, l2buf, cancel):
    xy, inv_w, dep, box = st.xy, st.inv_w, st.depth, st.box
    offsets, items, tiles_x, tiles_y = bins.offsets, bins.items, bins.tiles_x, bins.tiles_y
    tile, width, height = C.TILE, st.width, st.height
    while True:
        k = claim(counter)
        if k >= tiles_x * tiles_y or cancel[0]:
            return
        tx = k % tiles_x
        ty = k // tiles_x
        px0 = tx * tile
        py0 = ty * tile
        px1 = min(px0 + tile, width) - 1
        py1 = min(py0 + tile, height) - 1
        for y in range(py0, py1 + 1):
            # Row slices: a plain store loop (indexing element by element here compiles to
            # vector scatters, because the indices might be negative).
            zbuf[y, px0 : px1 + 1] = np.inf
            sbuf[y, px0 : px1 + 1] = -1
        for it in range(offsets[k], offsets[k + 1]):
            s = items[it]
            ax, ay, bx, by, cx, cy = xy[s, 0], xy[s, 1], xy[s, 2], xy[s, 3], xy[s, 4], xy[s, 5]
            own0 = _owns(cx - bx, cy - by)
            own1 = _owns(ax - cx, ay - cy)
            own2 = _owns(bx - ax, by - ay)
            w0, w1, w2 = inv_w[s, 0], inv_w[s, 1], inv_w[s, 2]
            d0, d1, d2 = dep[s, 0], dep[s, 1], dep[s, 2]
            xa = max(box[s, 0], px0)
            xb = min(box[s, 2], px1)
            ya = max(box[s, 1], py0)
            yb = min(box[s, 3], py1)
            # Per row, only the x span where every edge can be ≥ 0 is tested: edge
            # i is e = A_i sx + B_i sy + C_i, linear in sx; jitter moves a sample by
            # at most half a pixel each way, hence the margin m.
            j = 0.5 if use_jitter else 0.0
            a0, b0 = by - cy, cx - bx
            a1, b1 = cy - ay, ax - cx
            a2, b2 = ay - by, bx - ax
            m0 = (abs(a0) + abs(b0)) * j
            m1 = (abs(a1) + abs(b1)) * j
            m2 = (abs(a2) + abs(b2)) * j
            ia0 = 1.0 / a0 if a0 != 0.0 else 0.0
            ia1 = 1.0 / a1 if a1 != 0.0 else 0.0
            ia2 = 1.0 / a2 if a2 != 0.0 else 0.0
            for y in range(ya, yb + 1):
                syc = y + 0.5
                lo = float(xa)
                hi = float(xb)
                r0 = b0 * (syc - by) - a0 * bx + m0
                r1 = b1 * (syc - cy) - a1 * cx + m1
                r2 = b2 * (syc - ay) - a2 * ax + m2
                lo, hi = _span(a0, ia0, r0, lo, hi)
                lo, hi = _span(a1, ia1, r1, lo, hi)
                lo, hi = _span(a2, ia2, r2, lo, hi)
                if lo > hi:
                    continue
                # Edge functions at the first pixel centre of the span, stepped by a_i
                # per pixel: e0 ∝ λ0 (edge 1→2), e1 ∝ λ1 (2→0), e2 ∝ λ2 (0→1). Every
                # term is a multiple of 2^-16 far below 2^53, so the sums are exact and
                # equal the direct formula (the fill rule's ties stay exact).
                xs = int(lo)
                sxc = xs + 0.5
                f0 = b0 * (syc - by) + a0 * (sxc - bx)
                f1 = b1 * (syc - cy) + a1 * (sxc - cx)
                f2 = b2 * (syc - ay) + a2 * (sxc - ax)
                for x in range(xs, int(hi) + 1):
                    e0 = f0
                    e1 = f1
                    e2 = f2
                    f0 += a0
                    f1 += a1
                    f2 += a2
                    if use_jitter:
                        jx = jitter[y, x, 0]
                        jy = jitter[y, x, 1]
                        e0 += a0 * jx + b0 * jy
                        e1 += a1 * jx + b1 * jy
                        e2 += a2 * jx + b2 * jy
                    if e0 < 0.0 or (e0 == 0.0 and not own0):
                        continue
                    if e1 < 0.0 or (e1 == 0.0 and not own1):
                        continue
                    if e2 < 0.0 or (e2 == 0.0 and not own2):
                        continue
                    # Perspective-correct: weight screen barycentrics by 1/w. The depth
                    # z = Σ q d / Σ q is tested as Σ q d < zbuf · Σ q (Σ q > 0), so
                    # hidden samples cost no division.
                    q0 = e0 * w0
                    q1 = e1 * w1
                    q2 = e2 * w2
                    qs = q0 + q1 + q2
                    qd = q0 * d0 + q1 * d1 + q2 * d2
                    if qd < zbuf[y, x] * qs and qd <= far * qs:
                        inv = 1.0 / qs
                        z = qd * inv
                        if z >= zbuf[y, x]:  # rounding at an exact tie: keep the first
                            continue
                        zbuf[y, x] = z
                        sbuf[y, x] = s
                        l1buf[y, x] = q1 * inv
                        l2buf[y, x] = q2 * inv


class VisibilityBuffer:
    """Per-sample depth, screen-triangle id (-1 = none) and barycentrics (λ1, λ2)."""

    __slots__ = ("depth", "sid", "l1", "l2")

    def __init__(self, height: int, width: int):
        self.depth = buffers.empty((height, width), np.float32)
        self.sid = buffers.empty((height, width), np.int32)
        self.l1 = buffers.empty((height, width), np.float32)
        self.l2 = buffers.empty((height, width), np.float32)


def rasterize(tris, bins: Bins, vbuf: VisibilityBuffer, far: float, jitter=None, cancel=None):
    """Fill ``vbuf`` with the nearest screen triangle at each pixel's sample.

    Parameters
    ----------
    tris : renderer.clip.ScreenTriangles
    bins : Bins
    vbuf : VisibilityBuffer
        Output, shape (height, width) of ``tris``.
    far : float
        Samples beyond this eye depth are dropped.
    jitter : float32 (H, W, 2), optional
        Sample offsets from the pixel centre in [-0.5, 0.5); None = centres.
    cancel : uint8 (1,), optional
        Stops the kernel between tiles when ``cancel[0]`` becomes non-zero.
    """
    flag = cancel_flag(cancel)
    parallel_items(_raster, bins.tiles_x * bins.tiles_y, tris, bins,
                   NO_JITTER if jitter is None else jitter, jitter is not None, float(far),
                   vbuf.depth, vbuf.sid, vbuf.l1, vbuf.l2, flag)  # fmt: skip
