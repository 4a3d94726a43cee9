"""The frame a vertex gets when its UVs cannot give one.

A tangent field built from the normal alone: the frame (T, B, N) = (+X, -Z, +Y)
carried along the shortest rotation that takes +Y to N. With
R = I + [v]x + [v]x² / (1 + c), v = Y × N = (n_z, 0, -n_x), c = n_y:

    T = R·X = (1 - n_x² / (1 + n_y),  -n_x,  -n_x n_z / (1 + n_y))

It is continuous everywhere but at N = -Y (no continuous tangent field covers a
sphere), deterministic, and on a +Y-facing plane it gives T = +X, B = -Z — the
plane primitive's u and v directions, so UV-less planes match their textured twin.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from renderer.config import JIT

#: Where 1 + n_y is below this, N is taken as -Y and T = +X.
SINGULAR = 1e-12


def mikktspace_default_tangents(normals) -> np.ndarray:
    """MikkTSpace's default tangent (1, 0, 0) made perpendicular to the normals.

    MikkTSpace leaves a corner that no group reaches (all its triangles have
    zero UV area) at T = (1, 0, 0) with sign -1, which Blender reports as is.
    This is that tangent after one Gram-Schmidt step, so it stays within a small
    angle of Blender's where the normal is far from ±X; where it is within 1e-6
    of ±X, :func:`fallback_tangents` is used instead.

    Returns
    -------
    ndarray, (N, 3) float64
        Unit tangents with T·N = 0 (to rounding).
    """
    n = unit_normals(normals)
    t = np.zeros_like(n)
    t[:, 0] = 1.0
    t -= n * n[:, :1]
    length = np.linalg.norm(t, axis=1)
    ok = length > 1e-6
    t[ok] /= length[ok, None]
    if not ok.all():
        t[~ok] = fallback_tangents(n[~ok])
    return t


def unit_normals(normals) -> np.ndarray:
    """Rows scaled to unit length in float64; zero or non-finite rows become (0, 0, 1)."""
    n = np.asarray(normals, dtype=np.float64)
    length = np.sqrt(np.einsum("ij,ij->i", n, n))
    ok = np.isfinite(length) & (length > 0)
    out = np.empty_like(n)
    out[ok] = n[ok] / length[ok, None]
    out[~ok] = (0.0, 0.0, 1.0)
    return out


def fallback_tangents(normals) -> np.ndarray:
    """Unit tangents perpendicular to the given normals, from the normals alone.

    Parameters
    ----------
    normals : array_like, (N, 3)
        Normals (normalised here; zero rows count as +Z).

    Returns
    -------
    ndarray, (N, 3) float64
        Unit tangents with T·N = 0 (to rounding); the bitangent is cross(N, T)
        and the sign +1.
    """
    n = unit_normals(normals)
    nx, ny, nz = n[:, 0], n[:, 1], n[:, 2]
    one_plus = 1.0 + ny
    singular = one_plus < SINGULAR
    inv = 1.0 / np.where(singular, 1.0, one_plus)
    t = np.stack([1.0 - nx * nx * inv, -nx, -nx * nz * inv], axis=1)
    t[singular] = (1.0, 0.0, 0.0)
    # One Gram-Schmidt step and a normalisation clean up the rounding near N = -Y.
    t -= n * np.einsum("ij,ij->i", t, n)[:, None]
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return t


@njit(**JIT)
def _finish_kernel(nrm, vidx, t, s, fallback, t32, b32, s32):
    """Orthonormalise tangents against unit normals; bitangents = sign · (N × T).

    Row r uses normal ``nrm[vidx[r]]`` (normalised; zero counts as +Z). Rows with
    ``fallback`` set, or whose tangent has no component in the tangent plane,
    are flagged in ``fallback`` and left for the caller to fill.
    """
    for r in range(t.shape[0]):
        v = vidx[r]
        nx, ny, nz = np.float64(nrm[v, 0]), np.float64(nrm[v, 1]), np.float64(nrm[v, 2])
        ln = math.sqrt(nx * nx + ny * ny + nz * nz)
        if ln > 0.0 and ln < math.inf:
            nx, ny, nz = nx / ln, ny / ln, nz / ln
        else:
            nx, ny, nz = 0.0, 0.0, 1.0
        s32[r] = s[r]
        if fallback[r]:
            continue
        # Gram-Schmidt: T - N (N·T), normalised
        d = t[r, 0] * nx + t[r, 1] * ny + t[r, 2] * nz
        tx, ty, tz = t[r, 0] - d * nx, t[r, 1] - d * ny, t[r, 2] - d * nz
        lt = math.sqrt(tx * tx + ty * ty + tz * tz)
        if not lt > 1e-12:
            fallback[r] = True
            continue
        t32[r, 0] = tx / lt
        t32[r, 1] = ty / lt
        t32[r, 2] = tz / lt
        tx, ty, tz = np.float64(t32[r, 0]), np.float64(t32[r, 1]), np.float64(t32[r, 2])
        b32[r, 0] = s[r] * (ny * tz - nz * ty)
        b32[r, 1] = s[r] * (nz * tx - nx * tz)
        b32[r, 2] = s[r] * (nx * ty - ny * tx)


def finish_frames(normals, vertex_of_row, tangents, signs, fallback, mikk_default=False):
    """Unit tangents ⟂ N, bitangents and signs (float32), fallback rows filled.

    Parameters
    ----------
    normals : ndarray, (N, 3) float32
    vertex_of_row : ndarray, (R,) int
        The normal of each row.
    tangents : ndarray, (R, 3) float64
    signs : ndarray, (R,) float64
    fallback : ndarray, (R,) bool
        Rows that need the fallback frame (more are added where the tangent has
        no component in the tangent plane). Not modified.
    mikk_default : bool or ndarray, (R,) bool
        Rows (of those in ``fallback``) to fill with MikkTSpace's default frame
        (:func:`mikktspace_default_tangents`, sign -1) rather than
        :func:`fallback_tangents`; rows added here always get the latter.

    Returns
    -------
    tangents, bitangents : ndarray, (R, 3) float32
    signs : ndarray, (R,) float32
    fallback : ndarray, (R,) bool
    """
    r = len(tangents)
    t32 = np.empty((r, 3), dtype=np.float32)
    b32 = np.empty((r, 3), dtype=np.float32)
    s32 = np.empty(r, dtype=np.float32)
    fb = np.array(fallback, dtype=np.bool_)
    vidx = np.ascontiguousarray(vertex_of_row, dtype=np.int64)
    _finish_kernel(normals, vidx, np.ascontiguousarray(tangents, dtype=np.float64),
                   np.ascontiguousarray(signs, dtype=np.float64), fb, t32, b32, s32)
    if fb.any():
        rows = np.flatnonzero(fb)
        n = unit_normals(normals[vidx[rows]])
        t = fallback_tangents(n)
        s = np.ones(len(rows))
        md = np.asarray(fallback, dtype=np.bool_) & mikk_default
        md = md[rows]
        if md.any():
            t[md] = mikktspace_default_tangents(n[md])
            s[md] = -1.0
        t32[rows] = t
        s32[rows] = s
        b32[rows] = s[:, None] * np.cross(n, t32[rows].astype(np.float64))
    return t32, b32, s32, fb
