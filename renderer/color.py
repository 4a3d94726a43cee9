"""Colour encoding: linear ↔ sRGB (IEC 61966-2-1)."""

from __future__ import annotations

import numpy as np


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    """Encode linear values in [0, 1] (clipped) to sRGB, float32."""
    x = np.clip(np.asarray(x, np.float32), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055).astype(
        np.float32
    )


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """Decode sRGB values in [0, 1] to linear, float32."""
    x = np.asarray(x, np.float32)
    return np.where(x <= 0.04045, x / 12.92, np.power((x + 0.055) / 1.055, 2.4)).astype(np.float32)


_DECODE_LUT = srgb_to_linear(np.arange(256, dtype=np.float32) / 255.0)


def srgb8_to_linear(x: np.ndarray) -> np.ndarray:
    """Decode 8-bit sRGB (uint8) to linear float32 through a lookup table."""
    return _DECODE_LUT[np.asarray(x, np.uint8)]


def to_srgb8(rgb: np.ndarray) -> np.ndarray:
    """Linear float image to 8-bit sRGB (rounded)."""
    return np.round(linear_to_srgb(rgb) * 255.0).astype(np.uint8)
