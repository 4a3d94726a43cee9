"""Readable names for scene edits: field titles, short values and undo labels.

An edit is a JSON path with an old and a new value. :func:`edit_label` names it the
way the studio's docks do, from the scene schema's field names (``field_title``
gives the same text as a dock's row label), and shows both values briefly:

>>> from crystal_studio.scene import load_scene                   # doctest: +SKIP
>>> edit_label(scene, "objects[0].material.shininess", 40.0, 35.0)  # doctest: +SKIP
'Shininess 40 → 35'
>>> edit_label(scene, "shading.shadows", True, False)             # doctest: +SKIP
'Shadows on → off'

A whole sub-model or list set at once (a drag of the camera, a file material's
patch, a light added) is named by what differs inside it.
"""

from __future__ import annotations

import functools
import math
from pathlib import PurePath, PureWindowsPath
from typing import Any

from pydantic import BaseModel

from .scene import Material, Scene, field_info, parse_path

__all__ = ["edit_label", "field_title", "format_value", "path_title", "same_value"]

#: Words written differently in a title (acronyms, British spelling as in the docs).
_SPECIAL = {"fov": "FOV", "aa": "AA", "uv": "UV", "xtoon": "X-Toon", "ior": "IOR",
            "pcf": "PCF", "color": "colour", "hdri": "HDRI", "exr": "EXR"}
#: Path parts that say nothing a user needs in a title (``objects[0].material.x`` is x).
_SILENT = {"material", "materials", "shading", "transform"}
_AXES = "XYZW"
_MAX_LABEL = 90
_MISSING = object()


def field_title(name: str) -> str:
    """A field name as a row label: ``fov_y_deg`` → ``FOV y``; ``base_color`` → ``Base colour``.

    Parameters
    ----------
    name : str
        The field's name in the scene schema.

    Returns
    -------
    str
        The words, first letter upper case (acronyms kept).
    """
    words = name.replace("_deg", "").split("_")
    text = " ".join(_SPECIAL.get(w, w) for w in words if w)
    return text[:1].upper() + text[1:]


@functools.cache
def _fields(cls: type) -> dict[str, dict]:
    return {fi["name"]: fi for fi in field_info(cls)}


def _number(x: float) -> str:
    """Brief: 40, 0.35, 2048, 1.5e+06 (never 0.35000000149)."""
    if not math.isfinite(x):
        return str(x)
    if x == int(x) and abs(x) < 1e9:
        return str(int(x))
    if abs(x) >= 1e4:
        return f"{x:.6g}"
    return f"{x:.4g}"


def _srgb(c: float) -> float:
    return 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055


def _file_name(text: str) -> str:
    if "/" in text or "\\" in text:
        return PureWindowsPath(text).name if "\\" in text else PurePath(text).name
    return text


def format_value(value: Any, info: dict | None = None) -> str:
    """A value as a short text, as the field's editor shows it.

    Parameters
    ----------
    value : Any
        JSON-like value (numbers, bools, strings, lists, dicts, None).
    info : dict, optional
        The field's :func:`~crystal_studio.scene.field_info` entry: a colour
        (``widget="color"``) is shown as its sRGB hex code (the swatch's colour), an
        angle with ``°``, a choice with spaces for underscores, a file by its name.

    Returns
    -------
    str
    """
    info = info or {}
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, (int, float)):
        text = _number(float(value)) if isinstance(value, float) else str(value)
        return text + ("°" if info.get("unit") == "deg" else "")
    if isinstance(value, str):
        if info.get("choices"):
            return value.replace("_", " ")
        text = _file_name(value)
        return text if len(text) <= 40 else text[:39] + "…"
    if isinstance(value, (list, tuple)):
        if (info.get("widget") == "color" and len(value) == 3
                and all(isinstance(c, (int, float)) and 0 <= c <= 1 for c in value)):
            return "#" + "".join(f"{round(_srgb(float(c)) * 255):02x}" for c in value)
        if all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in value):
            return "(" + ", ".join(format_value(c, info) for c in value) + ")"
        return f"{len(value)} items"
    if isinstance(value, dict):
        if value.get("path"):  # a texture map or a file reference
            return _file_name(str(value["path"]))
        if value.get("voronoi") is not None:
            return "Voronoi"
        if value.get("url"):
            return _file_name(str(value["url"]))
        if "primitive" in value:
            return str(value["primitive"]).replace("_", " ")
        return "{…}"
    return str(value)


def _join(pieces: list[str]) -> str:
    """Title pieces as one phrase: the first capitalised, later ones lower case unless an
    acronym or a single letter (``Crystal`` + ``IOR``; ``Light 0`` + ``direction``)."""
    out = []
    for k, p in enumerate(pieces):
        if k and len(p) > 1 and p[1:2].islower():
            p = p[:1].lower() + p[1:]
        out.append(p)
    text = " ".join(out)
    return text[:1].upper() + text[1:]


def _walk(scene: Any, parts: list) -> tuple[list[str], dict | None]:
    """The title pieces of a parsed path in ``scene`` and the field info of its leaf."""
    pieces: list[str] = []
    node: Any = scene
    cls: type | None = type(scene) if isinstance(scene, BaseModel) else None
    info: dict | None = None
    prev: str | None = None
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        if isinstance(part, int):
            child = None
            try:
                child = node[part]
            except (TypeError, IndexError, KeyError):
                pass
            if prev == "lights":
                kind = getattr(child, "kind", None) or (
                    child.get("kind") if isinstance(child, dict) else None)
                pieces = [f"Light {part}"] if kind is None or not last else [
                    f"Light {part} ({kind})"]
            elif prev == "objects":
                count = len(node) if isinstance(node, (list, tuple)) else 0
                name = getattr(child, "name", None) or (
                    child.get("name") if isinstance(child, dict) else None)
                pieces = [f"“{name}”"] if name and (count > 1 or last) else []
            elif info is not None and str(info.get("type", "")).startswith("vector"):
                pieces.append(_AXES[part] if part < len(_AXES) else str(part))
            else:
                pieces.append(str(part))
            node = child
            cls = type(child) if isinstance(child, BaseModel) else (
                info.get("model") if info else None)
            continue
        if cls is not None and part in _fields(cls):  # a field of the schema
            info = _fields(cls)[part]
            if part == "enabled" and pieces:
                pass  # "Crystal on → off", not "Crystal enabled on → off"
            elif not (part in _SILENT and not last):
                pieces.append(field_title(part))
            child = getattr(node, part, None) if isinstance(node, BaseModel) else (
                node.get(part) if isinstance(node, dict) else None)
            node = child
            cls = type(child) if isinstance(child, BaseModel) else info.get("model")
        elif prev == "materials":  # a mesh file's material, by name
            pieces.append(f"“{part}”")
            info = None
            node = node.get(part) if isinstance(node, dict) else None
            cls = Material
        else:  # off the schema (a mesh spec's parameters): the key's own words
            pieces.append(field_title(str(part)))
            info = None
            node = node.get(part) if isinstance(node, dict) else None
            cls = None
        prev = part
    return pieces, info


def path_title(scene: Any, path: str) -> str:
    """The title of the field at ``path``: ``Shininess``, ``Light 0 direction``,
    ``Shadow map resolution``, ``Rotate Y``.

    Parameters
    ----------
    scene : Scene or None
        The scene the path is read in (object names, light kinds); None for the
        schema's words only.
    path : str
        A JSON path such as ``objects[0].material.shininess``.
    """
    pieces, _ = _walk(scene if scene is not None else Scene(), parse_path(path))
    return _join(pieces) if pieces else path


def same_value(a: Any, b: Any) -> bool:
    """Whether two JSON-like values are equal (lists and tuples alike; floats to 1e-9)."""
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b if isinstance(a, bool) and isinstance(b, bool) else False
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same_value(a[k], b[k]) for k in a)
    return a == b


def _is_vector(v: Any) -> bool:
    return isinstance(v, (list, tuple)) and all(
        isinstance(c, (int, float)) and not isinstance(c, bool) for c in v)


def _changes(old: Any, new: Any, at: list) -> list[tuple[list, Any, Any]]:
    """The leaves that differ between two JSON-like values: ``(parts, old, new)``."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in list(old) + [k for k in new if k not in old]:
            a, b = old.get(key, _MISSING), new.get(key, _MISSING)
            if a is _MISSING and isinstance(b, dict) and b:  # a new patch: its leaves
                out.extend(_changes({k: _MISSING for k in b}, b, at + [key]))
            elif b is _MISSING and isinstance(a, dict) and a:
                out.extend(_changes(a, {k: _MISSING for k in a}, at + [key]))
            elif a is _MISSING or b is _MISSING:
                if not (a is _MISSING and b is _MISSING):
                    out.append((at + [key], a, b))
            else:
                out.extend(_changes(a, b, at + [key]))
        return out
    if (isinstance(old, (list, tuple)) and isinstance(new, (list, tuple))
            and len(old) == len(new) and not (_is_vector(old) and _is_vector(new))):
        out = []
        for k, (a, b) in enumerate(zip(old, new, strict=True)):
            out.extend(_changes(a, b, at + [k]))
        return out
    return [] if same_value(old, new) else [(at, old, new)]


def _path_text(parts: list) -> str:
    import json

    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        elif p.isidentifier():
            out += f".{p}" if out else p
        else:
            out += f"[{json.dumps(p, ensure_ascii=False)}]"
    return out


def _added_or_removed(scene: Any, parts: list, old: list, new: list) -> str:
    """"Add point light", "Remove object “floor”": a list one item longer or shorter."""
    longer, shorter, verb = (new, old, "Add") if len(new) > len(old) else (old, new, "Remove")
    k = next((i for i, (a, b) in enumerate(zip(shorter, longer, strict=False))
              if not same_value(a, b)), len(shorter))
    item = longer[k] if k < len(longer) else None
    what = field_title(str(parts[-1])) if parts and isinstance(parts[-1], str) else "item"
    what = what[:-1] if what.endswith("s") else what
    what = what[:1].lower() + what[1:]
    if isinstance(item, dict) and item.get("kind"):
        return f"{verb} {item['kind']} {what}"
    if isinstance(item, dict) and item.get("name"):
        return f"{verb} {what} “{item['name']}”"
    return f"{verb} {what}"


def _shorten(text: str) -> str:
    return text if len(text) <= _MAX_LABEL else text[:_MAX_LABEL - 1] + "…"


def edit_label(scene: Any, path: str, old: Any, new: Any) -> str:
    """The undo label of one edit: ``Shininess 40 → 35``, ``Base colour #c03a2b →
    #ffffff``, ``Shadows on → off``, ``Light 0 direction (0, -1, 0) → (0.3, -1, 0)``.

    Parameters
    ----------
    scene : Scene or None
        The scene the edit applies to (for object names and light kinds).
    path : str
        The JSON path that was set.
    old, new : Any
        The JSON values before and after. A sub-model or list set whole is named by
        its one changed field, by the fields that changed, or as an item added or
        removed.

    Returns
    -------
    str
        At most 90 characters.
    """
    scene = scene if scene is not None else Scene()
    try:
        parts = parse_path(path)
    except Exception:  # noqa: BLE001 - a label must never fail an edit
        return _shorten(f"Set {path}")
    changes = _changes(old, new, [])
    if (isinstance(old, (list, tuple)) and isinstance(new, (list, tuple))
            and len(old) != len(new) and not (_is_vector(old) and _is_vector(new))):
        return _shorten(_added_or_removed(scene, parts, list(old), list(new)))
    if len(changes) == 1 and changes[0][0]:  # one field inside what was set
        sub, old, new = changes[0]
        parts = parts + sub
        if isinstance(old, list) and isinstance(new, list) and len(old) != len(new):
            return _shorten(_added_or_removed(scene, parts, old, new))
    pieces, info = _walk(scene, parts)
    title = _join(pieces) if pieces else _path_text(parts)
    if len(changes) > 1:
        names = []
        for sub, _a, _b in changes:
            p, _ = _walk(scene, parts + sub[:1])
            name = p[-1] if p else _path_text(sub[:1])
            if name not in names:
                names.append(name)
        if len(names) == 1:
            names = []
            for sub, _a, _b in changes:
                p, _ = _walk(scene, parts + sub[:2])
                if p and p[-1] not in names:
                    names.append(p[-1])
        shown = ", ".join(_join([n]).lower() if n[1:2].islower() else n for n in names[:3])
        more = "…" if len(names) > 3 else ""
        return _shorten(f"{title}: {shown}{more}")
    if old is _MISSING:  # a patch entry added: there was no value of its own before
        return _shorten(f"{title} set to {format_value(new, info)}")
    if new is _MISSING:
        return _shorten(f"{title} {format_value(old, info)} unset")
    return _shorten(f"{title} {format_value(old, info)} → {format_value(new, info)}")
