"""Building blocks of the scene model: the base class, number and vector types.

Every model forbids unknown keys (the loader turns them into warnings and drops
them, see :mod:`crystal_studio.scene.io`), rejects NaN and infinity, and
validates plain attribute assignment, so the studio can edit a scene with
``scene.camera.fov_y_deg = 30`` and still never hold an invalid one.
"""

from __future__ import annotations

import math
from contextvars import ContextVar
from typing import Annotated, Any

from annotated_types import Ge, Gt
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    Strict,
    model_validator,
)
from pydantic import ValidationError as _ValidationError
from pydantic.types import AllowInfNan
from pydantic_core import PydanticCustomError

__all__ = [
    "SceneModel",
    "Number",
    "Integer",
    "Flag",
    "Vec2",
    "Vec3",
    "RGB",
    "Direction",
    "PositiveVec3",
    "fld",
]


class SceneModel(BaseModel):
    """Base of every scene model.

    Assignment is validated; a bad value raises
    :class:`~crystal_studio.errors.SceneError` (not pydantic's error) and leaves
    the model unchanged.
    """

    model_config = ConfigDict(
        extra="forbid",
        validate_assignment=True,
        allow_inf_nan=False,
    )

    @model_validator(mode="wrap")
    @classmethod
    def _track_nesting(cls, data: Any, handler: Any) -> Any:
        # Counts the scene models being validated, so a model built inside another's
        # validation can let pydantic's error through (pydantic adds the JSON path).
        token = _DEPTH.set(_DEPTH.get() + 1)
        try:
            return handler(data)
        finally:
            _DEPTH.reset(token)

    def __setattr__(self, name: str, value: Any) -> None:
        # pydantic applies the value before running model-level checks and does
        # not undo it when they fail, so keep what to restore.
        saved = dict(self.__dict__)
        fields_set = set(self.__pydantic_fields_set__)
        try:
            super().__setattr__(name, value)
        except _ValidationError as exc:
            self.__dict__.clear()
            self.__dict__.update(saved)
            object.__setattr__(self, "__pydantic_fields_set__", fields_set)
            from .errors_format import scene_error_from_validation

            raise scene_error_from_validation(exc) from None


_DEPTH: ContextVar[int] = ContextVar("scene_model_validation_depth", default=0)


def validating_nested() -> bool:
    """True while a scene model is being validated (a nested model is being built)."""
    return _DEPTH.get() > 0


def fld(
    default: Any = ...,
    description: str = "",
    *,
    unit: str | None = None,
    step: float | None = None,
    widget: str | None = None,
    feature: str | None = None,
    **kwargs: Any,
) -> Any:
    """A pydantic ``Field`` with a description and UI hints.

    Parameters
    ----------
    default : object
        The default value (``...`` for a required field).
    description : str
        One line shown as the control's tooltip.
    unit, step, widget : optional
        Hints stored in ``json_schema_extra`` for generated UI controls.
    feature : str, optional
        The :class:`~crystal_studio.scene.Shading` switch this field is a parameter of
        (e.g. ``"crystal"``); the studio shows it in that feature's group.
    **kwargs
        Passed to :func:`pydantic.Field` (``ge``, ``le``, ``default_factory`` ...).
    """
    extra = {k: v for k, v in (("unit", unit), ("step", step), ("widget", widget),
                               ("feature", feature)) if v is not None}
    if extra:  # left out when empty, so a type's own hints (widget "color") stay
        kwargs["json_schema_extra"] = extra
    if "default_factory" in kwargs:
        return Field(description=description, **kwargs)
    return Field(default, description=description, **kwargs)


# --- scalars -------------------------------------------------------------------------------


def _integer_input(value: Any) -> Any:
    if isinstance(value, (bool, str, bytes)):
        raise PydanticCustomError("int_type", "Input should be a valid integer")
    return value


#: A finite float; ints are accepted, strings and booleans are not.
Number = Annotated[float, Strict(), AllowInfNan(False)]
#: An integer; integral floats (``800.0``) are accepted, strings and booleans are not.
Integer = Annotated[int, BeforeValidator(_integer_input)]
#: A JSON boolean (``true``/``false`` only).
Flag = Annotated[bool, Strict()]


# --- 3-vectors -----------------------------------------------------------------------------


def _vector_input(n: int):
    def check(value: Any) -> Any:
        if hasattr(value, "tolist") and not isinstance(value, (list, tuple)):
            value = value.tolist()  # numpy arrays from the UI
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise PydanticCustomError(f"vector{n}", f"expected a list of {n} numbers")
        return tuple(value)

    return check


_vector3_input = _vector_input(3)


def _nonzero(value: tuple[float, float, float]) -> tuple[float, float, float]:
    if math.hypot(*value) == 0.0:
        raise PydanticCustomError("zero_vector", "expected a non-zero direction")
    return value


_Finite = Annotated[float, Strict(), AllowInfNan(False)]
_NonNeg = Annotated[float, Strict(), AllowInfNan(False), Ge(0)]
_Pos = Annotated[float, Strict(), AllowInfNan(False), Gt(0)]

#: A 2-vector (UV scale or offset): 2 finite numbers.
Vec2 = Annotated[
    tuple[_Finite, _Finite],
    BeforeValidator(_vector_input(2)),
    Field(json_schema_extra={"widget": "vector2"}),
]
#: A position or offset: 3 finite numbers.
Vec3 = Annotated[
    tuple[_Finite, _Finite, _Finite],
    BeforeValidator(_vector3_input),
    Field(json_schema_extra={"widget": "vector3"}),
]
#: A linear RGB colour: 3 numbers >= 0 (above 1 allowed for HDR).
RGB = Annotated[
    tuple[_NonNeg, _NonNeg, _NonNeg],
    BeforeValidator(_vector3_input),
    Field(json_schema_extra={"widget": "color"}),
]
#: A direction: 3 finite numbers, not all zero (need not be normalised).
Direction = Annotated[
    tuple[_Finite, _Finite, _Finite],
    BeforeValidator(_vector3_input),
    AfterValidator(_nonzero),
    Field(json_schema_extra={"widget": "vector3"}),
]
#: A per-axis scale: 3 numbers > 0.
PositiveVec3 = Annotated[
    tuple[_Pos, _Pos, _Pos],
    BeforeValidator(_vector3_input),
    Field(json_schema_extra={"widget": "vector3"}),
]
