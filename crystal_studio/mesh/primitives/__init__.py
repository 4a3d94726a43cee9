"""Procedural meshes: unit sized, centred at the origin, counter-clockwise from outside.

Every primitive is registered here with a description and typed parameters
(:mod:`.params`); a scene names one as ``{"primitive": NAME, param: value, ...}``.
The families live in their own modules: :mod:`.sphere` (``uv_sphere``,
``icosphere``), :mod:`.flat` (``plane``, ``cube``), :mod:`.torus`, :mod:`.lathe`
(``cylinder``, ``lathe``, ``bottle``) and :mod:`.teapot`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from ...errors import MeshError
from ..model import Mesh
from .flat import cube, plane
from .lathe import PROFILES, bottle, cylinder, lathe
from .params import BoolParam, FloatParam, IntParam, Param, ProfileParam
from .sphere import icosphere, sphere_uv, uv_sphere
from .teapot import teapot
from .torus import torus

__all__ = [
    "PRIMITIVE_NAMES",
    "PROFILES",
    "canonical_spec",
    "list_primitives",
    "make_primitive",
    "sphere_uv",
]


@dataclass(frozen=True)
class _Primitive:
    build: Callable[..., Mesh]
    description: str
    params: dict[str, Param]


def _segments(default: int = 64) -> IntParam:
    return IntParam(default, "divisions around the axis", lo=3, hi=2048)


_PRIMITIVES: dict[str, _Primitive] = {
    "uv_sphere": _Primitive(
        uv_sphere,
        "Latitude/longitude sphere of radius 1 (seam at -Z, poles on Y).",
        {
            "segments": IntParam(64, "divisions around the equator", lo=3, hi=2048),
            "rings": IntParam(32, "divisions from pole to pole", lo=2, hi=1024),
        },
    ),
    "icosphere": _Primitive(
        icosphere,
        "Subdivided icosahedron of radius 1 (even triangles, spherical UVs).",
        {"subdivisions": IntParam(3, "times each triangle is split in four", lo=0, hi=7)},
    ),
    "plane": _Primitive(
        plane,
        "2 × 2 square in the XZ plane facing +Y (texture upright seen from above, -Z up).",
        {"subdivisions": IntParam(1, "divisions along each side", lo=1, hi=1024)},
    ),
    "cube": _Primitive(cube, "Cube spanning -1..1, flat faces, each face UV 0..1.", {}),
    "torus": _Primitive(
        torus,
        "Ring around the Y axis with outer radius 1 (u around the axis, v around the tube).",
        {
            "ratio": FloatParam(0.4, "tube radius / ring radius", lo=0.0, hi=1.0,
                                open_lo=True, open_hi=True, unit="ratio"),
            "segments": _segments(),
            "sides": IntParam(32, "divisions around the tube", lo=3, hi=1024),
        },
    ),
    "cylinder": _Primitive(
        cylinder,
        "Cylinder of radius 1 from y = -1 to 1 along Y (side on the top half of the "
        "texture and disc caps below when capped, else the side on all of it).",
        {
            "segments": _segments(),
            "rings": IntParam(1, "divisions along the height", lo=1, hi=1024),
            "caps": BoolParam(True, "close the ends with flat discs"),
        },
    ),
    "lathe": _Primitive(
        lathe,
        "Surface of revolution of an (r, y) profile about the Y axis (u around, v along "
        "the profile's arc length; the profile is used at its own size).",
        {
            "profile": ProfileParam("bottle", "the (r, y) points revolved, or a bundled "
                                    "profile's name", unit="world", presets=PROFILES),
            "segments": _segments(),
            "caps": BoolParam(True, "close ends off the axis with flat discs"),
            "crease_deg": FloatParam(30.0, "profile corners sharper than this get hard "
                                     "edges", lo=0.0, hi=180.0, unit="deg"),
        },
    ),
    "bottle": _Primitive(
        bottle,
        "A closed wine bottle 2 tall along Y (the lathe of the bundled 'bottle' profile).",
        {"segments": _segments()},
    ),
    "teapot": _Primitive(
        teapot,
        "The Utah teapot from Newell's Bézier patches, Y up, spout towards +X, largest "
        "half-extent 1 (not watertight: loose lid, open rim, handle and spout).",
        {
            "level": IntParam(8, "divisions along each side of every patch", lo=1, hi=64),
            "bottom": BoolParam(True, "include the bottom patches added to Newell's 28"),
        },
    ),
}

#: The names a scene may give as ``"primitive"``, in registry order.
PRIMITIVE_NAMES: tuple[str, ...] = tuple(_PRIMITIVES)


def list_primitives() -> dict[str, dict]:
    """The primitives and their parameters, for building UI controls.

    Returns
    -------
    dict
        ``{name: {"description": str, "parameters": {param: {"type": "int" |
        "float" | "bool" | "profile", "default": ..., "description": str,
        "unit": str or None, ...}}}}`` with ``min`` / ``max`` for numbers
        (``exclusive_min`` / ``exclusive_max`` for floats) and ``min_points`` /
        ``max_points`` / ``presets`` for profiles; plain JSON-serialisable values.
    """
    return {
        name: {
            "description": prim.description,
            "parameters": {p: spec.describe() for p, spec in prim.params.items()},
        }
        for name, prim in _PRIMITIVES.items()
    }


def canonical_spec(spec: Mapping) -> dict:
    """Validate a primitive spec and fill in the defaults.

    Parameters
    ----------
    spec : mapping
        ``{"primitive": name, param: value, ...}``.

    Returns
    -------
    dict
        ``{"primitive": name, **every parameter}`` with plain Python values
        (ints, floats, bools, a profile's name or a list of ``[r, y]`` lists).

    Raises
    ------
    MeshError
        Unknown primitive or parameter, or a value of the wrong type or range;
        the message names the parameter and what was expected.
    """
    if not isinstance(spec, Mapping) or "primitive" not in spec:
        raise MeshError("expected a primitive spec such as {'primitive': 'uv_sphere'}",
                        source="primitive")
    name = spec["primitive"]
    if not isinstance(name, str) or name not in _PRIMITIVES:
        raise MeshError(f"unknown primitive {name!r}; expected one of "
                        f"{', '.join(_PRIMITIVES)}", source="primitive")
    params = _PRIMITIVES[name].params
    src = f"primitive {name}"
    for key in spec:
        if key != "primitive" and key not in params:
            expected = ", ".join(params) if params else "no parameters"
            raise MeshError(f"unknown parameter '{key}'; expected {expected}", source=src)
    out: dict = {"primitive": name}
    for key, p in params.items():
        out[key] = p.check(key, spec.get(key, p.default), src)
    return out


def make_primitive(spec: Mapping) -> Mesh:
    """Build a procedural mesh.

    Parameters
    ----------
    spec : mapping
        The primitive's name beside its parameters, e.g.
        ``{"primitive": "uv_sphere", "segments": 64, "rings": 32}``. Missing
        parameters take their defaults (see :func:`list_primitives`).

    Returns
    -------
    Mesh
        Unit sized, centred at the origin, counter-clockwise seen from outside.

    Raises
    ------
    MeshError
        Unknown primitive or parameter, or a bad value (the message names it).
    """
    canon = canonical_spec(spec)
    build = _PRIMITIVES[canon["primitive"]].build
    return build(**{k: v for k, v in canon.items() if k != "primitive"})
