"""Texture sampling inside kernels: bilinear, repeat or clamp.

UV convention (OBJ / OpenGL): v = 0 at the *bottom* of the image, while row 0
of the stored image is its top. Texel centres sit at half-integers, so
x = u·w - 0.5 and y = (1 - v)·h - 0.5 in texel units.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import config as C
from . import layout as L


@njit(**C.FAST_HELPER)
def _wrap(i, n, mode):
    # i is within one texel of [0, n): a compare replaces the (slow) integer modulo.
    if mode == L.WRAP_CLAMP:
        return min(max(i, 0), n - 1)
    if i < 0:
        return i + n
    if i >= n:
        return i - n
    return i


@njit(**C.FAST_HELPER)
def _tap(data, i00, i10, i01, i11, w00, w10, w01, w11, k):
    # One channel: Σ weight · texel over the 2×2 footprint.
    return w00 * data[i00 + k] + w10 * data[i10 + k] + w01 * data[i01 + k] + w11 * data[i11 + k]


@njit(**C.FAST_HELPER)
def _tap8(data8, luts, li, i00, i10, i01, i11, w00, w10, w01, w11, k):
    # One channel of 8-bit texels: Σ weight · luts[li, byte]; same order of sums as _tap.
    # (luts is indexed in 2D: a row view per sample would cost reference counting.)
    return (
        w00 * luts[li, data8[i00 + k]]
        + w10 * luts[li, data8[i10 + k]]
        + w01 * luts[li, data8[i01 + k]]
        + w11 * luts[li, data8[i11 + k]]
    )


@njit(**C.INLINE)
def footprint(w, h, u, v, mode):
    """The 2×2 texel footprint of (u, v) in a w × h texture: texel (x, y) pairs and weights.

    Returns (x0, x1, y0, y1, w00, w10, w01, w11) with w_ij the bilinear weight of
    texel (x_i, y_j). It depends on the size only, so maps of one size share it.
    """
    if mode == L.WRAP_REPEAT:
        u = u - np.floor(u)
        v = v - np.floor(v)
    else:
        u = min(max(u, 0.0), 1.0)
        v = min(max(v, 0.0), 1.0)
    x = u * w - 0.5
    y = (1.0 - v) * h - 0.5
    fx0 = np.floor(x)
    fy0 = np.floor(y)
    gx = np.float32(x - fx0)
    gy = np.float32(y - fy0)
    hx = np.float32(1.0) - gx
    hy = np.float32(1.0) - gy
    return (
        _wrap(int(fx0), w, mode),
        _wrap(int(fx0) + 1, w, mode),
        _wrap(int(fy0), h, mode),
        _wrap(int(fy0) + 1, h, mode),
        hx * hy,
        gx * hy,
        hx * gy,
        gx * gy,
    )


@njit(**C.INLINE)
def fetch(tex, ti, fp):
    """Filter texture ``ti`` of ``tex`` (:class:`renderer.inputs.Textures`) over footprint
    ``fp``; returns (r, g, b, a) as float32.

    A one-channel texture returns its value in r, g and b with a = 1; a three-channel
    one returns a = 1.
    """
    meta = tex.meta
    off, w, c = meta[ti, L.TEX_OFFSET], meta[ti, L.TEX_WIDTH], meta[ti, L.TEX_CHANNELS]
    x0, x1, y0, y1, w00, w10, w01, w11 = fp
    i00 = off + (y0 * w + x0) * c
    i10 = off + (y0 * w + x1) * c
    i01 = off + (y1 * w + x0) * c
    i11 = off + (y1 * w + x1) * c
    if meta[ti, L.TEX_STORAGE] == L.TEX_U8:
        t8, tl = tex.data8, tex.luts
        li = meta[ti, L.TEX_LUT]
        r = _tap8(t8, tl, li, i00, i10, i01, i11, w00, w10, w01, w11, 0)
        if c < 3:
            return r, r, r, np.float32(1.0)
        g = _tap8(t8, tl, li, i00, i10, i01, i11, w00, w10, w01, w11, 1)
        b = _tap8(t8, tl, li, i00, i10, i01, i11, w00, w10, w01, w11, 2)
        a = np.float32(1.0)
        if c == 4:
            a = _tap8(t8, tl, 0, i00, i10, i01, i11, w00, w10, w01, w11, 3)  # linear alpha
        return r, g, b, a
    tf = tex.data
    r = _tap(tf, i00, i10, i01, i11, w00, w10, w01, w11, 0)
    if c < 3:
        return r, r, r, np.float32(1.0)
    g = _tap(tf, i00, i10, i01, i11, w00, w10, w01, w11, 1)
    b = _tap(tf, i00, i10, i01, i11, w00, w10, w01, w11, 2)
    a = _tap(tf, i00, i10, i01, i11, w00, w10, w01, w11, 3) if c == 4 else np.float32(1.0)
    return r, g, b, a


@njit(**C.INLINE)
def sample_bilinear(tex, ti, u, v, mode):
    """Bilinear sample of texture ``ti`` at (u, v); returns (r, g, b, a) (see :func:`fetch`)."""
    meta = tex.meta
    return fetch(tex, ti, footprint(meta[ti, L.TEX_WIDTH], meta[ti, L.TEX_HEIGHT], u, v, mode))


@njit(**C.INLINE)
def slot_footprint(meta, slots, o, k, u, v):
    """Footprint of slot k of material o (a :data:`renderer.layout.SLOT` row) at (u, v).

    The slot is read by index (no array view: a view per sample costs
    reference counting in the hot loop).
    """
    a = L.SLOT_UV
    uu = slots[o, k, a] * u + slots[o, k, a + 1] * v + slots[o, k, a + 2]
    vv = slots[o, k, a + 3] * u + slots[o, k, a + 4] * v + slots[o, k, a + 5]
    ti = int(slots[o, k, L.SLOT_TEXTURE])
    return footprint(meta[ti, L.TEX_WIDTH], meta[ti, L.TEX_HEIGHT], uu, vv,
                     int(slots[o, k, L.SLOT_WRAP]))


def same_footprint(slots: np.ndarray, meta: np.ndarray, a: int, b: int) -> np.ndarray:
    """Per material: do slots a and b use one UV transform, wrap and texture size?

    Where they do, the shading pass filters both maps over one footprint.
    """
    out = np.zeros(len(slots), np.int32)
    for o in range(len(slots)):  # a handful of materials: plain Python is quickest
        ta, tb = int(slots[o, a, L.SLOT_TEXTURE]), int(slots[o, b, L.SLOT_TEXTURE])
        if ta < 0 or tb < 0:
            continue
        size = (meta[ta, L.TEX_WIDTH] == meta[tb, L.TEX_WIDTH]
                and meta[ta, L.TEX_HEIGHT] == meta[tb, L.TEX_HEIGHT])
        rest = L.SLOT_TEXTURE + 1
        out[o] = size and bool(np.array_equal(slots[o, a, rest:], slots[o, b, rest:]))
    return out


def sample_many(textures, ti: int, u, v, wrap: int = L.WRAP_REPEAT) -> np.ndarray:
    """Sample texture ``ti`` at many (u, v): returns float32 (N, 4). For tests and tools."""
    u = np.ascontiguousarray(u, np.float64).ravel()
    v = np.ascontiguousarray(v, np.float64).ravel()
    return _sample_many(textures, int(ti), u, v, int(wrap))


@njit(**C.JIT)
def _sample_many(tex, ti, u, v, mode):
    out = np.empty((u.size, 4), np.float32)
    for i in range(u.size):
        r, g, b, a = sample_bilinear(tex, ti, u[i], v[i], mode)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = r, g, b, a
    return out
