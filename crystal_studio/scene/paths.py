"""Address scene values by JSON path: ``objects[0].material.shininess``.

Used for parameter sweeps and scripted edits; every change goes through full
validation and yields a new scene.
"""

from __future__ import annotations

import json
import re
from typing import Any

from pydantic import BaseModel

from ..errors import SceneError
from .errors_format import format_path, json_type_name
from .io import validate_scene_data
from .model import Scene

__all__ = ["parse_path", "set_by_path"]

_TOKEN = re.compile(r'([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]|(\.)|\[("(?:[^"\\]|\\.)*")\]')


def parse_path(path: str) -> list[str | int]:
    """``"objects[0].mesh.path"`` -> ``["objects", 0, "mesh", "path"]``.

    A key that is not an identifier is written as a JSON string in brackets:
    ``objects[0].materials["Material.001"].shininess``.

    Raises
    ------
    SceneError
        If ``path`` is not of the form ``key``, ``key[index]``, ``a.b`` ...
    """
    parts: list[str | int] = []
    pos = 0
    expect_key = True  # at the start and after a dot
    while pos < len(path):
        match = _TOKEN.match(path, pos)
        if match is None:
            break
        key, index, dot, quoted = match.groups()
        if quoted is not None:
            if expect_key and parts:
                break
            parts.append(json.loads(quoted))
            expect_key = False
        elif key is not None:
            if not expect_key:
                break
            parts.append(key)
            expect_key = False
        elif index is not None:
            if expect_key and parts:
                break
            parts.append(int(index))
            expect_key = False
        elif dot is not None:
            if expect_key:
                break
            expect_key = True
        pos = match.end()
    if pos != len(path) or expect_key:
        raise SceneError(
            f"invalid path {path!r}: expected keys joined by '.' with [index] for lists "
            '(["key"] for other keys)',
            location=path or None,
        )
    return parts


def _plain(value: Any) -> Any:
    """JSON-like data for ``value`` (models dumped, tuples made lists)."""
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json", context={"expand_textures": True})
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def set_by_path(scene: Scene, path: str, value: Any) -> Scene:
    """A new validated scene with the value at ``path`` replaced.

    Parameters
    ----------
    scene : Scene
        Left unchanged.
    path : str
        A JSON path such as ``"objects[0].material.shininess"`` or
        ``"camera.position[2]"``. Texture maps can be addressed in their object
        form (``"objects[0].material.texture.scale"``) even when given as a path.
    value : object
        The new value (JSON-like data, or a scene sub-model).

    Returns
    -------
    Scene
        With the same ``base_dir`` and ``source``.

    Raises
    ------
    SceneError
        The path does not exist (an unknown key is an error here, not a
        warning) or the new value does not validate.
    """
    parts = parse_path(path)
    data = scene.model_dump(mode="json", context={"expand_textures": True})
    node: Any = data
    for i, part in enumerate(parts):
        is_last = i == len(parts) - 1
        here = format_path(parts[: i + 1])
        if isinstance(part, int):
            if not isinstance(node, list):
                raise SceneError(
                    f"cannot index {json_type_name(node)} with [{part}]",
                    source=scene.source,
                    location=format_path(parts[:i]) or None,
                )
            if part >= len(node):
                raise SceneError(
                    f"index out of range: the list has {len(node)} items",
                    source=scene.source,
                    location=here,
                )
        elif not isinstance(node, dict):
            raise SceneError(
                f"cannot look up key {part!r} in {json_type_name(node)}",
                source=scene.source,
                location=format_path(parts[:i]) or None,
            )
        elif part not in node and not is_last:
            if parts[i - 1] != "materials":
                raise SceneError(f"unknown key {part!r}", source=scene.source, location=here)
            node[part] = {}  # the first change to a file material: a new patch
        if is_last:
            node[part] = _plain(value)
        else:
            if node[part] is None and isinstance(node, dict):
                node[part] = {}  # a field of an omitted model (a material): its defaults
            node = node[part]
    new = validate_scene_data(data, source=scene.source, unknown="error")
    return new.with_origin(scene.base_dir, scene.source)
