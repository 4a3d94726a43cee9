"""Supersampling: deterministic jittered sample positions and reconstruction.

Sample 0 of every pixel sits at its centre. Sample s ≥ 1 is the Halton point
(base 2, base 3) number s, rotated per pixel by a hashed Cranley–Patterson
shift so neighbouring pixels decorrelate, then snapped to 1/SUBPIXEL pixel.
Offsets are in [-0.5, 0.5). Same (x, y, s, seed): same offset, always.

Reconstruction gathers, for each pixel, the samples of itself and its eight
neighbours weighted by the filter at their distance d = (dx, dy):
box  w = 1 inside the pixel; tent w = (1-|dx|)(1-|dy|);
gaussian w = max(exp(-|d|²/2σ²) - exp(-r²/2σ²), 0) with σ = 0.5, r = 1.5.
The image is Σ w c / Σ w, accumulated in sample order (so waves of any size
give the same bits).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict

import numpy as np
from numba import njit

from . import buffers
from . import config as C
from .frame import cancel_flag
from .threads import claim, parallel_items

_0 = np.float32(0.0)
_1 = np.float32(1.0)

#: Passed to kernels in place of a jitter array when samples sit at pixel centres.
NO_JITTER = np.zeros((1, 1, 2), np.float32)


@njit(**C.JIT)
def _radical_inverse(i, base):
    f = 1.0
    r = 0.0
    while i > 0:
        f /= base
        r += f * (i % base)
        i //= base
    return r


@njit(**C.JIT)
def _hash(x, y, seed, dim):
    # 32-bit integer mix (PCG-style) of the pixel, seed and dimension → [0, 1).
    h = (x * 73856093) ^ (y * 19349663) ^ (seed * 83492791) ^ (dim * 2654435761)
    h &= 0xFFFFFFFF
    h ^= h >> 16
    h = (h * 0x7FEB352D) & 0xFFFFFFFF
    h ^= h >> 15
    h = (h * 0x846CA68B) & 0xFFFFFFFF
    h ^= h >> 16
    return h / 4294967296.0


@njit(**C.KERNEL)
def _offsets(counter, width, height, s, seed, out):
    hx = _radical_inverse(s, 2)
    hy = _radical_inverse(s, 3)
    while True:
        y = claim(counter)
        if y >= height:
            return
        for x in range(width):
            ox = hx + _hash(x, y, seed, 0)
            oy = hy + _hash(x, y, seed, 1)
            ox -= math.floor(ox)
            oy -= math.floor(oy)
            out[y, x, 0] = math.floor(ox * C.SUBPIXEL) / C.SUBPIXEL - 0.5
            out[y, x, 1] = math.floor(oy * C.SUBPIXEL) / C.SUBPIXEL - 0.5


#: Offsets of recent (width, height, sample, seed), newest last, up to OFFSET_CACHE_BYTES:
#: the studio re-renders one size over and over, and the offsets never change.
_offset_cache: OrderedDict[tuple, np.ndarray] = OrderedDict()
_offset_lock = threading.Lock()
OFFSET_CACHE_BYTES = 48 << 20


def sample_offsets(width: int, height: int, s: int, seed: int = 0) -> np.ndarray | None:
    """Offsets from the pixel centre of sample ``s``: float32 (H, W, 2), None for s = 0.

    The array may be shared with other renders of the same size: read it, never write.
    """
    if s == 0:
        return None
    key = (int(width), int(height), int(s), int(seed) & 0x7FFFFFFF)
    with _offset_lock:
        out = _offset_cache.get(key)
        if out is not None:
            _offset_cache.move_to_end(key)
            return out
    out = np.empty((height, width, 2), np.float32)
    parallel_items(_offsets, height, width, height, key[2], key[3], out)
    if out.nbytes <= OFFSET_CACHE_BYTES // 4:
        with _offset_lock:
            _offset_cache[key] = out
            while sum(a.nbytes for a in _offset_cache.values()) > OFFSET_CACHE_BYTES:
                _offset_cache.popitem(last=False)
    return out


@njit(**C.JIT)
def filter_weight(kind, dx, dy):
    """Reconstruction weight of a sample at offset (dx, dy) from a pixel centre."""
    if kind == C.FILTER_BOX:
        return 1.0 if (-0.5 <= dx < 0.5 and -0.5 <= dy < 0.5) else 0.0
    if kind == C.FILTER_TENT:
        return max(1.0 - abs(dx), 0.0) * max(1.0 - abs(dy), 0.0)
    r2 = dx * dx + dy * dy
    if r2 >= C.GAUSSIAN_RADIUS * C.GAUSSIAN_RADIUS:
        return 0.0
    k = 0.5 / (C.GAUSSIAN_SIGMA * C.GAUSSIAN_SIGMA)
    return max(math.exp(-k * r2) - math.exp(-k * C.GAUSSIAN_RADIUS * C.GAUSSIAN_RADIUS), 0.0)


@njit(**C.KERNEL)
def _accumulate(counter, color, sid, jitter, use_jitter, kind, acc, cancel):
    height, width = sid.shape
    r = 0 if kind == C.FILTER_BOX else 1
    while True:
        y = claim(counter)
        if y >= height or cancel[0]:
            return
        for x in range(width):
            sr = _0
            sg = _0
            sb = _0
            sa = _0
            sw = _0
            for j in range(-r, r + 1):
                yy = y + j
                if yy < 0 or yy >= height:
                    continue
                for i in range(-r, r + 1):
                    xx = x + i
                    if xx < 0 or xx >= width:
                        continue
                    dx = float(i)
                    dy = float(j)
                    if use_jitter:
                        dx += jitter[yy, xx, 0]
                        dy += jitter[yy, xx, 1]
                    w = np.float32(filter_weight(kind, dx, dy))
                    if w > 0.0:
                        sr += w * color[yy, xx, 0]
                        sg += w * color[yy, xx, 1]
                        sb += w * color[yy, xx, 2]
                        if sid[yy, xx] >= 0:
                            sa += w
                        sw += w
            acc[y, x, 0] += sr
            acc[y, x, 1] += sg
            acc[y, x, 2] += sb
            acc[y, x, 3] += sa
            acc[y, x, 4] += sw


@njit(**C.KERNEL)
def _splat_tent(counter, phase, color, sid, jitter, use_jitter, acc, cancel):
    # The tent filter from the samples' side: a sample at (x + jx, y + jy), |j| < 1/2,
    # reaches only its own pixel and the neighbour toward its jitter, with weights
    # (1 - |jx|, |jx|) × (1 - |jy|, |jy|): 4 updates instead of gathering 9 neighbours.
    # Rows y ≡ phase (mod 3) run together, so no two threads write the same row.
    height, width = sid.shape
    n = (height - phase + 2) // 3
    while True:
        k = claim(counter)
        if k >= n or cancel[0]:
            return
        y = phase + 3 * k
        for x in range(width):
            jx = jitter[y, x, 0] if use_jitter else _0
            jy = jitter[y, x, 1] if use_jitter else _0
            ax, ay = abs(jx), abs(jy)
            x1 = x + (1 if jx > 0.0 else -1)
            y1 = y + (1 if jy > 0.0 else -1)
            r, g, b = color[y, x, 0], color[y, x, 1], color[y, x, 2]
            a = _1 if sid[y, x] >= 0 else _0
            for yy, wy in ((y, _1 - ay), (y1, ay)):
                if wy == 0.0 or yy < 0 or yy >= height:
                    continue
                for xx, wx in ((x, _1 - ax), (x1, ax)):
                    if wx == 0.0 or xx < 0 or xx >= width:
                        continue
                    w = wx * wy
                    acc[yy, xx, 0] += w * r
                    acc[yy, xx, 1] += w * g
                    acc[yy, xx, 2] += w * b
                    acc[yy, xx, 3] += w * a
                    acc[yy, xx, 4] += w


class Accumulator:
    """Running weighted sums of samples per pixel.

    One float32 (H, W, 5) array holds Σ w r, Σ w g, Σ w b, Σ w α and Σ w for each
    pixel side by side, so a splat's five updates of a pixel are 20 neighbouring bytes
    (float32 keeps about 7 digits: over 256 samples of weight ≤ 1 the sums lose about
    10⁻⁵ relative).
    ``rgb``, ``alpha`` and ``weight`` are views of it. The array comes from the
    buffer pool: a new render does not fault in 13 MB of fresh pages.
    """

    def __init__(self, height: int, width: int, kind: int):
        self.kind = kind
        self.sums = buffers.empty((height, width, 5), np.float32)
        self.sums.fill(0.0)

    @property
    def rgb(self) -> np.ndarray:
        """Σ w c per pixel, (H, W, 3) view."""
        return self.sums[:, :, :3]

    @property
    def alpha(self) -> np.ndarray:
        """Σ w α per pixel (α = 1 on geometry), (H, W) view."""
        return self.sums[:, :, 3]

    @property
    def weight(self) -> np.ndarray:
        """Σ w per pixel, (H, W) view."""
        return self.sums[:, :, 4]

    def add(self, color, sid, jitter=None, cancel=None) -> None:
        """Add one sample per pixel (``color`` float32 H×W×3, ``sid`` its visibility)."""
        flag = cancel_flag(cancel)
        if self.kind == C.FILTER_TENT:
            for phase in range(3):
                parallel_items(
                    _splat_tent,
                    (color.shape[0] - phase + 2) // 3,
                    phase,
                    color,
                    sid,
                    NO_JITTER if jitter is None else jitter,
                    jitter is not None,
                    self.sums,
                    flag,
                )
            return
        parallel_items(
            _accumulate,
            color.shape[0],
            color,
            sid,
            NO_JITTER if jitter is None else jitter,
            jitter is not None,
            self.kind,
            self.sums,
            flag,
        )

    def resolve(self) -> tuple[np.ndarray, np.ndarray]:
        """The image so far: (rgb float32 H×W×3, alpha float32 H×W)."""
        h, w = self.sums.shape[:2]
        rgb = buffers.empty((h, w, 3), np.float32)
        alpha = buffers.empty((h, w), np.float32)
        parallel_items(_resolve, h, self.sums, rgb, alpha)
        return rgb, alpha


@njit(**C.KERNEL)
def _resolve(counter, acc, rgb, alpha):
    # Normalise the weighted sums: c = Σ w c / Σ w. Coverage by a true division, so a
    # pixel all on geometry (Σ w α = Σ w, the same sums) is exactly 1.
    while True:
        y = claim(counter)
        if y >= acc.shape[0]:
            return
        for x in range(acc.shape[1]):
            sw = acc[y, x, 4]
            k = _1 / sw if sw > 0.0 else _0
            rgb[y, x, 0] = acc[y, x, 0] * k
            rgb[y, x, 1] = acc[y, x, 1] * k
            rgb[y, x, 2] = acc[y, x, 2] * k
            alpha[y, x] = acc[y, x, 3] / sw if sw > 0.0 else _0


@njit(**C.KERNEL)
def _upsample(counter, src, iy, ix, out):
    # out[y, x] = src[iy[y], ix[x]], every channel.
    while True:
        y = claim(counter)
        if y >= out.shape[0]:
            return
        sy = iy[y]
        for x in range(out.shape[1]):
            sx = ix[x]
            for c in range(out.shape[2]):
                out[y, x, c] = src[sy, sx, c]


def upsample_nearest(src: np.ndarray, height: int, width: int) -> np.ndarray:
    """Nearest-neighbour enlargement of float32 ``src`` (h, w) or (h, w, c) to height × width.

    Output pixel (y, x) takes source pixel (⌊y h / height⌋, ⌊x w / width⌋). The result
    is a pooled buffer (:func:`renderer.buffers.empty`), filled on every core.
    """
    h, w = src.shape[:2]
    src3 = src.reshape(h, w, -1)
    out = buffers.empty((height, width, src3.shape[2]), np.float32)
    iy = (np.arange(height) * h // height).astype(np.int64)
    ix = (np.arange(width) * w // width).astype(np.int64)
    parallel_items(_upsample, height, np.ascontiguousarray(src3, np.float32), iy, ix, out)
    return out.reshape((height, width) + src.shape[2:])
