"""Vertex stage: object → world → view → clip space."""

from __future__ import annotations

import numpy as np
from numba import njit

from . import config as C
from .threads import claim, parallel_items
from .transforms import normal_matrix


def transform_points(points: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """Apply a 4×4 affine matrix to (N, 3) points; returns float32 (N, 3)."""
    m = np.asarray(matrix, np.float64)
    p = np.asarray(points, np.float64)
    with np.errstate(over="ignore"):  # beyond float32 becomes inf; callers check
        return np.ascontiguousarray(p @ m[:3, :3].T + m[:3, 3], dtype=np.float32)


def transform_normals(normals: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """Transform (N, 3) normals by the inverse-transpose of ``matrix`` and renormalise."""
    n = np.asarray(normals, np.float64) @ normal_matrix(matrix).T
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    return np.ascontiguousarray(n, dtype=np.float32)


def transform_tangents(tangents: np.ndarray, signs: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """Transform (N, 3) tangents and (N,) signs by ``matrix``; returns float32 (N, 4).

    A tangent is a surface direction, so it maps by the linear part M (not the
    normal matrix) and is renormalised. A mirroring M (det M < 0) reverses
    N × T relative to the surface, so the handedness sign flips with it.
    """
    m = np.asarray(matrix, np.float64)[:3, :3]
    t = np.asarray(tangents, np.float64) @ m.T
    length = np.linalg.norm(t, axis=1, keepdims=True)
    t = np.divide(t, length, out=np.zeros_like(t), where=length > 0)
    flip = -1.0 if np.linalg.det(m) < 0 else 1.0
    w = np.asarray(signs, np.float64).reshape(-1, 1) * flip
    return np.ascontiguousarray(np.hstack([t, w]), dtype=np.float32)


#: Vertices per work item of the vertex stage.
_CHUNK = 8192


@njit(**C.KERNEL)
def _to_clip(counter, p, view, proj, clip, depth):
    # v = V · (p, 1); clip = P · (v, 1); depth = -v_z (OpenGL view space looks down -Z).
    n = p.shape[0]
    while True:
        k = claim(counter)
        start = k * _CHUNK
        if start >= n:
            return
        for i in range(start, min(start + _CHUNK, n)):
            x, y, z = np.float64(p[i, 0]), np.float64(p[i, 1]), np.float64(p[i, 2])
            vx = view[0, 0] * x + view[0, 1] * y + view[0, 2] * z + view[0, 3]
            vy = view[1, 0] * x + view[1, 1] * y + view[1, 2] * z + view[1, 3]
            vz = view[2, 0] * x + view[2, 1] * y + view[2, 2] * z + view[2, 3]
            for r in range(4):
                clip[i, r] = proj[r, 0] * vx + proj[r, 1] * vy + proj[r, 2] * vz + proj[r, 3]
            depth[i] = -vz


def to_clip(world: np.ndarray, view: np.ndarray, proj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions to clip coordinates and eye-space depth.

    A Numba kernel rather than NumPy's matrix product: that hands small products to
    BLAS threads, which then spin and take the cores from the raster and shading
    threads.

    Returns
    -------
    clip : numpy.ndarray, float64 (N, 4)
        P · V · p.
    depth : numpy.ndarray, float64 (N,)
        Distance along the camera's forward axis, -z_view.
    """
    p = np.ascontiguousarray(world)
    if p.dtype not in (np.float32, np.float64):
        p = p.astype(np.float64)
    n = len(p)
    clip = np.empty((n, 4), np.float64)
    depth = np.empty(n, np.float64)
    view = np.ascontiguousarray(view, np.float64)
    proj = np.ascontiguousarray(proj, np.float64)
    parallel_items(_to_clip, (n + _CHUNK - 1) // _CHUNK, p, view, proj, clip, depth)
    return clip, depth
