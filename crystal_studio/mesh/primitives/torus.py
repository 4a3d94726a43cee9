"""The torus: a ring around the Y axis with outer radius 1.

With major radius R, tube radius r = ratio · R and R + r = 1, longitude φ (the
sphere's convention: d(φ) = (-sin φ, 0, -cos φ), u = φ / 2π, u = 0.5 facing +Z)
and tube angle θ (v = θ / 2π, v = 0 on the inner equator):

    p(φ, θ) = (R - r cos θ) d(φ) - r sin θ ŷ,     n(φ, θ) = -cos θ d(φ) - sin θ ŷ.

(∂p/∂u, ∂p/∂v, n) is right-handed, so the UVs are unmirrored seen from outside.
"""

from __future__ import annotations

import numpy as np

from ..model import Mesh
from ._common import grid_triangles, new_mesh


def circle(n: int) -> tuple[np.ndarray, np.ndarray]:
    """sin and cos of 2πk/n for k = 0..n, the last equal to the first exactly (a seam)."""
    a = 2.0 * np.pi * np.arange(n + 1) / n
    s, c = np.sin(a), np.cos(a)
    s[-1], c[-1] = s[0], c[0]
    return s, c


def torus_radii(ratio: float) -> tuple[float, float]:
    """Major and tube radius (R, r) with r = ratio · R and R + r = 1."""
    major = 1.0 / (1.0 + ratio)
    return major, ratio * major


def torus(ratio: float, segments: int, sides: int) -> Mesh:
    """Torus of outer radius 1; seams where u and v wrap (duplicated vertices)."""
    big, small = torus_radii(ratio)
    sp, cp = circle(segments)  # longitude φ per column j
    st, ct = circle(sides)  # tube angle θ per row i
    d = np.stack([-sp, np.zeros_like(sp), -cp], axis=1)  # (S + 1, 3)
    y = np.array([0.0, 1.0, 0.0])
    rad = (big - small * ct)[:, None, None]  # (T + 1, 1, 1)
    pos = rad * d[None] - (small * st)[:, None, None] * y
    nrm = -ct[:, None, None] * d[None] - st[:, None, None] * y
    u, v = np.meshgrid(np.arange(segments + 1) / segments, np.arange(sides + 1) / sides)
    uvs = np.stack([u, v], axis=-1)
    return new_mesh("torus", pos.reshape(-1, 3), nrm.reshape(-1, 3), uvs.reshape(-1, 2),
                    grid_triangles(sides, segments))
