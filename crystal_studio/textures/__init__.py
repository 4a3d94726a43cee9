"""Procedural textures baked to arrays: generated normal maps (issue 5: 2D Voronoi)."""

from .export import NORMAL_MAP_FORMATS, save_normal_map
from .voronoi import (
    TILT_DISTRIBUTIONS,
    VoronoiMap,
    bake_voronoi_map,
    bake_voronoi_normals_exact,
    encode_normal_map,
    save_voronoi_map,
)

__all__ = [
    "NORMAL_MAP_FORMATS",
    "TILT_DISTRIBUTIONS",
    "VoronoiMap",
    "bake_voronoi_map",
    "bake_voronoi_normals_exact",
    "encode_normal_map",
    "save_normal_map",
    "save_voronoi_map",
]
