"""Toon shading, X-Toon and outlines: a pass after the shading pass.

The shading pass leaves each sample's final normal n and albedo a (after textures,
normal map and facets) in buffers; this pass relights the samples.

Toon: with t = n·l times the light's shadow visibility, the band k is the number
of thresholds below t and the light adds L k_d a tone_k; with the specular band
on, it also adds L k_s s_tone where (n·h)^shininess exceeds its threshold.

X-Toon (Barla, Thollot, Markosian 2006): the light adds L a T(t, D), with T the
toon texture (u = tone t clamped to [0, 1], v = detail D) and D one of

    depth:        D = 1 - log(z / z_min) / log(r)     (z the eye depth), clamped to [0, 1]
    orientation:  D = |n·v|^r
    highlight:    D = |v·r_l|^s, r_l = 2 (n·l) n - l  (the mirrored light direction)

Ambient light adds k_a L a in both. Outlines: a sample with a neighbour within half
the outline width that differs in coverage, in depth by more than a fraction of the
nearer depth, or in normal by more than an angle, takes the outline colour (so
both sides of an edge do, and the line is the width wide).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import buffers
from . import config as C
from . import layout as L
from .shadow import visibility
from .surface import light_toward, norm3, original_barycentrics, surface
from .texture import sample_bilinear
from .threads import claim, parallel_items

_0 = np.float32(0.0)
_1 = np.float32(1.0)


@njit(**C.INLINE)
def band_of(t, style):
    """Index of the band of tone t: how many of the thresholds lie below it."""
    n = int(style[L.TOON_BANDS])
    k = 0
    for i in range(n - 1):
        if t > style[L.TOON_THRESHOLDS + i]:
            k += 1
    return k


@njit(**C.INLINE)
def xtoon_detail(kind, z, zmin, log_r, ndv, vdr, r, s):
    """The X-Toon detail D in [0, 1] (see the module docstring)."""
    if kind == L.XTOON_DEPTH:
        if z <= 0.0 or zmin <= 0.0 or log_r <= 0.0:
            return _1
        d = _1 - np.float32(math.log(z / zmin)) / log_r
    elif kind == L.XTOON_ORIENTATION:
        d = abs(ndv) ** r
    else:
        d = abs(vdr) ** s
    return min(max(d, _0), _1)


@njit(**C.FAST_KERNEL)
def _stylize(counter, smp, geo, tex, mat, lit, look, view, gbuf, out, cancel):
    sid, depth = smp.sid, smp.depth
    tris, tri_mat, pos, nrm = geo.triangles, geo.tri_material, geo.positions, geo.normals
    mats, lights, style = mat.rows, lit.lights, look.toon
    nbuf, abuf = gbuf.surface, gbuf.albedo
    height, width = sid.shape
    xtoon = style[L.TOON_MODE] == L.TOON_MODE_XTOON
    ti = int(style[L.TOON_XTOON_TEXTURE])
    kind = int(style[L.TOON_DETAIL])
    n = L.SURF_NORMAL
    while True:
        y = claim(counter)
        if y >= height or cancel[0]:
            return
        for x in range(width):
            s = sid[y, x]
            if s < 0:
                continue
            t, b0, b1, b2 = original_barycentrics(s, smp.l1[y, x], smp.l2[y, x], smp.tri,
                                                  smp.bary)
            i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
            px, py, pz, _, _, _, vx, vy, vz, _, gx, gy, gz = surface(
                b0, b1, b2, i0, i1, i2, pos, nrm, view.eye, view.fwd, view.ortho
            )
            o = tri_mat[t]
            nx, ny, nz = nbuf[y, x, n], nbuf[y, x, n + 1], nbuf[y, x, n + 2]
            ar, ag, ab = abuf[y, x, 0], abuf[y, x, 1], abuf[y, x, 2]
            ka, kd, ks = mats[o, L.MAT_AMBIENT], mats[o, L.MAT_DIFFUSE], mats[o, L.MAT_SPECULAR]
            shin = mats[o, L.MAT_SHININESS]
            cr = cg = cb = _0
            for li in range(lights.shape[0]):
                k = L.LIGHT_RGB
                lr, lg, lb = lights[li, k], lights[li, k + 1], lights[li, k + 2]
                if int(lights[li, L.LIGHT_KIND]) == L.LIGHT_AMBIENT:
                    cr += ka * lr * ar
                    cg += ka * lg * ag
                    cb += ka * lb * ab
                    continue
                lx, ly, lz, att = light_toward(lights, li, px, py, pz)
                if att == 0.0:
                    continue
                ndl = nx * lx + ny * ly + nz * lz
                m = int(lights[li, L.LIGHT_MAP])
                vis = _1
                if m >= 0 and ndl > 0.0:
                    vis = visibility(lit.maps, lit.blocks, lit.rows, m, px, py, pz, gx, gy, gz,
                                     lx, ly, lz)  # fmt: skip
                tone = max(ndl, _0) * vis
                if xtoon:
                    ndv = nx * vx + ny * vy + nz * vz
                    rx, ry, rz = 2 * ndl * nx - lx, 2 * ndl * ny - ly, 2 * ndl * nz - lz
                    d = xtoon_detail(kind, depth[y, x], style[L.TOON_ZMIN], style[L.TOON_LOG_R],
                                     ndv, vx * rx + vy * ry + vz * rz, style[L.TOON_ORIENTATION_R],
                                     style[L.TOON_HIGHLIGHT_S])  # fmt: skip
                    tr, tg, tb, _ = sample_bilinear(tex, ti, min(tone, _1), d, L.WRAP_CLAMP)
                    cr += att * lr * ar * tr
                    cg += att * lg * ag * tg
                    cb += att * lb * ab * tb
                    continue
                q = style[L.TOON_TONES + band_of(tone, style)]
                dif = att * kd * q
                cr += dif * lr * ar
                cg += dif * lg * ag
                cb += dif * lb * ab
                if style[L.TOON_SPECULAR] != 0.0 and ks > 0.0 and tone > 0.0:
                    hx, hy, hz = norm3(lx + vx, ly + vy, lz + vz)
                    ndh = max(nx * hx + ny * hy + nz * hz, _0)
                    if ndh**shin > style[L.TOON_SPECULAR_THRESHOLD]:
                        sp = att * ks * style[L.TOON_SPECULAR_TONE]
                        cr += sp * lr
                        cg += sp * lg
                        cb += sp * lb
            out[y, x, 0], out[y, x, 1], out[y, x, 2] = cr, cg, cb


@njit(**C.KERNEL)
def _outlines(counter, smp, nbuf, radius, depth_tol, cos_tol, color, src, out, cancel):
    # Edge test against every neighbour whose sample lies within the radius (pixels).
    sid, depth, jitter = smp.sid, smp.depth, smp.jitter
    height, width = sid.shape
    r = int(math.ceil(radius))
    r2 = radius * radius
    n = L.SURF_NORMAL
    while True:
        y = claim(counter)
        if y >= height or cancel[0]:
            return
        for x in range(width):
            out[y, x, 0], out[y, x, 1], out[y, x, 2] = src[y, x, 0], src[y, x, 1], src[y, x, 2]
            here = sid[y, x] >= 0
            edge = False
            for j in range(max(0, y - r), min(height, y + r + 1)):
                for i in range(max(0, x - r), min(width, x + r + 1)):
                    dx = np.float32(i - x)
                    dy = np.float32(j - y)
                    if smp.jittered:
                        dx += jitter[j, i, 0] - jitter[y, x, 0]
                        dy += jitter[j, i, 1] - jitter[y, x, 1]
                    if dx * dx + dy * dy > r2:
                        continue
                    there = sid[j, i] >= 0
                    if here != there:
                        edge = True
                    elif here:
                        z0, z1 = depth[y, x], depth[j, i]
                        if abs(z1 - z0) > depth_tol * min(z0, z1):
                            edge = True
                        elif (
                            nbuf[y, x, n] * nbuf[j, i, n]
                            + nbuf[y, x, n + 1] * nbuf[j, i, n + 1]
                            + nbuf[y, x, n + 2] * nbuf[j, i, n + 2]
                            < cos_tol
                        ):
                            edge = True
                    if edge:
                        break
                if edge:
                    break
            if edge:  # both sides of an edge: a line ``width`` wide
                out[y, x, 0], out[y, x, 1], out[y, x, 2] = color[0], color[1], color[2]


def uses_toon(inputs) -> bool:
    """Is toon or X-Toon shading on (scene-wide)?"""
    return int(inputs.toon_style[L.TOON_MODE]) != L.TOON_MODE_OFF


def uses_outline(inputs) -> bool:
    """Are toon outlines drawn (toon or X-Toon on, outlines on with a width)?"""
    st = inputs.toon_style
    return uses_toon(inputs) and st[L.TOON_OUTLINE] != 0.0 and st[L.TOON_OUTLINE_WIDTH] > 0.0


def stylize(smp, prep, gbuf, out, cancel) -> None:
    """Relight the samples of ``out`` (float32 H×W×3, in place) as toon or X-Toon from the
    G-buffer's normals and albedos."""
    parallel_items(_stylize, smp.sid.shape[0], smp, prep.geometry, prep.textures,
                   prep.materials, prep.shadows, prep.look, prep.view, gbuf, out,
                   cancel)  # fmt: skip


def outline(smp, prep, gbuf, out, cancel) -> None:
    """Draw outlines into ``out`` in place (when :func:`uses_outline`)."""
    st = prep.look.toon
    src = buffers.empty(out.shape, np.float32)  # the pool: no fresh pages each pass
    src[...] = out
    w = L.TOON_OUTLINE_WIDTH
    parallel_items(
        _outlines, smp.sid.shape[0], smp, gbuf.surface,
        np.float32(max(0.5, 0.5 * st[w] / smp.scale_x)), np.float32(st[L.TOON_OUTLINE_DEPTH]),
        np.float32(math.cos(math.radians(float(st[L.TOON_OUTLINE_ANGLE])))),
        np.ascontiguousarray(st[L.TOON_OUTLINE_COLOR : L.TOON_OUTLINE_COLOR + 3]), src, out,
        cancel,
    )  # fmt: skip
