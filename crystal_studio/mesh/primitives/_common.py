"""Helpers shared by the primitive builders."""

from __future__ import annotations

import numpy as np

from ..model import Mesh


def new_mesh(name: str, positions, normals, uvs, triangles) -> Mesh:
    """A single-material Mesh from the builder's arrays."""
    return Mesh(
        positions=positions,
        normals=normals,
        uvs=uvs,
        triangles=triangles,
        triangle_material=np.zeros(len(triangles), dtype=np.int32),
        name=name,
    )


def grid_triangles(rows: int, cols: int, offset: int = 0) -> np.ndarray:
    """Two triangles per cell of a (rows + 1) × (cols + 1) vertex grid, row-major.

    Vertex (i, j) is ``offset + i * (cols + 1) + j``. Cell (i, j) is split into
    (a, b, c) and (a, c, d) with a = (i, j), b = (i, j + 1), c = (i + 1, j + 1),
    d = (i + 1, j): counter-clockwise when j runs along u and i along v of an
    unmirrored (u, v) frame seen from the front.
    """
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = offset + i * (cols + 1) + j
    b, d = a + 1, a + cols + 1
    c = d + 1
    return np.stack([a, b, c, a, c, d], axis=-1).reshape(-1, 3)
