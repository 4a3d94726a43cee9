"""Turn pydantic validation errors into one readable :class:`SceneError`.

A message names the JSON path (``objects[0].transform.rotate_deg``, with list
indices in brackets and union tags removed), what was expected and what was
found: ``camera.fov_y_deg: expected a number ≤ 179, found 200``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Sequence
from typing import Any

from pydantic import ValidationError

from ..errors import SceneError
from .lights import LIGHT_KINDS
from .objects import UNION_TAGS

__all__ = [
    "format_path",
    "data_path",
    "describe_error",
    "scene_error_from_errors",
    "scene_error_from_validation",
    "short_repr",
    "json_type_name",
]

#: Location parts pydantic adds for the member of a tagged union.
_TAGS = frozenset(LIGHT_KINDS) | UNION_TAGS
_FOUND_LIMIT = 60


_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def format_path(parts: Iterable[str | int]) -> str:
    """``("objects", 0, "mesh")`` -> ``"objects[0].mesh"``; a key that is not an
    identifier (a material named ``Material.001``) is written ``["Material.001"]``."""
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        elif not _IDENTIFIER.match(str(part)):
            out += "[" + json.dumps(str(part), ensure_ascii=False) + "]"
        else:
            out += f".{part}" if out else str(part)
    return out


def data_path(loc: Sequence[str | int], data: Any = None, *, keep_last: bool = False) -> list:
    """The path into the input data of a pydantic error location.

    Drops the tags pydantic inserts for tagged-union members (``directional``,
    ``primitive_mesh`` ...). A tag-like part is kept when the input really has
    such a key there (when ``data`` is given) or, with ``keep_last``, when it is
    the last part (an unknown key the user wrote).
    """
    out: list = []
    node = data
    for i, part in enumerate(loc):
        is_last = i == len(loc) - 1
        if isinstance(part, str) and part in _TAGS:
            real_key = isinstance(node, dict) and part in node
            if not real_key and not (keep_last and is_last and data is None):
                continue
        out.append(part)
        if isinstance(node, dict) and isinstance(part, str):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and -len(node) <= part < len(node):
            node = node[part]
        else:
            node = None
    return out


def short_repr(value: Any, limit: int = _FOUND_LIMIT) -> str:
    """``repr(value)`` cut to about ``limit`` characters."""
    try:
        text = repr(value)
    except ValueError:  # an int past Python's digit limit for str(), perhaps in a list
        if isinstance(value, int):
            return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
        return f"{json_type_name(value)} holding an integer of over 4300 digits"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def json_type_name(value: Any) -> str:
    """How JSON calls the type of ``value``: "an object", "a list", "null" ..."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


def _num(value: Any) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return str(value)


def _choices(expected: str) -> str:
    # pydantic writes "'a', 'b' or 'c'"; we write "'a', 'b', 'c'".
    head, sep, tail = expected.rpartition(" or ")
    return f"{head}, {tail}" if sep else expected


_SIMPLE = {
    "float_type": "expected a number",
    "float_parsing": "expected a number",
    "finite_number": "expected a finite number",
    "int_type": "expected an integer",
    "int_parsing": "expected an integer",
    "int_from_float": "expected an integer",
    "bool_type": "expected true or false",
    "bool_parsing": "expected true or false",
    "string_type": "expected a string",
    "string_too_short": "expected a non-empty string",
    "model_type": "expected an object",
    "model_attributes_type": "expected an object",
    "dict_type": "expected an object",
    "list_type": "expected a list",
    "tuple_type": "expected a list",
}


def describe_error(error: dict, data: Any = None) -> tuple[str, str]:
    """``(json_path, message)`` for one entry of ``ValidationError.errors()``.

    Parameters
    ----------
    error : dict
        One pydantic error (``type``, ``loc``, ``msg``, ``input``, ``ctx``).
    data : object, optional
        The input that was validated; used to tell union tags from keys.
    """
    kind = error["type"]
    ctx = error.get("ctx") or {}
    unknown_key = kind in ("extra_forbidden", "no_such_attribute")
    loc = data_path(error.get("loc", ()), data, keep_last=unknown_key)
    found: Any = error.get("input")
    show_found = True

    if kind in _SIMPLE:
        expected = _SIMPLE[kind]
    elif kind == "missing":
        expected, show_found = "required key missing", False
    elif kind == "greater_than_equal":
        expected = f"expected a number ≥ {_num(ctx.get('ge'))}"
    elif kind == "greater_than":
        expected = f"expected a number > {_num(ctx.get('gt'))}"
    elif kind == "less_than_equal":
        expected = f"expected a number ≤ {_num(ctx.get('le'))}"
    elif kind == "less_than":
        expected = f"expected a number < {_num(ctx.get('lt'))}"
    elif kind == "literal_error":
        choices = _choices(str(ctx.get("expected", "")))
        expected = f"expected one of {choices}" if "," in choices else f"expected {choices}"
    elif kind == "union_tag_invalid":
        key = str(ctx.get("discriminator", "")).strip("'")
        expected = f"expected {key} one of {_choices(str(ctx.get('expected_tags', '')))}"
        found = ctx.get("tag")
    elif kind == "union_tag_not_found":
        expected = f"expected a key {ctx.get('discriminator')}"
    elif kind == "too_short":
        expected = f"expected at least {ctx.get('min_length')} items"
    elif kind == "too_long":
        expected = f"expected at most {ctx.get('max_length')} items"
    elif unknown_key:
        expected = f"unknown key {short_repr(loc[-1]) if loc else ''}".rstrip()
        show_found = False
    else:
        expected = str(error.get("msg", kind))
        if expected.startswith("Value error, "):
            expected = expected[len("Value error, ") :]
        if "field" in ctx:  # a model-level check that points at one of its fields
            loc = [*loc, ctx["field"]]
            show_found = "found" in ctx
        found = ctx.get("found", found)

    message = f"{expected}, found {short_repr(found)}" if show_found else expected
    if kind in _BOUND_KINDS:
        span = _range_text(error.get("loc", ()))
        if span:
            message += f" (allowed range {span})"
    return format_path(loc), message


_BOUND_KINDS = frozenset({"greater_than_equal", "greater_than", "less_than_equal", "less_than"})


def _models_in(tp: Any) -> list:
    """The scene model classes inside an annotation (through Annotated, unions, lists)."""
    import typing

    from pydantic import BaseModel

    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    out = []
    for arg in typing.get_args(tp):
        out.extend(_models_in(arg))
    return out


def _range_text(loc: Sequence[str | int]) -> str | None:
    """``"1…179"`` (or ``"> 0 … 1"``) for the field at a raw pydantic location, if bounded."""
    import annotated_types as at

    from .model import Scene

    candidates: list = [Scene]
    field = None
    for part in loc:
        if isinstance(part, int):
            continue
        owner = next((m for m in candidates if part in m.model_fields), None)
        if owner is None:
            if part in _TAGS:
                continue  # a union member's tag: the next key is looked up in every member
            return None
        field = owner.model_fields[part]
        candidates = _models_in(field.annotation)
    if field is None or not isinstance(loc[-1], str):
        return None  # a list or vector item: its bounds are the item type's
    lo = hi = None
    lo_open = hi_open = False
    for meta in field.metadata:
        if isinstance(meta, at.Ge):
            lo = meta.ge
        elif isinstance(meta, at.Gt):
            lo, lo_open = meta.gt, True
        elif isinstance(meta, at.Le):
            hi = meta.le
        elif isinstance(meta, at.Lt):
            hi, hi_open = meta.lt, True
    if lo is None or hi is None:
        return None
    left = f"> {_num(lo)} " if lo_open else f"{_num(lo)}"
    right = f" < {_num(hi)}" if hi_open else f"{_num(hi)}"
    return f"{left}…{right}"


def scene_error_from_errors(
    errors: Sequence[dict], data: Any = None, *, source: str | None = None
) -> SceneError:
    """One :class:`SceneError` for the first error, counting the rest."""
    path, message = describe_error(errors[0], data)
    if len(errors) > 1:
        message += f" (and {len(errors) - 1} more)"
    return SceneError(message, source=source, location=path or None)


def scene_error_from_validation(
    exc: ValidationError, data: Any = None, *, source: str | None = None
) -> SceneError:
    """One :class:`SceneError` from a pydantic ``ValidationError``."""
    return scene_error_from_errors(exc.errors(include_url=False), data, source=source)
