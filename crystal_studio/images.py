"""Image files in and out: decode to linear float32 arrays, encode atomically.

Colour images (textures, backgrounds) are sRGB-decoded to linear on load;
data images (specular, normal maps) are kept as stored values in [0, 1].
"""

from __future__ import annotations

import hashlib
import io
import os
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from renderer.color import srgb8_to_linear, srgb_to_linear, to_srgb8
from renderer.inputs import Texture8

from . import files
from .atomic import atomic_path, atomic_paths
from .cache import LRUCache
from .errors import ImageError, os_reason
from .files import env_limit

#: Refuse images with more pixels than this (decompression-bomb guard;
#: ``CRYSTAL_STUDIO_MAX_IMAGE_PIXELS``). Image files above
#: :data:`crystal_studio.files.MAX_IMAGE_BYTES` are refused before they are opened.
MAX_PIXELS = env_limit("CRYSTAL_STUDIO_MAX_IMAGE_PIXELS", 64 * 1024 * 1024)
#: Modes that hold no colour, only grey (and alpha): never a tangent-space normal map.
_GREY_MODES = frozenset({"1", "L", "LA", "La", "I", "I;16", "I;16B", "I;16L", "I;16N", "F"})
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


def pixel_limit_text() -> str:
    """"expected at most N pixels (set CRYSTAL_STUDIO_MAX_IMAGE_PIXELS to allow more)"."""
    return (f"expected at most {MAX_PIXELS} pixels (set CRYSTAL_STUDIO_MAX_IMAGE_PIXELS to "
            "allow more)")


def _open_input(p, src):
    """``p`` opened for reading: a regular file within the size cap (a BytesIO as is)."""
    if isinstance(p, io.BytesIO):
        return p
    return files.open_input(p, "image", files.MAX_IMAGE_BYTES,
                            env="CRYSTAL_STUDIO_MAX_IMAGE_BYTES", error=ImageError, source=src)


def _read(p, colorspace: str, keep_bytes: bool = False, src=None):
    src = p if src is None else src
    fh = _open_input(p, src)
    try:
        with fh, warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(fh) as im:
                w, h = im.size
                if w * h > MAX_PIXELS:
                    raise ImageError(f"image is {w}×{h}; {pixel_limit_text()}", source=src)
                if colorspace == "normal" and im.mode in _GREY_MODES:
                    channels = len(im.getbands())
                    what = ("grey and alpha" if "A" in im.getbands() or "a" in im.getbands()
                            else "grey")
                    raise ImageError(
                        f"normal map is a {what} image ({im.mode}: {channels} channel"
                        f"{'s' if channels != 1 else ''}); expected an RGB image", source=src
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
    return _write(p, _rgb8_writer(p, rgb8, formats, what))


def _rgb8_writer(p: Path, rgb8: np.ndarray, formats: dict, what: str):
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

    return write


def save_array(path: str | os.PathLike, array: np.ndarray) -> Path:
    """Write a NumPy ``.npy`` file atomically."""
    return _write(Path(path), _array_writer(array))


def _array_writer(array: np.ndarray):
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:  # a file object: np.save would add ".npy" to a name
            np.save(fh, array, allow_pickle=False)

    return write


def _write(p: Path, write) -> Path:
    # write(tmp) fills a temp file beside p, which then replaces p; a failure leaves p intact.
    try:
        with atomic_path(p) as tmp:
            write(tmp)
    except (OSError, ValueError) as e:
        raise ImageError(f"cannot write: {os_reason(e)}", source=p) from None
    return p


# --- a render's image and AOVs, together ---------------------------------------------------

#: 32-bit float linear output formats by suffix.
FLOAT_FORMATS = {".exr": "OpenEXR", ".pfm": "PFM"}
#: Every format :func:`save_render` writes: 8-bit sRGB and float linear.
RENDER_FORMATS = {**WRITE_FORMATS, **FLOAT_FORMATS}
#: The EXR channels of each AOV (:func:`save_render`); the image is ``R``, ``G``, ``B``.
EXR_AOV_CHANNELS = {
    "depth": ("Z",),
    "normal": ("N.x", "N.y", "N.z"),
    "object_id": ("object_id",),
    "shadow": ("shadow",),
}


def aov_path(output: str | os.PathLike, name: str) -> Path:
    """``OUT.png`` → ``OUT.NAME.npy``: where an AOV is written beside its image."""
    out = Path(output)
    return out.with_name(f"{out.stem}.{name}.npy")


def _openexr(source):
    try:
        import OpenEXR
    except ImportError:
        raise ImageError("EXR output needs the 'openexr' package (pip install openexr)",
                         source=source) from None
    return OpenEXR


def check_render_output(path: str | os.PathLike, aovs=()) -> Path:
    """Check, before a render, that :func:`save_render` can write ``path`` and its AOVs.

    The suffix must be one of :data:`RENDER_FORMATS` (EXR needs the ``openexr``
    package), the folder must exist and take a new file, and neither the image nor an
    ``OUT.NAME.npy`` may be a folder.

    Raises
    ------
    ImageError
        One line naming the path and what was expected.
    """
    p = Path(path)
    if p.suffix.lower() not in RENDER_FORMATS:
        raise ImageError(f"unsupported output format '{p.suffix}'; expected one of "
                         f"{', '.join(sorted(RENDER_FORMATS))}", source=p)
    for name in aovs:
        if name not in EXR_AOV_CHANNELS:
            raise ImageError(f"unknown AOV {name!r}; expected one of "
                             f"{', '.join(EXR_AOV_CHANNELS)}", source=p)
    if p.suffix.lower() == ".exr":
        _openexr(p)
    folder = p.parent
    if not folder.exists():
        raise ImageError("output folder does not exist", source=folder)
    if not folder.is_dir():
        raise ImageError("expected an output folder, found a file", source=folder)
    for target in [p, *(aov_path(p, name) for name in aovs)]:
        if target.is_dir():
            raise ImageError("it is a folder; expected a file name to write", source=target)
    try:  # a file of our temp pattern, so a kill here leaves nothing the next save keeps
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise ImageError(f"cannot write in the output folder: {os_reason(e)}",
                         source=folder) from None
    return p


def _float_rgb(rgb, source) -> np.ndarray:
    a = np.asarray(rgb, dtype=np.float32)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ImageError(f"expected an H×W×3 image, found shape {a.shape}", source=source)
    return a


def _exr_writer(p: Path, rgb: np.ndarray, aovs: dict, alpha=None):
    openexr = _openexr(p)
    a = _float_rgb(rgb, p)
    h, w = a.shape[:2]
    channels = {c: np.ascontiguousarray(a[:, :, k]) for k, c in enumerate("RGB")}
    if alpha is not None:
        cover = np.asarray(alpha, dtype=np.float32)
        if cover.shape != (h, w):
            raise ImageError(f"alpha has shape {cover.shape}; expected {h}×{w}", source=p)
        channels["A"] = np.ascontiguousarray(cover)
    for name, value in aovs.items():
        names = EXR_AOV_CHANNELS.get(name)
        if names is None:
            raise ImageError(f"unknown AOV {name!r}; expected one of "
                             f"{', '.join(EXR_AOV_CHANNELS)}", source=p)
        v = np.asarray(value)
        v = v.reshape(v.shape[:2] + (-1,)) if v.ndim >= 2 else v
        if v.shape != (h, w, len(names)):
            raise ImageError(f"AOV {name!r} has shape {np.shape(value)}; expected {h}×{w}"
                             f"{f'×{len(names)}' if len(names) > 1 else ''}", source=p)
        for k, c in enumerate(names):  # float32 (object ids exact below 2^24, -1 kept)
            channels[c] = np.ascontiguousarray(v[:, :, k], dtype=np.float32)
    header = {"compression": openexr.ZIP_COMPRESSION, "type": openexr.scanlineimage}

    def write(tmp: Path) -> None:
        try:
            openexr.File(header, channels).write(str(tmp))
        except RuntimeError as exc:  # OpenEXR's own write errors (a full disk ...)
            detail = str(exc).rsplit(". ", 1)[-1].rstrip(".") or str(exc)
            raise OSError(detail) from None

    return write


def _pfm_writer(p: Path, rgb: np.ndarray):
    a = np.ascontiguousarray(_float_rgb(rgb, p))
    h, w, _ = a.shape
    scale = -1.0 if sys.byteorder == "little" else 1.0  # negative scale: little-endian
    header = f"PF\n{w} {h}\n{scale:.1f}\n".encode("ascii")

    def write(tmp: Path) -> None:  # colour PFM: float32, bottom row first
        with open(tmp, "wb") as fh:
            fh.write(header)
            fh.write(a[::-1].tobytes())

    return write


def save_render(path: str | os.PathLike, rgb: np.ndarray, aovs: dict | None = None, *,
                alpha: np.ndarray | None = None, sidecars: bool = True) -> Path:
    """Save a render: the image by suffix and each AOV as ``OUT.NAME.npy``, all or nothing.

    PNG, TIFF and JPEG are 8-bit sRGB; EXR (32-bit float, ZIP) and PFM keep the linear
    radiance as it is. An EXR also holds the AOVs as channels beside ``R``, ``G``,
    ``B`` (:data:`EXR_AOV_CHANNELS`: ``Z`` depth, ``N.x`` ``N.y`` ``N.z`` normal,
    ``object_id`` and ``shadow``, all float32) and, given ``alpha``, an ``A`` channel.
    The studio's Save Image and ``crystal-studio render`` both write through here.

    Parameters
    ----------
    path : path-like
        The image; its suffix picks the format (:data:`RENDER_FORMATS`).
    rgb : numpy.ndarray
        Linear float H×W×3, the background composited (``Frame.rgb``).
    aovs : dict, optional
        AOV name → H×W (or H×W×3) array: channels of an EXR and, with ``sidecars``,
        ``OUT.NAME.npy`` files beside any format.
    alpha : numpy.ndarray, optional
        H×W coverage (``Frame.alpha``: 1 where a surface covers the pixel, 0 on
        background), written as the EXR's ``A`` channel (other formats ignore it).
        RGB keeps the background composited, so with a black background RGBA is
        premultiplied and composites over a plate as it is.
    sidecars : bool
        Write each AOV as ``OUT.NAME.npy`` too (the CLI's ``--aov`` contract); the
        studio's EXR keeps its layers in the one file.

    Every file is written to a temp file and fsynced first; only then are they renamed
    into place, so a failed write (a full disk, a bad AOV) leaves every old file as it
    was (:func:`crystal_studio.atomic.atomic_paths`).

    Raises
    ------
    ImageError
        An unknown suffix or AOV, or a failed write, naming the file.
    """
    p = Path(path)
    aovs = dict(aovs or {})
    suffix = p.suffix.lower()
    if suffix == ".exr":
        main = _exr_writer(p, rgb, aovs, alpha)
    elif suffix == ".pfm":
        main = _pfm_writer(p, rgb)
    elif suffix in WRITE_FORMATS:
        main = _rgb8_writer(p, to_srgb8(rgb), WRITE_FORMATS, "image")
    else:
        raise ImageError(f"unsupported output format '{p.suffix}'; expected one of "
                         f"{', '.join(sorted(RENDER_FORMATS))}", source=p)
    jobs = [(p, main)] + [(aov_path(p, name), _array_writer(value))
                          for name, value in aovs.items() if sidecars]
    current = p
    try:
        with atomic_paths([target for target, _ in jobs]) as temps:
            for (target, write), tmp in zip(jobs, temps, strict=True):
                current = target
                write(tmp)
            current = p
    except (OSError, ValueError) as e:
        # A failed rename names its target (os.replace's second file name).
        failed = getattr(e, "filename2", None)
        if failed is not None and Path(failed) in {target for target, _ in jobs}:
            current = Path(failed)
        raise ImageError(f"cannot write: {os_reason(e)}", source=current) from None
    return p
