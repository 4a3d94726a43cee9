"""Vertex stage: object → world → view → clip space."""

from __future__ import annotations

import numpy as np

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


def to_clip(world: np.ndarray, view: np.ndarray, proj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions to clip coordinates and eye-space depth.

    Returns
    -------
    clip : numpy.ndarray, float64 (N, 4)
        P · V · p.
    depth : numpy.ndarray, float64 (N,)
        Distance along the camera's forward axis, -z_view.
    """
    p = np.asarray(world, np.float64)
    v = p @ view[:3, :3].T + view[:3, 3]
    clip = v @ proj[:3, :3].T + proj[:3, 3]
    w = v @ proj[3, :3] + proj[3, 3]
    return np.ascontiguousarray(np.column_stack([clip, w])), np.ascontiguousarray(-v[:, 2])
