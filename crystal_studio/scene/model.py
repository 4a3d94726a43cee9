"""The scene: image, camera, lights, objects and shading (schema_version 1).

This is the *description* of a scene (see DESIGN.md, "Scene JSON"); compiling
it to the arrays the renderer runs on happens elsewhere.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, PrivateAttr, model_serializer, model_validator
from pydantic_core import PydanticCustomError

from .base import (
    MAX_COORD,
    MAX_FAR_NEAR,
    MIN_DISTANCE,
    RGB,
    Coordinate,
    Direction,
    Integer,
    Number,
    Range,
    SceneModel,
    Vec3,
    fld,
    range_number,
)
from .lights import Light, default_lights
from .objects import SceneObject
from .resource import (
    SHA256_DESCRIPTION,
    URL_DESCRIPTION,
    FileRefField,
    Sha256,
    Url,
    check_file_source,
    drop_none_refs,
)
from .shading import Shading

__all__ = [
    "CURRENT_SCHEMA_VERSION",
    "Gradient",
    "BackgroundImage",
    "Background",
    "Image",
    "Camera",
    "Scene",
]

#: The scene schema this version reads and writes.
CURRENT_SCHEMA_VERSION = 1


class Gradient(SceneModel):
    """A vertical background gradient, from the top row to the bottom row."""

    top: RGB = fld((0.10, 0.10, 0.14), "Linear RGB colour of the top row.")
    bottom: RGB = fld((0.01, 0.01, 0.015), "Linear RGB colour of the bottom row.")


class BackgroundImage(SceneModel):
    """An image behind the scene: a path, a backup URL or both."""

    path: str | None = fld(
        None,
        "Image file; relative paths resolve against the scene's folder.",
        min_length=1,
        widget="file",
    )
    url: Url | None = fld(None, URL_DESCRIPTION)
    sha256: Sha256 | None = fld(None, SHA256_DESCRIPTION)
    fit: Literal["stretch", "fit", "fill", "tile"] = fld(
        "fill", "stretch to the frame, fit inside it, fill it (cropping) or tile at 1:1."
    )

    @model_validator(mode="after")
    def _source(self):
        check_file_source(self.path, self.url, self.sha256)
        return self

    @model_serializer(mode="wrap")
    def _compact(self, handler, info) -> Any:
        return drop_none_refs(handler(self))


class Background(SceneModel):
    """What shows where no geometry is.

    When ``mode`` is not given it is inferred: ``image`` if an image is given,
    else ``gradient`` if a gradient is given, else ``color``.
    """

    mode: Literal["color", "gradient", "image"] = fld("color", "Which background to draw.")
    color: RGB = fld((0.02, 0.02, 0.03), "Linear RGB colour (mode 'color').")
    gradient: Gradient = Field(default_factory=Gradient, description="Gradient (mode 'gradient').")
    image: BackgroundImage | None = fld(None, "Image (mode 'image'), or null.")

    @model_validator(mode="before")
    @classmethod
    def _infer_mode(cls, data: Any) -> Any:
        if isinstance(data, dict) and data.get("mode") is None:
            data = dict(data)
            if data.get("image") is not None:
                data["mode"] = "image"
            elif data.get("gradient") is not None:
                data["mode"] = "gradient"
            else:
                data["mode"] = "color"
        return data

    @model_validator(mode="after")
    def _image_given(self) -> Background:
        if self.mode == "image" and self.image is None:
            raise PydanticCustomError(
                "background_image_missing",
                "expected an image with a 'path' when mode is 'image'",
                {"field": "image"},
            )
        return self


class Image(SceneModel):
    """The rendered image: size and background."""

    width: Integer = fld(800, "Image width in pixels.", ge=1, le=16384, unit="px", widget="spin")
    height: Integer = fld(800, "Image height in pixels.", ge=1, le=16384, unit="px", widget="spin")
    background: Background = Field(default_factory=Background, description="Background.")


#: A near distance or view height: a number in 1e-6…1e6.
_Distance = Annotated[Number, Range(MIN_DISTANCE, MAX_COORD)]


class Camera(SceneModel):
    """A look-at camera; OpenGL-style view space (looks down -Z)."""

    position: Vec3 = fld((0.0, 0.0, 4.0), "Eye position.", unit="world", step=0.1)
    target: Vec3 = fld((0.0, 0.0, 0.0), "Point looked at.", unit="world", step=0.1)
    up: Direction = fld((0.0, 1.0, 0.0), "Up direction (need not be unit or orthogonal).")
    fov_y_deg: Number = fld(
        40.0,
        "Vertical field of view (perspective).",
        ge=1,
        le=179,
        unit="deg",
        step=1.0,
        widget="slider",
    )
    near: _Distance = fld(0.1, "Near clipping distance.", gt=0, unit="world", step=0.01)
    far: Annotated[Number, Range(MIN_DISTANCE, MAX_FAR_NEAR)] = fld(
        100.0, "Far clipping distance (> near, at most 1e7 × near).", gt=0, unit="world",
        step=1.0,
    )
    projection: Literal["perspective", "orthographic"] = fld("perspective", "Projection type.")
    ortho_height: _Distance = fld(
        2.0, "Height of the orthographic view in world units.", gt=0, unit="world", step=0.1
    )

    @model_validator(mode="after")
    def _check_frame(self) -> Camera:
        if not self.far > self.near:
            raise PydanticCustomError(
                "far_not_beyond_near",
                "expected far > near ({near})",
                {"field": "far", "found": self.far, "near": self.near},
            )
        if self.far > self.near * MAX_FAR_NEAR:  # depth precision, and a finite projection
            raise PydanticCustomError(
                "far_near_ratio",
                "expected far ≤ {ratio} × near = {limit}",
                {"field": "far", "found": self.far, "ratio": range_number(MAX_FAR_NEAR),
                 "limit": f"{self.near * MAX_FAR_NEAR:g}"},
            )
        view = [t - p for t, p in zip(self.target, self.position, strict=True)]
        if math.hypot(*view) < MIN_DISTANCE:
            raise PydanticCustomError(
                "camera_target",
                "expected a target different from the position (at least {d} away)",
                {"field": "target", "found": list(self.target), "d": range_number(MIN_DISTANCE)},
            )
        ux, uy, uz = self.up
        vx, vy, vz = view
        cross = math.hypot(uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx)
        if cross <= 1e-9 * math.hypot(*self.up) * math.hypot(*view):
            raise PydanticCustomError(
                "camera_up",
                "expected an up direction not parallel to the view direction",
                {"field": "up", "found": list(self.up)},
            )
        return self


class Environment(SceneModel):
    """The surroundings crystals reflect: an equirectangular (latitude-longitude) image."""

    image: FileRefField = fld(
        None,
        "Equirectangular image (PNG, JPEG, PFM, …): a path, or {path, url, sha256}; "
        "null = the bundled studio.",
        widget="file",
    )
    intensity: Number = fld(
        1.0, "Multiplies the environment's radiance.", ge=0, le=100, step=0.05, widget="slider"
    )
    rotation_deg: Coordinate = fld(
        0.0, "Turns the environment about the world's up axis (+Y).",
        unit="deg", step=1.0, widget="slider",
    )


class Scene(SceneModel):
    """A whole scene, as read from and written to scene JSON.

    Attributes
    ----------
    base_dir : pathlib.Path or None
        The folder of the file it was loaded from (relative paths resolve there).
    source : str or None
        Where it came from (file path or preset name), for messages.

    Notes
    -----
    Two scenes are equal when their content is equal; ``base_dir`` and
    ``source`` do not take part.
    """

    schema_version: Literal[1] = fld(1, "Version of the scene schema.")
    description: str = fld("", "One line about the look (shown in preset lists).",
                           max_length=500)
    image: Image = Field(default_factory=Image, description="Rendered image size and background.")
    camera: Camera = Field(default_factory=Camera, description="The camera.")
    lights: list[Light] = Field(
        default_factory=default_lights, description="Lights: directional, point or ambient."
    )
    objects: list[SceneObject] = Field(default_factory=list, description="The objects.")
    shading: Shading = Field(default_factory=Shading, description="Shading switches and AA.")
    environment: Environment = fld(
        default_factory=Environment, description="What crystals reflect.", feature="crystal"
    )

    _base_dir: Path | None = PrivateAttr(default=None)
    _source: str | None = PrivateAttr(default=None)

    @property
    def base_dir(self) -> Path | None:
        """The folder relative paths resolve against (None if not from a file)."""
        return self._base_dir

    @property
    def source(self) -> str | None:
        """The file or preset this scene came from, for messages."""
        return self._source

    def with_origin(self, base_dir: Path | str | None, source: str | None) -> Scene:
        """Set ``base_dir`` and ``source`` in place and return ``self``."""
        self._base_dir = Path(base_dir) if base_dir is not None else None
        self._source = source
        return self

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scene):
            return NotImplemented
        return self.__dict__ == other.__dict__

    __hash__ = None  # mutable

    def content_hash(self) -> str:
        """SHA-1 hex digest of the canonical JSON of this scene's content."""
        text = json.dumps(
            self.model_dump(mode="json"),
            sort_keys=True,
            separators=(",", ":"),
            ensure_ascii=True,
            allow_nan=False,
        )
        return hashlib.sha1(text.encode("ascii")).hexdigest()
