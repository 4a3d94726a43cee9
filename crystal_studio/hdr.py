"""High-dynamic-range image output: 32-bit float OpenEXR and PFM, written atomically.

The renderer's linear radiance is stored as is (no sRGB encoding, no clamping).
"""

from __future__ import annotations

import math
import os
import re
import sys
from pathlib import Path

import numpy as np

from .atomic import atomic_path
from .errors import ImageError, os_reason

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
    except (OSError, ValueError) as exc:
        raise ImageError(f"cannot write: {os_reason(exc)}", source=p) from exc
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
    except (OSError, ValueError) as exc:
        raise ImageError(f"cannot write: {os_reason(exc)}", source=p) from exc
    except RuntimeError as exc:  # OpenEXR's own write errors (a full disk ...)
        detail = str(exc).rsplit(". ", 1)[-1].rstrip(".") or str(exc)
        raise ImageError(f"cannot write: {detail}", source=p) from None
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


_PFM_HEADER = re.compile(rb"(P[Ff])\s+(\d{1,9})\s+(\d{1,9})\s+([-+]?[0-9.eE+-]{1,32})\s")
#: The most header bytes read: the magic, the size and the scale with some white space.
_PFM_HEADER_BYTES = 256


def load_pfm(path: str | os.PathLike) -> np.ndarray:
    """Read a colour or grey PFM as float32 H×W×C, row 0 at the top.

    Only a regular file is opened, of at most :data:`crystal_studio.files.MAX_IMAGE_BYTES`
    (``CRYSTAL_STUDIO_MAX_IMAGE_BYTES``); the header is read first, and then only the
    W×H×C floats it promises (bytes after them are not read).

    Raises
    ------
    ImageError
        Unreadable or non-regular file, a file above the size cap, a malformed header
        (``PF``/``Pf``, width, height, scale), more than
        :data:`crystal_studio.images.MAX_PIXELS` pixels, or fewer pixel bytes than the
        header promises.
    """
    from . import files
    from .images import MAX_PIXELS, pixel_limit_text

    p = Path(path)
    with files.open_input(p, "image", files.MAX_IMAGE_BYTES,
                          env="CRYSTAL_STUDIO_MAX_IMAGE_BYTES", error=ImageError) as fh:
        try:
            head = fh.read(_PFM_HEADER_BYTES)
            m = _PFM_HEADER.match(head)
            if m is None:
                raise ImageError("not a PFM file: expected 'PF' or 'Pf', width, height and "
                                 "scale separated by white space", source=p)
            kind, w, h = m.group(1), int(m.group(2)), int(m.group(3))
            try:
                scale = float(m.group(4))
            except ValueError:
                scale = math.nan
            if not math.isfinite(scale) or scale == 0.0:
                raise ImageError(f"PFM scale must be a non-zero number, found "
                                 f"{m.group(4)!r}", source=p)
            if w < 1 or h < 1:
                raise ImageError(f"PFM size is {w}×{h}; expected at least 1×1", source=p)
            if w * h > MAX_PIXELS:
                raise ImageError(f"image is {w}×{h}; {pixel_limit_text()}", source=p)
            c = 3 if kind == b"PF" else 1
            need = w * h * c * 4
            fh.seek(m.end())
            pixels = fh.read(need)  # what the header promises, never the rest of the file
        except (OSError, ValueError) as exc:
            raise ImageError(f"cannot read: {os_reason(exc)}", source=p) from None
        except MemoryError:
            raise ImageError("not enough memory to read the image", source=p) from None
    if len(pixels) < need:
        raise ImageError(f"truncated PFM: the header promises {w}×{h}×{c} floats "
                         f"({need} bytes), found {len(pixels)} bytes", source=p)
    dtype = np.dtype("<f4") if scale < 0 else np.dtype(">f4")
    a = np.frombuffer(pixels, dtype=dtype, count=w * h * c).astype(np.float32)
    return a.reshape(h, w, c)[::-1].copy()
