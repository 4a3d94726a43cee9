"""Per-object tangent frames: ``seed``, ``per_fragment`` and ``mikktspace``.

:func:`tangent_frames` is the entry point: a pure function of the mesh's content
and the mode (its kernel results are cached by content hash), returning a
:class:`TangentFrames` whose ``mesh`` has the same triangles in the same order as
the input but may have more vertices (MikkTSpace splits a vertex whose corners
get different frames). A mesh that carries stored frames (a mesh JSON file with
``tan`` / ``binorm`` / ``tangent_sign``) gets them back as they are, mode ``"file"``.

Modes:

``seed``
    The original student project's method (see :mod:`.seed`): unit face
    tangents from UV gradients averaged per vertex, Gram-Schmidt against the
    normal, handedness kept.
``per_fragment``
    The renderer evaluates dP/du and dP/dv per pixel from the triangle's
    position and UV deltas (:func:`face_tangents`). For display and export the
    vertex frames of this mode are the ``seed`` ones.
``mikktspace``
    Compatible with MikkTSpace (Blender, Substance, Marmoset, glTF), see
    :mod:`.mikktspace`.

Wherever the UVs give no frame (a mesh without UVs, zero-area UV triangles all
around a vertex) the frame comes from the normal alone (:mod:`.fallback`);
``fallback_count`` says at how many vertices.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ...cache import LRUCache
from ...errors import MeshError
from ..model import Mesh

# The kernels (fallback, mikktspace, seed, stats: Numba) load on first use, so the scene
# model and the studio window come up without importing Numba.
_LAZY = {"fallback_tangents": "fallback", "tangent_stats": "stats"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "MODES",
    "TangentFrames",
    "clear_tangent_cache",
    "face_tangents",
    "fallback_tangents",
    "tangent_frames",
    "tangent_stats",
]

#: The modes :func:`tangent_frames` computes (a mesh with stored frames reports "file").
MODES = ("seed", "per_fragment", "mikktspace")
#: The modes a scene object names: also "file" (the stored frames) and "auto" (those
#: when the mesh stores them, else MikkTSpace).
SCENE_MODES = ("auto", "file", *MODES)
#: How many meshes' frames the in-process cache keeps.
CACHE_SIZE = 8

_cache: LRUCache[tuple] = LRUCache(CACHE_SIZE)


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class TangentFrames:
    """Per-vertex tangent frames of a mesh.

    Attributes
    ----------
    mesh : Mesh
        The mesh the frames belong to: the input itself, or a copy with split
        vertices (same triangles in the same order, indices remapped, same
        per-triangle materials).
    tangents : ndarray, (N, 3) float32
        Unit, perpendicular to ``mesh.normals`` (stored ``"file"`` frames are
        returned as they are).
    bitangents : ndarray, (N, 3) float32
        ``signs · cross(normal, tangent)``.
    signs : ndarray, (N,) float32
        Handedness, +1 or -1 (-1 where the UVs are mirrored).
    mode : str
        ``"seed"``, ``"per_fragment"``, ``"mikktspace"`` or ``"file"``.
    fallback_count : int
        Vertices of ``mesh`` whose frame was built from the normal alone
        (no UVs, or only zero-area UV triangles around them).
    """

    mesh: Mesh
    tangents: np.ndarray
    bitangents: np.ndarray
    signs: np.ndarray
    mode: str
    fallback_count: int

    def to_mesh(self) -> Mesh:
        """``mesh`` carrying these frames as its stored tangents (for saving)."""
        return dataclasses.replace(
            self.mesh, tangents=self.tangents, bitangents=self.bitangents,
            tangent_signs=self.signs,
        )


def face_tangents(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-triangle surface derivatives for per-fragment tangent frames.

    With e1 = p1 - p0, e2 = p2 - p0, UV deltas (du1, dv1), (du2, dv2) and
    det = du1·dv2 - du2·dv1: dP/du = (dv2·e1 - dv1·e2) / det and
    dP/dv = (du1·e2 - du2·e1) / det (object space, not normalised).

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    dpdu, dpdv : ndarray, (M, 3) float32
        Zero on degenerate triangles.
    degenerate : ndarray, (M,) bool
        True where the triangle has zero area in UV space (relative tolerance of
        :mod:`crystal_studio.mesh.stats`) or in 3D, and everywhere on a mesh
        without UVs; the renderer then uses the vertex frames.
    """
    from .seed import face_derivatives

    m = mesh.triangle_count
    if mesh.uvs is None:
        z = np.zeros((m, 3), dtype=np.float32)
        return z, z.copy(), np.ones(m, dtype=np.bool_)
    return face_derivatives(mesh.positions, mesh.uvs, mesh.triangles)


def _seed(mesh: Mesh):
    from .fallback import unit_normals
    from .seed import seed_frames

    n = unit_normals(mesh.normals)
    if mesh.uvs is None:
        t = np.zeros((mesh.vertex_count, 3))
        return t, np.ones(mesh.vertex_count), np.ones(mesh.vertex_count, dtype=np.bool_)
    dpdu, dpdv, degenerate = face_tangents(mesh)
    return seed_frames(n, mesh.triangles, dpdu, dpdv, degenerate)


def _compute(mesh: Mesh, mode: str) -> tuple:
    """(triangles or None, source vertex or None, tangents, bitangents, signs, fallback)."""
    from .fallback import finish_frames
    from .mikktspace import mikktspace_groups, split_vertices

    if mode in ("seed", "per_fragment"):
        t, s, fb = _seed(mesh)
        return (None, None, *finish_frames(mesh.normals, np.arange(len(t)), t, s, fb))
    if mesh.uvs is None or mesh.triangle_count == 0:
        nv = mesh.vertex_count
        return (None, None, *finish_frames(mesh.normals, np.arange(nv), np.zeros((nv, 3)),
                                           np.ones(nv), np.ones(nv, dtype=np.bool_)))
    cid, gt, gs, _ = mikktspace_groups(mesh.positions, mesh.normals, mesh.uvs,
                                        mesh.triangles)
    tri, src, rep = split_vertices(mesh.triangles, mesh.vertex_count, cid)
    ng = len(gt)
    # The frame of each output vertex: its group's, MikkTSpace's default where no
    # group reached it (as Blender reports it: (1, 0, 0) made perpendicular, sign
    # -1), the fallback frame where no triangle uses it.
    fid = np.where(rep >= 0, cid[np.maximum(rep, 0)], -1)
    grouped = fid >= 0
    grouped[grouped] = fid[grouped] < ng
    gid = np.where(grouped, fid, 0)
    tangents = gt[gid] if ng else np.zeros((len(src), 3))
    signs = gs[gid] if ng else np.ones(len(src))
    out = finish_frames(mesh.normals, src, tangents, signs, ~grouped,
                        mikk_default=fid >= 0)
    identity = len(src) == mesh.vertex_count
    return (None if identity else tri, None if identity else src, *out)


def _split_mesh(mesh: Mesh, tri: np.ndarray, src: np.ndarray) -> Mesh:
    return dataclasses.replace(
        mesh,
        positions=mesh.positions[src],
        normals=mesh.normals[src],
        uvs=None if mesh.uvs is None else mesh.uvs[src],
        triangles=tri,
        tangents=None,
        bitangents=None,
        tangent_signs=None,
    )


def tangent_frames(mesh: Mesh, mode: str = "mikktspace", *,
                   use_stored: bool = True) -> TangentFrames:
    """Tangent frames of a mesh.

    Parameters
    ----------
    mesh : Mesh
    mode : {"auto", "file", "seed", "per_fragment", "mikktspace"}
        How to compute them (see the module docstring); "auto" and "file" return the
        mesh's stored frames, and compute MikkTSpace for a mesh without any.
    use_stored : bool
        For a computed mode: when the mesh carries stored frames, return those (mode
        ``"file"``) instead of computing; False recomputes with ``mode``.

    Returns
    -------
    TangentFrames
        Arrays are read-only. ``frames.mesh`` is ``mesh`` itself unless vertices
        were split.

    Raises
    ------
    MeshError
        Unknown mode.
    """
    if mode in ("auto", "file"):
        mode, use_stored = "mikktspace", True
    elif mode not in MODES:
        raise MeshError(f"unknown tangent mode {mode!r}; expected one of "
                        f"{', '.join(SCENE_MODES)}", source="tangents")
    if use_stored and mesh.tangents is not None:
        return TangentFrames(mesh, mesh.tangents, mesh.bitangents, mesh.tangent_signs,
                             "file", 0)
    key = (mesh.content_hash, mode)
    tri, src, t, b, s, fb = _cache.get(
        key, lambda: tuple(None if a is None else _frozen(a) for a in _compute(mesh, mode))
    )
    out_mesh = mesh if tri is None else _split_mesh(mesh, tri, src)
    if mesh.tangents is not None and tri is None:
        out_mesh = dataclasses.replace(mesh, tangents=None, bitangents=None, tangent_signs=None)
    return TangentFrames(out_mesh, t, b, s, mode, int(np.count_nonzero(fb)))


def clear_tangent_cache() -> None:
    """Forget every cached result."""
    _cache.clear()
