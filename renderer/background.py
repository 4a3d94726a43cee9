"""Background evaluated per sample, so anti-aliasing composites it for free.

Positions are in full-resolution pixels (a preview pass passes its scale).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import config as C
from . import layout as L
from .texture import sample_bilinear


@njit(**C.INLINE)
def background_at(bg, tex, sx, sy, width, height):
    """Background radiance (r, g, b) at pixel position (sx, sy) of a width × height image.

    ``bg`` is the :data:`renderer.layout.BACKGROUND` row, ``tex`` the textures.
    """
    mode = int(bg[L.BG_MODE])
    if mode == L.BG_MODE_GRADIENT:
        t = min(max(sy / height, 0.0), 1.0)  # 0 on the top row, 1 on the bottom
        top, bot = L.BG_TOP, L.BG_BOTTOM
        return (
            bg[top] + (bg[bot] - bg[top]) * t,
            bg[top + 1] + (bg[bot + 1] - bg[top + 1]) * t,
            bg[top + 2] + (bg[bot + 2] - bg[top + 2]) * t,
        )
    ti = int(bg[L.BG_TEXTURE])
    if mode == L.BG_MODE_IMAGE and ti >= 0:
        iw = float(tex.meta[ti, L.TEX_WIDTH])
        ih = float(tex.meta[ti, L.TEX_HEIGHT])
        fit = int(bg[L.BG_FIT])
        wrap = L.WRAP_CLAMP
        if fit == L.FIT_STRETCH:
            ix = sx / width * iw
            iy = sy / height * ih
        elif fit == L.FIT_TILE:
            ix = sx
            iy = sy
            wrap = L.WRAP_REPEAT
        else:
            # fit = contain (letterbox), fill = cover (crop); image centred.
            k = min(width / iw, height / ih) if fit == L.FIT_FIT else max(width / iw, height / ih)
            ix = (sx - 0.5 * width) / k + 0.5 * iw
            iy = (sy - 0.5 * height) / k + 0.5 * ih
            if fit == L.FIT_FIT and (ix < 0.0 or iy < 0.0 or ix > iw or iy > ih):
                return bg[L.BG_COLOR], bg[L.BG_COLOR + 1], bg[L.BG_COLOR + 2]
        r, g, b, _ = sample_bilinear(tex, ti, ix / iw, 1.0 - iy / ih, wrap)
        return r, g, b
    return bg[L.BG_COLOR], bg[L.BG_COLOR + 1], bg[L.BG_COLOR + 2]


@njit(**C.KERNEL)
def _fill(bg, tex, width, height, out):
    for y in range(out.shape[0]):
        for x in range(out.shape[1]):
            r, g, b = background_at(bg, tex, x + 0.5, y + 0.5, width, height)
            out[y, x, 0], out[y, x, 1], out[y, x, 2] = r, g, b


def background_image(bg: np.ndarray, textures, width: int, height: int) -> np.ndarray:
    """The background alone at pixel centres: float32 (height, width, 3)."""
    out = np.empty((height, width, 3), np.float32)
    _fill(bg, textures, float(width), float(height), out)
    return out
