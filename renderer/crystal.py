"""Crystal shading: Fresnel, environment reflection and the refraction look.

With n the shading normal, v the unit view vector, F0 = ((ior - 1)/(ior + 1))²:

    F  = F0 + (1 - F0)(1 - n·v)^5                      (Schlick)
    r  = 2 (n·v) n - v                                 (mirror direction)
    c' = (1 - t) c + t (1 - F) tint · bg(x + k n⊥) + F ρ tint · E(r)

where c is the Blinn-Phong colour, t the transparency, bg the background seen
at the sample shifted by the normal's screen-plane part n⊥ (k = refraction ×
REFRACTION_SHIFT × image height), ρ the reflection strength and E the
equirectangular environment: u = 1/2 + atan2(x, -z)/2π, v = 1/2 + asin(y)/π
after turning r about +Y.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import config as C
from .texture import sample_bilinear

_0 = np.float32(0.0)
_1 = np.float32(1.0)
_INV_2PI = np.float32(0.5 / math.pi)
_INV_PI = np.float32(1.0 / math.pi)


@njit(**C.INLINE)
def schlick(f0, cos_theta):
    """Schlick's Fresnel reflectance for F0 and cos θ = n·v (clamped to [0, 1])."""
    c = min(max(cos_theta, _0), _1)
    m = _1 - c
    m2 = m * m
    return f0 + (_1 - f0) * (m2 * m2 * m)


def f0_from_ior(ior: float) -> float:
    """Reflectance at normal incidence of an interface from air: ((n - 1)/(n + 1))²."""
    return ((ior - 1.0) / (ior + 1.0)) ** 2


@njit(**C.INLINE)
def environment(env, tf, t8, tl, meta, rx, ry, rz):
    """Radiance of the environment in direction r (any length); black when there is none."""
    ti = int(env[0])
    if ti < 0:
        return _0, _0, _0
    c, s = env[2], env[3]
    x = c * rx + s * rz  # turn about +Y by -θ
    z = -s * rx + c * rz
    n = math.sqrt(x * x + ry * ry + z * z)
    if n == 0:
        return _0, _0, _0
    y = min(max(ry / n, -_1), _1)
    u = np.float32(0.5) + np.float32(math.atan2(x, -z)) * _INV_2PI
    v = np.float32(0.5) + np.float32(math.asin(y)) * _INV_PI
    r, g, b, _ = sample_bilinear(tf, t8, tl, meta, ti, u, v, C.WRAP_REPEAT)
    k = env[1]
    return r * k, g * k, b * k
