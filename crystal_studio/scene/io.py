"""Read, validate and write scene JSON.

Loading goes file -> JSON -> :func:`~crystal_studio.scene.migrate.migrate` ->
validation. Bad input raises one :class:`~crystal_studio.errors.SceneError`
naming the file, the JSON path and what was expected; unknown keys are not
errors: each gives a :class:`~crystal_studio.errors.SceneWarning` and is dropped.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any, Literal

from pydantic import ValidationError

from ..atomic import atomic_write_text
from ..errors import SceneError, SceneWarning, os_reason
from ..jsonio import load_json
from .errors_format import data_path, format_path, json_type_name, scene_error_from_errors
from .migrate import migrate
from .model import Scene

__all__ = ["load_scene", "save_scene", "scene_to_dict", "scene_json_schema", "validate_scene_data"]

JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"


def load_scene(
    source: str | os.PathLike | dict | Scene,
    *,
    name_hint: str | None = None,
    base_dir: str | os.PathLike | None = None,
) -> Scene:
    """Load and validate a scene.

    Parameters
    ----------
    source : str, path-like, dict or Scene
        A scene JSON file, or the already-parsed JSON object. A Scene is
        returned as is.
    name_hint : str, optional
        What to call a dict source in messages (for example a preset name).
    base_dir : path-like, optional
        For a dict source, the folder its relative paths resolve against.
        For a file it is always the file's folder.

    Returns
    -------
    Scene
        With ``scene.base_dir`` and ``scene.source`` set.

    Raises
    ------
    SceneError
        The file cannot be read, is not valid JSON, is not an object, has an
        unsupported ``schema_version`` or does not validate.

    Warns
    -----
    SceneWarning
        Once per unknown key, naming its JSON path; the key is ignored.
    """
    if isinstance(source, Scene):
        return source
    if isinstance(source, dict):
        label = name_hint
        data = source
        folder = Path(base_dir) if base_dir is not None else None
    elif isinstance(source, (str, os.PathLike)):
        path = Path(source)
        label = os.fspath(source)
        data = _read_json(path)
        folder = path.resolve().parent
    else:
        raise SceneError(
            f"expected a scene file path or a JSON object, found {json_type_name(source)}",
            source=name_hint,
        )
    data = migrate(data, source=label)
    scene = validate_scene_data(data, source=label)
    return scene.with_origin(folder, name_hint or label)


def _read_json(path: Path) -> Any:
    # Regular files only, size-capped, depth / digit / range bounded: see crystal_studio.jsonio.
    return load_json(path, source=path, error=SceneError, what="scene")


def validate_scene_data(
    data: dict,
    *,
    source: str | None = None,
    unknown: Literal["warn", "error"] = "warn",
) -> Scene:
    """Validate a current-version scene dict.

    Parameters
    ----------
    data : dict
        Scene JSON at :data:`CURRENT_SCHEMA_VERSION` (see ``migrate``). With
        ``unknown="warn"`` unknown keys are deleted from it in place.
    source : str, optional
        The file or preset name, for messages.
    unknown : {"warn", "error"}
        Whether an unknown key warns and is dropped, or is an error.

    Returns
    -------
    Scene
        ``base_dir`` and ``source`` are not set.
    """
    for _ in range(64):  # each pass drops at least one unknown key
        try:
            return Scene.model_validate(data)
        except ValidationError as exc:
            errors = exc.errors(include_url=False)
        extras = [e for e in errors if e["type"] == "extra_forbidden"]
        if unknown == "error" or not extras:
            raise scene_error_from_errors(errors, data, source=source)
        for error in extras:
            _drop_unknown(data, data_path(error["loc"], data, keep_last=True), source)
    raise scene_error_from_errors(errors, data, source=source)  # pragma: no cover


def _drop_unknown(data: Any, path: list, source: str | None) -> None:
    parent = data
    for part in path[:-1]:
        parent = parent[part]
    key = path[-1]
    where = f"{source}: " if source else ""
    warnings.warn(
        f"{where}{format_path(path)}: unknown key {key!r} ignored", SceneWarning, stacklevel=4
    )
    del parent[key]


def scene_to_dict(scene: Scene) -> dict:
    """The scene as plain JSON data, every key present (tuples become lists).

    Texture maps whose only non-default field is ``path`` are written as the
    plain path string.
    """
    return scene.model_dump(mode="json")


def save_scene(scene: Scene, path: str | os.PathLike) -> Path:
    """Write ``scene`` to ``path`` as pretty JSON, atomically.

    A failed save leaves any existing file untouched.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    SceneError
        The file cannot be written.
    """
    text = json.dumps(scene_to_dict(scene), indent=2, ensure_ascii=False, allow_nan=False) + "\n"
    target = Path(path)
    try:
        atomic_write_text(target, text)
    except (OSError, ValueError) as exc:
        raise SceneError(f"cannot save: {os_reason(exc)}", source=target) from exc
    return target


def scene_json_schema() -> dict:
    """The JSON Schema of scene files (what ``crystal-studio schema`` prints).

    Unknown keys are marked as not allowed; the loader warns about and ignores
    them rather than failing.
    """
    schema = Scene.model_json_schema()
    schema.pop("title", None)
    return {
        "$schema": JSON_SCHEMA_DIALECT,
        "title": "Crystal Studio scene",
        "description": "A Crystal Studio scene file (schema_version 1).",
        **schema,
    }
