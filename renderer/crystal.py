"""Crystal shading: Fresnel, environment reflection and the refraction look.

With n the shading normal, v the unit view vector, F0 = ((ior - 1)/(ior + 1))²:

    F  = F0 + (1 - F0)(1 - n·v)^5                      (Schlick)
    r  = 2 (n·v) n - v                                 (mirror direction)
    c' = (1 - t) c + t (1 - F) tint · bg(x + k n⊥) + F ρ tint · E(r)

where c is the Blinn-Phong colour, t the transparency, bg the background seen
at the sample shifted by the normal's screen-plane part n⊥ (k = refraction ×
REFRACTION_SHIFT × image height), ρ the reflection strength and E the
equirectangular environment: u = 1/2 + atan2(x, -z)/2π, v = 1/2 + asin(y)/π
after turning r about +Y (asin y = atan2(y, √(1 - y²)), both by one polynomial).

The composite is a pass of its own after the shading pass, over the samples of
crystal materials only, reading the shading pass's final normal (after normal
map and facets) and view vector: scenes without crystal pay nothing for it, and its code
compiles apart from the shading kernel's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import config as C
from . import layout as L
from .background import background_at
from .texture import sample_bilinear
from .threads import claim, parallel_items

_0 = np.float32(0.0)
_1 = np.float32(1.0)
_INV_2PI = np.float32(0.5 / math.pi)
_INV_PI = np.float32(1.0 / math.pi)


@njit(**C.FAST_HELPER)
def schlick(f0, cos_theta):
    """Schlick's Fresnel reflectance for F0 and cos θ = n·v (clamped to [0, 1])."""
    c = min(max(cos_theta, _0), _1)
    m = _1 - c
    m2 = m * m
    return f0 + (_1 - f0) * (m2 * m2 * m)


def f0_from_ior(ior: float) -> float:
    """Reflectance at normal incidence of an interface from air: ((n - 1)/(n + 1))²."""
    return ((ior - 1.0) / (ior + 1.0)) ** 2


#: atan z ≈ z (1 + a₂z² + … + a₁₆z¹⁶) on [0, 1], |error| ≤ 2·10⁻⁸ (Abramowitz & Stegun
#: 4.4.49): float32 accuracy at a fraction of a libm call's cost.
_A2, _A4, _A6, _A8, _A10, _A12, _A14, _A16 = (
    np.float32(c)
    for c in (
        -0.3333314528, 0.1999355085, -0.1420889944, 0.1065626393,
        -0.0752896400, 0.0429096138, -0.0161657367, 0.0028662257,
    )
)  # fmt: skip
_HALF_PI = np.float32(0.5 * math.pi)
_PI = np.float32(math.pi)


@njit(**C.FAST_HELPER)
def fast_atan2(y, x):
    """atan2(y, x) in float32 by a polynomial (no libm call); 0 at the origin."""
    ax, ay = abs(x), abs(y)
    hi = max(ax, ay)
    if hi == 0:
        return _0
    z = min(ax, ay) / hi  # atan2 folded onto atan z, z ∈ [0, 1]
    z2 = z * z
    p = ((((((_A16 * z2 + _A14) * z2 + _A12) * z2 + _A10) * z2 + _A8) * z2 + _A6) * z2 + _A4)
    r = z + z * z2 * (p * z2 + _A2)
    if ay > ax:
        r = _HALF_PI - r
    if x < 0:
        r = _PI - r
    return -r if y < 0 else r


@njit(**C.INLINE)
def environment(env, tex, rx, ry, rz):
    """Radiance of the environment (the ENVIRONMENT row ``env``) in direction r (any
    length); black when there is none."""
    ti = int(env[L.ENV_TEXTURE])
    if ti < 0:
        return _0, _0, _0
    c, s = env[L.ENV_COS], env[L.ENV_SIN]
    x = c * rx + s * rz  # turn about +Y by -θ
    z = -s * rx + c * rz
    n = math.sqrt(x * x + ry * ry + z * z)
    if n == 0:
        return _0, _0, _0
    y = min(max(ry / n, -_1), _1)
    u = np.float32(0.5) + fast_atan2(x, -z) * _INV_2PI
    v = np.float32(0.5) + fast_atan2(y, np.float32(math.sqrt(_1 - y * y))) * _INV_PI  # asin y
    r, g, b, _ = sample_bilinear(tex, ti, u, v, L.WRAP_REPEAT)
    k = env[L.ENV_INTENSITY]
    return r * k, g * k, b * k


@njit(**C.JIT)
def fast_atan2_many(y, x):
    """:func:`fast_atan2` over arrays (float32, same shape). For tests."""
    out = np.empty(y.shape, np.float32)
    for i in range(y.size):
        out.flat[i] = fast_atan2(y.flat[i], x.flat[i])
    return out


@njit(**C.FAST_KERNEL)
def _composite(counter, smp, tri_mat, tex, mat, look, view, gbuf, out, cancel):
    sid, jitter, nbuf, mats = smp.sid, smp.jitter, gbuf.surface, mat.rows
    height, width = sid.shape
    shift = C.REFRACTION_SHIFT * smp.full_h
    right, up = view.right, view.up
    n, w = L.SURF_NORMAL, L.SURF_VIEW
    while True:
        y = claim(counter)
        if y >= height or cancel[0]:
            return
        for x in range(width):
            s = sid[y, x]
            if s < 0:
                continue
            o = tri_mat[smp.tri[s]]
            if mats[o, L.MAT_CRYSTAL] == 0.0:
                continue
            nx, ny, nz = nbuf[y, x, n], nbuf[y, x, n + 1], nbuf[y, x, n + 2]
            vx, vy, vz = nbuf[y, x, w], nbuf[y, x, w + 1], nbuf[y, x, w + 2]
            ndv = nx * vx + ny * vy + nz * vz
            f = schlick(mats[o, L.MAT_F0], ndv)
            er, eg, eb = environment(look.environment, tex, 2 * ndv * nx - vx,
                                     2 * ndv * ny - vy, 2 * ndv * nz - vz)  # fmt: skip
            # The background seen through the crystal, shifted by n's screen-plane part.
            k = mats[o, L.MAT_REFRACTION] * shift
            sx = (x + 0.5 + (jitter[y, x, 0] if smp.jittered else _0)) * smp.scale_x
            sy = (y + 0.5 + (jitter[y, x, 1] if smp.jittered else _0)) * smp.scale_y
            sx += k * (nx * right[0] + ny * right[1] + nz * right[2])
            sy -= k * (nx * up[0] + ny * up[1] + nz * up[2])
            br, bgc, bb = background_at(look.background, tex, sx, sy, smp.full_w, smp.full_h)
            tt = mats[o, L.MAT_TRANSPARENCY]
            through = tt * (_1 - f)
            refl = f * mats[o, L.MAT_REFLECTION]
            t = L.MAT_TINT
            kr, kg, kb = mats[o, t], mats[o, t + 1], mats[o, t + 2]
            out[y, x, 0] = (_1 - tt) * out[y, x, 0] + kr * (through * br + refl * er)
            out[y, x, 1] = (_1 - tt) * out[y, x, 1] + kg * (through * bgc + refl * eg)
            out[y, x, 2] = (_1 - tt) * out[y, x, 2] + kb * (through * bb + refl * eb)


def uses_crystal(inputs) -> bool:
    """Is crystal shading on and used by some material?"""
    return bool(inputs.flags[L.FLAG_CRYSTAL]) and bool(
        np.any(inputs.materials[:, L.MAT_CRYSTAL] != 0.0)
    )


def composite(smp, prep, gbuf, out, cancel) -> None:
    """Composite the crystal look over the shaded samples ``out`` (in place).

    ``gbuf.surface`` holds the shading pass's final normal and view vector of each
    crystal sample (see :func:`renderer.shade.shade` for the other arguments).
    """
    parallel_items(_composite, smp.sid.shape[0], smp, prep.geometry.tri_material, prep.textures,
                   prep.materials, prep.look, prep.view, gbuf, out, cancel)  # fmt: skip
