"""Perlin noise for the domain: vectorised solid noise and tileable 2D noise textures.

>>> from crystal_studio.textures import pnoise3, NoiseTexture, bake_noise_texture
>>> v = pnoise3(x, y, z, octaves=4)          # equals noise.pnoise3 at each point
>>> t = bake_noise_texture(NoiseTexture(frequency=8, octaves=6))   # float32 1024², tiles

Solid noise is :mod:`renderer.noise` (Numba, float32, value for value the ``noise``
package's). A texture of ``frequency`` F lattice cells across samples
``pnoise2(F x, F y, repeatx=F, repeaty=F)`` at x = column / size, y = row / size:
the period is F lattice units, so column ``size`` (one past the last) equals
column 0 and the image tiles exactly (with a whole lacunarity every octave's
period l^k F is whole too). Bakes are cached in memory and on disk
(``$CRYSTAL_STUDIO_TEXTURE_CACHE``, default the user cache's ``textures``
folder) as ``.npy`` files named by a digest of the parameters.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import platformdirs
from annotated_types import Ge, Le
from pydantic import ValidationError

from ..cache import LRUCache
from ..scene.base import RGB, Integer, Number, SceneModel, fld, validating_nested


def _kernels():
    """renderer.noise (Numba), imported on first use so the scene model loads without it."""
    from renderer import noise

    return noise

__all__ = [
    "NoiseTexture",
    "bake_noise_texture",
    "fbm3",
    "noise_image",
    "noise_texture_values",
    "pnoise3",
    "save_noise_texture",
    "texture_cache_dir",
    "turbulence3",
]

#: Bump when the bake's formula changes: old cached files are then not read.
BAKE_VERSION = 1
#: How many bakes the in-process cache keeps (a 4096² bake takes 64 MiB).
CACHE_SIZE = 8
#: Lossless formats the texture writer accepts.
FORMATS = {".png": "PNG", ".tif": "TIFF", ".tiff": "TIFF"}


def pnoise3(x, y, z, octaves=1, persistence=0.5, lacunarity=2.0, repeatx=1024, repeaty=1024,
            repeatz=1024, base=0) -> np.ndarray:
    """Solid Perlin noise over arrays: ``noise.pnoise3`` with the same arguments, per point.

    Parameters
    ----------
    x, y, z : array_like
        Coordinates, broadcast together (float32 precision, as in ``noise``).
    octaves : int
        Octaves of fBm (≥ 1), each ``lacunarity`` times the frequency and
        ``persistence`` times the amplitude of the last, normalised by Σ amplitudes.
    repeatx, repeaty, repeatz : int
        Lattice periods (> 0).
    base : int
        Seed: the permutation offset, 0…255.

    Returns
    -------
    numpy.ndarray
        float32 values in the broadcast shape, within 1e-6 of the package's.
    """
    return _kernels().pnoise3(x, y, z, octaves, persistence, lacunarity, repeatx, repeaty,
                              repeatz, base)


def fbm3(x, y, z, octaves=4, persistence=0.5, lacunarity=2.0, base=0, *, gradient=False):
    """Fractal Brownian motion Σ p^k n(l^k q) / Σ p^k (:func:`pnoise3`), optionally with ∇.

    Returns float32 values, and with ``gradient`` also their analytic gradient (…, 3).
    """
    return _kernels().noise3(x, y, z, octaves, persistence, lacunarity, base=base,
                             gradient=gradient)


def turbulence3(x, y, z, octaves=4, persistence=0.5, lacunarity=2.0, base=0, *,
                gradient=False):
    """Perlin's turbulence Σ p^k |n(l^k q)| / Σ p^k, in [0, 1), optionally with ∇."""
    return _kernels().noise3(x, y, z, octaves, persistence, lacunarity, base=base, turbulence=True,
                  gradient=gradient)


class NoiseTexture(SceneModel):
    """Parameters of a baked, tileable 2D Perlin noise texture.

    A bad value, at construction or on assignment, raises
    :class:`~crystal_studio.errors.SceneError` naming the field.
    """

    frequency: Annotated[Integer, Ge(1), Le(256)] = fld(
        8, "Noise lattice cells across (and down) the tile (whole, so it tiles).", step=1
    )
    octaves: Annotated[Integer, Ge(1), Le(12)] = fld(6, "Octaves of fractal noise.", step=1)
    persistence: Annotated[Number, Ge(0), Le(1)] = fld(
        0.5, "Amplitude factor from one octave to the next.", step=0.05
    )
    lacunarity: Annotated[Integer, Ge(1), Le(4)] = fld(
        2, "Frequency factor from one octave to the next (whole, so every octave tiles).",
        step=1,
    )
    seed: Annotated[Integer, Ge(0), Le(255)] = fld(
        0, "Noise seed (the permutation offset, ``base`` of the noise package).", step=1
    )
    kind: Literal["fbm", "turbulence"] = fld(
        "fbm", "fbm: signed noise; turbulence: the sum of |noise| per octave."
    )
    contrast: Annotated[Number, Ge(0), Le(16)] = fld(
        1.5, "Image value = 1/2 + contrast · noise / 2 (fbm) or contrast · noise "
        "(turbulence), clamped to 0…1.", step=0.1,
    )
    low: RGB = fld((0.0, 0.0, 0.0), "Linear RGB where the image value is 0.")
    high: RGB = fld((1.0, 1.0, 1.0), "Linear RGB where the image value is 1.")
    resolution: Annotated[Integer, Ge(16), Le(4096)] = fld(
        1024, "Texture width and height.", unit="px", step=16
    )

    def __init__(self, **data):
        try:
            super().__init__(**data)
        except ValidationError as exc:
            if validating_nested():
                raise
            from ..scene.errors_format import scene_error_from_validation

            raise scene_error_from_validation(exc) from None

    def bake_key(self) -> dict:
        """The parameters the noise values depend on (not the colour mapping)."""
        return {k: getattr(self, k) for k in
                ("frequency", "octaves", "persistence", "lacunarity", "seed", "kind",
                 "resolution")}

    def digest(self) -> str:
        """A hex digest of :meth:`bake_key` and the bake version (names the cache file)."""
        text = json.dumps({"v": BAKE_VERSION, **self.bake_key()}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:32]


def texture_cache_dir() -> Path:
    """Where baked textures are kept: ``$CRYSTAL_STUDIO_TEXTURE_CACHE`` or the user cache."""
    env = os.environ.get("CRYSTAL_STUDIO_TEXTURE_CACHE")
    if env:
        return Path(env)
    return Path(platformdirs.user_cache_dir("crystal-studio", appauthor=False)) / "textures"


def noise_texture_values(params: NoiseTexture, x, y) -> np.ndarray:
    """The texture's noise at tile coordinates (x, y) (1 = one tile), float32.

    ``pnoise2(F x, F y, octaves, persistence, lacunarity, repeatx=F, repeaty=F,
    base=seed)`` with F = ``frequency``; turbulence sums |noise| per octave. Whole
    coordinates one tile apart give equal values.
    """
    f = float(params.frequency)
    x = np.asarray(x, np.float32) * np.float32(f)
    y = np.asarray(y, np.float32) * np.float32(f)
    pnoise2 = _kernels().pnoise2
    if params.kind == "fbm":
        return pnoise2(x, y, params.octaves, params.persistence, params.lacunarity, f, f,
                       params.seed)
    # Turbulence: the octaves one at a time (each tiles with period l^k F).
    total = np.zeros(np.broadcast(x, y).shape, np.float32)
    amp, freq, top = np.float32(1), np.float32(1), np.float32(0)
    for _ in range(params.octaves):
        total += amp * np.abs(pnoise2(x * freq, y * freq, 1, 0.5, 2.0, f * float(freq),
                                      f * float(freq), params.seed))
        top += amp
        freq *= np.float32(params.lacunarity)
        amp *= np.float32(params.persistence)
    return total / top


def _bake(params: NoiseTexture) -> np.ndarray:
    n = params.resolution
    c = np.arange(n, dtype=np.float32) / np.float32(n)  # column / size: n/n = 1 is column 0
    arr = np.ascontiguousarray(noise_texture_values(params, c[None, :], c[:, None]))
    return arr


_cache: LRUCache[np.ndarray] = LRUCache(CACHE_SIZE)


def _load_or_bake(params: NoiseTexture) -> np.ndarray:
    path = texture_cache_dir() / "noise" / f"{params.digest()}.npy"
    try:
        arr = np.load(path, allow_pickle=False)
        if arr.shape == (params.resolution, params.resolution) and arr.dtype == np.float32:
            arr.setflags(write=False)
            return arr
    except (OSError, ValueError):  # missing or unreadable: bake it again
        pass
    arr = _bake(params)
    try:
        from ..images import save_array

        path.parent.mkdir(parents=True, exist_ok=True)
        save_array(path, arr)  # atomic: a reader never sees a partial file
    except Exception:  # noqa: BLE001 - a read-only cache only costs the next bake
        pass
    arr.setflags(write=False)
    return arr


def bake_noise_texture(params: NoiseTexture) -> np.ndarray:
    """The texture's noise values, float32 (resolution, resolution), row 0 at the top.

    Cached in memory and on disk by the parameters' digest; read-only.
    """
    return _cache.get(params.digest(), lambda: _load_or_bake(params))


def noise_image(params: NoiseTexture) -> np.ndarray:
    """The texture as linear RGB float32 (N, N, 3): lerp(low, high, clamped value)."""
    v = bake_noise_texture(params)
    if params.kind == "fbm":
        t = 0.5 + 0.5 * params.contrast * v
    else:
        t = params.contrast * v
    t = np.clip(t, 0.0, 1.0)[:, :, None]
    low = np.asarray(params.low, np.float32)
    high = np.asarray(params.high, np.float32)
    return (low + t * (high - low)).astype(np.float32)


def save_noise_texture(path: str | os.PathLike, params: NoiseTexture) -> Path:
    """Write the texture as 8-bit RGB (PNG or TIFF), round(255 · linear value), atomically.

    The bytes are the linear values (no sRGB curve): a data map, as specular maps
    and bump sources are read.
    """
    rgb8 = np.round(noise_image(params) * 255.0).astype(np.uint8)
    from ..images import write_rgb8  # Pillow: imported on first use

    return write_rgb8(path, rgb8, FORMATS, "noise texture")
