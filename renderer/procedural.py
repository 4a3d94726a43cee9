"""Procedural noise materials: marble, wood, grass, granite, as a pass before shading.

Per sample of a material that uses noise, the pass evaluates a pattern at a
point q of pattern space and writes the albedo, a specular factor and the
world-space gradient of the pattern's height h (its bump) to a buffer the
shading pass reads. The pass is a kernel of its own: scenes without noise
never run (or compile) it, and the shading kernel only reads three values.

Pattern space, with scale S (pattern cells per unit):

- object space: q = M p + m = S (R (A p + t) + o), [A | t] the world → object map,
  R and o the pattern's rotation and offset, so the pattern moves with the object
  and needs no UVs; ∇_p h = Mᵀ ∇_q h;
- UV space: q = (S u, S v, z₀) with S rounded to a whole number and used as the lattice
  period, and every frequency across u, v whole too, so the pattern tiles across
  u, v = 0/1 (marble's vein direction becomes (⌊F⌉, ⌊0.6 F⌉); wood's rings run along v,
  ρ = ⌊F⌉ u + W n; grass's blade frequencies round). The fBm's octaves tile too with a
  whole lacunarity (the default 2); a fractional one leaves a seam in its finer octaves;
  ∇_p h = S (∂h/∂q_x ∇u + ∂h/∂q_y ∇v), ∇f of a linear f on the triangle being
  ((f₁ - f₀)(e₂ × ĝ) + (f₂ - f₀)(ĝ × e₁)) / |g|, g = e₁ × e₂.

The bump treats h as a height of h / S object units (UV space: h / S of a UV
unit's world length), so its look does not change with S. With b the strength
and G = b ∇(h/S), the shading normal becomes n' = normalize(n - (G - (G·n) n)):
a constant h leaves n exactly as it was. Seen from behind (n turned to the back
side) the bump is a dent: G turns with n.

Patterns (F = frequency, W = warp, k = sharpness, n = fBm and T = turbulence
of the material's octaves at q; x_d = (q_x + 0.6 q_y)/S):

- marble: φ = π (F x_d + W T), vein = (1 - |sin φ|)^k; colour lerp(lerp(A, B, T), C, vein),
  h = vein;
- wood (rings about the object's y axis): ρ = F √(q_x² + q_z²)/S + W n,
  ring = ((1 + cos 2πρ)/2)^k; grain g from one octave at (8 q_x, q_y / 2, 8 q_z);
  colour lerp(lerp(A, B, ring), C, 0.35 g'), h = ring;
- grass: patches m = clamp(1/2 + W n), blades b = 0.6 s(F q) + 0.4 s(2.7 F q + δ) of
  single-octave noise s, tips (1/2 + b)^k;
  colour lerp(lerp(A, B, m), C, tips), h = b;
- granite: dark speckle d = smoothstep(τ, τ + 0.3/k, n) with τ = 0.25 - 0.4 F, light
  grains l = smoothstep(τ', τ' + 0.3/k, -n) with τ' = 0.25 - 0.4 W;
  colour lerp(lerp(A, B, l), C, d), h = d - l/2.

The albedo is lerp(base colour, pattern colour, colour amount) and the specular
factor max(0, 1 - specular variation · h).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import buffers
from . import config as C
from . import layout as L
from .bundles import NO_NOISE
from .noise import octaves3_grad, perlin3, perlin3_grad
from .surface import original_barycentrics
from .threads import claim, parallel_items

_0 = np.float32(0.0)
_1 = np.float32(1.0)
_H = np.float32(0.5)
_PI = np.float32(math.pi)
_2PI = np.float32(2.0 * math.pi)
#: The z of the UV-space pattern plane (off the lattice, where noise would vanish).
UV_Z = 0.371
#: Period of object-space noise, in lattice cells (no visible repeat at any sane scale).
OBJECT_PERIOD = 1024


@njit(**C.INLINE)
def _mix(t, a0, a1, a2, b0, b1, b2):
    return a0 + t * (b0 - a0), a1 + t * (b1 - a1), a2 + t * (b2 - a2)


@njit(**C.INLINE)
def _clamp01(x):
    return min(max(x, _0), _1)


@njit(**C.INLINE)
def _smoothstep(e0, e1, x):
    # s(t) = t² (3 - 2t), t = clamp((x - e0)/(e1 - e0)); returns s and ds/dx.
    w = e1 - e0
    t = (x - e0) / w
    if t <= _0:
        return _0, _0
    if t >= _1:
        return _1, _0
    return t * t * (3 - 2 * t), 6 * t * (_1 - t) / w


@njit(**C.INLINE)
def uv_point(scale, u, v):
    """UV space's pattern point q = (S u, S v, z₀) and period S, S = the scale rounded to
    a whole number (≥ 1) so that the pattern tiles across u, v = 0/1."""
    per = max(_1, np.float32(math.floor(scale + _H)))
    return per * u, per * v, np.float32(UV_Z), per


@njit(**C.HELPER)
def pattern(row, qx, qy, qz, rx, ry, uv):
    """The pattern of noise row ``row`` at q: colour (3), height h and ∇_q h (3).

    ``rx``, ``ry`` are the lattice periods along q_x, q_y: 1024 in object space; in
    UV space (``uv``) the whole scale S, and every frequency across u and v is then
    whole too, so the pattern tiles across u, v = 0/1.
    """
    kind = int(row[L.NOISE_KIND])
    s = rx if uv else row[L.NOISE_SCALE]
    nocts = int(row[L.NOISE_OCTAVES])
    pers = row[L.NOISE_PERSISTENCE]
    lac = row[L.NOISE_LACUNARITY]
    base = int(row[L.NOISE_BASE])
    f = row[L.NOISE_FREQUENCY]
    w = row[L.NOISE_WARP]
    k = row[L.NOISE_SHARPNESS]
    a0, a1, a2 = row[L.NOISE_COLOR_A], row[L.NOISE_COLOR_A + 1], row[L.NOISE_COLOR_A + 2]
    b0, b1, b2 = row[L.NOISE_COLOR_B], row[L.NOISE_COLOR_B + 1], row[L.NOISE_COLOR_B + 2]
    c0, c1, c2 = row[L.NOISE_COLOR_C], row[L.NOISE_COLOR_C + 1], row[L.NOISE_COLOR_C + 2]
    rz = OBJECT_PERIOD
    turb = kind == L.NOISE_MARBLE
    n, nx, ny, nz = octaves3_grad(qx, qy, qz, nocts, pers, lac, rx, ry, rz, base, turb)
    if kind == L.NOISE_MARBLE:
        fu, fv = f, f * np.float32(0.6)
        if uv:  # whole vein periods across u and v
            fu, fv = np.float32(round(fu)), np.float32(round(fv))
            phi = _PI * ((fu * qx + fv * qy) / s + w * n)
        else:
            phi = _PI * (f * (qx + np.float32(0.6) * qy) / s + w * n)
        sp = math.sin(phi)
        m = _1 - abs(sp)
        vein = m**k
        # dvein/dφ = -k m^(k-1) sign(sin φ) cos φ; ∇φ = π (F (1, 0.6, 0)/S + W ∇T).
        dv = -k * (m ** (k - _1) if m > _0 else _0) * (_1 if sp >= 0 else -_1) * math.cos(phi)
        dv *= _PI
        gx = dv * (fu / s + w * nx)
        gy = dv * (fv / s + w * ny)
        gz = dv * (w * nz)
        r, g, b = _mix(_clamp01(n), a0, a1, a2, b0, b1, b2)
        r, g, b = _mix(vein, r, g, b, c0, c1, c2)
        return r, g, b, vein, gx, gy, gz
    if kind == L.NOISE_WOOD:
        if uv:  # rings along v, as a board's face shows them: ρ from u, whole periods
            f = np.float32(round(f))
            rho = f * qx / s + w * n
            ex, ez = f / s, _0
        else:  # rings about the object's y axis
            rad = math.sqrt(qx * qx + qz * qz)
            inv = _1 / rad if rad > 0 else _0
            rho = f * rad / s + w * n
            ex, ez = f * qx * inv / s, f * qz * inv / s
        cs = math.cos(_2PI * rho)
        base_ring = _H * (_1 + cs)
        ring = base_ring**k
        # dring/dρ = -k base^(k-1) π sin 2πρ; ∇ρ = F (q_x, 0, q_z)/(S |q_xz|) + W ∇n
        # (UV space: F (1, 0, 0)/S + W ∇n).
        dr = -k * (base_ring ** (k - _1) if base_ring > _0 else _0) * _PI * math.sin(_2PI * rho)
        gx = dr * (ex + w * nx)
        gy = dr * (w * ny)
        gz = dr * (ez + w * nz)
        # Grain: one octave stretched along the rings (UV space: along v, whole periods).
        ux, uy, uz, upx, upy = np.float32(8.0) * qx, _H * qy, np.float32(8.0) * qz, rz, rz
        if uv:
            uy, uz, upx, upy = qy, qz, 8 * int(rx), int(ry)
        grain = perlin3(ux, uy, uz, upx, upy, rz, base)
        r, g, b = _mix(ring, a0, a1, a2, b0, b1, b2)
        r, g, b = _mix(np.float32(0.35) * _clamp01(_H + grain), r, g, b, c0, c1, c2)
        return r, g, b, ring, gx, gy, gz
    if kind == L.NOISE_GRASS:
        patch = _clamp01(_H + w * n)
        # Blades: two octaves of noise, the finer one shifted off the coarser's lattice.
        f2 = np.float32(2.7) * f
        p1x, p1y, p2x, p2y = rz, rz, rz, rz
        if uv:  # whole frequencies, periods scaled with them
            f = max(_1, np.float32(round(f)))
            f2 = np.float32(round(np.float32(2.7) * f))
            p1x, p1y = int(f) * int(rx), int(f) * int(ry)
            p2x, p2y = int(f2) * int(rx), int(f2) * int(ry)
        bl, bx, by, bz = perlin3_grad(f * qx, f * qy, f * qz, p1x, p1y, rz, base)
        o2 = np.float32(17.31)
        b2l, b2x, b2y, b2z = perlin3_grad(f2 * qx + o2, f2 * qy + o2, f2 * qz, p2x, p2y, rz,
                                          base)  # fmt: skip
        bl = np.float32(0.6) * bl + np.float32(0.4) * b2l
        bx = np.float32(0.6) * f * bx + np.float32(0.4) * f2 * b2x
        by = np.float32(0.6) * f * by + np.float32(0.4) * f2 * b2y
        bz = np.float32(0.6) * f * bz + np.float32(0.4) * f2 * b2z
        tip = _clamp01(_H + bl) ** k
        r, g, b = _mix(patch, a0, a1, a2, b0, b1, b2)
        r, g, b = _mix(tip, r, g, b, c0, c1, c2)
        return r, g, b, bl, bx, by, bz
    # Granite: dark speckles on the upper tail of n, light grains on the lower.
    soft = np.float32(0.3) / k
    td = np.float32(0.25) - np.float32(0.4) * f
    tl = np.float32(0.25) - np.float32(0.4) * w
    d, dd = _smoothstep(td, td + soft, n)
    lt, dl = _smoothstep(tl, tl + soft, -n)
    r, g, b = _mix(lt, a0, a1, a2, b0, b1, b2)
    r, g, b = _mix(d, r, g, b, c0, c1, c2)
    dh = dd + _H * dl  # d(d - l/2)/dn, with dl/dn = -dl
    return r, g, b, d - _H * lt, dh * nx, dh * ny, dh * nz


@njit(**C.INLINE)
def bump(nx, ny, nz, gx, gy, gz, fl):
    """n' = normalize(n - (G - (G·n) n)) for a unit n and the bump gradient G (n when G = 0).

    ``fl`` is -1 where n is the front normal turned to the back side (seen from
    behind): the height rises along the front normal, so there it is a dent and G
    turns, n' = normalize(n + (G - (G·n) n)), the front's n' reversed.
    """
    if gx == _0 and gy == _0 and gz == _0:
        return nx, ny, nz
    gx, gy, gz = fl * gx, fl * gy, fl * gz
    gn = gx * nx + gy * ny + gz * nz
    rx = nx - (gx - gn * nx)
    ry = ny - (gy - gn * ny)
    rz = nz - (gz - gn * nz)
    k = _1 / math.sqrt(rx * rx + ry * ry + rz * rz)
    return rx * k, ry * k, rz * k


def patterns_at(row, q, uv=False):
    """:func:`pattern` of one noise row at points q (N, 3) in pattern space, object-space
    periods: float32 (N, 7) colour, h, ∇_q h. With ``uv``, q holds (u, v, -) and the
    pattern is taken in UV space as the noise pass does. For tests."""
    return _patterns_at(row, np.asarray(q, np.float64), bool(uv))


@njit(**C.JIT)
def _patterns_at(row, q, uv):
    out = np.empty((q.shape[0], 7), np.float32)
    per = np.float32(OBJECT_PERIOD)
    for m in range(q.shape[0]):
        qx, qy, qz = np.float32(q[m, 0]), np.float32(q[m, 1]), np.float32(q[m, 2])
        if uv:
            qx, qy, qz, per = uv_point(row[L.NOISE_SCALE], qx, qy)
        r, g, b, h, hx, hy, hz = pattern(row, qx, qy, qz, per, per, uv)
        out[m, 0], out[m, 1], out[m, 2], out[m, 3] = r, g, b, h
        out[m, 4], out[m, 5], out[m, 6] = hx, hy, hz
    return out


@njit(**C.KERNEL)
def _noise_pass(counter, smp, geo, mat, out, cancel):
    # out[y, x] = a NOISE_SAMPLE row (albedo, specular factor, bump gradient G in world
    # space) for the samples of noise materials.
    sid = smp.sid
    tris, pos, uv, tri_mat = geo.triangles, geo.positions, geo.uvs, geo.tri_material
    mats, rows = mat.rows, mat.noise
    height, width = sid.shape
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
            o = tri_mat[t]
            if mats[o, L.MAT_NOISE] == 0.0:
                continue
            row = rows[o]
            i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
            sc = row[L.NOISE_SCALE]
            in_uv = int(row[L.NOISE_SPACE]) == L.SPACE_UV
            if in_uv:
                u = b0 * uv[i0, 0] + b1 * uv[i1, 0] + b2 * uv[i2, 0]
                v = b0 * uv[i0, 1] + b1 * uv[i1, 1] + b2 * uv[i2, 1]
                qx, qy, qz, per = uv_point(sc, u, v)
            else:
                px = b0 * pos[i0, 0] + b1 * pos[i1, 0] + b2 * pos[i2, 0]
                py = b0 * pos[i0, 1] + b1 * pos[i1, 1] + b2 * pos[i2, 1]
                pz = b0 * pos[i0, 2] + b1 * pos[i1, 2] + b2 * pos[i2, 2]
                m = L.NOISE_XF
                qx = row[m] * px + row[m + 1] * py + row[m + 2] * pz + row[m + 3]
                qy = row[m + 4] * px + row[m + 5] * py + row[m + 6] * pz + row[m + 7]
                qz = row[m + 8] * px + row[m + 9] * py + row[m + 10] * pz + row[m + 11]
                per = np.float32(OBJECT_PERIOD)
            cr, cg, cb, h, hx, hy, hz = pattern(row, qx, qy, qz, per, per, in_uv)
            kb = row[L.NOISE_BUMP]
            wx = wy = wz = _0
            if kb == 0.0:
                pass
            elif in_uv:
                # G = b L (h_x ∇u + h_y ∇v), L = √(|g| / |det uv|) the world length of a UV
                # unit; ∇u, ∇v on the triangle as in the module docstring.
                e1x, e1y, e1z = (pos[i1, 0] - pos[i0, 0], pos[i1, 1] - pos[i0, 1],
                                 pos[i1, 2] - pos[i0, 2])
                e2x, e2y, e2z = (pos[i2, 0] - pos[i0, 0], pos[i2, 1] - pos[i0, 1],
                                 pos[i2, 2] - pos[i0, 2])
                gx, gy, gz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
                g2 = gx * gx + gy * gy + gz * gz
                du1, dv1 = uv[i1, 0] - uv[i0, 0], uv[i1, 1] - uv[i0, 1]
                du2, dv2 = uv[i2, 0] - uv[i0, 0], uv[i2, 1] - uv[i0, 1]
                det = abs(du1 * dv2 - du2 * dv1)
                if g2 > 0.0 and det > 0.0:
                    # h_x ∇u + h_y ∇v = ((h·Δuv₁)(e₂ × g) + (h·Δuv₂)(g × e₁)) / |g|²
                    ax, ay, az = e2y * gz - e2z * gy, e2z * gx - e2x * gz, e2x * gy - e2y * gx
                    bx, by, bz = gy * e1z - gz * e1y, gz * e1x - gx * e1z, gx * e1y - gy * e1x
                    k = kb * np.float32(math.sqrt(math.sqrt(g2) / det) / g2)
                    cu = hx * du1 + hy * dv1
                    cv = hx * du2 + hy * dv2
                    wx = k * (cu * ax + cv * bx)
                    wy = k * (cu * ay + cv * by)
                    wz = k * (cu * az + cv * bz)
            else:
                # G = b ∇(h / S) = (b / S) Mᵀ ∇_q h.
                k = kb / sc
                m = L.NOISE_XF
                wx = k * (row[m] * hx + row[m + 4] * hy + row[m + 8] * hz)
                wy = k * (row[m + 1] * hx + row[m + 5] * hy + row[m + 9] * hz)
                wz = k * (row[m + 2] * hx + row[m + 6] * hy + row[m + 10] * hz)
            amt = row[L.NOISE_COLOR_AMOUNT]
            b = L.MAT_BASE_COLOR
            r, g, bl = _mix(amt, mats[o, b], mats[o, b + 1], mats[o, b + 2], cr, cg, cb)
            a = L.NZ_ALBEDO
            out[y, x, a], out[y, x, a + 1], out[y, x, a + 2] = r, g, bl
            out[y, x, L.NZ_SPEC] = max(_0, _1 - row[L.NOISE_SPECULAR_VARIATION] * h)
            d = L.NZ_GRAD
            out[y, x, d], out[y, x, d + 1], out[y, x, d + 2] = wx, wy, wz


def uses_noise(inputs) -> bool:
    """Is the noise feature on and used by some material?"""
    return bool(inputs.flags[L.FLAG_NOISE]) and bool(
        np.any(inputs.materials[:, L.MAT_NOISE] != 0.0)
    )


def noise_samples(smp, prep, cancel) -> np.ndarray:
    """The noise pass over a pass's samples: float32 (H, W, NZ_STRIDE) NOISE_SAMPLE rows,
    or NO_NOISE when no material uses noise. Samples of other materials are left unset.
    """
    if not prep.noise:
        return NO_NOISE
    h, w = smp.sid.shape
    out = buffers.empty((h, w, L.NZ_STRIDE), np.float32)
    parallel_items(_noise_pass, h, smp, prep.geometry, prep.materials, out, cancel)
    return out
