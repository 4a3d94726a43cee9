"""Face tangents from UV gradients, and the seed project's per-vertex average.

For a triangle with edges e1 = p1 - p0, e2 = p2 - p0 and UV deltas
(du1, dv1), (du2, dv2), the surface derivatives solve

    [e1 e2] = [dP/du dP/dv] · [[du1 du2], [dv1 dv2]]

so with det = du1·dv2 - du2·dv1 (twice the signed UV area):

    dP/du = ( dv2·e1 - dv1·e2) / det
    dP/dv = (-du2·e1 + du1·e2) / det

The seed method sums the *unit* face tangents and bitangents onto the
triangle's vertices, removes the normal component of the tangent sum
(Gram-Schmidt) and keeps the handedness:
sign = sign((N × T) · B_sum), bitangent = sign · (N × T).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from renderer.config import JIT


@njit(**JIT)
def _face_kernel(pos, uv, tri, uv_eps, dpdu, dpdv, degenerate):
    """Per triangle dP/du, dP/dv (float64 maths, float32 out) and a degenerate flag.

    A triangle is degenerate when |det| <= uv_eps or it has no area in 3D;
    its derivatives are left at zero.
    """
    for f in range(tri.shape[0]):
        i0, i1, i2 = tri[f, 0], tri[f, 1], tri[f, 2]
        e1x = np.float64(pos[i1, 0]) - np.float64(pos[i0, 0])
        e1y = np.float64(pos[i1, 1]) - np.float64(pos[i0, 1])
        e1z = np.float64(pos[i1, 2]) - np.float64(pos[i0, 2])
        e2x = np.float64(pos[i2, 0]) - np.float64(pos[i0, 0])
        e2y = np.float64(pos[i2, 1]) - np.float64(pos[i0, 1])
        e2z = np.float64(pos[i2, 2]) - np.float64(pos[i0, 2])
        du1 = np.float64(uv[i1, 0]) - np.float64(uv[i0, 0])
        dv1 = np.float64(uv[i1, 1]) - np.float64(uv[i0, 1])
        du2 = np.float64(uv[i2, 0]) - np.float64(uv[i0, 0])
        dv2 = np.float64(uv[i2, 1]) - np.float64(uv[i0, 1])
        det = du1 * dv2 - du2 * dv1
        # |e1 × e2|² = 0 means no area in 3D.
        cx = e1y * e2z - e1z * e2y
        cy = e1z * e2x - e1x * e2z
        cz = e1x * e2y - e1y * e2x
        if abs(det) <= uv_eps or cx * cx + cy * cy + cz * cz == 0.0:
            degenerate[f] = True
            for k in range(3):
                dpdu[f, k] = 0.0
                dpdv[f, k] = 0.0
            continue
        degenerate[f] = False
        r = 1.0 / det
        dpdu[f, 0] = (dv2 * e1x - dv1 * e2x) * r
        dpdu[f, 1] = (dv2 * e1y - dv1 * e2y) * r
        dpdu[f, 2] = (dv2 * e1z - dv1 * e2z) * r
        dpdv[f, 0] = (du1 * e2x - du2 * e1x) * r
        dpdv[f, 1] = (du1 * e2y - du2 * e1y) * r
        dpdv[f, 2] = (du1 * e2z - du2 * e1z) * r


@njit(**JIT)
def _seed_kernel(nrm, tri, dpdu, dpdv, degenerate, tangents, signs, fallback):
    """Average unit face tangents per vertex, Gram-Schmidt against N, keep the sign.

    ``nrm`` are unit float64 normals. Writes float64 ``tangents`` (N, 3), ``signs``
    (N,) and ``fallback`` (N,) = True where no usable face tangent reached the vertex.
    """
    n = nrm.shape[0]
    tsum = np.zeros((n, 3))
    bsum = np.zeros((n, 3))
    for f in range(tri.shape[0]):
        if degenerate[f]:
            continue
        tu = math.sqrt(dpdu[f, 0] ** 2 + dpdu[f, 1] ** 2 + dpdu[f, 2] ** 2)
        tv = math.sqrt(dpdv[f, 0] ** 2 + dpdv[f, 1] ** 2 + dpdv[f, 2] ** 2)
        if tu == 0.0 or tv == 0.0:
            continue
        for c in range(3):
            v = tri[f, c]
            for k in range(3):
                tsum[v, k] += dpdu[f, k] / tu
                bsum[v, k] += dpdv[f, k] / tv
    for v in range(n):
        nx, ny, nz = nrm[v, 0], nrm[v, 1], nrm[v, 2]
        d = tsum[v, 0] * nx + tsum[v, 1] * ny + tsum[v, 2] * nz
        tx = tsum[v, 0] - d * nx
        ty = tsum[v, 1] - d * ny
        tz = tsum[v, 2] - d * nz
        length = math.sqrt(tx * tx + ty * ty + tz * tz)
        # A zero sum (no faces, or tangents that cancel) has no direction: fall back.
        if not length > 1e-12:
            fallback[v] = True
            signs[v] = 1.0
            continue
        fallback[v] = False
        tx /= length
        ty /= length
        tz /= length
        tangents[v, 0] = tx
        tangents[v, 1] = ty
        tangents[v, 2] = tz
        # (N × T) · B_sum < 0: the UVs are mirrored here.
        bx = ny * tz - nz * ty
        by = nz * tx - nx * tz
        bz = nx * ty - ny * tx
        s = bx * bsum[v, 0] + by * bsum[v, 1] + bz * bsum[v, 2]
        signs[v] = -1.0 if s < 0.0 else 1.0


def uv_epsilon(uvs: np.ndarray) -> float:
    """|det| at or below which a triangle counts as zero-area in UV space.

    The tolerance of :mod:`crystal_studio.mesh.stats` (relative to the squared
    diagonal of the UV bounding box), so ``degenerate_uv_triangles`` agrees.
    """
    from ..stats import DEGENERATE_TOLERANCE

    if len(uvs) == 0:
        return 0.0
    span = np.ptp(uvs.astype(np.float64), axis=0)
    return float(DEGENERATE_TOLERANCE * np.sum(span * span))


def face_derivatives(positions, uvs, triangles):
    """Run the face kernel: (dpdu, dpdv) (M, 3) float32 and degenerate (M,) bool."""
    m = len(triangles)
    dpdu = np.empty((m, 3), dtype=np.float32)
    dpdv = np.empty((m, 3), dtype=np.float32)
    degenerate = np.empty(m, dtype=np.bool_)
    _face_kernel(positions, uvs, triangles, uv_epsilon(uvs), dpdu, dpdv, degenerate)
    return dpdu, dpdv, degenerate


def seed_frames(normals, triangles, dpdu, dpdv, degenerate):
    """Run the seed kernel: tangents (N, 3) float64, signs (N,) float64, fallback (N,) bool.

    ``normals`` are unit float64 normals; fallback rows of ``tangents`` are unset.
    """
    n = len(normals)
    tangents = np.zeros((n, 3))
    signs = np.ones(n)
    fallback = np.zeros(n, dtype=np.bool_)
    _seed_kernel(normals, triangles, dpdu, dpdv, degenerate, tangents, signs, fallback)
    return tangents, signs, fallback
