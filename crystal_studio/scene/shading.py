"""Scene-wide shading switches and antialiasing."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from .base import Flag, Integer, SceneModel, fld

__all__ = ["Antialiasing", "Shading"]


class Antialiasing(SceneModel):
    """Supersampling: jittered samples per pixel, reconstructed with a filter."""

    samples: Integer = fld(
        1, "Samples per pixel (1 = no antialiasing).", ge=1, le=256, step=1, widget="spin"
    )
    filter: Literal["box", "tent", "gaussian"] = fld("tent", "Reconstruction filter.")
    seed: Integer = fld(
        0, "Seed of the jitter pattern (same seed, same image).", ge=0, widget="spin"
    )


class Shading(SceneModel):
    """Which shading features are on; each has its parameters elsewhere."""

    texture_mapping: Flag = fld(True, "Use the materials' colour textures.")
    normal_mapping: Flag = fld(True, "Use the materials' normal maps.")
    specular_mapping: Flag = fld(True, "Use the materials' specular maps.")
    shadows: Flag = fld(True, "Shadow mapping for lights that cast shadows.")
    crystal: Flag = fld(True, "Crystal shading for the materials that enable it.")
    solid_facets: Flag = fld(True, "3D Voronoi facets for the materials that enable them.")
    toon: Flag = fld(False, "Toon bands with outlines.")
    xtoon: Flag = fld(False, "X-Toon shading (Barla et al. 2006).")
    backface_culling: Flag = fld(False, "Skip triangles that face away from the camera.")
    antialiasing: Antialiasing = Field(
        default_factory=Antialiasing, description="Supersampling settings."
    )
