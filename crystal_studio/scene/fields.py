"""Describe model fields for generated UI controls (docks, tooltips)."""

from __future__ import annotations

import types
import typing
from typing import Any, Literal

import annotated_types as at
from pydantic import BaseModel
from pydantic_core import PydanticUndefined

__all__ = ["field_info"]


def _strip_annotated(tp: Any) -> Any:
    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def _union_args(tp: Any) -> tuple:
    tp = _strip_annotated(tp)
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return tuple(_strip_annotated(a) for a in typing.get_args(tp))
    return (tp,)


def _type_name(tp: Any) -> str:
    tp = _strip_annotated(tp)
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "choice"
    if origin in (typing.Union, types.UnionType):
        return " | ".join(_type_name(a) for a in typing.get_args(tp))
    if origin is tuple:
        return f"vector{len(typing.get_args(tp))}"
    if origin is list:
        args = typing.get_args(tp)
        return f"list[{_type_name(args[0])}]" if args else "list"
    if tp is type(None):
        return "null"
    return getattr(tp, "__name__", str(tp))


def _model_class(tp: Any) -> type[BaseModel] | None:
    tp = _strip_annotated(tp)
    if typing.get_origin(tp) is list:
        tp = _strip_annotated(typing.get_args(tp)[0])
    members = [a for a in _union_args(tp) if a is not type(None)]
    if len(members) == 1 and isinstance(members[0], type) and issubclass(members[0], BaseModel):
        return members[0]
    return None


def _default(field: Any) -> Any:
    value = field.get_default(call_default_factory=True)
    if value is PydanticUndefined:
        return None
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    if isinstance(value, list):
        return [v.model_dump(mode="json") if isinstance(v, BaseModel) else v for v in value]
    return value


def field_info(model_cls: type[BaseModel]) -> list[dict]:
    """One dict per field of ``model_cls``, in declaration order.

    Parameters
    ----------
    model_cls : type
        A scene model class such as ``Camera`` or ``Material``.

    Returns
    -------
    list of dict
        Keys: ``name``, ``type`` (``"float"``, ``"int"``, ``"bool"``, ``"str"``,
        ``"choice"``, ``"vector3"``, a model name ...), ``default`` (JSON-like),
        ``required``, ``ge``, ``gt``, ``le``, ``lt`` (None when unbounded),
        ``unit``, ``step``, ``widget``, ``feature`` (the shading switch the field is a
        parameter of; None when not set), ``description``,
        ``choices`` (tuple for Literal fields, else None) and ``model`` (the
        sub-model class for nested models and lists of them, else None).
    """
    out = []
    for name, field in model_cls.model_fields.items():
        bounds: dict[str, Any] = {"ge": None, "gt": None, "le": None, "lt": None}
        for meta in field.metadata:
            for key, cls in (("ge", at.Ge), ("gt", at.Gt), ("le", at.Le), ("lt", at.Lt)):
                if isinstance(meta, cls):
                    bounds[key] = getattr(meta, key)
        extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
        choices = None
        for arg in _union_args(field.annotation):
            if typing.get_origin(arg) is Literal:
                choices = tuple(typing.get_args(arg))
        out.append(
            {
                "name": name,
                "type": _type_name(field.annotation),
                "default": _default(field),
                "required": field.is_required(),
                **bounds,
                "unit": extra.get("unit"),
                "step": extra.get("step"),
                "widget": extra.get("widget") or ("choice" if choices else None),
                "feature": extra.get("feature"),
                "description": field.description or "",
                "choices": choices,
                "model": _model_class(field.annotation),
            }
        )
    return out
