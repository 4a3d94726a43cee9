"""Tangent frames and normal mapping inside the shading kernels.

A tangent-space normal m = (m_x, m_y, m_z) (decoded at compile time so that
the byte 128 is exactly 0) moves the shading normal to

    n' = normalize(s m_x T + s m_y B + m_z N)

where N is the interpolated unit normal, s the strength, T the tangent made
orthogonal to N by Gram-Schmidt (T ← normalize(T - (T·N) N)) and
B = sign · N × T. Two frame sources:

- per vertex (``seed`` / ``mikktspace`` / file): T = Σ b_k T_k interpolated,
  sign from the vertices' signs;
- per fragment: from the triangle's position and UV deltas
  e1 = p1 - p0, e2 = p2 - p0, (du1, dv1), (du2, dv2):
  T = (dv2 e1 - dv1 e2) / det, B = (du1 e2 - du2 e1) / det, det = du1 dv2 - du2 dv1,
  and sign = sign(det) · sign((N × T) · B) folded into one test.

Where no frame exists (zero UV area, no UVs) the frame is built from N alone
(Duff et al. 2017, "Building an orthonormal basis, revisited"), so the map
still perturbs deterministically.

A map sampled through a UV transform (u', v') = A (u, v) + c is expressed in
(u', v'): ∂P/∂u' = T A⁻¹₀₀ + B A⁻¹₁₀ and ∂P/∂v' = T A⁻¹₀₁ + B A⁻¹₁₁.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import config as C
from . import layout as L
from .texture import fetch

_0 = np.float32(0.0)
_1 = np.float32(1.0)
#: |det| of the UV deltas below this (in UV² units) counts as zero UV area.
_UV_EPS = np.float32(1e-12)


@njit(**C.FAST_HELPER)
def _unit(x, y, z):
    n2 = x * x + y * y + z * z
    if n2 == _0:
        return _0, _0, _0, False
    k = _1 / math.sqrt(n2)
    return x * k, y * k, z * k, True


@njit(**C.FAST_HELPER)
def basis_from_normal(nx, ny, nz):
    """A unit tangent ⟂ n for a unit n, continuous except across n_z = 0 (Duff et al.)."""
    sgn = _1 if nz >= _0 else -_1
    a = -_1 / (sgn + nz)
    b = nx * ny * a
    return _1 + sgn * nx * nx * a, sgn * b, -sgn * nx


@njit(**C.FAST_HELPER)
def vertex_tangent(b0, b1, b2, i0, i1, i2, tan):
    """Interpolated tangent Σ b_k T_k and the sign (±1) of Σ b_k sign_k."""
    tx = b0 * tan[i0, 0] + b1 * tan[i1, 0] + b2 * tan[i2, 0]
    ty = b0 * tan[i0, 1] + b1 * tan[i1, 1] + b2 * tan[i2, 1]
    tz = b0 * tan[i0, 2] + b1 * tan[i1, 2] + b2 * tan[i2, 2]
    w = b0 * tan[i0, 3] + b1 * tan[i1, 3] + b2 * tan[i2, 3]
    return tx, ty, tz, _1 if w >= _0 else -_1


@njit(**C.INLINE)
def fragment_tangent(i0, i1, i2, pos, uv, nx, ny, nz):
    """Tangent from the triangle's position and UV deltas, and its handedness sign."""
    e1x, e1y, e1z = pos[i1, 0] - pos[i0, 0], pos[i1, 1] - pos[i0, 1], pos[i1, 2] - pos[i0, 2]
    e2x, e2y, e2z = pos[i2, 0] - pos[i0, 0], pos[i2, 1] - pos[i0, 1], pos[i2, 2] - pos[i0, 2]
    du1, dv1 = uv[i1, 0] - uv[i0, 0], uv[i1, 1] - uv[i0, 1]
    du2, dv2 = uv[i2, 0] - uv[i0, 0], uv[i2, 1] - uv[i0, 1]
    det = du1 * dv2 - du2 * dv1
    if abs(det) <= _UV_EPS:
        return _0, _0, _0, _1
    # Only directions matter, so T and B are scaled by |det| (no division):
    # T ∝ (dv2 e1 - dv1 e2) sign(det), B ∝ (du1 e2 - du2 e1) sign(det).
    k = _1 if det > _0 else -_1
    tx = (dv2 * e1x - dv1 * e2x) * k
    ty = (dv2 * e1y - dv1 * e2y) * k
    tz = (dv2 * e1z - dv1 * e2z) * k
    bx = (du1 * e2x - du2 * e1x) * k
    by = (du1 * e2y - du2 * e1y) * k
    bz = (du1 * e2z - du2 * e1z) * k
    # sign = +1 when (N × T) · B > 0 (right-handed UVs), -1 on mirrored ones.
    cx, cy, cz = ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx
    return tx, ty, tz, _1 if cx * bx + cy * by + cz * bz >= _0 else -_1


@njit(**C.INLINE)
def perturb(nx, ny, nz, tx, ty, tz, sign, mx, my, mz, strength, green, a, b, d, e):
    """The normal-mapped unit normal (see the module docstring).

    (a, b, d, e) is the 2×2 part A of the map's UV transform; it re-expresses
    the frame in the map's UVs. Returns n unchanged when the map
    does not nudge (m_x = m_y = 0) or the result degenerates.
    """
    mx = mx * strength
    my = my * green * strength
    if mx == _0 and my == _0:
        return nx, ny, nz
    # Gram-Schmidt against N; the fallback frame where there is no tangent.
    tn = tx * nx + ty * ny + tz * nz
    ux, uy, uz, ok = _unit(tx - tn * nx, ty - tn * ny, tz - tn * nz)
    if not ok:
        ux, uy, uz = basis_from_normal(nx, ny, nz)
        sign = _1
    vx = sign * (ny * uz - nz * uy)
    vy = sign * (nz * ux - nx * uz)
    vz = sign * (nx * uy - ny * ux)
    if not (a == _1 and b == _0 and d == _0 and e == _1):
        # A = [[a, b], [d, e]] (u' = a u + b v + c, v' = d u + e v + f); the map's
        # axes are ∂P/∂u' = T A⁻¹₀₀ + B A⁻¹₁₀ and ∂P/∂v' = T A⁻¹₀₁ + B A⁻¹₁₁.
        det = a * e - b * d
        if det != _0:
            k = _1 / det
            i00, i01, i10, i11 = e * k, -b * k, -d * k, a * k
            px, py, pz, _ = _unit(ux * i00 + vx * i10, uy * i00 + vy * i10, uz * i00 + vz * i10)
            qx, qy, qz, _ = _unit(ux * i01 + vx * i11, uy * i01 + vy * i11, uz * i01 + vz * i11)
            ux, uy, uz, vx, vy, vz = px, py, pz, qx, qy, qz
    rx, ry, rz, ok = _unit(
        mx * ux + my * vx + mz * nx, mx * uy + my * vy + mz * ny, mx * uz + my * vz + mz * nz
    )
    if not ok:
        return nx, ny, nz
    return rx, ry, rz


@njit(**C.INLINE)
def normal_mapped(nx, ny, nz, fl, bary, corners, o, pos, uv, tan, mats, slots, tex, fp):
    """Apply material o's normal map, filtered over footprint ``fp``, to the shading normal.

    (nx, ny, nz) is the viewer-facing unit normal and ``fl`` = ±1 how it was
    turned from the interpolated one: the map perturbs the interpolated normal
    and the result is turned the same way (seen from behind, a bump is a dent).
    ``bary`` and ``corners`` are the sample's barycentrics and its triangle's vertices.
    """
    b0, b1, b2 = bary
    i0, i1, i2 = corners
    k = L.SLOT_NORMAL
    mx, my, mz, _ = fetch(tex, int(slots[o, k, L.SLOT_TEXTURE]), fp)
    ox, oy, oz = fl * nx, fl * ny, fl * nz
    if mats[o, L.MAT_TANGENT_MODE] == L.TANGENT_FRAGMENT:
        tx, ty, tz, sg = fragment_tangent(i0, i1, i2, pos, uv, ox, oy, oz)
    else:
        tx, ty, tz, sg = vertex_tangent(b0, b1, b2, i0, i1, i2, tan)
    a = L.SLOT_UV  # the 2×2 part (a, b, d, e) of the map's UV transform
    rx, ry, rz = perturb(ox, oy, oz, tx, ty, tz, sg, mx, my, mz,
                         mats[o, L.MAT_NORMAL_STRENGTH], mats[o, L.MAT_NORMAL_GREEN],
                         slots[o, k, a], slots[o, k, a + 1], slots[o, k, a + 3],
                         slots[o, k, a + 4])  # fmt: skip
    return fl * rx, fl * ry, fl * rz
