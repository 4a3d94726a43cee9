"""Wavefront MTL material libraries (the parts Crystal Studio uses).

Read: ``newmtl``, ``Kd``, ``Ks``, ``Ns``, ``map_Kd``, ``map_Ks`` and the normal /
bump map under any of its names (``map_Bump``, ``bump``, ``norm``, ...), with the
texture options (``-bm 1.0``, ``-o u v w``, ...) that may precede the file name.
Everything else is ignored.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import MeshError, os_reason
from .model import MtlMaterial

# Texture-map options and how many numeric / word arguments follow them.
# A (lo, hi) pair means "lo to hi numbers" (-o, -s, -t take 1 to 3).
_MAP_OPTIONS: dict[str, int | tuple[int, int]] = {
    "-bm": 1,
    "-boost": 1,
    "-mm": 2,
    "-o": (1, 3),
    "-s": (1, 3),
    "-t": (1, 3),
    "-texres": 1,
    "-clamp": 1,
    "-blendu": 1,
    "-blendv": 1,
    "-imfchan": 1,
    "-cc": 1,
    "-type": 1,
}

_DIFFUSE = {"map_kd"}
_SPECULAR = {"map_ks"}
_NORMAL = {"map_bump", "bump", "norm", "map_norm", "map_kn"}


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _number(token: str, what: str, src: str, lineno: int) -> float:
    try:
        value = float(token)
    except ValueError:
        raise MeshError(f"{what}: expected a number, found '{token}'", source=src,
                        location=lineno) from None
    return value


def parse_map(args: list[str], keyword: str, src: str, lineno: int) -> tuple[str, dict]:
    """Split a map statement's arguments into the file name and its options.

    Parameters
    ----------
    args : list of str
        The tokens after the keyword, e.g. ``["-bm", "0.5", "nm.png"]``.
    keyword : str
        The statement keyword, for messages.
    src : str
        The MTL file, for messages.
    lineno : int
        The line, for messages.

    Returns
    -------
    (str, dict)
        The file name as written (tokens after the options, joined by one space)
        and the options, ``{"-bm": ["0.5"]}``.
    """
    options: dict[str, list[str]] = {}
    i = 0
    while i < len(args) and args[i].startswith("-") and args[i].lower() in _MAP_OPTIONS:
        name = args[i].lower()
        spec = _MAP_OPTIONS[name]
        lo, hi = spec if isinstance(spec, tuple) else (spec, spec)
        values = args[i + 1 : i + 1 + hi]
        if isinstance(spec, tuple):
            # Variable count: take the numbers that follow, at most hi.
            n = 0
            while n < len(values) and _is_number(values[n]):
                n += 1
            values = values[:n]
        if len(values) < lo:
            raise MeshError(f"{keyword} {name}: expected {lo} value(s)", source=src,
                            location=lineno)
        options[name] = values
        i += 1 + len(values)
    rest = args[i:]
    if not rest:
        raise MeshError(f"{keyword}: expected a texture file name", source=src, location=lineno)
    return " ".join(rest), options


def _color(args: list[str], keyword: str, src: str, lineno: int):
    """``Kd r g b`` (or ``Kd r`` meaning grey); spectral / xyz forms are ignored."""
    if args and args[0].lower() in ("spectral", "xyz"):
        return None
    if not args:
        raise MeshError(f"{keyword}: expected 3 numbers", source=src, location=lineno)
    values = [_number(a, keyword, src, lineno) for a in args[:3]]
    if len(values) == 2:
        raise MeshError(f"{keyword}: expected 3 numbers, found 2", source=src, location=lineno)
    if len(values) == 1:
        values = values * 3
    return tuple(values)


def read_mtl(path: str | os.PathLike) -> list[MtlMaterial]:
    """Read the materials of an MTL file.

    Parameters
    ----------
    path : path-like
        The MTL file.

    Returns
    -------
    list of MtlMaterial
        In file order; ``base_dir`` is the file's folder.

    Raises
    ------
    MeshError
        When the file cannot be read or a number is malformed (with its line).
    """
    src = os.fspath(path)
    try:
        data = Path(path).read_bytes()
    except (OSError, ValueError) as exc:
        raise MeshError(f"cannot open: {os_reason(exc)}", source=src) from None
    if b"\x00" in data:
        line = data.count(b"\n", 0, data.index(b"\x00")) + 1
        raise MeshError("binary data (NUL byte); expected a text MTL file", source=src,
                        location=line)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    base_dir = str(Path(src).resolve().parent)
    materials: list[MtlMaterial] = []
    current: dict | None = None

    def flush():
        if current is not None:
            fields = {k: v for k, v in current.items() if not k.startswith("_")}
            materials.append(MtlMaterial(base_dir=base_dir, **fields))

    for lineno, raw in enumerate(text.splitlines(), start=1):
        tokens = raw.split("#", 1)[0].split()
        if not tokens:
            continue
        key, args = tokens[0].lower(), tokens[1:]
        if key == "newmtl":
            flush()
            if not args:
                raise MeshError("newmtl: expected a material name", source=src, location=lineno)
            current = {"name": " ".join(args)}
            continue
        if current is None:
            continue  # statements before the first newmtl have no material to go to
        if key == "kd":
            current["kd"] = _color(args, tokens[0], src, lineno)
        elif key == "ks":
            current["ks"] = _color(args, tokens[0], src, lineno)
        elif key == "ns":
            if not args:
                raise MeshError("Ns: expected a number", source=src, location=lineno)
            current["ns"] = _number(args[0], "Ns", src, lineno)
        elif key in _DIFFUSE or key in _SPECULAR or key in _NORMAL:
            filename, options = parse_map(args, tokens[0], src, lineno)
            if key in _DIFFUSE:
                current["diffuse_map"] = filename
            elif key in _SPECULAR:
                current["specular_map"] = filename
            elif key in _NORMAL:
                # `norm` is an explicit normal map; it wins over a bump map.
                if key in ("norm", "map_norm", "map_kn") or not current.get("_explicit"):
                    current["normal_map"] = filename
                    if "-bm" in options:
                        current["bump_multiplier"] = _number(options["-bm"][0], "-bm", src,
                                                             lineno)
                if key in ("norm", "map_norm", "map_kn"):
                    current["_explicit"] = True
    flush()
    return materials
