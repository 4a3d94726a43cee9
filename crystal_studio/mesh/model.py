"""The mesh data model: plain, immutable arrays plus the materials of an MTL file.

A :class:`Mesh` is what every loader and primitive produces and what the scene
compiler consumes. Its arrays are C-contiguous, of fixed dtypes and read-only, so
a mesh can be shared (the loader cache hands out the same object) and hashed once.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import MeshError


@dataclass(frozen=True, eq=False)
class MtlMaterial:
    """One ``newmtl`` block of an MTL file.

    Map paths are kept exactly as written in the MTL file (usually relative);
    ``base_dir`` is the MTL file's folder, against which they resolve.
    """

    name: str
    diffuse_map: str | None = None
    normal_map: str | None = None
    specular_map: str | None = None
    kd: tuple[float, float, float] | None = None
    ks: tuple[float, float, float] | None = None
    ns: float | None = None
    base_dir: str | None = None
    #: The ``-bm`` multiplier given on the bump / normal map statement, if any.
    bump_multiplier: float | None = None

    def map_path(self, which: str) -> str | None:
        """The path of a map joined to ``base_dir``.

        Parameters
        ----------
        which : {"diffuse_map", "normal_map", "specular_map"}
            The map to return.

        Returns
        -------
        str or None
            ``base_dir / map`` (or the map as written when it is absolute or there
            is no ``base_dir``); None when the material has no such map.
        """
        value = getattr(self, which)
        if value is None:
            return None
        if self.base_dir is None or os.path.isabs(value):
            return value
        return os.path.join(self.base_dir, value)


def _array(value, dtype, tail: tuple[int, ...], what: str, source) -> np.ndarray:
    """Copy ``value`` to a read-only C-contiguous array of ``dtype`` and shape (n, *tail)."""
    try:
        arr = np.asarray(value, dtype=dtype, order="C")
    except (TypeError, ValueError) as exc:
        raise MeshError(f"{what}: expected a numeric array ({exc})", source=source) from None
    if arr is value or arr.base is not None:
        arr = arr.copy()  # never freeze (or alias) an array the caller still holds
    if arr.ndim != 1 + len(tail) or arr.shape[1:] != tail:
        want = "(n, " + ", ".join(str(t) for t in tail) + ")" if tail else "(n,)"
        raise MeshError(f"{what}: expected shape {want}, found {arr.shape}", source=source)
    arr.setflags(write=False)
    return arr


#: The optional stored tangent-frame fields of a Mesh, all given or all None.
TANGENT_FIELDS = ("tangents", "bitangents", "tangent_signs")


def _tangent_fields(mesh, n: int, src) -> tuple:
    """Validate the stored tangent frames of ``mesh`` (n vertices): arrays or Nones."""
    given = [getattr(mesh, f) is not None for f in TANGENT_FIELDS]
    if not any(given):
        return (None, None, None)
    if not all(given):
        missing = [f for f, g in zip(TANGENT_FIELDS, given, strict=True) if not g]
        raise MeshError(f"tangent frames: expected tangents, bitangents and tangent_signs "
                        f"together, missing {', '.join(missing)}", source=src)
    tan = _array(mesh.tangents, np.float32, (3,), "tangents", src)
    bit = _array(mesh.bitangents, np.float32, (3,), "bitangents", src)
    sgn = _array(mesh.tangent_signs, np.float32, (), "tangent_signs", src)
    for what, arr in (("tangents", tan), ("bitangents", bit), ("tangent_signs", sgn)):
        if len(arr) != n:
            raise MeshError(f"{what}: expected {n} rows like positions, found {len(arr)}",
                            source=src)
        if not np.isfinite(arr).all():
            raise MeshError(f"{what}: expected finite numbers, found nan or inf", source=src)
    if not np.isin(sgn, (-1.0, 1.0)).all():
        bad = int(np.flatnonzero(~np.isin(sgn, (-1.0, 1.0)))[0])
        raise MeshError(f"tangent_signs[{bad}]: expected 1 or -1, found {float(sgn[bad]):g}",
                        source=src)
    return (tan, bit, sgn)


@dataclass(frozen=True, eq=False)
class Mesh:
    """A welded triangle mesh.

    Attributes
    ----------
    positions : ndarray, (N, 3) float32
        Vertex positions.
    normals : ndarray, (N, 3) float32
        Unit vertex normals.
    uvs : ndarray, (N, 2) float32 or None
        Texture coordinates, OBJ convention (v = 0 at the bottom of the image).
    triangles : ndarray, (M, 3) int32
        Vertex indices; counter-clockwise seen from the front.
    triangle_material : ndarray, (M,) int32
        Index into ``materials`` per triangle (0 when there are none).
    materials : tuple of MtlMaterial
        The materials, in the order ``triangle_material`` indexes them.
    name, source : str
        A display name and the file (or None) the mesh came from.
    normals_from_file : bool
        True when every normal was read from the file rather than computed.
    tangents, bitangents : ndarray, (N, 3) float32 or None
        Stored per-vertex tangent frames (from a mesh JSON file), kept as given;
        all three tangent fields are present together or all are None.
    tangent_signs : ndarray, (N,) float32 or None
        Handedness per vertex, +1 or -1: bitangent = sign · cross(normal, tangent).
    """

    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray | None
    triangles: np.ndarray
    triangle_material: np.ndarray
    materials: tuple[MtlMaterial, ...] = ()
    name: str = "mesh"
    source: str | None = None
    normals_from_file: bool = False
    tangents: np.ndarray | None = None
    bitangents: np.ndarray | None = None
    tangent_signs: np.ndarray | None = None

    def __post_init__(self) -> None:
        src = self.source
        pos = _array(self.positions, np.float32, (3,), "positions", src)
        n = len(pos)
        nrm = _array(self.normals, np.float32, (3,), "normals", src)
        uvs = None if self.uvs is None else _array(self.uvs, np.float32, (2,), "uvs", src)
        tri = _array(self.triangles, np.int32, (3,), "triangles", src)
        mat = _array(self.triangle_material, np.int32, (), "triangle_material", src)
        materials = tuple(self.materials)
        if len(nrm) != n or (uvs is not None and len(uvs) != n):
            raise MeshError(
                f"normals / uvs: expected {n} rows like positions, found "
                f"{len(nrm)} / {None if uvs is None else len(uvs)}",
                source=src,
            )
        if not np.isfinite(pos).all():
            raise MeshError("positions: expected finite numbers, found nan or inf", source=src)
        if tri.size and (tri.min() < 0 or tri.max() >= n):
            raise MeshError(f"triangles: expected vertex indices in 0..{n - 1}", source=src)
        if len(mat) != len(tri):
            raise MeshError(
                f"triangle_material: expected {len(tri)} entries, found {len(mat)}", source=src
            )
        if mat.size and (mat.min() < 0 or mat.max() >= max(1, len(materials))):
            raise MeshError(
                f"triangle_material: expected indices in 0..{max(1, len(materials)) - 1}",
                source=src,
            )
        frames = _tangent_fields(self, n, src)
        for field, value in (
            *zip(TANGENT_FIELDS, frames, strict=True),
            ("positions", pos),
            ("normals", nrm),
            ("uvs", uvs),
            ("triangles", tri),
            ("triangle_material", mat),
            ("materials", materials),
        ):
            object.__setattr__(self, field, value)

    @property
    def has_tangents(self) -> bool:
        """True when the mesh carries stored tangent frames."""
        return self.tangents is not None

    @property
    def vertex_count(self) -> int:
        """Number of (welded) vertices."""
        return len(self.positions)

    @property
    def triangle_count(self) -> int:
        """Number of triangles."""
        return len(self.triangles)

    @cached_property
    def content_hash(self) -> str:
        """SHA-1 hex digest of the arrays' shapes and bytes (computed once)."""
        h = hashlib.sha1()
        for field in ("positions", "normals", "uvs", "triangles", "triangle_material"):
            arr = getattr(self, field)
            if arr is None:
                h.update(f"{field}:none;".encode())
                continue
            h.update(f"{field}:{arr.dtype.str}:{arr.shape};".encode())
            h.update(memoryview(arr).cast("B"))
        # Stored frames only when present, so meshes without them keep their old hash.
        for field in TANGENT_FIELDS:
            arr = getattr(self, field)
            if arr is not None:
                h.update(f"{field}:{arr.dtype.str}:{arr.shape};".encode())
                h.update(memoryview(arr).cast("B"))
        return h.hexdigest()

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The axis-aligned bounding box ``(min, max)``, each a (3,) float64 array."""
        if len(self.positions) == 0:
            return np.zeros(3), np.zeros(3)
        return (
            self.positions.min(axis=0).astype(np.float64),
            self.positions.max(axis=0).astype(np.float64),
        )
