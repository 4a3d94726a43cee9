"""The mesh data model: plain, immutable arrays plus the materials the file defines.

A :class:`Mesh` is what every loader and primitive produces and what the scene
compiler consumes. Its arrays are C-contiguous, of fixed dtypes and read-only, so
a mesh can be shared (the loader cache hands out the same object) and hashed once.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import MeshError

#: The identity UV transform ``(a, b, c, d, e, f)``: u' = a u + b v + c, v' = d u + e v + f.
IDENTITY_UV = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)


@dataclass(frozen=True, eq=False)
class FileMap:
    """A texture a mesh file names: where its image is and how it lies on the UVs.

    Attributes
    ----------
    path : str or None
        The file name as written (MTL options removed; a ``file:`` or relative glTF URI
        decoded), None when the image is embedded.
    data : bytes or None
        The encoded image when the file embeds it (a ``.glb`` buffer view, a ``data:``
        URI); then ``path`` is None.
    uv : tuple of 6 float
        UV transform on the mesh's UVs (OBJ convention, v up), as
        :func:`renderer.transforms.uv_affine` gives it: from MTL ``-o`` / ``-s``, or glTF's
        KHR_texture_transform.
    wrap : {"repeat", "clamp"}
        Outside UVs 0..1 (MTL ``-clamp on``, a glTF sampler's CLAMP_TO_EDGE).
    where : str
        Who named it, for messages: ``"box.mtl" line 12`` or ``"car.glb" materials[0].
        normalTexture``.
    """

    path: str | None = None
    data: bytes | None = None
    uv: tuple[float, ...] = IDENTITY_UV
    wrap: str = "repeat"
    where: str = ""

    @cached_property
    def key(self) -> str:
        """What identifies the image: its path, or a digest of the embedded bytes."""
        if self.data is not None:
            return "embedded:" + hashlib.sha1(self.data).hexdigest()
        return f"path:{self.path}"


@dataclass(frozen=True, eq=False)
class FileMaterial:
    """A material a mesh file defines (an MTL ``newmtl`` block or a glTF material).

    Every value is None where the file does not give it. Map paths resolve against
    ``base_dir`` (the MTL's folder), then ``extra_dirs`` (the mesh file's folder).

    Attributes
    ----------
    name : str
        The name faces use (``usemtl``, a glTF material's name or ``material_<i>``).
    base_color : tuple of 3 float or None
        Diffuse colour, linear (MTL ``Kd``, glTF ``baseColorFactor``).
    specular_color : tuple of 3 float or None
        MTL ``Ks``.
    shininess : float or None
        Blinn-Phong exponent (MTL ``Ns``).
    opacity : float or None
        MTL ``d`` (or ``1 - Tr``), glTF baseColorFactor's alpha. Read and shown; the
        renderer draws every surface opaque.
    diffuse_map, specular_map, normal_map : FileMap or None
        ``map_Kd`` / baseColorTexture, ``map_Ks``, and the normal map (``norm``,
        ``map_Kn``, ``map_Bump`` / ``bump``, glTF normalTexture).
    normal_scale : float or None
        The normal map's strength: MTL ``-bm``, glTF normalTexture ``scale``.
    bump : bool
        The normal map came from a bump statement (``map_Bump`` / ``bump``), which may
        hold a height map rather than a normal map: a grey image is turned into a
        normal map when it is loaded.
    where : str
        Where the material is defined, for messages.
    """

    name: str
    base_color: tuple[float, float, float] | None = None
    specular_color: tuple[float, float, float] | None = None
    shininess: float | None = None
    opacity: float | None = None
    diffuse_map: FileMap | None = None
    specular_map: FileMap | None = None
    normal_map: FileMap | None = None
    normal_scale: float | None = None
    bump: bool = False
    base_dir: str | None = None
    extra_dirs: tuple[str, ...] = ()
    where: str = ""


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
    materials : tuple of FileMaterial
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
    materials: tuple[FileMaterial, ...] = ()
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
