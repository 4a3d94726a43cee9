"""The studio environment crystals reflect, and loading environment images.

:func:`studio_environment` paints an equirectangular HDR "photo studio": a dim
gradient room with soft-edged light boxes, a top light, rim strips and a few
small hot spots that make facets glint. ``scripts/make_studio_environment.py``
writes it to ``resources/environments/studio.pfm``, which scenes use when their
``environment.image`` is null.

Equirectangular convention (as :mod:`renderer.crystal` samples it): column u
is the azimuth φ = 2π (u - 1/2) measured from -Z toward +X, row v the
elevation θ = π (1/2 - row/height), so the top row looks straight up (+Y).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import ImageError
from ..hdr import load_pfm
from ..images import load_texture
from ..resources import RESOURCES_DIR

#: The bundled environment used when a scene names none.
STUDIO_PATH = RESOURCES_DIR / "environments" / "studio.pfm"

# (azimuth°, elevation°, half-width°, half-height°, softness°, RGB radiance)
_BOXES = (
    (-40.0, 28.0, 22.0, 16.0, 5.0, (7.0, 6.6, 6.0)),  # key softbox, warm
    (65.0, 12.0, 5.0, 26.0, 3.0, (2.2, 3.0, 4.2)),  # fill strip, cool
    (160.0, 8.0, 4.0, 30.0, 2.0, (5.0, 5.0, 5.5)),  # rim strips behind
    (-160.0, 8.0, 4.0, 30.0, 2.0, (5.0, 5.0, 5.5)),
    (10.0, -8.0, 40.0, 3.0, 4.0, (0.6, 0.55, 0.5)),  # bounce card low in front
)
# (azimuth°, elevation°, radius°, RGB radiance): small hot spots for glints.
_SPOTS = (
    (-75.0, 40.0, 1.5, (30.0, 28.0, 26.0)),
    (110.0, 35.0, 1.2, (22.0, 26.0, 30.0)),
    (30.0, 55.0, 1.0, (28.0, 24.0, 30.0)),
    (-120.0, 20.0, 1.0, (26.0, 26.0, 24.0)),
)


def _smooth(edge: np.ndarray, soft: float) -> np.ndarray:
    # 1 inside, 0 outside, a smoothstep over `soft` degrees across the border (edge ≤ 0 inside).
    t = np.clip(0.5 - edge / max(soft, 1e-6), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def studio_environment(width: int = 1024, height: int = 512) -> np.ndarray:
    """Paint the studio: float32 height × width × 3 linear radiance, row 0 looking up.

    Parameters
    ----------
    width, height : int
        Size of the equirectangular image (width = 2 · height is the usual shape).
    """
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height
    phi = np.degrees(2 * np.pi * (u - 0.5))[None, :]  # azimuth from -Z toward +X
    theta = np.degrees(np.pi * (0.5 - v))[:, None]  # elevation, +90 at the top row
    # The room: a dim blue-grey above the horizon, a dark warm floor below.
    up = np.clip(theta / 90.0, 0.0, 1.0)
    down = np.clip(-theta / 90.0, 0.0, 1.0)
    img = np.zeros((height, width, 3))
    img += (0.06 + 0.05 * (1 - up))[..., None] * np.array([0.55, 0.62, 0.8])
    img *= (theta >= 0)[..., None]
    img += ((0.05 * (1 - down)) * (theta < 0))[..., None] * np.array([0.7, 0.6, 0.5])
    for az, el, hw, hh, soft, rgb in _BOXES:
        dphi = (phi - az + 180.0) % 360.0 - 180.0
        inside = np.maximum(np.abs(dphi) - hw, np.abs(theta - el) - hh)
        img += _smooth(inside, soft)[..., None] * np.asarray(rgb)
    # A round top light.
    img += _smooth(90.0 - theta - 14.0, 4.0)[..., None] * np.array([4.0, 4.0, 4.2])
    for az, el, radius, rgb in _SPOTS:
        dphi = (phi - az + 180.0) % 360.0 - 180.0
        d = np.hypot(dphi * np.cos(np.radians(el)), theta - el)
        img += _smooth(d - radius, 0.6)[..., None] * np.asarray(rgb)
    return np.ascontiguousarray(img, dtype=np.float32)


def load_environment(path: str | os.PathLike):
    """Read an environment image: PFM as float HDR, anything Pillow reads as sRGB.

    Returns
    -------
    ndarray or renderer.inputs.Texture8
        What :class:`renderer.inputs.Textures` packs.

    Raises
    ------
    ImageError
        Unreadable file or not an RGB image.
    """
    p = Path(path)
    if p.suffix.lower() == ".pfm":
        arr = load_pfm(p)
        if arr.shape[2] != 3:
            raise ImageError("environment PFM must be colour (PF), found grey (Pf)", source=p)
        if not np.isfinite(arr).all():
            raise ImageError("environment contains NaN or infinite values", source=p)
        return arr
    return load_texture(p, "srgb")
