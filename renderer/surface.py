"""The surface under a sample: original barycentrics, position, normal, view.

For a sample with screen triangle s and barycentrics (λ0, λ1, λ2) the original
triangle's barycentrics are b = Σ_k λ_k B_k, where B_k are the original
barycentrics of the screen triangle's vertices (identity unless clipped).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import config as C
from . import layout as L

_0 = np.float32(0.0)
_1 = np.float32(1.0)


@njit(**C.FAST_HELPER)
def norm3(x, y, z):
    """(x, y, z) / |(x, y, z)|, or 0 for the zero vector."""
    n2 = x * x + y * y + z * z
    if n2 == _0:
        return _0, _0, _0
    k = _1 / math.sqrt(n2)
    return x * k, y * k, z * k


@njit(**C.FAST_HELPER)
def original_barycentrics(s, m1, m2, st_tri, st_bary):
    """Original triangle and its barycentrics (b0, b1, b2) of screen triangle s at (λ1, λ2)."""
    # b = Σ_k λ_k B_k: the screen triangle's barycentrics mapped to the original's.
    m0 = _1 - m1 - m2
    b0 = m0 * st_bary[s, 0] + m1 * st_bary[s, 3] + m2 * st_bary[s, 6]
    b1 = m0 * st_bary[s, 1] + m1 * st_bary[s, 4] + m2 * st_bary[s, 7]
    b2 = m0 * st_bary[s, 2] + m1 * st_bary[s, 5] + m2 * st_bary[s, 8]
    return st_tri[s], b0, b1, b2


@njit(**C.INLINE)
def surface(b0, b1, b2, i0, i1, i2, pos, nrm, eye, fwd, ortho):
    """Position p, unit shading normal n, unit view vector v, the turn fl = ±1 and g.

    n is turned to face the viewer (two-sided lighting): the geometric normal
    g = (p1 - p0) × (p2 - p0) (not unit) is flipped toward v, then n into g's
    hemisphere; fl = -1 when n is the interpolated normal reversed.
    """
    px = b0 * pos[i0, 0] + b1 * pos[i1, 0] + b2 * pos[i2, 0]
    py = b0 * pos[i0, 1] + b1 * pos[i1, 1] + b2 * pos[i2, 1]
    pz = b0 * pos[i0, 2] + b1 * pos[i1, 2] + b2 * pos[i2, 2]
    nx, ny, nz = norm3(
        b0 * nrm[i0, 0] + b1 * nrm[i1, 0] + b2 * nrm[i2, 0],
        b0 * nrm[i0, 1] + b1 * nrm[i1, 1] + b2 * nrm[i2, 1],
        b0 * nrm[i0, 2] + b1 * nrm[i1, 2] + b2 * nrm[i2, 2],
    )
    e1x, e1y, e1z = pos[i1, 0] - pos[i0, 0], pos[i1, 1] - pos[i0, 1], pos[i1, 2] - pos[i0, 2]
    e2x, e2y, e2z = pos[i2, 0] - pos[i0, 0], pos[i2, 1] - pos[i0, 1], pos[i2, 2] - pos[i0, 2]
    gx, gy, gz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
    if ortho:
        vx, vy, vz = -fwd[0], -fwd[1], -fwd[2]
    else:
        vx, vy, vz = norm3(eye[0] - px, eye[1] - py, eye[2] - pz)
    if gx * vx + gy * vy + gz * vz < 0.0:
        gx, gy, gz = -gx, -gy, -gz
    fl = _1
    if nx * gx + ny * gy + nz * gz < 0.0:
        nx, ny, nz = -nx, -ny, -nz
        fl = -_1
    if nx == 0.0 and ny == 0.0 and nz == 0.0:
        nx, ny, nz = norm3(gx, gy, gz)
    return px, py, pz, nx, ny, nz, vx, vy, vz, fl, gx, gy, gz


@njit(**C.FAST_HELPER)
def light_toward(lights, li, px, py, pz):
    """Unit direction l from p toward light ``li`` and its attenuation (0 = no light).

    Directional: l = -d, attenuation 1. Point: l = (q - p)/|q - p|, attenuation
    1/|q - p|² (or 1 without falloff), 0 at the light's own position.
    """
    k = L.LIGHT_VECTOR
    if lights[li, L.LIGHT_KIND] == L.LIGHT_DIRECTIONAL:
        return -lights[li, k], -lights[li, k + 1], -lights[li, k + 2], _1
    dx, dy, dz = lights[li, k] - px, lights[li, k + 1] - py, lights[li, k + 2] - pz
    d2 = dx * dx + dy * dy + dz * dz
    if d2 == 0.0:
        return _0, _0, _1, _0
    lx, ly, lz = norm3(dx, dy, dz)
    return lx, ly, lz, (_1 / d2 if lights[li, L.LIGHT_FALLOFF] != 0.0 else _1)
