"""STL reader (binary and ASCII) through numpy-stl.

STL stores three unshared corners per triangle and flat facet normals. Corners
are welded by exact position and given smooth, area-weighted vertex normals
(the facet normals are not used); STL has no texture coordinates.
"""

from __future__ import annotations

import os
import struct
import warnings
from pathlib import Path

import numpy as np

from ..errors import MeshError, SceneWarning, os_reason
from . import limits
from .model import Mesh
from .normals import vertex_normals
from .topology import position_classes

_HEADER, _RECORD = 84, 50  # binary STL: 80-byte header + uint32 count, 50 bytes a triangle

#: What numpy-stl raises on malformed input (it uses assertions and RuntimeError too).
_LIB_ERRORS = (ValueError, AssertionError, RuntimeError, TypeError, IndexError, KeyError,
               EOFError, struct.error, UnicodeDecodeError)


def _is_binary(data: bytes) -> bool:
    """Binary when the size matches the triangle count; ASCII when it starts with 'solid'.

    Some binary exporters also begin their header with "solid", so the size
    check comes first.
    """
    if len(data) >= _HEADER:
        (count,) = struct.unpack("<I", data[80:84])
        if len(data) == _HEADER + _RECORD * count:
            return True
    return not data.lstrip()[:5].lower() == b"solid"


def _corners(path: Path, data: bytes) -> np.ndarray:
    """The (M, 3, 3) float32 triangle corners of an STL file's bytes."""
    from stl import mesh as stl_mesh
    from stl.stl import Mode

    src = str(path)
    if not data.strip():
        raise MeshError("empty file; expected a binary or ASCII STL", source=src)
    if _is_binary(data):
        if len(data) < _HEADER:
            raise MeshError(f"truncated binary STL: expected an {_HEADER}-byte header, "
                            f"found {len(data)} bytes", source=src)
        (count,) = struct.unpack("<I", data[80:84])
        need = _HEADER + _RECORD * count
        if len(data) < need:
            raise MeshError(f"truncated binary STL: the header promises {count} triangles "
                            f"({need} bytes), found {len(data)} bytes", source=src)
        if len(data) > need:
            extra = len(data) - need
            records, rest = divmod(extra, _RECORD)
            what = (f"{records} more triangle record{'s' if records != 1 else ''}"
                    + (f" and {rest} bytes" if rest else "") if records
                    else f"{extra} more bytes")
            tris = f"{count} triangle{'s' if count != 1 else ''}"
            warnings.warn(f"{src}: binary STL: the file holds {what} after the {tris} its "
                          "header counts; they are not read", SceneWarning, stacklevel=4)
        try:
            meshes = [stl_mesh.Mesh.from_file(src, calculate_normals=False, mode=Mode.BINARY)]
        except _LIB_ERRORS as exc:
            raise MeshError(f"cannot read binary STL: {exc}", source=src) from None
    else:
        try:
            meshes = list(stl_mesh.Mesh.from_multi_file(src, calculate_normals=False,
                                                        mode=Mode.ASCII))
        except _LIB_ERRORS as exc:
            detail = exc.args[-1] if isinstance(exc, RuntimeError) and exc.args else exc
            raise MeshError(f"cannot read ASCII STL: {detail}; expected 'facet normal' "
                            "blocks of 'outer loop', three 'vertex x y z', 'endloop', "
                            "'endfacet'", source=src) from None
    vectors = [np.asarray(m.vectors, dtype=np.float32).reshape(-1, 3, 3) for m in meshes]
    corners = np.concatenate(vectors) if vectors else np.zeros((0, 3, 3), np.float32)
    if len(corners) == 0:
        raise MeshError("no triangles; expected at least one facet", source=src)
    if not np.isfinite(corners).all():
        bad = int(np.flatnonzero(~np.isfinite(corners).reshape(len(corners), -1).all(1))[0])
        raise MeshError(f"triangle {bad}: expected finite coordinates, found nan or inf",
                        source=src)
    return corners


def read_stl(path: str | os.PathLike) -> Mesh:
    """Read an STL file (binary or ASCII) into a welded triangle mesh.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    Mesh
        Corners welded by exact position, smooth area-weighted vertex normals,
        ``uvs`` None; ``normals_from_file`` False.

    Raises
    ------
    MeshError
        Unreadable, empty, truncated or malformed file, or non-finite coordinates;
        the message names the file and what was wrong.
    """
    path = Path(path)
    size = limits.check_file_size(path)
    try:
        with open(path, "rb") as fh:
            head = fh.read(_HEADER)
    except (OSError, ValueError) as exc:
        raise MeshError(f"cannot open: {os_reason(exc)}", source=path) from None
    if len(head) == _HEADER:
        (count,) = struct.unpack("<I", head[80:84])
        if size == _HEADER + _RECORD * count:  # binary: the header tells the size
            limits.check_triangles(count, path)
    data = limits.read_limited(path)
    corners = _corners(path, data)
    limits.check_triangles(len(corners), path)
    flat = corners.reshape(-1, 3)
    ids, count = position_classes(flat)
    first = np.zeros(count, dtype=np.int64)
    first[ids[::-1]] = np.arange(len(ids))[::-1]  # the first corner of each position
    positions = flat[first]
    triangles = ids.reshape(-1, 3)
    return Mesh(
        positions=positions,
        normals=vertex_normals(positions, triangles),
        uvs=None,
        triangles=triangles,
        triangle_material=np.zeros(len(triangles), dtype=np.int32),
        name=path.stem,
        source=str(path),
    )
