"""File references in scenes: a plain path, or ``{"path", "url", "sha256"}``.

Wherever a scene names a file (a mesh, a texture map, a background or an
environment image) it may give a backup URL, downloaded when the path is found
nowhere locally, and the SHA-256 of that download (see
:mod:`crystal_studio.resources`). Only http:// and https:// URLs validate.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import AfterValidator, BeforeValidator, Field, model_serializer, model_validator
from pydantic_core import PydanticCustomError

from ..resources.ref import sha256_problem, url_problem
from .base import SceneModel, fld

__all__ = ["FileRef", "FileRefField", "Sha256", "Url", "check_file_source", "drop_none_refs"]


def _url(value: str) -> str:
    problem = url_problem(value)
    if problem:
        raise PydanticCustomError("url", problem)
    return value


def _sha256(value: str) -> str:
    problem = sha256_problem(value)
    if problem:
        raise PydanticCustomError("sha256", problem)
    return value.lower()


#: An http:// or https:// URL.
Url = Annotated[
    str,
    AfterValidator(_url),
    Field(json_schema_extra={"format": "uri", "pattern": "^[Hh][Tt][Tt][Pp][Ss]?://"}),
]
#: A SHA-256 hex digest (64 hex digits; stored lower-case).
Sha256 = Annotated[str, AfterValidator(_sha256), Field(pattern="^[0-9a-fA-F]{64}$")]

URL_DESCRIPTION = ("Backup http(s) URL, downloaded into the user's cache when the path is "
                   "found nowhere locally.")
SHA256_DESCRIPTION = "SHA-256 (64 hex digits) the download must have."


def check_file_source(path, url, sha256, *, also_voronoi: bool = False, voronoi=None):
    """Model-level checks shared by every file reference: a path or a URL; sha256 needs a URL."""
    has_file = path is not None or url is not None
    if also_voronoi:
        if has_file == (voronoi is not None):
            raise PydanticCustomError(
                "texture_source", "expected exactly one of 'path' (or 'url') or 'voronoi'"
            )
    elif not has_file:
        raise PydanticCustomError("file_source", "expected a 'path' or a 'url' (or both)")
    if sha256 is not None and url is None:
        raise PydanticCustomError(
            "sha256_without_url", "expected a 'url' with 'sha256' (it is the download's checksum)",
            {"field": "url"},
        )


def drop_none_refs(data: Any) -> Any:
    """Leave out ``url`` / ``sha256`` (and ``path``) when they are null, as files were written."""
    if isinstance(data, dict):
        for key in ("url", "sha256", "path"):
            if key in data and data[key] is None:
                del data[key]
    return data


class FileRef(SceneModel):
    """A file: a local path, a backup URL, or both (and the URL's checksum).

    In JSON either a plain path string or this object; written back as the
    plain string when only ``path`` is set.
    """

    path: str | None = fld(
        None, "Local file; relative paths resolve against the scene's folder, the user's "
        "data folder, then the bundled resources.", min_length=1, widget="file",
    )
    url: Url | None = fld(None, URL_DESCRIPTION)
    sha256: Sha256 | None = fld(None, SHA256_DESCRIPTION)

    @model_validator(mode="after")
    def _source(self):
        check_file_source(self.path, self.url, self.sha256)
        return self

    @model_serializer(mode="wrap")
    def _compact(self, handler, info) -> Any:
        data = handler(self)
        if isinstance(data, dict) and self.url is None and self.sha256 is None:
            return data.get("path")
        return drop_none_refs(data)


def _file_input(value: Any) -> Any:
    if value is None or isinstance(value, (dict, FileRef)):
        return value
    if isinstance(value, str):
        if not value:
            raise PydanticCustomError("file_type", "expected a non-empty path")
        return {"path": value}
    if hasattr(value, "__fspath__"):
        return {"path": str(value)}
    raise PydanticCustomError(
        "file_type", "expected null, a path string or an object with 'path' and/or 'url'"
    )


#: An optional file: null, a path string, or a :class:`FileRef` object.
FileRefField = Annotated[
    FileRef | None,
    BeforeValidator(_file_input, json_schema_input_type=str | FileRef | None),
]
