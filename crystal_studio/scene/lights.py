"""Lights: directional, point and ambient, told apart by their ``kind``."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from .base import RGB, Direction, Flag, Intensity, SceneModel, Vec3, fld

__all__ = ["DirectionalLight", "PointLight", "AmbientLight", "Light", "LIGHT_KINDS"]

#: The values of a light's ``kind``.
LIGHT_KINDS = ("directional", "point", "ambient")


class DirectionalLight(SceneModel):
    """A light at infinity; ``direction`` is the way its light travels."""

    kind: Literal["directional"] = fld("directional", "Light type.")
    direction: Direction = fld(
        (-1.0, -1.0, -1.0), "Direction the light travels (world space, need not be unit)."
    )
    color: RGB = fld((1.0, 1.0, 1.0), "Linear RGB colour of the light.")
    intensity: Intensity = fld(1.0, "Multiplier on the colour.", ge=0, step=0.05, widget="slider")
    shadows: Flag = fld(False, "Cast shadows from this light (shadow mapping).",
                        feature="shadows")


class PointLight(SceneModel):
    """A light at a point, radiating in every direction."""

    kind: Literal["point"] = fld("point", "Light type.")
    position: Vec3 = fld((0.0, 2.0, 2.0), "World-space position of the light.", unit="world")
    color: RGB = fld((1.0, 1.0, 1.0), "Linear RGB colour of the light.")
    intensity: Intensity = fld(1.0, "Multiplier on the colour.", ge=0, step=0.05, widget="slider")
    falloff: Literal["inverse_square", "none"] = fld(
        "inverse_square", "How intensity falls off with distance."
    )
    shadows: Flag = fld(False, "Cast shadows from this light (a cube of six shadow maps).",
                        feature="shadows")


class AmbientLight(SceneModel):
    """Uniform light from everywhere, scaled by each material's ``ambient``."""

    kind: Literal["ambient"] = fld("ambient", "Light type.")
    color: RGB = fld((1.0, 1.0, 1.0), "Linear RGB colour of the light.")
    intensity: Intensity = fld(0.1, "Multiplier on the colour.", ge=0, step=0.01, widget="slider")


#: Any light; JSON picks the type by ``kind``.
Light = Annotated[DirectionalLight | PointLight | AmbientLight, Field(discriminator="kind")]


def default_lights() -> list:
    """The lights of a scene that names none: a white key light and a dim ambient."""
    return [DirectionalLight(), AmbientLight()]
