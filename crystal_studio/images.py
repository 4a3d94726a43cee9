"""Image files in and out: decode to linear float32 arrays, encode atomically.

Colour images (textures, backgrounds) are sRGB-decoded to linear on load;
data images (specular, normal maps) are kept as stored values in [0, 1].
"""

from __future__ import annotations

import hashlib
import io
import os
import warnings
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from renderer.color import srgb8_to_linear, srgb_to_linear, to_srgb8
from renderer.inputs import Texture8

from .atomic import atomic_path
from .cache import LRUCache
from .errors import ImageError, os_reason

#: Refuse images with more pixels than this (decompression-bomb guard).
MAX_PIXELS = 64 * 1024 * 1024
#: How many decoded images the in-process cache keeps.
CACHE_SIZE = 32
#: Output formats by suffix.
WRITE_FORMATS = {".png": "PNG", ".tif": "TIFF", ".tiff": "TIFF", ".jpg": "JPEG", ".jpeg": "JPEG"}

_cache: LRUCache[np.ndarray] = LRUCache(CACHE_SIZE)
#: Tangent-space normal-map bytes to components: x = (k - 128) / 127, so the byte 128
#: is exactly 0 ("no nudge") and 255 is 1; 0 clamps to -1.
NORMAL8 = np.clip((np.arange(256) - 128) / 127.0, -1.0, 1.0).astype(np.float32)


def _lut(colorspace: str) -> np.ndarray:
    """The byte → value table of an 8-bit channel in ``colorspace``."""
    if colorspace == "normal":
        return NORMAL8
    if colorspace == "srgb":
        return srgb8_to_linear(np.arange(256, dtype=np.uint8))
    return (np.arange(256) / np.float32(255.0)).astype(np.float32)


def _decode(im: Image.Image, colorspace: str, keep_bytes: bool = False):
    # To float in [0, 1]: 8-bit modes through a LUT, 16-bit and float by scaling.
    if im.mode == "P":
        im = im.convert("RGBA" if "transparency" in im.info else "RGB")
    elif im.mode in ("1", "CMYK", "YCbCr", "LAB", "HSV"):
        im = im.convert("RGB")
    elif im.mode == "PA":
        im = im.convert("RGBA")
    elif im.mode == "LA":
        im = im.convert("RGBA")
    if im.mode in ("I;16", "I;16B", "I;16L", "I"):
        a = np.asarray(im, dtype=np.float64)
        a = a / (65535.0 if im.mode.startswith("I;16") or a.max() > 255 else 255.0)
        a = np.clip(a, 0, 1).astype(np.float32)
        if colorspace == "normal":
            return (2 * a - 1).astype(np.float32)
        return srgb_to_linear(a) if colorspace == "srgb" else a
    if im.mode == "F":
        return np.asarray(im, dtype=np.float32)
    a = np.asarray(im)
    if a.dtype != np.uint8:
        a = np.clip(a, 0, 255).astype(np.uint8)
    if keep_bytes:  # the texture keeps its bytes; a table decodes them
        return Texture8(a, _lut(colorspace))
    if colorspace == "normal":
        return NORMAL8[a]
    if colorspace == "srgb":
        out = srgb8_to_linear(a)
        if out.ndim == 3 and out.shape[2] == 4:  # alpha is linear already
            out[..., 3] = a[..., 3] / np.float32(255.0)
        return out
    return (a / np.float32(255.0)).astype(np.float32)


def load_image(path: str | os.PathLike, colorspace: str = "srgb") -> np.ndarray:
    """Read an image as float32 H×W×C (C = 1, 3 or 4), row 0 at the top.

    Parameters
    ----------
    path : path-like
        Any format Pillow reads (PNG, TGA, JPEG, TIFF, BMP, …).
    colorspace : {"srgb", "linear", "normal"}
        ``"srgb"`` decodes colour to linear light; ``"linear"`` keeps values
        (specular maps); ``"normal"`` decodes a tangent-space normal map to
        components in [-1, 1] with the byte 128 exactly 0 (RGB only).

    Raises
    ------
    ImageError
        When the file is missing, not an image, truncated, or too large.
    """
    p = Path(path)
    try:
        st = p.stat()
    except (OSError, ValueError) as e:
        raise ImageError(f"cannot open: {os_reason(e)}", source=p) from None
    key = (str(p.resolve()), st.st_mtime_ns, st.st_size, colorspace)
    return _cache.get(key, lambda: _read(p, colorspace))


def load_texture(path: str | os.PathLike, colorspace: str = "srgb"):
    """Read an image for the renderer: 8-bit images stay bytes with a decoding table.

    Parameters and errors as :func:`load_image`; the decoded values are the same.

    Returns
    -------
    renderer.inputs.Texture8 or ndarray
        :class:`~renderer.inputs.Texture8` (H×W×C uint8 and its table) for 8-bit
        images, a read-only float32 H×W×C array for 16-bit and float ones.
    """
    p = Path(path)
    try:
        st = p.stat()
    except (OSError, ValueError) as e:
        raise ImageError(f"cannot open: {os_reason(e)}", source=p) from None
    key = (str(p.resolve()), st.st_mtime_ns, st.st_size, colorspace, "texture")
    return _cache.get(key, lambda: _read(p, colorspace, keep_bytes=True))


def load_texture_data(data: bytes, label: str, colorspace: str = "srgb"):
    """:func:`load_texture` of an image held in memory (a texture a ``.glb`` embeds).

    Parameters
    ----------
    data : bytes
        The encoded image (PNG, JPEG, ...).
    label : str
        Names it in errors (``"car.glb" materials[0].normalTexture``).
    colorspace : str
        As for :func:`load_texture`.
    """
    key = ("data", hashlib.sha1(data).hexdigest(), colorspace, "texture")
    return _cache.get(key, lambda: _read(io.BytesIO(data), colorspace, keep_bytes=True,
                                         src=label))


def _read(p, colorspace: str, keep_bytes: bool = False, src=None):
    src = p if src is None else src
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(p) as im:
                w, h = im.size
                if w * h > MAX_PIXELS:
                    raise ImageError(
                        f"image is {w}×{h}; expected at most {MAX_PIXELS} pixels", source=src
                    )
                im.load()
                arr = _decode(im, colorspace, keep_bytes)
    except ImageError:
        raise
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as e:
        raise ImageError(f"image too large (decompression-bomb guard): {e}; expected at most "
                         f"{MAX_PIXELS} pixels", source=src) from None
    except UnidentifiedImageError as e:
        raise ImageError(f"not a readable image ({e.__class__.__name__})", source=src) from None
    except MemoryError:
        raise ImageError("not enough memory to decode the image", source=src) from None
    except (OSError, ValueError, SyntaxError, EOFError) as e:
        raise ImageError(f"cannot decode image: {e}", source=src) from None
    texture = arr if isinstance(arr, Texture8) else None
    arr = texture.texels if texture is not None else arr
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if colorspace == "normal":
        if arr.shape[2] < 3:
            raise ImageError(
                f"normal map has {arr.shape[2]} channel(s); expected an RGB image", source=src
            )
        arr = arr[:, :, :3]
    if texture is not None:
        arr = np.ascontiguousarray(arr)
        arr.setflags(write=False)
        return Texture8(arr, texture.lut)
    if not np.isfinite(arr).all():
        raise ImageError("image contains NaN or infinite values; expected finite pixels",
                         source=src)
    arr = np.ascontiguousarray(arr, dtype=np.float32)
    arr.setflags(write=False)
    return arr


def height_to_normal(height: np.ndarray, strength: float = 1.0) -> np.ndarray:
    """A tangent-space normal map (OpenGL: green = +v) from a height map.

    The slope by central differences, wrapping at the edges (tileable maps stay
    tileable), in height units per texel scaled by ``strength`` · the map's width / 64
    (so a ramp of full height over 1/64 of the map leans 45°):
    n = normalize(-s ∂h/∂x, s ∂h/∂y, 1), with y the image row going down (v goes up).

    Parameters
    ----------
    height : ndarray, (H, W) float
        Heights in [0, 1].
    strength : float
        Scales the slopes.

    Returns
    -------
    ndarray, (H, W, 3) float32
        Unit normals.
    """
    h = np.asarray(height, np.float64)
    s = strength * h.shape[1] / 64.0
    dx = 0.5 * (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1))
    dy = 0.5 * (np.roll(h, -1, axis=0) - np.roll(h, 1, axis=0))  # down the rows
    n = np.stack([-s * dx, s * dy, np.ones_like(h)], axis=-1)
    return (n / np.linalg.norm(n, axis=-1, keepdims=True)).astype(np.float32)


def is_height_map(texels: np.ndarray) -> bool:
    """Whether an image meant as a bump map holds heights (grey) rather than normals."""
    a = np.asarray(texels)
    if a.ndim == 2 or a.shape[2] < 3:
        return True
    rgb = a[:, :, :3].astype(np.int16)
    return bool(np.abs(rgb[:, :, 0] - rgb[:, :, 1]).max() <= 2
                and np.abs(rgb[:, :, 1] - rgb[:, :, 2]).max() <= 2)


def save_image(path: str | os.PathLike, rgb: np.ndarray) -> Path:
    """Write a linear float H×W×3 image as 8-bit sRGB (PNG, TIFF or JPEG), atomically.

    Raises
    ------
    ImageError
        For an unknown suffix or a failed write (the old file is left intact).
    """
    return write_rgb8(path, to_srgb8(rgb), WRITE_FORMATS, "image")


def write_rgb8(path: str | os.PathLike, rgb8: np.ndarray, formats: dict, what: str) -> Path:
    """Write H×W×3 uint8 bytes as they are, atomically, in a format chosen by suffix.

    Parameters
    ----------
    formats : dict
        Pillow format names by lower-case suffix (e.g. :data:`WRITE_FORMATS`).
    what : str
        What the file is, for the error message ("image", "normal-map").

    Raises
    ------
    ImageError
        For a suffix not in ``formats`` or a failed write (the old file is left intact).
    """
    p = Path(path)
    fmt = formats.get(p.suffix.lower())
    if fmt is None:
        raise ImageError(
            f"unsupported {what} format '{p.suffix}'; expected one of "
            f"{', '.join(sorted(formats))}",
            source=p,
        )
    im = Image.fromarray(np.ascontiguousarray(rgb8, np.uint8), "RGB")
    # Encode in memory, then write the bytes ourselves: Pillow's TIFF writer ignores a
    # failed write (a full disk left a truncated file that replaced the old one).
    def write(tmp: Path) -> None:
        buf = io.BytesIO()
        im.save(buf, format=fmt)
        tmp.write_bytes(buf.getbuffer())

    return _write(p, write)


def save_array(path: str | os.PathLike, array: np.ndarray) -> Path:
    """Write a NumPy ``.npy`` file atomically."""
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:  # a file object: np.save would add ".npy" to a name
            np.save(fh, array, allow_pickle=False)

    return _write(Path(path), write)


def _write(p: Path, write) -> Path:
    # write(tmp) fills a temp file beside p, which then replaces p; a failure leaves p intact.
    try:
        with atomic_path(p) as tmp:
            write(tmp)
    except (OSError, ValueError) as e:
        raise ImageError(f"cannot write: {os_reason(e)}", source=p) from None
    return p
