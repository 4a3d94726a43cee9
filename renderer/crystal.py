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

The composite is a pass of its own after the shading pass, over the samples of
crystal materials only, reading the shading pass's final normal (after normal
map and facets): scenes without crystal pay nothing for it, and its code
compiles apart from the shading kernel's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import config as C
from .aa import NO_JITTER
from .background import background_at
from .frame import cancel_flag
from .surface import original_barycentrics, surface
from .texture import sample_bilinear
from .threads import claim, parallel_items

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


@njit(**C.FAST_KERNEL)
def _composite(
    counter,
    sid,
    l1buf,
    l2buf,
    jitter,
    use_jitter,
    bg_scale_x,
    bg_scale_y,
    st_tri,
    st_bary,
    tris,
    pos,
    nrm,
    tri_obj,
    mats,
    tf,
    t8,
    tl,
    meta,
    bg,
    env,
    eye,
    fwd,
    ortho,
    right,
    up,
    full_w,
    full_h,
    nbuf,
    out,
    cancel,
):
    height, width = sid.shape
    shift = C.REFRACTION_SHIFT * full_h
    while True:
        y = claim(counter)
        if y >= height or cancel[0]:
            return
        for x in range(width):
            s = sid[y, x]
            if s < 0:
                continue
            t, b0, b1, b2 = original_barycentrics(s, l1buf[y, x], l2buf[y, x], st_tri, st_bary)
            o = tri_obj[t]
            if mats[o, C.MAT_CRYSTAL] == 0.0:
                continue
            i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
            _, _, _, _, _, _, vx, vy, vz, _, _, _, _ = surface(
                b0, b1, b2, i0, i1, i2, pos, nrm, eye, fwd, ortho
            )
            nx, ny, nz = nbuf[y, x, 0], nbuf[y, x, 1], nbuf[y, x, 2]
            ndv = nx * vx + ny * vy + nz * vz
            f = schlick(mats[o, C.MAT_F0], ndv)
            er, eg, eb = environment(
                env, tf, t8, tl, meta, 2 * ndv * nx - vx, 2 * ndv * ny - vy, 2 * ndv * nz - vz
            )
            # The background seen through the crystal, shifted by n's screen-plane part.
            k = mats[o, C.MAT_REFRACTION] * shift
            sx = (x + 0.5 + (jitter[y, x, 0] if use_jitter else _0)) * bg_scale_x
            sy = (y + 0.5 + (jitter[y, x, 1] if use_jitter else _0)) * bg_scale_y
            sx += k * (nx * right[0] + ny * right[1] + nz * right[2])
            sy -= k * (nx * up[0] + ny * up[1] + nz * up[2])
            br, bgc, bb = background_at(bg, tf, t8, tl, meta, sx, sy, full_w, full_h)
            tt = mats[o, C.MAT_TRANSPARENCY]
            through = tt * (_1 - f)
            refl = f * mats[o, C.MAT_REFLECT]
            kr, kg, kb = mats[o, C.MAT_TINT_R], mats[o, C.MAT_TINT_G], mats[o, C.MAT_TINT_B]
            out[y, x, 0] = (_1 - tt) * out[y, x, 0] + kr * (through * br + refl * er)
            out[y, x, 1] = (_1 - tt) * out[y, x, 1] + kg * (through * bgc + refl * eg)
            out[y, x, 2] = (_1 - tt) * out[y, x, 2] + kb * (through * bb + refl * eb)


def view_of(camera):
    """The eye position and unit forward direction of a camera, float32."""
    eye = np.asarray(camera.position, np.float64)
    fwd = np.asarray(camera.target, np.float64) - eye
    return eye.astype(np.float32), (fwd / np.linalg.norm(fwd)).astype(np.float32)


def screen_axes(camera):
    """World directions of the image's +x (right) and +y (up) axes: the view matrix's rows."""
    view = camera.view()
    return view[0, :3].astype(np.float32), view[1, :3].astype(np.float32)


def uses_crystal(inputs) -> bool:
    """Is crystal shading on and used by some material?"""
    return bool(inputs.flags[C.FLAG_CRYSTAL]) and bool(
        np.any(inputs.materials[:, C.MAT_CRYSTAL] != 0.0)
    )


def composite(
    vbuf, tris, inputs, nbuf, out, *, jitter=None, bg_scale=(1.0, 1.0), full_size=None,
    cancel=None,
) -> None:
    """Composite the crystal look over the shaded samples ``out`` (in place).

    ``nbuf`` (float32 H×W×3) holds the shading pass's final normal of each
    crystal sample; the other arguments are those of :func:`renderer.shade.shade`.
    """
    h, w = vbuf.sid.shape
    fw, fh = full_size if full_size is not None else (w, h)
    eye, fwd = view_of(inputs.camera)
    right, up = screen_axes(inputs.camera)
    parallel_items(
        _composite,
        h,
        vbuf.sid,
        vbuf.l1,
        vbuf.l2,
        NO_JITTER if jitter is None else jitter,
        jitter is not None,
        float(bg_scale[0]),
        float(bg_scale[1]),
        tris.tri,
        tris.bary,
        inputs.triangles,
        inputs.positions,
        inputs.normals,
        inputs.tri_object,
        inputs.materials,
        *inputs.textures.texels,
        inputs.textures.meta,
        inputs.background,
        inputs.environment,
        eye,
        fwd,
        bool(inputs.camera.orthographic),
        right,
        up,
        float(fw),
        float(fh),
        nbuf,
        out,
        cancel_flag(cancel),
    )
