"""Generated tileable Voronoi normal maps: the parameter model, a cached bake, PNG export.

>>> from crystal_studio.textures import VoronoiMap, bake_voronoi_map, save_voronoi_map
>>> params = VoronoiMap(cells=16, tilt_deg=20, resolution=256)
>>> normals = bake_voronoi_map(params)      # float32 256×256×3, as a PNG of it decodes
>>> save_voronoi_map("facets.png", params)  # 8-bit RGB, (128, 128, 255) is flat

The map is square, ``cells × cells`` facets over ``resolution²`` pixels, in tangent
space with the OpenGL convention (green = +v = toward the top row of the image).
See :mod:`renderer.voronoi` for the geometry.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from annotated_types import Ge, Le
from pydantic import ValidationError

from ..cache import LRUCache
from ..scene.base import Integer, Number, SceneModel, fld, validating_nested
from .export import save_normal_map

__all__ = [
    "TILT_DISTRIBUTIONS",
    "VoronoiMap",
    "bake_voronoi_map",
    "bake_voronoi_normals_exact",
    "encode_normal_map",
    "save_voronoi_map",
]

TILT_DISTRIBUTIONS = ("uniform", "cone", "fixed")
#: How many baked maps the in-process cache keeps (a 4096² map takes 192 MiB).
CACHE_SIZE = 4


class VoronoiMap(SceneModel):
    """Parameters of a generated, tileable Voronoi (crystal facet) normal map.

    A bad value, at construction or on assignment, raises
    :class:`~crystal_studio.errors.SceneError` naming the field.
    """

    cells: Annotated[Integer, Ge(1), Le(512)] = fld(
        24, "Facets across (and down) the tile.", step=1
    )
    jitter: Annotated[Number, Ge(0), Le(1)] = fld(
        1.0, "Randomness of the facet centres: 0 is a square grid.", step=0.05
    )
    seed: Annotated[Integer, Ge(0), Le(2**32 - 1)] = fld(
        0, "Random seed: the same seed gives the same map.", step=1
    )
    tilt_deg: Annotated[Number, Ge(0), Le(60)] = fld(
        18.0, "Largest angle a facet's normal leans from straight out.", unit="deg", step=1
    )
    tilt_distribution: Literal["uniform", "cone", "fixed"] = fld(
        "uniform",
        "How tilts are drawn: uniform angle, uniform over the cone, or all exactly the tilt.",
    )
    edge_width: Annotated[Number, Ge(0), Le(0.5)] = fld(
        0.04, "Width of the bevel along the facet edges (0 = sharp).", unit="cells", step=0.01
    )
    edge_softness: Annotated[Number, Ge(0.1), Le(8)] = fld(
        1.5, "Bevel profile exponent: above 1 the bevel starts more gently.", step=0.1
    )
    edge_tilt_deg: Annotated[Number, Ge(0), Le(80)] = fld(
        45.0, "How far the bevel leans toward the edge, at the edge.", unit="deg", step=1
    )
    warp: Annotated[Number, Ge(0), Le(1)] = fld(
        0.0, "Perlin warp of the cell borders (0 = straight edges).", unit="cells", step=0.05
    )
    warp_frequency: Annotated[Integer, Ge(1), Le(64)] = fld(
        4, "Warp noise cells across the tile (whole, so the map still tiles).", step=1
    )
    resolution: Annotated[Integer, Ge(16), Le(4096)] = fld(
        1024, "Map width and height.", unit="px", step=16
    )

    def __init__(self, **data):
        # Construction raises our SceneError (naming the field), as assignment does.
        try:
            super().__init__(**data)
        except ValidationError as exc:
            if validating_nested():  # inside a scene's validation: pydantic adds the path
                raise
            # Imported here: the scene model imports this module (generated normal maps).
            from ..scene.errors_format import scene_error_from_validation

            raise scene_error_from_validation(exc) from None

    def cache_key(self) -> tuple:
        """A hashable key of every parameter (the bake's cache key)."""
        return tuple(sorted(self.model_dump().items()))


_cache: LRUCache[np.ndarray] = LRUCache(CACHE_SIZE)


def bake_voronoi_normals_exact(params: VoronoiMap) -> np.ndarray:
    """The map's unit normals before 8-bit quantisation: float32 (N, N, 3), not cached."""
    from renderer.voronoi import bake_voronoi_normals  # Numba: imported on first use

    n = params.resolution
    return bake_voronoi_normals(
        params.cells,
        params.cells,
        n,
        n,
        jitter=params.jitter,
        seed=params.seed,
        tilt_deg=params.tilt_deg,
        distribution=params.tilt_distribution,
        edge_width=params.edge_width,
        edge_softness=params.edge_softness,
        edge_tilt_deg=params.edge_tilt_deg,
        warp=params.warp,
        warp_frequency=params.warp_frequency,
    )


def _bake_decoded(params: VoronoiMap) -> np.ndarray:
    from renderer.voronoi import decode_normals, encode_normals

    arr = decode_normals(encode_normals(bake_voronoi_normals_exact(params)))
    arr = np.ascontiguousarray(arr, dtype=np.float32)
    arr.setflags(write=False)
    return arr


def bake_voronoi_map(params: VoronoiMap) -> np.ndarray:
    """Bake the map as the renderer reads a normal-map file, cached by the parameters.

    Parameters
    ----------
    params : VoronoiMap
        The map's parameters (a copy of them keys the cache).

    Returns
    -------
    numpy.ndarray
        float32 (resolution, resolution, 3), read-only, row 0 at the top: the
        components x = (k - 128)/127 of the 8-bit encoding k = round(127 n + 128),
        that is exactly what ``load_image(png, colorspace="normal")`` returns for
        the PNG :func:`save_voronoi_map` writes (so a preview and an exported map
        render the same). The flat map is exactly (0, 0, 1).
    """
    return _cache.get(params.cache_key(), lambda: _bake_decoded(params))


def encode_normal_map(normals: np.ndarray) -> np.ndarray:
    """Tangent-space normals (components in [-1, 1]) to uint8 H×W×3: round(127 x + 128)."""
    from renderer.voronoi import encode_normals

    return encode_normals(normals)


def save_voronoi_map(path: str | os.PathLike, params: VoronoiMap) -> Path:
    """Bake ``params`` and write it as an 8-bit RGB PNG (or TIFF), atomically.

    Raises
    ------
    ImageError
        For an unsupported suffix or a failed write (an old file is left intact).
    """
    return save_normal_map(path, bake_voronoi_map(params))
