"""What a sweep can vary: a scene's numeric fields by JSON path, and value lists for them.

The studio's "Render sweep…" dialog offers :func:`numeric_parameters` of the current
scene (with each field's range from the model) and turns the user's text into values
with :func:`parse_values` or :func:`grid_values`; the spec it builds is validated by
:func:`~crystal_studio.batch.plan_batch` like any other.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

from ..scene import Scene, field_info
from .errors import BatchError

__all__ = ["Parameter", "grid_values", "numeric_parameters", "parse_values"]

#: Numeric field types (as :func:`crystal_studio.scene.field_info` names them).
_NUMERIC = {"float": float, "int": int, "float | null": float, "int | null": int}
#: Set by the batch spec itself (width, height, samples): sweeping them would do nothing.
_SET_BY_SPEC = {"image.width", "image.height", "shading.antialiasing.samples"}


@dataclass(frozen=True)
class Parameter:
    """One numeric scene value a sweep can vary."""

    path: str  #: JSON path, ``objects[0].material.shininess``
    integer: bool
    value: float | int | None  #: the scene's current value (None when unset)
    low: float | None  #: the smallest allowed value (None: unbounded)
    high: float | None  #: the largest allowed value
    low_open: bool  #: ``low`` itself is not allowed (``gt``)
    high_open: bool
    unit: str | None
    description: str

    def range_text(self) -> str:
        """``1 … 10000``, ``> 0``, ``any`` — for labels and tooltips."""
        lo = None if self.low is None else f"{self.low:g}"
        hi = None if self.high is None else f"{self.high:g}"
        if lo is not None and hi is not None:
            return f"{'(' if self.low_open else ''}{lo} … {hi}{')' if self.high_open else ''}"
        if lo is not None:
            return f"{'>' if self.low_open else '≥'} {lo}"
        if hi is not None:
            return f"{'<' if self.high_open else '≤'} {hi}"
        return "any"


def numeric_parameters(scene: Scene) -> list[Parameter]:
    """Every int or float field of ``scene``, by JSON path, in the model's order.

    Lists of sub-models (lights, objects) give one entry per item
    (``lights[1].intensity``); unset optional sub-models are left out. The image
    size and AA samples are left out too: a batch spec sets them.
    """
    out: list[Parameter] = []
    _walk(scene, "", out)
    return [p for p in out if p.path not in _SET_BY_SPEC]


def _walk(model: BaseModel, prefix: str, out: list[Parameter]) -> None:
    for info in field_info(type(model)):
        path = f"{prefix}{info['name']}"
        value = getattr(model, info["name"])
        if isinstance(value, BaseModel):
            _walk(value, path + ".", out)
        elif isinstance(value, list) and value and isinstance(value[0], BaseModel):
            for k, item in enumerate(value):
                _walk(item, f"{path}[{k}].", out)
        elif info["type"] in _NUMERIC and not isinstance(value, bool):
            lo = info["ge"] if info["ge"] is not None else info["gt"]
            hi = info["le"] if info["le"] is not None else info["lt"]
            out.append(Parameter(
                path=path, integer=_NUMERIC[info["type"]] is int, value=value,
                low=None if lo is None else float(lo), high=None if hi is None else float(hi),
                low_open=info["ge"] is None and info["gt"] is not None,
                high_open=info["le"] is None and info["lt"] is not None,
                unit=info["unit"], description=info["description"],
            ))


def parse_values(text: str, *, what: str = "values") -> list[Any]:
    """Comma-separated JSON values: ``16, 64, 256`` or ``[1, 0, 0], [0, 1, 0]`` or ``"a", "b"``.

    Raises
    ------
    BatchError
        Empty text, or text that is not JSON values separated by commas (the message
        names ``what``).
    """
    if not text.strip():
        raise BatchError(f"{what}: expected at least one value, found none")
    try:
        values = json.loads(f"[{text}]")
    except json.JSONDecodeError as exc:
        raise BatchError(f"{what}: expected numbers or JSON values separated by commas, "
                         f"found {text.strip()!r} ({exc.msg} at column {exc.colno - 1})"
                         ) from None
    if not values:
        raise BatchError(f"{what}: expected at least one value, found none")
    return values


def grid_values(start: float, stop: float, count: int, *, integer: bool = False,
                what: str = "values") -> list[float] | list[int]:
    """``count`` evenly spaced values from ``start`` to ``stop``, both included.

    Integers are rounded and repeats dropped (``1 … 3`` in 5 steps is ``1, 2, 3``).

    Raises
    ------
    BatchError
        ``count`` below 1, or a bound that is not finite.
    """
    if count < 1:
        raise BatchError(f"{what}: expected a count of at least 1, found {count}")
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise BatchError(f"{what}: expected finite start and stop, found {start} … {stop}")
    if count == 1:
        values = [float(start)]
    else:  # start + k (stop - start) / (count - 1), the last exactly stop
        values = [start + k * (stop - start) / (count - 1) for k in range(count - 1)] + [stop]
    if integer:
        return list(dict.fromkeys(int(round(v)) for v in values))
    return [float(v) for v in values]
