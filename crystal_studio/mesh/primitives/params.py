"""Typed parameters of the procedural meshes.

Each parameter knows its default, its range, a unit and a one-line description
(the studio builds its controls from :meth:`Param.describe`), and checks a value
from a scene with :meth:`Param.check`, raising a :class:`MeshError` that names
the parameter and what was expected.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ...errors import MeshError

#: The largest |r| or |y| of a lathe profile point: primitives are unit sized, and the
#: scene's own coordinates stop at 1e6 too (so nothing overflows downstream).
MAX_PROFILE_COORD = 1e6


@dataclass(frozen=True)
class Param:
    """Base of the parameter types: a default and a description."""

    default: object
    description: str
    unit: str | None = None

    kind = "any"

    def describe(self) -> dict:
        """The parameter as plain JSON values, for building a UI control."""
        return {"type": self.kind, "default": self.default, "description": self.description,
                "unit": self.unit}

    def check(self, key: str, value, src: str):
        """The canonical value of ``value`` (raises MeshError naming ``key``)."""
        raise NotImplementedError

    def _fail(self, key: str, expected: str, value, src: str):
        raise MeshError(f"parameter '{key}': expected {expected}, found {value!r}", source=src)


def _is_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_))


class _Shown(str):
    """A value as the message should print it (its repr is the text itself)."""

    def __repr__(self) -> str:
        return str(self)


@dataclass(frozen=True)
class IntParam(Param):
    """An integer in ``lo..hi`` (an integral float such as 8.0 is accepted)."""

    lo: int = 0
    hi: int = 0
    kind = "int"

    def describe(self) -> dict:
        return {**super().describe(), "min": self.lo, "max": self.hi}

    def check(self, key, value, src):
        expected = f"an integer {self.lo}..{self.hi}"
        if isinstance(value, (float, np.floating)) and float(value).is_integer():
            value = int(value)
        if not _is_number(value) or not isinstance(value, (int, np.integer)):
            self._fail(key, expected, value, src)
        if not self.lo <= value <= self.hi:
            # a huge integer (1e298 written as a float) is shown as the number, not its digits
            shown = int(value) if abs(value) < 10**15 else _Shown(f"{float(value):.3g}")
            self._fail(key, expected, shown, src)
        return int(value)


@dataclass(frozen=True)
class FloatParam(Param):
    """A finite number in ``lo..hi`` (bounds included unless ``open_lo``/``open_hi``)."""

    lo: float = 0.0
    hi: float = 1.0
    open_lo: bool = False
    open_hi: bool = False
    kind = "float"

    def describe(self) -> dict:
        return {**super().describe(), "min": self.lo, "max": self.hi,
                "exclusive_min": self.open_lo, "exclusive_max": self.open_hi}

    def _range(self) -> str:
        lo = f"> {self.lo:g}" if self.open_lo else f">= {self.lo:g}"
        hi = f"< {self.hi:g}" if self.open_hi else f"<= {self.hi:g}"
        return f"a number {lo} and {hi}"

    def check(self, key, value, src):
        if not _is_number(value) or not math.isfinite(float(value)):
            self._fail(key, self._range(), value, src)
        x = float(value)
        below = x <= self.lo if self.open_lo else x < self.lo
        above = x >= self.hi if self.open_hi else x > self.hi
        if below or above:
            self._fail(key, self._range(), x, src)
        return x


@dataclass(frozen=True)
class BoolParam(Param):
    """``true`` or ``false``."""

    kind = "bool"

    def check(self, key, value, src):
        if not isinstance(value, (bool, np.bool_)):
            self._fail(key, "true or false", value, src)
        return bool(value)


@dataclass(frozen=True)
class ProfileParam(Param):
    """A 2D profile: a list of ``[r, y]`` points (r >= 0) or the name of a bundled one.

    The canonical value is the preset's name, or a list of ``[r, y]`` float lists.
    """

    presets: Mapping[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    min_points: int = 2
    max_points: int = 4096
    kind = "profile"

    def describe(self) -> dict:
        return {**super().describe(), "min_points": self.min_points,
                "max_points": self.max_points, "presets": sorted(self.presets)}

    def check(self, key, value, src):
        expected = (f"a list of {self.min_points}..{self.max_points} [r, y] points with "
                    "finite numbers and r >= 0")
        if self.presets:
            expected += " or one of " + ", ".join(repr(p) for p in sorted(self.presets))
        if isinstance(value, str):
            if value not in self.presets:
                self._fail(key, expected, value, src)
            return value
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if not isinstance(value, Sequence) or not (
                self.min_points <= len(value) <= self.max_points):
            shown = f"{len(value)} points" if isinstance(value, Sequence) else value
            self._fail(key, expected, shown, src)
        out = []
        for i, pt in enumerate(value):
            if (isinstance(pt, np.ndarray)):
                pt = pt.tolist()
            ok = (isinstance(pt, Sequence) and not isinstance(pt, str) and len(pt) == 2
                  and all(_is_number(c) and math.isfinite(float(c))
                          and abs(float(c)) <= MAX_PROFILE_COORD for c in pt))
            if not ok or float(pt[0]) < 0:
                shown = repr(pt) if len(repr(pt)) <= 80 else repr(pt)[:77] + "..."
                raise MeshError(f"parameter '{key}': point {i}: expected [r, y] with numbers "
                                f"in -{MAX_PROFILE_COORD:g}..{MAX_PROFILE_COORD:g} and r >= 0, "
                                f"found {shown}", source=src)
            out.append([float(pt[0]), float(pt[1])])
        return out

    def points(self, value) -> np.ndarray:
        """The (n, 2) float64 points of a canonical value (a preset name or a list)."""
        if isinstance(value, str):
            value = self.presets[value]
        return np.asarray(value, dtype=np.float64).reshape(-1, 2)
