"""Meshes: OBJ/MTL, PLY and STL reading, procedural primitives, normals and statistics.

:func:`load_mesh` is the entry point the scene compiler uses; it accepts a path,
``{"path": ...}`` or a primitive spec and caches what it built.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

from ..cache import LRUCache
from ..errors import MeshError
from ..resources import resolve_path
from .meshjson import read_mesh_json
from .model import Mesh, MtlMaterial
from .normals import face_normals, vertex_normals
from .obj import read_obj
from .ply import read_ply
from .primitives import canonical_spec, list_primitives, make_primitive
from .stats import mesh_stats
from .stl import read_stl

__all__ = [
    "Mesh",
    "MtlMaterial",
    "clear_mesh_cache",
    "face_normals",
    "list_primitives",
    "load_mesh",
    "make_primitive",
    "mesh_stats",
    "read_obj",
    "read_ply",
    "read_stl",
    "vertex_normals",
]

#: The reader of each file format load_mesh reads, by lower-case suffix.
_READERS = {".obj": read_obj, ".ply": read_ply, ".stl": read_stl, ".json": read_mesh_json}
#: File formats load_mesh reads, by lower-case suffix.
SUPPORTED_SUFFIXES = tuple(_READERS)
#: How many meshes the in-process cache keeps (least recently used go first).
CACHE_SIZE = 16

_cache: LRUCache[Mesh] = LRUCache(CACHE_SIZE)


def clear_mesh_cache() -> None:
    """Forget every cached mesh."""
    _cache.clear()


def _path_of(spec) -> str | os.PathLike:
    """The path in a path or ``{"path": ...}`` spec."""
    if isinstance(spec, (str, os.PathLike)):
        return spec
    extra = sorted(set(spec) - {"path"})
    if extra:
        raise MeshError(f"mesh spec: unexpected key(s) {', '.join(map(repr, extra))}; "
                        "expected 'path' or 'primitive' with its parameters", source="mesh")
    path = spec["path"]
    if not isinstance(path, (str, os.PathLike)):
        raise MeshError(f"mesh spec 'path': expected a string, found {type(path).__name__}",
                        source="mesh")
    return path


def load_mesh(spec, base_dir: str | os.PathLike | None = None) -> Mesh:
    """Load a mesh file or build a primitive, with an in-process cache.

    Parameters
    ----------
    spec : str, path-like or mapping
        A path, ``{"path": "head.obj"}`` or a primitive spec such as
        ``{"primitive": "uv_sphere", "segments": 64}``. A Mesh is returned as is.
    base_dir : path-like, optional
        The folder relative paths resolve against first (the scene file's folder),
        then the bundled resources (see :func:`crystal_studio.resources.resolve_path`).

    Returns
    -------
    Mesh
        Shared between callers: its arrays are read-only. Files are cached by
        (resolved path, mtime, size), primitives by their canonical spec.

    Raises
    ------
    MeshError
        Malformed spec, unsupported format or unreadable file.
    ResourceError
        When the file is found nowhere.
    """
    if isinstance(spec, Mesh):
        return spec
    if isinstance(spec, Mapping) and "primitive" in spec:
        if "path" in spec:
            raise MeshError("mesh spec: give either 'path' or 'primitive', not both",
                            source="mesh")
        canon = canonical_spec(spec)
        key = ("primitive", json.dumps(canon, sort_keys=True))
        return _cache.get(key, lambda: make_primitive(canon))
    if not isinstance(spec, (str, os.PathLike, Mapping)):
        raise MeshError(f"expected a mesh path, {{'path': ...}} or {{'primitive': ...}}, "
                        f"found {type(spec).__name__}", source="mesh")
    if isinstance(spec, Mapping) and "path" not in spec:
        raise MeshError("mesh spec: expected a 'path' or 'primitive' key, found "
                        f"{', '.join(map(repr, spec)) or 'none'}", source="mesh")
    path = _path_of(spec)
    suffix = Path(path).suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        raise MeshError(f"unsupported mesh format '{suffix or '(none)'}'; expected "
                        f"{' or '.join(SUPPORTED_SUFFIXES)}", source=path)
    resolved = resolve_path(path, base_dir, what="mesh")
    try:
        st = resolved.stat()
    except OSError as exc:
        raise MeshError(f"cannot open: {exc.strerror or exc}", source=resolved) from None
    key = ("file", str(resolved), st.st_mtime_ns, st.st_size)
    return _cache.get(key, lambda: _READERS[suffix](resolved))
