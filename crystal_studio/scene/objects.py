"""Scene objects: a mesh (primitive or file), a transform and a material."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    field_serializer,
    model_serializer,
    model_validator,
)
from pydantic_core import PydanticCustomError

from ..mesh.primitives import PRIMITIVE_NAMES
from .base import Flag, Number, PositiveScale, PositiveVec3, SceneModel, Vec3, fld
from .material import Material
from .resource import (
    SHA256_DESCRIPTION,
    URL_DESCRIPTION,
    Sha256,
    Url,
    check_file_source,
    drop_none_refs,
)

__all__ = [
    "PRIMITIVES",
    "PrimitiveMesh",
    "FileMesh",
    "MeshSpec",
    "Transform",
    "SceneObject",
    "UNION_TAGS",
]

#: The procedural meshes a scene can name: the mesh registry's (see DESIGN.md for sizes).
PRIMITIVES = PRIMITIVE_NAMES

#: Internal tags of the callable-discriminated unions below; they appear in
#: pydantic's error locations and are removed from the JSON paths we report.
UNION_TAGS = frozenset({"primitive_mesh", "file_mesh", "uniform", "per_axis"})


class PrimitiveMesh(SceneModel):
    """A procedural mesh; its parameters sit beside its name.

    Example: ``{"primitive": "uv_sphere", "segments": 64, "rings": 32}``. The
    parameters are checked by the mesh builder, not here.
    """

    model_config = ConfigDict(
        extra="allow",
        json_schema_extra={"not": {"anyOf": [{"required": ["path"]}, {"required": ["url"]}]}},
    )

    primitive: Literal[PRIMITIVES] = fld(  # type: ignore[valid-type]
        ..., "Which procedural mesh (unit-sized, centred at the origin)."
    )

    @property
    def params(self) -> dict[str, Any]:
        """The parameters given beside ``primitive`` (a copy)."""
        return dict(self.model_extra or {})


class FileMesh(SceneModel):
    """A mesh read from a file (OBJ, PLY, STL or mesh JSON): a path, a backup URL or both."""

    model_config = ConfigDict(
        json_schema_extra={"anyOf": [{"required": ["path"]}, {"required": ["url"]}]}
    )

    path: str | None = fld(
        None,
        "Mesh file; relative paths resolve against the scene's folder.",
        min_length=1,
        widget="file",
    )
    url: Url | None = fld(None, URL_DESCRIPTION)
    sha256: Sha256 | None = fld(None, SHA256_DESCRIPTION)
    smooth_angle_deg: Number | None = fld(
        None,
        "Compute the normals again, smooth where faces meet at less than this angle and "
        "creased elsewhere (OBJ smoothing groups still apply). Null: the file's normals; "
        "a file without any gets them creased at 60 degrees (or by its smoothing groups).",
        ge=0, le=180, step=1.0, unit="deg",
    )

    @model_validator(mode="after")
    def _source(self):
        check_file_source(self.path, self.url, self.sha256)
        return self

    @model_serializer(mode="wrap")
    def _compact(self, handler, info) -> Any:
        data = drop_none_refs(handler(self))
        if isinstance(data, dict) and data.get("smooth_angle_deg", 0) is None:
            del data["smooth_angle_deg"]
        return data


def _mesh_input(value: Any) -> Any:
    if isinstance(value, dict):
        has_primitive = "primitive" in value
        has_file = "path" in value or "url" in value
        if has_primitive and has_file:
            raise PydanticCustomError(
                "mesh_both", "expected exactly one of 'primitive' or 'path'/'url', not both"
            )
        if not (has_primitive or has_file):
            raise PydanticCustomError(
                "mesh_neither", "expected exactly one of 'primitive' or 'path'/'url'"
            )
    elif not isinstance(value, (PrimitiveMesh, FileMesh)):
        raise PydanticCustomError(
            "mesh_type", "expected an object with a 'primitive', or a 'path' and/or 'url'"
        )
    return value


def _mesh_tag(value: Any) -> str | None:
    if isinstance(value, PrimitiveMesh) or (isinstance(value, dict) and "primitive" in value):
        return "primitive_mesh"
    if isinstance(value, FileMesh) or (
        isinstance(value, dict) and ("path" in value or "url" in value)
    ):
        return "file_mesh"
    return None


#: ``{"primitive": name, ...params}`` or ``{"path": file, "url": ..., "sha256": ...}``.
MeshSpec = Annotated[
    Annotated[PrimitiveMesh, Tag("primitive_mesh")] | Annotated[FileMesh, Tag("file_mesh")],
    Discriminator(_mesh_tag),
    BeforeValidator(_mesh_input),
]


def _scale_tag(value: Any) -> str | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return "uniform"
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        return "per_axis"
    return None


#: A uniform scale (a number in 1e-6…1e6) or a per-axis one (3 of them).
Scale = Annotated[
    Annotated[PositiveScale, Tag("uniform")] | Annotated[PositiveVec3, Tag("per_axis")],
    Discriminator(
        _scale_tag,
        custom_error_type="scale_type",
        custom_error_message="expected a number > 0 or a list of 3 numbers > 0",
    ),
]


class Transform(SceneModel):
    """Object placement; the model matrix is T·R·S."""

    translate: Vec3 = fld((0.0, 0.0, 0.0), "World-space translation.", unit="world", step=0.1)
    rotate_deg: Vec3 = fld(
        (0.0, 0.0, 0.0), "Rotation in degrees about X, then Y, then Z.", unit="deg", step=1.0
    )
    scale: Scale = fld(
        1.0, "Uniform scale (a number) or per-axis scale (3 numbers).", step=0.1, widget="scale"
    )

    @property
    def scale_xyz(self) -> tuple[float, float, float]:
        """The scale as three per-axis factors."""
        s = self.scale
        return (float(s),) * 3 if isinstance(s, (int, float)) else tuple(float(v) for v in s)


class SceneObject(SceneModel):
    """One mesh instance in the scene."""

    name: str = fld("object", "Name shown in the studio.", min_length=1)
    mesh: MeshSpec = fld(
        default_factory=lambda: PrimitiveMesh(primitive="uv_sphere"),
        description="A primitive (with its parameters) or a mesh file.",
    )
    transform: Transform = Field(default_factory=Transform, description="Placement in the world.")
    material: Material | None = Field(
        None,
        description="Surface appearance of the whole object. Omitted (or null): the mesh "
        "file's own materials, one per face (MTL, glTF); a primitive, or a file without "
        "materials, has the default material. Given: it replaces the file's materials "
        "(their texture maps still apply where this names none).",
    )
    materials: dict[str, Material] = Field(
        default_factory=dict,
        description="Changes to the mesh file's materials, by name: each entry holds only "
        "the fields it changes (e.g. {\"red\": {\"shininess\": 80}}) and applies over the "
        "file's material of that name (or over 'material' when that is given).",
    )
    tangents: Literal["auto", "file", "seed", "per_fragment", "mikktspace"] = fld(
        "auto", "How tangent frames are computed for normal mapping: 'file' uses the "
        "tangents the mesh file stores (glTF TANGENT, mesh JSON); 'auto' uses them when "
        "the file has them, else MikkTSpace.",
        feature="normal_mapping",
    )
    visible: Flag = fld(True, "Render this object.")

    @field_serializer("materials")
    def _partial(self, value: dict[str, Material], info) -> dict[str, Any]:
        # Each entry is a patch: only the fields it sets are written, so a file's
        # Kd or maps are not overwritten by defaults when the scene is saved again.
        return {name: m.model_dump(mode=info.mode, exclude_unset=True, context=info.context)
                for name, m in value.items()}

    def material_patch(self, name: str) -> dict[str, Any]:
        """The fields ``materials[name]`` sets, as JSON data ({} when there is none)."""
        m = self.materials.get(name)
        return {} if m is None else m.model_dump(mode="json", exclude_unset=True,
                                                 context={"expand_textures": True})
