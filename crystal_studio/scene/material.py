"""A Blinn-Phong material and the texture maps it references."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, model_serializer, model_validator
from pydantic_core import PydanticCustomError

from ..textures.voronoi import VoronoiMap
from .base import RGB, Coordinate, Flag, Integer, Number, SceneModel, UVScale, Vec2, fld
from .noise import NoiseMaterial
from .resource import SHA256_DESCRIPTION, URL_DESCRIPTION, Sha256, Url, check_file_source

__all__ = ["Crystal", "Material", "SolidFacets", "TextureMap", "TextureRef"]


class TextureMap(SceneModel):
    """An image mapped onto UVs with its own scale, offset and rotation.

    In JSON a map is either a plain path string or this object. It is held as
    this object; it is written back as the plain string unless a field other
    than ``path`` differs from its default. A file map may give a backup
    ``url`` (and its ``sha256``) besides or instead of its ``path``.
    """

    path: str | None = fld(
        None,
        "Image file; relative paths resolve against the scene's folder.",
        min_length=1,
        widget="file",
    )
    url: Url | None = fld(None, URL_DESCRIPTION)
    sha256: Sha256 | None = fld(None, SHA256_DESCRIPTION)
    voronoi: VoronoiMap | None = fld(
        None, "A generated tileable Voronoi facet normal map instead of a file."
    )
    scale: UVScale = fld((1.0, 1.0), "UV repeat count (su, sv).", step=0.1, widget="vector2")
    offset: Vec2 = fld(
        (0.0, 0.0), "UV offset (ou, ov), applied after scaling.", step=0.01, widget="vector2"
    )
    rotation_deg: Coordinate = fld(
        0.0,
        "UV rotation about (0.5, 0.5), counter-clockwise.",
        unit="deg",
        step=1.0,
        widget="slider",
    )
    wrap: Literal["repeat", "clamp"] = fld("repeat", "What lies outside UVs 0..1.")

    @model_validator(mode="after")
    def _one_source(self):
        check_file_source(self.path, self.url, self.sha256, also_voronoi=True,
                          voronoi=self.voronoi)
        return self

    @model_serializer(mode="wrap")
    def _compact(self, handler, info) -> Any:
        data = handler(self)
        expand = bool(info.context and info.context.get("expand_textures"))
        if expand or not isinstance(data, dict):
            return data
        defaults = {
            name: f.get_default(call_default_factory=True)
            for name, f in type(self).model_fields.items()
            if name not in ("path", "voronoi")
        }
        for key in ("url", "sha256"):  # written only when given
            if data.get(key) is None:
                data.pop(key, None)
        if self.voronoi is not None:
            data.pop("path", None)
            return data
        if self.path is not None and all(
            getattr(self, name) == value for name, value in defaults.items()
        ):
            return data["path"]
        if self.path is None:
            data.pop("path", None)
        return data


def _texture_input(value: Any) -> Any:
    if value is None or isinstance(value, (dict, TextureMap)):
        return value
    if isinstance(value, str):
        if not value:
            raise PydanticCustomError("texture_type", "expected a non-empty path")
        return {"path": value}
    if hasattr(value, "__fspath__"):
        return {"path": str(value)}
    raise PydanticCustomError(
        "texture_type",
        "expected null, a path string or an object with a 'path', a 'url' or 'voronoi'",
    )


#: A texture slot: null, a path string, or a :class:`TextureMap` object.
TextureRef = Annotated[
    TextureMap | None,
    BeforeValidator(_texture_input, json_schema_input_type=str | TextureMap | None),
]


class Crystal(SceneModel):
    """Crystal shading: environment reflection with Fresnel, glints and a refraction look.

    c = (1 - t) c_phong + t (1 - F) tint · bg(x + k n_view) + F r tint · env(reflect(v, n))
        + Σ_lights glint,  F = F0 + (1 - F0)(1 - n·v)^5,  F0 = ((ior - 1)/(ior + 1))²
    """

    enabled: Flag = fld(False, "Shade this material as a crystal.")
    ior: Number = fld(
        1.55, "Index of refraction; sets the Fresnel reflectance at normal incidence.",
        ge=1.0, le=3.0, step=0.01, widget="slider",
    )
    reflection: Number = fld(
        1.0, "Strength of the environment reflection.", ge=0, le=2, step=0.01, widget="slider"
    )
    sparkle: Number = fld(
        1.0, "Intensity of the sharp glints the lights make on facets.",
        ge=0, le=8, step=0.05, widget="slider",
    )
    sparkle_sharpness: Number = fld(
        2000.0, "Exponent of the glint lobe: higher is a smaller, sharper glint.",
        ge=16, le=100000, step=10.0, widget="slider",
    )
    tint: RGB = fld(
        (1.0, 1.0, 1.0), "Linear RGB colour of light passing through or reflected by the crystal."
    )
    transparency: Number = fld(
        0.6, "How much of the background shows through the crystal.",
        ge=0, le=1, step=0.01, widget="slider",
    )
    refraction: Number = fld(
        0.3, "How far the surface normal shifts the background seen through the crystal.",
        ge=0, le=1, step=0.01, widget="slider",
    )


class SolidFacets(SceneModel):
    """3D Voronoi facets in object space: any mesh, no UVs, no seams, no pole pinching."""

    enabled: Flag = fld(False, "Cut the surface into facets by 3D Voronoi cells.")
    cell_size: Number = fld(
        0.3, "Facet size in object units.", ge=0.005, le=100, step=0.01, unit="object units"
    )
    tilt_deg: Number = fld(
        16.0, "Largest angle a facet leans away from the surface.",
        ge=0, le=60, step=0.5, unit="deg", widget="slider",
    )
    seed: Integer = fld(0, "Random seed of the cells and tilts.", ge=0, le=2**31 - 1, widget="spin")
    bevel: Number = fld(
        0.08, "Width of the rounded edge between facets, in cell units.",
        ge=0, le=0.5, step=0.01, widget="slider",
    )
    edge_darkening: Number = fld(
        0.35, "How much the edges between facets darken.", ge=0, le=1, step=0.01, widget="slider"
    )


class Material(SceneModel):
    """Blinn-Phong coefficients, colour and optional maps."""

    base_color: RGB = fld((0.8, 0.8, 0.8), "Linear RGB albedo (multiplied by the texture).")
    ambient: Number = fld(
        1.0, "How much ambient light the surface receives.", ge=0, le=1, step=0.01, widget="slider"
    )
    diffuse: Number = fld(
        0.8, "Diffuse (Lambert) coefficient.", ge=0, le=1, step=0.01, widget="slider"
    )
    specular: Number = fld(
        0.5, "Specular (Blinn-Phong) coefficient.", ge=0, le=1, step=0.01, widget="slider"
    )
    shininess: Number = fld(
        32.0,
        "Blinn-Phong exponent: higher is a tighter highlight.",
        ge=1,
        le=10000,
        step=1.0,
        widget="slider",
    )
    texture: TextureRef = fld(None, "Colour texture (sRGB image), or null.",
                              feature="texture_mapping")
    normal_map: TextureRef = fld(None, "Tangent-space normal map, or null.",
                                 feature="normal_mapping")
    specular_map: TextureRef = fld(None, "Specular-strength map (red channel), or null.",
                                   feature="specular_mapping")
    normal_strength: Number = fld(
        1.0,
        "Normal-map strength; negative pushes the surface in.",
        ge=-2,
        le=2,
        step=0.05,
        widget="slider",
        feature="normal_mapping",
    )
    normal_map_convention: Literal["opengl", "directx"] = fld(
        "opengl", "Green channel convention of the normal map (DirectX flips green).",
        feature="normal_mapping",
    )
    crystal: Crystal = fld(
        default_factory=Crystal, description="Crystal shading.", feature="crystal"
    )
    facets: SolidFacets = fld(
        default_factory=SolidFacets, description="3D Voronoi facets in object space.",
        feature="solid_facets",
    )
    noise: NoiseMaterial = fld(
        default_factory=NoiseMaterial,
        description="Perlin-noise pattern (marble, wood, grass, granite) on colour, specular "
        "and normal.",
        feature="noise",
    )
