"""The Crystal Studio mesh JSON format: a mesh with its tangent frames.

::

    {"format": "crystal-studio-mesh", "version": 1,
     "positions": [[x, y, z], ...], "normals": [[...]], "uvs": [[u, v], ...],
     "tan": [[...]], "binorm": [[...]], "tangent_sign": [1, -1, ...],
     "triangles": [[i, j, k], ...]}

``positions`` and ``triangles`` are required; ``normals`` (computed when
absent), ``uvs`` and the tangent frame trio ``tan`` / ``binorm`` /
``tangent_sign`` (all three or none) are optional. Floats are written as the
exact decimal value of each float32 (its double's shortest repr), so loading
gives bit-identical arrays.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np

from ..atomic import atomic_write_text
from ..errors import MeshError, SceneWarning, os_reason
from ..jsonio import load_json
from . import limits
from .model import Mesh
from .normals import vertex_normals

FORMAT = "crystal-studio-mesh"
VERSION = 1
#: Keys in the order they are written.
KEYS = ("format", "version", "positions", "normals", "uvs", "tan", "binorm", "tangent_sign",
        "triangles")
_FRAME_KEYS = ("tan", "binorm", "tangent_sign")


def _floats(a: np.ndarray) -> list:
    # float32 -> float64 is exact, and a double's repr round-trips exactly.
    return np.asarray(a, dtype=np.float32).astype(np.float64).tolist()


def mesh_json_text(mesh: Mesh, frames=None) -> str:
    """The mesh JSON document of a mesh (see the module docstring).

    Parameters
    ----------
    mesh : Mesh
    frames : TangentFrames, optional
        Tangent frames to write; their ``frames.mesh`` (which may have split
        vertices) is written instead of ``mesh``. Without it, the mesh's stored
        frames are written if it has any.

    Returns
    -------
    str
    """
    if frames is not None:
        mesh = frames.to_mesh()
    doc: dict = {"format": FORMAT, "version": VERSION,
                 "positions": _floats(mesh.positions), "normals": _floats(mesh.normals)}
    if mesh.uvs is not None:
        doc["uvs"] = _floats(mesh.uvs)
    if mesh.tangents is not None:
        doc["tan"] = _floats(mesh.tangents)
        doc["binorm"] = _floats(mesh.bitangents)
        doc["tangent_sign"] = [1 if s > 0 else -1 for s in mesh.tangent_signs.tolist()]
    doc["triangles"] = mesh.triangles.tolist()
    return json.dumps(doc, separators=(",", ":")) + "\n"


def save_mesh_json(path: str | os.PathLike, mesh: Mesh, frames=None) -> None:
    """Write a mesh (and its tangent frames) as mesh JSON, atomically.

    Parameters
    ----------
    path : path-like
        Destination; its folder must exist. A failed save leaves an old file intact.
    mesh : Mesh
    frames : TangentFrames, optional
        See :func:`mesh_json_text`.

    Raises
    ------
    MeshError
        The file cannot be written (the old file, if any, is left intact).
    """
    text = mesh_json_text(mesh, frames)
    try:
        atomic_write_text(path, text)
    except (OSError, ValueError) as exc:
        raise MeshError(f"cannot save: {os_reason(exc)}", source=path) from None


def _kind(x) -> str:
    return "null" if x is None else type(x).__name__


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _has_bool(rows: list) -> bool:
    return any(x is True or x is False for row in rows if isinstance(row, list) for x in row)


def _rows(doc: dict, key: str, width: int, src: str, integer: bool = False,
          bools: bool = True) -> np.ndarray:
    """``doc[key]`` as an (n, width) float64 (or int64) array, or a MeshError naming the row.

    numpy reads ``true`` as 1: with ``bools`` (the document has a ``true`` or ``false``
    somewhere) the rows are searched for them.
    """
    value = doc[key]
    what = "integers" if integer else "numbers"
    if not isinstance(value, list):
        raise MeshError(f"expected a list of [{width} {what}] rows, found {_kind(value)}",
                        source=src, location=key)
    try:
        arr = np.array(value) if value else np.zeros((0, width), np.int64 if integer else float)
    except (ValueError, TypeError):  # ragged
        arr = None
    kinds = "iu" if integer else "iuf"
    if (arr is None or arr.dtype.kind not in kinds or arr.shape != (len(value), width)
            or (bools and _has_bool(value))):
        for i, row in enumerate(value):
            if not isinstance(row, list):
                raise MeshError(f"expected {width} {what}, found {_kind(row)}",
                                source=src, location=f"{key}[{i}]")
            if len(row) != width:
                raise MeshError(f"expected {width} {what}, found {len(row)}",
                                source=src, location=f"{key}[{i}]")
            for j, x in enumerate(row):
                if not _is_number(x) or (integer and not isinstance(x, int)):
                    shown = json.dumps(x) if len(json.dumps(x)) <= 20 else _kind(x)
                    raise MeshError(f"expected {'an integer' if integer else 'a number'}, "
                                    f"found {shown}", source=src, location=f"{key}[{i}][{j}]")
        raise MeshError(f"expected a list of [{width} {what}] rows", source=src, location=key)
    if integer:
        return arr.astype(np.int64)
    arr = arr.astype(np.float64)
    with np.errstate(over="ignore"):  # beyond float32's range becomes inf: reported below
        bad = ~np.isfinite(arr.astype(np.float32)).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise MeshError(f"expected finite float32 numbers, found {value[i]}", source=src,
                        location=f"{key}[{i}]")
    return arr


def _signs(doc: dict, src: str) -> np.ndarray:
    value = doc["tangent_sign"]
    if not isinstance(value, list):
        raise MeshError(f"expected a list of 1 or -1, found {_kind(value)}", source=src,
                        location="tangent_sign")
    for i, x in enumerate(value):
        if not _is_number(x) or x not in (1, -1):
            raise MeshError(f"expected 1 or -1, found {json.dumps(x)}", source=src,
                            location=f"tangent_sign[{i}]")
    return np.array(value, dtype=np.float32)


def parse_mesh_json(text: str, src: str = "<mesh json>", name: str = "mesh") -> Mesh:
    """Build a Mesh from mesh JSON text.

    Parameters
    ----------
    text : str
    src : str
        The file name errors and ``Mesh.source`` use.
    name : str
        The mesh's display name.

    Returns
    -------
    Mesh
        With stored tangent frames when the document has them.

    Raises
    ------
    MeshError
        Invalid JSON, wrong format or version, malformed arrays (the message names
        the JSON path, e.g. ``tan[12]: expected 3 numbers, found 2``), lengths that
        do not match ``positions``, or vertex indices out of range.
    """
    doc = load_json(text, source=src, error=MeshError, what="mesh JSON",
                    max_bytes=limits.MAX_FILE_BYTES, bytes_env="CRYSTAL_STUDIO_MAX_MESH_BYTES")
    bools = "true" in text or "false" in text
    if not isinstance(doc, dict):
        raise MeshError(f"expected a JSON object, found {_kind(doc)}", source=src)
    if doc.get("format") != FORMAT:
        raise MeshError(f"expected \"{FORMAT}\", found {json.dumps(doc.get('format'))}",
                        source=src, location="format")
    version = doc.get("version")
    if isinstance(version, bool) or version != VERSION:
        raise MeshError(f"unsupported version {json.dumps(version)}; expected {VERSION}",
                        source=src, location="version")
    unknown = [k for k in doc if k not in KEYS]
    if unknown:
        warnings.warn(f"{src}: ignored unknown key(s) {', '.join(map(repr, unknown))}",
                      SceneWarning, stacklevel=3)
    for key in ("positions", "triangles"):
        if key not in doc:
            raise MeshError(f"missing required key '{key}'", source=src)
    if isinstance(doc["triangles"], list):
        limits.check_triangles(len(doc["triangles"]), src)
    pos = _rows(doc, "positions", 3, src, bools=bools)
    n = len(pos)
    arrays = {"positions": pos}
    for key, width in (("normals", 3), ("uvs", 2), ("tan", 3), ("binorm", 3)):
        if key in doc:
            arrays[key] = _rows(doc, key, width, src, bools=bools)
    if "tangent_sign" in doc:
        arrays["tangent_sign"] = _signs(doc, src)
    frames = [k for k in _FRAME_KEYS if k in doc]
    if frames and len(frames) != 3:
        missing = [k for k in _FRAME_KEYS if k not in doc]
        raise MeshError(f"tangent frames need tan, binorm and tangent_sign together; missing "
                        f"{', '.join(missing)}", source=src)
    for key, arr in arrays.items():
        if len(arr) != n:
            raise MeshError(f"expected {n} entries like positions, found {len(arr)}",
                            source=src, location=key)
    tri = _rows(doc, "triangles", 3, src, integer=True, bools=bools)
    if len(tri) == 0:
        raise MeshError("contains no triangles; expected at least one [i, j, k] row",
                        source=src, location="triangles")
    bad = (tri < 0) | (tri >= n)
    if bad.any():
        i, j = (int(x) for x in np.argwhere(bad)[0])
        raise MeshError(f"vertex index {int(tri[i, j])} out of range; expected 0..{n - 1}",
                        source=src, location=f"triangles[{i}][{j}]")
    f32 = {k: a.astype(np.float32) for k, a in arrays.items()}
    normals = f32.get("normals")
    return Mesh(
        positions=f32["positions"],
        normals=normals if normals is not None else vertex_normals(f32["positions"], tri),
        uvs=f32.get("uvs"),
        triangles=tri.astype(np.int32),
        triangle_material=np.zeros(len(tri), dtype=np.int32),
        name=name,
        source=src,
        normals_from_file=normals is not None,
        tangents=f32.get("tan"),
        bitangents=f32.get("binorm"),
        tangent_signs=f32.get("tangent_sign"),
    )


def read_mesh_json(path: str | os.PathLike) -> Mesh:
    """Read a mesh JSON file (see :func:`parse_mesh_json`).

    Raises
    ------
    MeshError
        Unreadable file, or anything :func:`parse_mesh_json` rejects.
    """
    p = Path(path)
    try:
        text = limits.read_limited(p, verb="read").decode("utf-8")
    except UnicodeDecodeError as e:
        raise MeshError(f"expected UTF-8 text ({e.reason} at byte {e.start})",
                        source=p) from None
    return parse_mesh_json(text, str(p), name=p.stem)
