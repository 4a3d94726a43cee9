"""High-dynamic-range image output: 32-bit float OpenEXR and PFM, written atomically.

The renderer's linear radiance is stored as is (no sRGB encoding, no clamping).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from .atomic import atomic_path
from .errors import ImageError

#: HDR output formats by suffix.
HDR_FORMATS = {".exr": "OpenEXR", ".pfm": "PFM"}


def _rgb(rgb: np.ndarray, source) -> np.ndarray:
    a = np.asarray(rgb, dtype=np.float32)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ImageError(f"expected an H×W×3 image, found shape {a.shape}", source=source)
    return np.ascontiguousarray(a)


def save_pfm(path: str | os.PathLike, rgb: np.ndarray) -> Path:
    """Write a colour PFM (``PF``): float32, bottom row first, native byte order."""
    p = Path(path)
    a = _rgb(rgb, p)
    h, w, _ = a.shape
    scale = -1.0 if sys.byteorder == "little" else 1.0  # negative scale: little-endian
    header = f"PF\n{w} {h}\n{scale:.1f}\n".encode("ascii")
    try:
        with atomic_path(p) as tmp:
            with open(tmp, "wb") as f:
                f.write(header)
                f.write(a[::-1].tobytes())
    except OSError as exc:
        raise ImageError(f"cannot write: {exc.strerror or exc}", source=p) from exc
    return p


def save_exr(path: str | os.PathLike, rgb: np.ndarray) -> Path:
    """Write a 32-bit float RGB OpenEXR (ZIP compressed) with the ``openexr`` package."""
    p = Path(path)
    a = _rgb(rgb, p)
    try:
        import OpenEXR
    except ImportError:
        raise ImageError("EXR output needs the 'openexr' package (pip install openexr)",
                         source=p) from None
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    try:
        with atomic_path(p) as tmp:
            OpenEXR.File(header, {"RGB": a}).write(str(tmp))
    except OSError as exc:
        raise ImageError(f"cannot write: {exc.strerror or exc}", source=p) from exc
    return p


def save_hdr(path: str | os.PathLike, rgb: np.ndarray) -> Path:
    """Write ``.exr`` or ``.pfm`` by suffix."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".exr":
        return save_exr(p, rgb)
    if suffix == ".pfm":
        return save_pfm(p, rgb)
    raise ImageError(f"unsupported HDR format '{suffix}'; expected .exr or .pfm", source=p)


def load_pfm(path: str | os.PathLike) -> np.ndarray:
    """Read a colour or grey PFM as float32 H×W×C, row 0 at the top (for tests and tools)."""
    p = Path(path)
    data = p.read_bytes()
    parts = data.split(b"\n", 3)
    if len(parts) < 4 or parts[0] not in (b"PF", b"Pf"):
        raise ImageError("not a PFM file: expected 'PF' or 'Pf' header", source=p)
    w, h = (int(v) for v in parts[1].split())
    scale = float(parts[2])
    c = 3 if parts[0] == b"PF" else 1
    dtype = np.dtype("<f4") if scale < 0 else np.dtype(">f4")
    a = np.frombuffer(parts[3], dtype=dtype, count=w * h * c).astype(np.float32)
    return a.reshape(h, w, c)[::-1].copy()
