"""Tangent-frame glyphs, UV seams and mirrored triangles of a mesh, as plain arrays.

What the studio's 3D preview and UV view draw of a mesh's tangent frames, seams and
flips (moved here from ``ui/tbn.py``: none of it needs Qt or VTK). Everything comes
from the domain: :func:`crystal_studio.mesh.tangents.tangent_frames` (the frames the
renderer uses, in the object's chosen mode) and the position-space topology of
:mod:`crystal_studio.mesh.topology` (so the seams drawn are the seams
``crystal-studio mesh inspect`` counts).

Where glyphs sit:

``seed`` / ``mikktspace`` / ``file``
    One frame per vertex of ``frames.mesh`` (MikkTSpace may split vertices: a
    split vertex shows one frame per split).
``per_fragment``
    The renderer builds the frame per pixel from the triangle's dP/du, dP/dv and the
    interpolated normal. ``at="centroids"`` shows that frame at each triangle's
    centroid (the normal interpolated there); ``at="vertices"`` shows the seed
    vertex frames, which is what a mesh JSON export of this mode stores.

:func:`segments` packs line segments as points and index pairs, so the preview's
worker thread hands the GUI thread arrays ready to draw.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mesh import Mesh
from .mesh.tangents import TangentFrames, face_tangents, tangent_frames
from .mesh.topology import half_edges, position_classes

#: Where per_fragment glyphs are placed (see the module docstring).
PLACEMENTS = ("centroids", "vertices")


@dataclass(frozen=True)
class Glyphs:
    """Frames to draw, in object space.

    ``origins`` (K, 3), ``tangents`` / ``bitangents`` / ``normals`` (K, 3) unit-ish
    float64, ``signs`` (K,) ±1. ``mode`` is the frames' mode (``"file"`` for stored
    frames) and ``placement`` says where they sit: ``"vertices"`` or
    ``"centroids"``. ``fallback_count``: vertices (or triangles, at centroids)
    whose frame came from the normal alone.
    """

    origins: np.ndarray
    tangents: np.ndarray
    bitangents: np.ndarray
    normals: np.ndarray
    signs: np.ndarray
    mode: str
    placement: str
    fallback_count: int

    def __len__(self) -> int:
        return len(self.origins)

    def short(self) -> str:
        """A few words for a toolbar: the mode and where the frames sit."""
        if self.mode == "per_fragment":
            return "per-face frames" if self.placement == "centroids" else "seed vertex frames"
        return "stored frames" if self.mode == "file" else f"{self.mode} frames"

    def describe(self) -> str:
        """One line for the UI: which frames these are and where they sit."""
        if self.mode == "file":
            what = "frames stored in the mesh file, at vertices"
        elif self.mode == "per_fragment" and self.placement == "centroids":
            what = "per_fragment: per-face frames (dP/du) at triangle centroids"
        elif self.mode == "per_fragment":
            what = "per_fragment: seed vertex frames (what export stores)"
        else:
            what = f"{self.mode} frames at vertices"
        if self.fallback_count:
            what += f" · {self.fallback_count} from the normal alone"
        return what


def _unit_rows(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, np.float64)
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def frames_of(mesh: Mesh, mode: str) -> TangentFrames:
    """The frames the renderer uses for an object in ``mode``."""
    # What the renderer uses: stored frames for "auto" / "file", else computed ones.
    return tangent_frames(mesh, mode, use_stored=mode in ("auto", "file"))


def centroid_frames(mesh: Mesh) -> tuple[np.ndarray, ...]:
    """Per-triangle per-fragment frames at the centroids, in object space.

    N = the normalised mean of the corner normals (the interpolated normal at the
    centroid); T = dP/du Gram-Schmidt against N; sign = sign((N × T) · dP/dv);
    B = sign · N × T, as :func:`renderer.tangent.fragment_tangent` and ``perturb``
    compute them. Degenerate UV triangles get the renderer's fallback (a tangent
    from the normal alone, sign +1).

    Returns
    -------
    origins, tangents, bitangents, normals, signs, degenerate
    """
    tri = mesh.triangles
    p = mesh.positions.astype(np.float64)
    origins = p[tri].mean(axis=1)
    n = _unit_rows(mesh.normals.astype(np.float64)[tri].sum(axis=1))
    dpdu, dpdv, degenerate = face_tangents(mesh)
    dpdu = dpdu.astype(np.float64)
    dpdv = dpdv.astype(np.float64)
    t = dpdu - n * np.einsum("ij,ij->i", n, dpdu)[:, None]
    t = _unit_rows(t)
    bad = degenerate | (np.linalg.norm(t, axis=1) == 0)
    if bad.any():
        from .mesh.tangents import fallback_tangents  # Numba, on first use

        t[bad] = fallback_tangents(n[bad])
    signs = np.where(np.einsum("ij,ij->i", np.cross(n, t), dpdv) >= 0, 1.0, -1.0)
    signs[bad] = 1.0
    b = signs[:, None] * np.cross(n, t)
    return origins, t, b, n, signs, bad


def glyphs(mesh: Mesh, mode: str, at: str = "centroids") -> Glyphs:
    """The frames to draw for an object whose tangent mode is ``mode``.

    ``at`` only matters for ``per_fragment`` (see the module docstring).
    """
    frames = frames_of(mesh, mode)
    if frames.mode == "per_fragment" and at == "centroids" and mesh.triangle_count:
        o, t, b, n, s, bad = centroid_frames(mesh)
        return Glyphs(o, t, b, n, s, "per_fragment", "centroids", int(np.count_nonzero(bad)))
    fm = frames.mesh
    return Glyphs(fm.positions.astype(np.float64), frames.tangents.astype(np.float64),
                  frames.bitangents.astype(np.float64), _unit_rows(fm.normals),
                  frames.signs.astype(np.float64), frames.mode, "vertices",
                  int(frames.fallback_count))


def to_world(g: Glyphs, model: np.ndarray, normal_matrix: np.ndarray) -> tuple[np.ndarray, ...]:
    """Origins, T, B, N transformed like the mesh: points and surface directions (T, B)
    by the model matrix, normals by the normal matrix; directions renormalised."""
    m = np.asarray(model, np.float64)
    nm = np.asarray(normal_matrix, np.float64)
    origins = g.origins @ m[:3, :3].T + m[:3, 3]
    return (origins, _unit_rows(g.tangents @ m[:3, :3].T), _unit_rows(g.bitangents @ m[:3, :3].T),
            _unit_rows(g.normals @ nm[:3, :3].T))


def sample(count: int, cap: int) -> np.ndarray:
    """At most ``cap`` indices of ``count``, evenly spread and the same every call."""
    if count <= cap:
        return np.arange(count)
    return np.sort(np.random.default_rng(0).choice(count, cap, replace=False))


# --- seams and flips ---------------------------------------------------------------------


def seam_half_edges(mesh: Mesh) -> np.ndarray:
    """(M, 3) bool: corner k → k+1 of each triangle lies on a UV seam.

    A seam is a position edge (vertices grouped by exact position, as in
    :func:`crystal_studio.mesh.topology.topology_stats`) shared by two or more
    triangles whose corners at its ends carry different uvs. Both sides of a seam
    are marked, so in UV space each seam shows as two edges.
    """
    m = mesh.triangle_count
    if mesh.uvs is None or m == 0:
        return np.zeros((m, 3), dtype=bool)
    va, vb, real, forward, key = half_edges(mesh)
    key = np.where(real, key, -1 - np.arange(len(key)))  # collapsed edges: each alone
    uv = mesh.uvs
    v_lo, v_hi = np.where(forward, va, vb), np.where(forward, vb, va)
    ends = np.concatenate([uv[v_lo], uv[v_hi]], axis=1)
    order = np.argsort(key, kind="stable")
    k = key[order]
    n = len(k)
    starts = np.flatnonzero(np.concatenate([[True], k[1:] != k[:-1]]))
    counts = np.diff(np.append(starts, n))
    first = np.repeat(starts, counts)
    differs = np.any(ends[order] != ends[order][first], axis=1)
    split = np.logical_or.reduceat(differs, starts) & (counts >= 2)
    out = np.zeros(n, dtype=bool)
    out[order] = np.repeat(split, counts)
    return (out & real).reshape(m, 3)


def uv_seam_edges(mesh: Mesh) -> np.ndarray:
    """(K, 2) vertex index pairs, one per seam position edge (for drawing in 3D).

    ``len`` equals ``topology_stats(mesh)["uv_seam_edges"]``.
    """
    half = seam_half_edges(mesh)
    if not half.any():
        return np.zeros((0, 2), np.int64)
    tri = mesh.triangles.astype(np.int64)
    f, c = np.nonzero(half)
    pairs = np.stack([tri[f, c], tri[f, (c + 1) % 3]], axis=1)
    pid, count = position_classes(mesh.positions)
    ends = np.sort(pid[pairs], axis=1)
    _, keep = np.unique(ends[:, 0] * count + ends[:, 1], return_index=True)
    return pairs[np.sort(keep)]


def flipped_triangles(frames: TangentFrames) -> np.ndarray:
    """Indices of left-handed triangles: most of their corner signs are -1 (mirrored UVs).

    The count equals ``tangent_stats(...)["handedness_flips"]``; the triangle order of
    ``frames.mesh`` is the input mesh's.
    """
    tri = frames.mesh.triangles
    if len(tri) == 0:
        return np.zeros(0, np.int64)
    return np.flatnonzero(frames.signs[tri].sum(axis=1) < 0)


# --- line segments -----------------------------------------------------------------------


def segments(starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segments ``starts[k]`` → ``ends[k]`` as (points (2K, 3) float32, pairs (K, 2)
    int64): segment k joins points 2k and 2k + 1 (VTK line cells, ready to wrap)."""
    starts = np.asarray(starts, np.float32).reshape(-1, 3)
    ends = np.asarray(ends, np.float32).reshape(-1, 3)
    n = len(starts)
    pts = np.empty((2 * n, 3), np.float32)
    pts[0::2], pts[1::2] = starts, ends
    return pts, np.arange(2 * n, dtype=np.int64).reshape(n, 2)


def subset(g: Glyphs, idx: np.ndarray) -> Glyphs:
    """The glyphs ``idx`` of ``g`` (same mode and placement)."""
    return Glyphs(g.origins[idx], g.tangents[idx], g.bitangents[idx], g.normals[idx],
                  g.signs[idx], g.mode, g.placement, g.fallback_count)
