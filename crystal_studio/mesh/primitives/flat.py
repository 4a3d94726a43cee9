"""Flat-faced primitives: the floor plane and the cube."""

from __future__ import annotations

import numpy as np

from ..model import Mesh
from ._common import new_mesh as _mesh


def plane(subdivisions: int) -> Mesh:
    """2 × 2 grid in the XZ plane facing +Y; u along +X, v along -Z."""
    n = subdivisions
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1))  # j rows (along -Z), i columns
    u, v = i.ravel() / n, j.ravel() / n
    positions = np.stack([2.0 * u - 1.0, np.zeros_like(u), 1.0 - 2.0 * v], axis=1)
    normals = np.tile([0.0, 1.0, 0.0], (len(u), 1))

    def vid(ii, jj):
        return jj * (n + 1) + ii

    ii, jj = np.meshgrid(np.arange(n), np.arange(n))
    a, b, c, d = vid(ii, jj), vid(ii + 1, jj), vid(ii + 1, jj + 1), vid(ii, jj + 1)
    # Seen from +Y with -Z up, (u, v) is an unmirrored frame: a b c d is counter-clockwise.
    tris = np.stack([a, b, c, a, c, d], axis=-1).reshape(-1, 3)
    return _mesh("plane", positions, normals, np.stack([u, v], 1), tris)


# Per face: outward normal, "right" and "up" with right × up = normal (UV frame).
_CUBE_FACES = [
    ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
    ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
    ((0, 1, 0), (1, 0, 0), (0, 0, -1)),
    ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
    ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
    ((0, 0, -1), (-1, 0, 0), (0, 1, 0)),
]


def cube() -> Mesh:
    """Cube spanning -1..1: 24 vertices, flat normals, each face UV 0..1."""
    corner_uv = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], dtype=np.float64)
    pos, nrm, uvs, tris = [], [], [], []
    for f, (n, r, up) in enumerate(_CUBE_FACES):
        n, r, up = (np.asarray(x, dtype=np.float64) for x in (n, r, up))
        for cu, cv in corner_uv:
            pos.append(n + (2 * cu - 1) * r + (2 * cv - 1) * up)
            nrm.append(n)
            uvs.append((cu, cv))
        b = 4 * f
        tris += [(b, b + 1, b + 2), (b, b + 2, b + 3)]
    return _mesh("cube", np.array(pos), np.array(nrm), np.array(uvs), np.array(tris))
