"""Meshes: OBJ/MTL, PLY and STL reading, procedural primitives, normals and statistics.

:func:`load_mesh` is the entry point the scene compiler uses; it accepts a path,
``{"path": ...}`` or a primitive spec and caches what it built.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from urllib.parse import urlsplit

from ..cache import LRUCache
from ..errors import MeshError, ResourceError, os_reason
from ..resources import ResourceRef, as_ref, resolve
from .gltf import read_gltf
from .meshjson import read_mesh_json
from .model import FileMap, FileMaterial, Mesh
from .normals import crease, face_normals, vertex_normals
from .obj import AUTO_SMOOTH_DEG, read_obj
from .ply import read_ply
from .primitives import canonical_spec, list_primitives, make_primitive
from .stats import mesh_stats
from .stl import read_stl

__all__ = [
    "Mesh",
    "FileMap",
    "FileMaterial",
    "clear_mesh_cache",
    "face_normals",
    "list_primitives",
    "load_mesh",
    "loaded_mesh",
    "make_primitive",
    "mesh_stats",
    "read_gltf",
    "read_obj",
    "read_ply",
    "read_stl",
    "vertex_normals",
]

#: The reader of each file format load_mesh reads, by lower-case suffix.
_READERS = {".obj": read_obj, ".ply": read_ply, ".stl": read_stl, ".json": read_mesh_json,
            ".gltf": read_gltf, ".glb": read_gltf}
#: File formats load_mesh reads, by lower-case suffix.
SUPPORTED_SUFFIXES = tuple(_READERS)
#: How many meshes the in-process cache keeps (least recently used go first).
CACHE_SIZE = 16

_cache: LRUCache[Mesh] = LRUCache(CACHE_SIZE)
#: The last mesh each spec loaded as, for :func:`loaded_mesh`.
_by_spec: LRUCache[Mesh] = LRUCache(CACHE_SIZE)


def clear_mesh_cache() -> None:
    """Forget every cached mesh."""
    _cache.clear()
    _by_spec.clear()


def _spec_key(spec, base_dir) -> str:
    return json.dumps([spec if isinstance(spec, Mapping) else os.fspath(spec),
                       None if base_dir is None else os.fspath(base_dir)],
                      sort_keys=True, default=str)


def loaded_mesh(spec, base_dir=None) -> Mesh | None:
    """The mesh ``spec`` last loaded as (by :func:`load_mesh`), or None: reads no file,
    so the studio's GUI thread can show a mesh's materials without loading it."""
    if isinstance(spec, Mesh):
        return spec
    try:
        return _by_spec.peek(_spec_key(spec, base_dir))
    except (TypeError, ValueError):
        return None


def _ref_of(spec) -> ResourceRef:
    """The file reference in a path or ``{"path": ..., "url": ..., "sha256": ...}`` spec."""
    if isinstance(spec, (str, os.PathLike)):
        return as_ref(spec)
    extra = sorted(map(str, set(spec) - {"path", "url", "sha256", "smooth_angle_deg"}))
    if extra:
        raise MeshError(f"mesh spec: unexpected key(s) {', '.join(map(repr, extra))}; "
                        "expected 'path' and/or 'url' (and 'sha256'), or 'primitive' with "
                        "its parameters", source="mesh")
    for key in ("path", "url", "sha256"):
        value = spec.get(key)
        if value is not None and not isinstance(value, (str, os.PathLike)):
            raise MeshError(f"mesh spec '{key}': expected a string, found "
                            f"{type(value).__name__}", source="mesh")
    spec = {k: spec.get(k) for k in ("path", "url", "sha256")}
    if isinstance(spec["path"], os.PathLike):
        spec["path"] = os.fspath(spec["path"])
    if spec["path"] is None and spec["url"] is None:
        raise MeshError("mesh spec: expected a 'path' or a 'url'", source="mesh")
    return as_ref(spec)


def _suffix(ref: ResourceRef) -> str:
    """The file format suffix: of the path, else of the URL's last path segment."""
    if ref.path is not None:
        return Path(ref.path).suffix.lower()
    return Path(urlsplit(ref.url).path).suffix.lower()


def load_mesh(spec, base_dir: str | os.PathLike | None = None) -> Mesh:
    """Load a mesh file or build a primitive, with an in-process cache.

    Parameters
    ----------
    spec : str, path-like or mapping
        A path, ``{"path": "head.obj"}`` (with an optional backup ``"url"`` and its
        ``"sha256"``, see :func:`crystal_studio.resources.resolve`) or a primitive spec such as
        ``{"primitive": "uv_sphere", "segments": 64}``. A Mesh is returned as is.
    base_dir : path-like, optional
        The folder relative paths resolve against first (the scene file's folder),
        then the user's data folder and the bundled resources, then the URL.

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
        When the file is found nowhere, or its download fails.
    """
    if isinstance(spec, Mesh):
        return spec
    mesh = _load(spec, base_dir)
    with contextlib.suppress(TypeError, ValueError):
        _by_spec.put(_spec_key(spec, base_dir), mesh)
    return mesh


def _load(spec, base_dir) -> Mesh:
    if isinstance(spec, Mapping) and "primitive" in spec:
        if "path" in spec or "url" in spec:
            raise MeshError("mesh spec: give either 'path' (or 'url') or 'primitive', not both",
                            source="mesh")
        canon = canonical_spec(spec)
        key = ("primitive", json.dumps(canon, sort_keys=True))
        return _cache.get(key, lambda: make_primitive(canon))
    if not isinstance(spec, (str, os.PathLike, Mapping)):
        raise MeshError(f"expected a mesh path, {{'path': ...}} or {{'primitive': ...}}, "
                        f"found {type(spec).__name__}", source="mesh")
    if isinstance(spec, Mapping) and "path" not in spec and "url" not in spec:
        raise MeshError("mesh spec: expected a 'path' or 'primitive' key (or a 'url'), found "
                        f"{', '.join(map(repr, spec)) or 'none'}", source="mesh")
    try:
        ref = _ref_of(spec)
    except ResourceError as exc:
        raise MeshError(f"mesh spec: {exc.message}", source=exc.source or "mesh") from None
    suffix = _suffix(ref)
    if suffix not in SUPPORTED_SUFFIXES:
        raise MeshError(f"unsupported mesh format '{suffix or '(none)'}'; expected "
                        f"{' or '.join(SUPPORTED_SUFFIXES)}", source=ref.label)
    resolved = resolve(ref, base_dir, what="mesh")
    suffix = resolved.suffix.lower()  # a download is named after its URL
    if suffix not in SUPPORTED_SUFFIXES:
        raise MeshError(f"unsupported mesh format '{suffix or '(none)'}'; expected "
                        f"{' or '.join(SUPPORTED_SUFFIXES)}", source=resolved)
    try:
        st = resolved.stat()
    except (OSError, ValueError) as exc:
        raise MeshError(f"cannot open: {os_reason(exc)}", source=resolved) from None
    angle = _smooth_angle(spec)
    key = ("file", str(resolved), st.st_mtime_ns, st.st_size, angle)
    return _cache.get(key, lambda: _read(suffix, resolved, angle))


def _smooth_angle(spec) -> float | None:
    """The ``smooth_angle_deg`` of a mesh spec (None when absent)."""
    value = spec.get("smooth_angle_deg") if isinstance(spec, Mapping) else None
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 180:
        raise MeshError(f"mesh spec 'smooth_angle_deg': expected a number of degrees in "
                        f"0..180, found {value!r}", source="mesh")
    return float(value)


def _read(suffix: str, path: Path, angle: float | None) -> Mesh:
    """Read a mesh file; with ``angle``, its normals computed again, creased there. An STL
    or PLY file without normals is creased at AUTO_SMOOTH_DEG, as an OBJ without any."""
    if suffix == ".obj":
        return read_obj(path, smooth_angle_deg=angle)  # honours smoothing groups too
    mesh = _READERS[suffix](path)
    if angle is None and suffix in (".stl", ".ply") and not mesh.normals_from_file:
        angle = AUTO_SMOOTH_DEG  # no normals in the file: crease as for an OBJ
    return mesh if angle is None else crease(mesh, angle)
