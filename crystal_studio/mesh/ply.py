"""PLY reader (ASCII and binary) through plyfile.

Vertices are used as the file shares them. Optional vertex properties: normals
``nx, ny, nz`` and texture coordinates as ``s, t``, ``u, v``, ``texture_u,
texture_v`` or ``texture_s, texture_t``. Faces are the ``vertex_indices`` (or
``vertex_index``) lists of the ``face`` element; polygons are triangulated.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np

from ..errors import MeshError
from .model import Mesh
from .normals import vertex_normals
from .triangulate import triangulate

#: Vertex property pairs read as texture coordinates, in order of preference.
UV_NAMES = (("s", "t"), ("u", "v"), ("texture_u", "texture_v"), ("texture_s", "texture_t"))
_FACE_LISTS = ("vertex_indices", "vertex_index")

_LIB_ERRORS = (ValueError, TypeError, IndexError, KeyError, EOFError, struct.error,
               UnicodeDecodeError, AssertionError, MemoryError)


def _read(path: Path):
    from plyfile import PlyData, PlyElementParseError, PlyParseError

    # Triangles first: plyfile then reads a binary face list as one block, not row by
    # row (about 500 times faster); any other polygon makes it re-read generally.
    triangles = {"face": {k: 3 for k in _FACE_LISTS}}
    try:
        with open(path, "rb") as fh:
            try:
                return PlyData.read(fh, known_list_len=triangles)  # needs its mmap
            except PlyElementParseError as exc:
                if "unexpected list length" not in str(exc):
                    raise
                fh.seek(0)
                return PlyData.read(fh)
    except OSError as exc:
        raise MeshError(f"cannot open: {exc.strerror or exc}", source=path) from None
    except PlyParseError as exc:
        raise MeshError(f"malformed PLY: {exc}", source=path) from None
    except _LIB_ERRORS as exc:
        raise MeshError(f"malformed PLY: {type(exc).__name__}: {exc}; expected a PLY header "
                        "('ply', 'format ...', elements, 'end_header') and the data it "
                        "declares", source=path) from None


def _column(vertex, name: str, src: str) -> np.ndarray:
    values = np.asarray(vertex[name], dtype=np.float64)
    if values.ndim != 1:
        raise MeshError(f"vertex property '{name}': expected a scalar, found a list",
                        source=src)
    if not np.isfinite(values).all():
        i = int(np.flatnonzero(~np.isfinite(values))[0])
        raise MeshError(f"vertex {i}: property '{name}': expected a finite number, found "
                        f"{values[i]}", source=src)
    return values


def _faces(ply, nv: int, positions: np.ndarray, src: str) -> np.ndarray:
    """Triangles of the face element's polygons, (M, 3) int64."""
    names = [e.name for e in ply.elements]
    if "face" not in names:
        raise MeshError("no 'face' element; expected a mesh with faces (point clouds "
                        "cannot be rendered)", source=src)
    face = ply["face"]
    props = [p.name for p in face.properties]
    key = next((k for k in _FACE_LISTS if k in props), None)
    if key is None:
        raise MeshError(f"face element: expected a list property 'vertex_indices', found "
                        f"{', '.join(props) or 'none'}", source=src)
    lists = face[key]
    if len(lists) == 0:
        raise MeshError("no faces; expected at least one face", source=src)
    if lists.dtype == object:  # one index array per face
        lengths = np.fromiter(map(len, lists), dtype=np.int64, count=len(lists))
        flat = np.concatenate(lists)
    else:  # a fixed-size list read as a 2D array
        lengths = np.full(len(lists), lists.shape[1], dtype=np.int64)
        flat = lists.ravel()
    if flat.dtype.kind not in "iu":
        raise MeshError(f"face property '{key}': expected integer indices, found "
                        f"{flat.dtype}", source=src)
    flat = flat.astype(np.int64)
    short = np.flatnonzero(lengths < 3)
    if len(short):
        raise MeshError(f"face {short[0]}: expected at least 3 vertex indices, found "
                        f"{lengths[short[0]]}", source=src)
    bad = np.flatnonzero((flat < 0) | (flat >= nv))
    if len(bad):
        face_of = int(np.searchsorted(np.cumsum(lengths), bad[0], side="right"))
        raise MeshError(f"face {face_of}: vertex index {flat[bad[0]]} out of range; expected "
                        f"0..{nv - 1}", source=src)
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    tris = []
    order = []
    for c in np.unique(lengths).tolist():
        fids = np.flatnonzero(lengths == c)
        vidx = flat[offsets[fids][:, None] + np.arange(c)]  # (n, c)
        local = triangulate(positions, vidx)  # (n, c - 2, 3) corners
        tris.append(np.take_along_axis(vidx[:, None, :].repeat(c - 2, 1), local, axis=2)
                    .reshape(-1, 3))
        order.append(np.repeat(fids, c - 2))
    # Keep file order: triangles of face k before those of face k + 1.
    tri = np.concatenate(tris)
    return tri[np.argsort(np.concatenate(order), kind="stable")]


def read_ply(path: str | os.PathLike) -> Mesh:
    """Read a PLY file (ASCII or binary) into a triangle mesh.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    Mesh
        Vertices as in the file; normals from ``nx, ny, nz`` when present
        (``normals_from_file`` True), else smooth area-weighted ones; uvs from
        the first of :data:`UV_NAMES` present, else None.

    Raises
    ------
    MeshError
        A malformed file, missing x / y / z or faces, bad indices or non-finite
        values; the message names the file and what was wrong.
    """
    path = Path(path)
    src = str(path)
    ply = _read(path)
    names = [e.name for e in ply.elements]
    if "vertex" not in names:
        raise MeshError(f"no 'vertex' element; expected one with x, y, z, found "
                        f"{', '.join(names) or 'no elements'}", source=src)
    vertex = ply["vertex"]
    props = {p.name for p in vertex.properties}
    missing = [c for c in "xyz" if c not in props]
    if missing:
        raise MeshError(f"vertex element: expected properties x, y, z, missing "
                        f"{', '.join(missing)}", source=src)
    positions = np.stack([_column(vertex, c, src) for c in "xyz"], axis=1)
    triangles = _faces(ply, len(positions), positions, src)
    from_file = {"nx", "ny", "nz"} <= props
    normals = vertex_normals(positions, triangles)
    if from_file:
        given = np.stack([_column(vertex, c, src) for c in ("nx", "ny", "nz")], axis=1)
        length = np.linalg.norm(given, axis=1)
        ok = length > 0  # zero normals in the file fall back to computed ones
        normals = normals.astype(np.float64)
        normals[ok] = given[ok] / length[ok, None]
    uvs = None
    for a, b in UV_NAMES:
        if a in props and b in props:
            uvs = np.stack([_column(vertex, a, src), _column(vertex, b, src)], axis=1)
            break
    return Mesh(
        positions=positions,
        normals=normals,
        uvs=uvs,
        triangles=triangles,
        triangle_material=np.zeros(len(triangles), dtype=np.int32),
        name=path.stem,
        source=src,
        normals_from_file=from_file,
    )
