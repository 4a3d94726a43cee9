"""Procedural textures: generated Voronoi normal maps, Perlin noise (solid and baked 2D)."""

from .export import NORMAL_MAP_FORMATS, save_normal_map
from .noise import (
    NoiseTexture,
    bake_noise_texture,
    fbm3,
    noise_image,
    noise_texture_values,
    pnoise3,
    save_noise_texture,
    texture_cache_dir,
    turbulence3,
)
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
    "NoiseTexture",
    "bake_noise_texture",
    "fbm3",
    "noise_image",
    "noise_texture_values",
    "pnoise3",
    "save_noise_texture",
    "texture_cache_dir",
    "turbulence3",
    "TILT_DISTRIBUTIONS",
    "VoronoiMap",
    "bake_voronoi_map",
    "bake_voronoi_normals_exact",
    "encode_normal_map",
    "save_normal_map",
    "save_voronoi_map",
]
