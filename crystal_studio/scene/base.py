"""Building blocks of the scene model: the base class, number and vector types.

Every model forbids unknown keys (the loader turns them into warnings and drops
them, see :mod:`crystal_studio.scene.io`), rejects NaN and infinity, and
validates plain attribute assignment, so the studio can edit a scene with
``scene.camera.fov_y_deg = 30`` and still never hold an invalid one.

Finite but absurd numbers are refused too, so nothing downstream computes an infinity
(``1e308 - 4`` is fine in Python, its square is not). The ranges (:class:`Range`, in the
JSON Schema as ``minimum`` / ``maximum``):

==========================================  ========================================
what                                        allowed
==========================================  ========================================
coordinates, offsets, angles in degrees     -1e6 … 1e6 (:data:`MAX_COORD`)
scales (uniform or per axis)                1e-6 … 1e6 (:data:`MIN_SCALE`, :data:`MAX_SCALE`)
directions                                  components as coordinates, length ≥ 1e-6
colours (linear RGB components)             0 … 1000 (:data:`MAX_COLOR`)
light intensities                           0 … 10000 (:data:`MAX_INTENSITY`)
texture UV scale (repeats)                  -10000 … 10000 (:data:`MAX_UV_SCALE`)
camera near, ortho height                   1e-6 … 1e6; far ≤ 1e7 and far / near ≤ 1e7
==========================================  ========================================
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
from pydantic.types import AllowInfNan
from pydantic_core import PydanticCustomError, core_schema

from ..errors import SceneError

__all__ = [
    "MAX_COLOR",
    "MAX_COORD",
    "MAX_FAR_NEAR",
    "MAX_INTENSITY",
    "MAX_SCALE",
    "MAX_UV_SCALE",
    "MIN_DISTANCE",
    "MIN_SCALE",
    "Range",
    "Coordinate",
    "Intensity",
    "UVScale",
    "SceneModel",
    "Number",
    "Integer",
    "Flag",
    "Vec2",
    "Vec3",
    "RGB",
    "Direction",
    "PositiveVec3",
    "PositiveScale",
    "fld",
]


class SceneModel(BaseModel):
    """Base of every scene model: immutable once validated.

    A scene changes in one way only: :func:`crystal_studio.scene.paths.set_by_path` (the
    studio's document, sweeps and scripts use it) returns a new, fully validated scene,
    so every holder of the old one (a render in flight, the undo stack) keeps a
    consistent value. Assigning to a field raises :class:`~crystal_studio.errors.SceneError`
    saying so.
    """

    model_config = ConfigDict(
        extra="forbid",
        frozen=True,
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
        if name.startswith("_"):  # private state (a scene's origin), not a field
            super().__setattr__(name, value)
            return
        raise SceneError(
            f"{type(self).__name__}.{name}: scene models are immutable; expected "
            f"set_by_path(scene, \"...{name}\", value), which returns a new scene")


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


# --- ranges --------------------------------------------------------------------------------

#: Largest coordinate, offset or angle (degrees) in magnitude.
MAX_COORD = 1e6
#: Smallest and largest scale factor.
MIN_SCALE, MAX_SCALE = 1e-6, 1e6
#: Largest linear RGB component (above 1 is HDR).
MAX_COLOR = 1e3
#: Largest light intensity.
MAX_INTENSITY = 1e4
#: Largest texture UV repeat count in magnitude.
MAX_UV_SCALE = 1e4
#: Largest far / near ratio of the camera (and largest far distance).
MAX_FAR_NEAR = 1e7
#: Smallest length of a direction, distance of the camera's target, near and ortho height.
MIN_DISTANCE = 1e-6


def range_number(x: float) -> str:
    """A bound as people write it: ``1e6``, ``1e-6``, ``10000``, ``0.5``."""
    if float(x).is_integer() and abs(x) < 1e5:
        return str(int(x))
    text = f"{x:g}"
    return text.replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


class Range:
    """A closed range a number must lie in: ``Annotated[Number, Range(0, 1e4)]``.

    Unlike ``ge`` / ``le`` it is not a UI bound (a slider still spans its usual soft
    range); it is the sanity limit past which a value is an error, shown as "expected a
    number in the allowed range 0…10000, found 1e+308". It appears in the JSON Schema as
    ``minimum`` and ``maximum``.
    """

    __slots__ = ("lo", "hi")

    def __init__(self, lo: float, hi: float):
        self.lo, self.hi = float(lo), float(hi)

    def text(self) -> str:
        """``"-1e6…1e6"``."""
        return f"{range_number(self.lo)}…{range_number(self.hi)}"

    def _check(self, value: Any) -> Any:
        if isinstance(value, (int, float)) and not self.lo <= value <= self.hi:
            raise PydanticCustomError(
                "number_range", "expected a number in the allowed range {range}",
                {"range": self.text(), "ge": self.lo, "le": self.hi},
            )
        return value

    def __get_pydantic_core_schema__(self, source: Any, handler: Any) -> Any:
        return core_schema.no_info_after_validator_function(self._check, handler(source))

    def __get_pydantic_json_schema__(self, schema: Any, handler: Any) -> Any:
        out = handler(schema)
        out["minimum"] = max(out.get("minimum", self.lo), self.lo)
        out["maximum"] = min(out.get("maximum", self.hi), self.hi)
        return out

    def __repr__(self) -> str:
        return f"Range({self.lo!r}, {self.hi!r})"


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
    if math.hypot(*value) < MIN_DISTANCE:
        raise PydanticCustomError(
            "zero_vector",
            f"expected a non-zero direction (of length at least {range_number(MIN_DISTANCE)})",
        )
    return value


_Coord = Annotated[float, Strict(), AllowInfNan(False), Range(-MAX_COORD, MAX_COORD)]
_UVScale = Annotated[float, Strict(), AllowInfNan(False), Range(-MAX_UV_SCALE, MAX_UV_SCALE)]
_Colour = Annotated[float, Strict(), AllowInfNan(False), Ge(0), Range(0, MAX_COLOR)]
_Scale = Annotated[float, Strict(), AllowInfNan(False), Gt(0), Range(MIN_SCALE, MAX_SCALE)]

#: A coordinate, offset or angle in degrees: a finite number in -1e6…1e6.
Coordinate = Annotated[Number, Range(-MAX_COORD, MAX_COORD)]
#: A light intensity: a number in 0…1e4 (``ge=0`` is given by the field).
Intensity = Annotated[Number, Range(0, MAX_INTENSITY)]

#: A 2-vector (UV offset): 2 numbers in -1e6…1e6.
Vec2 = Annotated[
    tuple[_Coord, _Coord],
    BeforeValidator(_vector_input(2)),
    Field(json_schema_extra={"widget": "vector2"}),
]
#: A UV scale (repeat count): 2 numbers in -1e4…1e4.
UVScale = Annotated[
    tuple[_UVScale, _UVScale],
    BeforeValidator(_vector_input(2)),
    Field(json_schema_extra={"widget": "vector2"}),
]
#: A position or offset: 3 numbers in -1e6…1e6.
Vec3 = Annotated[
    tuple[_Coord, _Coord, _Coord],
    BeforeValidator(_vector3_input),
    Field(json_schema_extra={"widget": "vector3"}),
]
#: A linear RGB colour: 3 numbers in 0…1000 (above 1 allowed for HDR).
RGB = Annotated[
    tuple[_Colour, _Colour, _Colour],
    BeforeValidator(_vector3_input),
    Field(json_schema_extra={"widget": "color"}),
]
#: A direction: 3 numbers in -1e6…1e6, of length at least 1e-6 (need not be normalised).
Direction = Annotated[
    tuple[_Coord, _Coord, _Coord],
    BeforeValidator(_vector3_input),
    AfterValidator(_nonzero),
    Field(json_schema_extra={"widget": "vector3"}),
]
#: A per-axis scale: 3 numbers in 1e-6…1e6.
PositiveVec3 = Annotated[
    tuple[_Scale, _Scale, _Scale],
    BeforeValidator(_vector3_input),
    Field(json_schema_extra={"widget": "vector3"}),
]
#: A uniform scale: a number in 1e-6…1e6.
PositiveScale = Annotated[Number, Gt(0), Range(MIN_SCALE, MAX_SCALE)]
