"""Background evaluated per sample, so anti-aliasing composites it for free.

Positions are in full-resolution pixels (a preview pass passes its scale).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import config as C
from .texture import sample_bilinear


@njit(**C.INLINE)  # per background sample in two kernels: a call there costs ~10 ns
def background_at(bg, tf, t8, tl, tex_meta, sx, sy, width, height):
    """Background radiance (r, g, b) at pixel position (sx, sy) of a width × height image."""
    mode = int(bg[0])
    if mode == C.BG_GRADIENT:
        t = min(max(sy / height, 0.0), 1.0)  # 0 on the top row, 1 on the bottom
        return (
            bg[4] + (bg[7] - bg[4]) * t,
            bg[5] + (bg[8] - bg[5]) * t,
            bg[6] + (bg[9] - bg[6]) * t,
        )
    ti = int(bg[10])
    if mode == C.BG_IMAGE and ti >= 0:
        iw = float(tex_meta[ti, 1])
        ih = float(tex_meta[ti, 2])
        fit = int(bg[11])
        wrap = C.WRAP_CLAMP
        if fit == C.FIT_STRETCH:
            ix = sx / width * iw
            iy = sy / height * ih
        elif fit == C.FIT_TILE:
            ix = sx
            iy = sy
            wrap = C.WRAP_REPEAT
        else:
            # fit = contain (letterbox), fill = cover (crop); image centred.
            k = min(width / iw, height / ih) if fit == C.FIT_FIT else max(width / iw, height / ih)
            ix = (sx - 0.5 * width) / k + 0.5 * iw
            iy = (sy - 0.5 * height) / k + 0.5 * ih
            if fit == C.FIT_FIT and (ix < 0.0 or iy < 0.0 or ix > iw or iy > ih):
                return bg[1], bg[2], bg[3]
        r, g, b, _ = sample_bilinear(tf, t8, tl, tex_meta, ti, ix / iw, 1.0 - iy / ih, wrap)
        return r, g, b
    return bg[1], bg[2], bg[3]


@njit(**C.KERNEL)
def _fill(bg, tf, t8, tl, tex_meta, width, height, out):
    for y in range(out.shape[0]):
        for x in range(out.shape[1]):
            r, g, b = background_at(bg, tf, t8, tl, tex_meta, x + 0.5, y + 0.5, width, height)
            out[y, x, 0], out[y, x, 1], out[y, x, 2] = r, g, b


def background_image(bg: np.ndarray, textures, width: int, height: int) -> np.ndarray:
    """The background alone at pixel centres: float32 (height, width, 3)."""
    out = np.empty((height, width, 3), np.float32)
    _fill(bg, *textures.texels, textures.meta, float(width), float(height), out)
    return out
