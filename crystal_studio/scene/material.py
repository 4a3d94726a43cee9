"""A Blinn-Phong material and the texture maps it references."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, model_serializer
from pydantic_core import PydanticCustomError

from .base import RGB, Number, SceneModel, Vec2, fld

__all__ = ["TextureMap", "Material", "TextureRef"]


class TextureMap(SceneModel):
    """An image mapped onto UVs with its own scale, offset and rotation.

    In JSON a map is either a plain path string or this object. It is held as
    this object; it is written back as the plain string unless a field other
    than ``path`` differs from its default.
    """

    path: str = fld(
        ...,
        "Image file; relative paths resolve against the scene's folder.",
        min_length=1,
        widget="file",
    )
    scale: Vec2 = fld((1.0, 1.0), "UV repeat count (su, sv).", step=0.1, widget="vector2")
    offset: Vec2 = fld(
        (0.0, 0.0), "UV offset (ou, ov), applied after scaling.", step=0.01, widget="vector2"
    )
    rotation_deg: Number = fld(
        0.0,
        "UV rotation about (0.5, 0.5), counter-clockwise.",
        unit="deg",
        step=1.0,
        widget="slider",
    )
    wrap: Literal["repeat", "clamp"] = fld("repeat", "What lies outside UVs 0..1.")

    @model_serializer(mode="wrap")
    def _compact(self, handler, info) -> Any:
        data = handler(self)
        expand = bool(info.context and info.context.get("expand_textures"))
        if expand or not isinstance(data, dict):
            return data
        defaults = {
            name: f.get_default(call_default_factory=True)
            for name, f in type(self).model_fields.items()
            if name != "path"
        }
        if all(getattr(self, name) == value for name, value in defaults.items()):
            return data["path"]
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
        "texture_type", "expected null, a path string or an object with a 'path'"
    )


#: A texture slot: null, a path string, or a :class:`TextureMap` object.
TextureRef = Annotated[
    TextureMap | None,
    BeforeValidator(_texture_input, json_schema_input_type=str | TextureMap | None),
]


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
    texture: TextureRef = fld(None, "Colour texture (sRGB image), or null.")
    normal_map: TextureRef = fld(None, "Tangent-space normal map, or null.")
    specular_map: TextureRef = fld(None, "Specular-strength map (red channel), or null.")
    normal_strength: Number = fld(
        1.0,
        "Normal-map strength; negative pushes the surface in.",
        ge=-2,
        le=2,
        step=0.05,
        widget="slider",
    )
    normal_map_convention: Literal["opengl", "directx"] = fld(
        "opengl", "Green channel convention of the normal map (DirectX flips green)."
    )
