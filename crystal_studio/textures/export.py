"""Write tangent-space normal maps as 8-bit RGB images (no colour encoding), atomically."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["NORMAL_MAP_FORMATS", "save_normal_map"]

#: Lossless formats by suffix (a normal map must not go through JPEG).
NORMAL_MAP_FORMATS = {".png": "PNG", ".tif": "TIFF", ".tiff": "TIFF"}


def save_normal_map(path: str | os.PathLike, normals: np.ndarray) -> Path:
    """Write H×W×3 normals as 8-bit RGB, k = round(127 x + 128) (or uint8 bytes as they are).

    Parameters
    ----------
    path : path-like
        ``.png``, ``.tif`` or ``.tiff``; its folder must exist.
    normals : numpy.ndarray
        float components in [-1, 1], or an already encoded uint8 array.

    Raises
    ------
    ImageError
        For an unsupported suffix or a failed write (the old file is left intact).
    """
    arr = np.asarray(normals)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f"expected an H×W×3 array, found shape {arr.shape}")
    from renderer.voronoi import encode_normals  # Numba: imported on first use

    rgb8 = arr if arr.dtype == np.uint8 else encode_normals(arr)
    from ..images import write_rgb8  # Pillow: imported on first use

    return write_rgb8(path, rgb8, NORMAL_MAP_FORMATS, "normal-map")
