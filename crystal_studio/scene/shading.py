"""Scene-wide shading switches and antialiasing."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from .base import Flag, Integer, Number, SceneModel, fld
from .toon import Outlines, ToonStyle, XToonStyle

__all__ = ["Antialiasing", "Shading", "ShadowMap"]


class Antialiasing(SceneModel):
    """Supersampling: jittered samples per pixel, reconstructed with a filter."""

    samples: Integer = fld(
        1, "Samples per pixel (1 = no antialiasing).", ge=1, le=256, step=1, widget="spin"
    )
    filter: Literal["box", "tent", "gaussian"] = fld("tent", "Reconstruction filter.")
    seed: Integer = fld(
        0, "Seed of the jitter pattern (same seed, same image).", ge=0, le=2**31 - 1,
        widget="spin",
    )


class ShadowMap(SceneModel):
    """Shadow mapping of directional lights: map size, filtering and biases."""

    resolution: Integer = fld(
        2048, "Shadow map size in texels (square).", ge=512, le=8192, step=512, unit="texels",
        widget="spin",
    )
    pcf: Literal["off", "3x3", "5x5", "poisson"] = fld(
        "3x3", "Percentage-closer filtering of the shadow edge (compare, then average)."
    )
    bias: Number = fld(
        1.0, "Constant depth bias against shadow acne.", ge=0, le=20, step=0.1, unit="texels"
    )
    slope_bias: Number = fld(
        1.5, "Extra depth bias times tan of the light's angle to the surface.", ge=0, le=20,
        step=0.1, unit="texels",
    )
    normal_offset: Number = fld(
        1.0, "Offset of the lookup along the geometric normal.", ge=0, le=20, step=0.1,
        unit="texels",
    )
    poisson_radius: Number = fld(
        2.0, "Radius of the Poisson-disc filter.", ge=0.5, le=16, step=0.5, unit="texels"
    )


class Shading(SceneModel):
    """Which shading features are on; each has its parameters elsewhere."""

    texture_mapping: Flag = fld(True, "Use the materials' colour textures.")
    normal_mapping: Flag = fld(True, "Use the materials' normal maps.")
    specular_mapping: Flag = fld(True, "Use the materials' specular maps.")
    shadows: Flag = fld(True, "Shadow mapping for lights that cast shadows.")
    crystal: Flag = fld(True, "Crystal shading for the materials that enable it.")
    solid_facets: Flag = fld(True, "3D Voronoi facets for the materials that enable them.")
    noise: Flag = fld(True, "Noise materials (marble, wood, grass, granite) for the materials "
                      "that enable them.")
    toon: Flag = fld(False, "Toon bands with outlines.")
    xtoon: Flag = fld(False, "X-Toon shading (Barla et al. 2006).")
    backface_culling: Flag = fld(False, "Skip triangles that face away from the camera.")
    antialiasing: Antialiasing = Field(
        default_factory=Antialiasing, description="Supersampling settings."
    )
    shadow_map: ShadowMap = fld(
        default_factory=ShadowMap, description="Shadow map size, filtering and biases.",
        feature="shadows",
    )
    toon_style: ToonStyle = fld(
        default_factory=ToonStyle, description="Toon bands and the specular band.",
        feature="toon",
    )
    xtoon_style: XToonStyle = fld(
        default_factory=XToonStyle, description="X-Toon texture and detail.", feature="xtoon"
    )
    outlines: Outlines = fld(
        default_factory=Outlines, description="Outlines (drawn with toon and X-Toon shading).",
        feature="toon",
    )
