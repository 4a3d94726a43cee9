"""Wavefront MTL material libraries, as Blender, Maya, ZBrush and 3ds Max write them.

Read: ``newmtl``, ``Kd``, ``Ks``, ``Ns``, ``d`` / ``Tr``, ``map_Kd``, ``map_Ks`` and the
normal map under any of its names (``norm``, ``map_Kn``, ``map_Bump``, ``bump``), with
the texture options of the MTL specification (``-bm 0.5``, ``-o u v``, ``-clamp on``, ...)
parsed apart from the file name. Everything else is ignored. Map files are not looked
up here: :mod:`crystal_studio.mesh.maps` resolves them when a scene is compiled, so a
missing texture is a warning there, not an error here.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

from ..errors import MeshError, SceneWarning
from .model import IDENTITY_UV, FileMap, FileMaterial
from .text import decode_text

# Texture-map options and how many arguments follow them. A (lo, hi) pair means
# "lo to hi numbers" (-o, -s, -t take 1 to 3).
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
    "-colorspace": 1,  # not in the 1995 spec; written by some exporters (sRGB, linear, ...)
}

_DIFFUSE = {"map_kd"}
_SPECULAR = {"map_ks"}
_NORMAL = {"norm", "map_norm", "map_kn"}  # tangent-space normal maps
_BUMP = {"map_bump", "bump"}  # a bump map: a height map, or a normal map by habit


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


def _unquote(name: str) -> str:
    """A file name as written, without surrounding quotes."""
    if len(name) >= 2 and name[0] == name[-1] and name[0] in "\"'":
        return name[1:-1]
    return name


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
        The file name as written (the tokens after the options, joined by one space,
        quotes removed) and the options, ``{"-bm": ["0.5"]}``. An option the
        specification does not know is skipped with its one argument and a warning.
    """
    options: dict[str, list[str]] = {}
    i = 0
    # The last token is always part of the file name, never an option's argument.
    while i < len(args) - 1 and args[i].startswith("-") and not _is_number(args[i]):
        name = args[i].lower()
        spec = _MAP_OPTIONS.get(name)
        if spec is None:
            warnings.warn(f"{src}: line {lineno}: {keyword}: unknown option '{args[i]}' "
                          "ignored with its argument", SceneWarning, stacklevel=4)
            i += 2
            continue
        lo, hi = spec if isinstance(spec, tuple) else (spec, spec)
        values = args[i + 1 : min(i + 1 + hi, len(args) - 1)]
        if isinstance(spec, tuple):
            # Variable count: take the numbers that follow, at most hi.
            n = 0
            while n < len(values) and _is_number(values[n]):
                n += 1
            values = values[:n]
        if len(values) < lo:
            raise MeshError(f"{keyword} {name}: expected {lo} value(s) before the file name",
                            source=src, location=lineno)
        options[name] = values
        i += 1 + len(values)
    rest = args[i:]
    if not rest:
        raise MeshError(f"{keyword}: expected a texture file name", source=src, location=lineno)
    return _unquote(" ".join(rest)), options


def _map_uv(options: dict, src: str, lineno: int) -> tuple[float, ...]:
    """``-s`` then ``-o``: (u', v') = (s_u u + o_u, s_v v + o_v) as 6 affine numbers."""
    def pair(key, default):
        vals = [_number(v, key, src, lineno) for v in options.get(key, [])]
        if not vals:
            return default
        return (vals[0], vals[1] if len(vals) > 1 else default[1])

    su, sv = pair("-s", (1.0, 1.0))
    ou, ov = pair("-o", (0.0, 0.0))
    if (su, sv, ou, ov) == (1.0, 1.0, 0.0, 0.0):
        return IDENTITY_UV
    return (su, 0.0, ou, 0.0, sv, ov)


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


def _scalar(args: list[str], keyword: str, src: str, lineno: int) -> float:
    if not args:
        raise MeshError(f"{keyword}: expected a number", source=src, location=lineno)
    return _number(args[0], keyword, src, lineno)


def read_mtl(path: str | os.PathLike, extra_dirs: tuple[str, ...] = ()) -> list[FileMaterial]:
    """Read the materials of an MTL file.

    Parameters
    ----------
    path : path-like
        The MTL file.
    extra_dirs : tuple of str
        Further folders its map files may lie in (the OBJ file's).

    Returns
    -------
    list of FileMaterial
        In file order; ``base_dir`` is the file's folder, each map's ``where`` its file
        and line.

    Raises
    ------
    MeshError
        When the file cannot be read or a number is malformed (with its line).
    """
    src = os.fspath(path)
    text = decode_text(path, src, "MTL")
    base_dir = str(Path(src).resolve().parent)
    label = Path(src).name
    materials: list[FileMaterial] = []
    current: dict | None = None

    def flush():
        if current is not None:
            fields = {k: v for k, v in current.items() if not k.startswith("_")}
            materials.append(FileMaterial(base_dir=base_dir, extra_dirs=tuple(extra_dirs),
                                          **fields))

    for lineno, raw in enumerate(text.splitlines(), start=1):
        tokens = raw.split("#", 1)[0].split()
        if not tokens:
            continue
        key, args = tokens[0].lower(), tokens[1:]
        if key == "newmtl":
            flush()
            if not args:
                raise MeshError("newmtl: expected a material name", source=src, location=lineno)
            current = {"name": " ".join(args), "where": f'"{label}" line {lineno}'}
            continue
        if current is None:
            continue  # statements before the first newmtl have no material to go to
        if key == "kd":
            current["base_color"] = _color(args, tokens[0], src, lineno)
        elif key == "ks":
            current["specular_color"] = _color(args, tokens[0], src, lineno)
        elif key == "ns":
            current["shininess"] = _scalar(args, "Ns", src, lineno)
        elif key == "d":
            # `d -halo f` is a view-dependent dissolve: its factor is still the opacity.
            rest = args[1:] if args and args[0].lower() == "-halo" else args
            current["opacity"] = _scalar(rest, "d", src, lineno)
            current["_d"] = True
        elif key == "tr" and not current.get("_d"):
            current["opacity"] = 1.0 - _scalar(args, "Tr", src, lineno)  # Tr = 1 - d
        elif key in _DIFFUSE or key in _SPECULAR or key in _NORMAL or key in _BUMP:
            filename, options = parse_map(args, tokens[0], src, lineno)
            fmap = FileMap(path=filename, uv=_map_uv(options, src, lineno),
                           wrap="clamp" if options.get("-clamp", ["off"])[0].lower() == "on"
                           else "repeat",
                           where=f'"{label}" line {lineno} ({tokens[0]})')
            if key in _DIFFUSE:
                current["diffuse_map"] = fmap
            elif key in _SPECULAR:
                current["specular_map"] = fmap
            elif key in _NORMAL or not current.get("_explicit"):
                # An explicit normal map (`norm`) wins over a bump map in either order.
                current["normal_map"] = fmap
                current["bump"] = key in _BUMP
                current.pop("normal_scale", None)
                if "-bm" in options:
                    current["normal_scale"] = _number(options["-bm"][0], "-bm", src, lineno)
                current["_explicit"] = key in _NORMAL
    flush()
    return materials
