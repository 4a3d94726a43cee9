"""Shading pass: each visible sample shaded exactly once (Blinn-Phong).

Radiance, with albedo a (base colour × texture), light radiance L, unit
normal n, unit light direction l (toward the light), view v and h = (l+v)/|l+v|:

    c = Σ_ambient k_a L a + Σ_lights L [k_d a max(n·l, 0) + k_s (n·h)^shininess [n·l > 0]]

Point lights fall off as 1/d² unless their falloff is off. The shading normal
lies in the hemisphere of the geometric normal turned toward the viewer,
so a surface seen from behind is lit as its back side.

The pass reads the noise pass's albedo and bump (renderer.procedural) and leaves the
final normal, the view vector and the albedo in the G-buffer for the crystal and toon
passes after it (renderer.pipeline lists the stages).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import buffers
from . import config as C
from . import layout as L
from .background import background_at
from .bundles import NO_NOISE, GBuffer
from .facets import no_hint, solid_facet
from .procedural import bump
from .shadow import visibility
from .shadow_reuse import RECORD, REUSE
from .surface import light_toward, norm3, original_barycentrics, surface
from .tangent import normal_mapped
from .texture import fetch, slot_footprint
from .threads import claim, parallel_items

# Shading runs in float32 (the arrays' type): its divisions and square roots are about
# a third cheaper than float64's. Constants are float32 too, or they would promote.
_0 = np.float32(0.0)
_1 = np.float32(1.0)

_NO_FP = (0, 0, 0, 0, _0, _0, _0, _0)


@njit(**C.INLINE)
def detail_normal(nx, ny, nz, fl, px, py, pz, bary, corners, o, u, v, fp, fp_shared, geo, mat,
                  tex, use_nm, use_facets, hint):
    """The shading and AOV passes' detail on top of the surface normal n.

    Material o's normal map (filtered over ``fp`` when ``fp_shared``, the diffuse
    footprint, else over its own), then its solid facets. Returns the new normal,
    the glint strength (1; with facets 3 h³ for the facet's random h in [0, 1), so a
    few facets glint brightly), the edge brightness and the facet search's hint for
    the next sample of the row (``renderer.facets.worley_near``). ``bary`` and
    ``corners`` are the sample's barycentrics and its triangle's vertex indices.
    """
    mats, slots = mat.rows, mat.slots
    if use_nm and slots[o, L.SLOT_NORMAL, L.SLOT_TEXTURE] >= 0.0:
        nfp = fp if fp_shared else slot_footprint(tex.meta, slots, o, L.SLOT_NORMAL, u, v)
        nx, ny, nz = normal_mapped(nx, ny, nz, fl, bary, corners, o, geo.positions, geo.uvs,
                                   geo.tangents, mats, slots, tex, nfp)
    glint = _1
    edge = _1
    if use_facets and mats[o, L.MAT_FACETS] != 0.0:
        nx, ny, nz, cell, edge, hint = solid_facet(
            px, py, pz, nx, ny, nz, geo.object_xf, o, mats[o, L.MAT_INV_CELL],
            mats[o, L.MAT_TAN_TILT], int(mats[o, L.MAT_FACET_SEED]), mats[o, L.MAT_BEVEL],
            mats[o, L.MAT_EDGE_DARKENING], hint,
        )  # fmt: skip
        glint = np.float32(3.0) * cell * cell * cell
    return nx, ny, nz, glint, edge, hint


@njit(**C.FAST_HELPER)
def _spec_pow(x, s):
    # x^s: whole exponents up to 1024 by binary exponentiation (several times faster
    # than pow), others through pow.
    if s == math.floor(s) and 0.0 <= s <= 1024.0:
        n = int(s)
        r = _1
        while n > 0:
            if n & 1:
                r *= x
            x *= x
            n >>= 1
        return r
    return x**s


@njit(**C.FAST_KERNEL)
def _shade(counter, smp, geo, tex, mat, lit, look, view, reuse, gbuf, out, cancel):
    sid, jitter = smp.sid, smp.jitter
    tris, tri_mat = geo.triangles, geo.tri_material
    pos, nrm, uv = geo.positions, geo.normals, geo.uvs
    mats, slots = mat.rows, mat.slots
    lights = lit.lights
    flags, bg = look.flags, look.background
    nbuf, abuf, nzbuf, alpha = gbuf.surface, gbuf.albedo, gbuf.noise, gbuf.alpha
    height, width = sid.shape
    use_tex = flags[L.FLAG_TEXTURE] != 0
    use_spec = flags[L.FLAG_SPECULAR_MAP] != 0
    use_nm = flags[L.FLAG_NORMAL_MAP] != 0
    use_crystal = flags[L.FLAG_CRYSTAL] != 0
    use_facets = flags[L.FLAG_SOLID_FACETS] != 0
    use_noise = flags[L.FLAG_NOISE] != 0
    # With toon or X-Toon the toon pass relights every sample: no lights here, and the
    # normal and albedo of every sample go to the G-buffer.
    relit = look.toon[L.TOON_MODE] != L.TOON_MODE_OFF
    bg_mode = int(bg[L.BG_MODE])
    c = L.BG_COLOR
    while True:
        y = claim(counter)
        if y >= height or cancel[0]:
            return
        hint = no_hint()
        for x in range(width):
            s = sid[y, x]
            if reuse.mode == RECORD:  # -1 for each light that looks no map up here
                for k in range(reuse.vis.shape[0]):
                    reuse.vis[k, y, x] = -_1
            if s < 0:
                if bg_mode == L.BG_MODE_COLOR:
                    out[y, x, 0], out[y, x, 1], out[y, x, 2] = bg[c], bg[c + 1], bg[c + 2]
                else:
                    sx = x + 0.5
                    sy = y + 0.5
                    if smp.jittered:
                        sx += jitter[y, x, 0]
                        sy += jitter[y, x, 1]
                    r, g, b = background_at(bg, tex, sx * smp.scale_x, sy * smp.scale_y,
                                            smp.full_w, smp.full_h)
                    out[y, x, 0], out[y, x, 1], out[y, x, 2] = r, g, b
                if gbuf.want_alpha:
                    alpha[y, x] = 0.0
                continue
            t, b0, b1, b2 = original_barycentrics(s, smp.l1[y, x], smp.l2[y, x], smp.tri,
                                                  smp.bary)
            i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
            px, py, pz, nx, ny, nz, vx, vy, vz, fl, gx, gy, gz = surface(
                b0, b1, b2, i0, i1, i2, pos, nrm, view.eye, view.fwd, view.ortho
            )
            u = b0 * uv[i0, 0] + b1 * uv[i1, 0] + b2 * uv[i2, 0]
            v = b0 * uv[i0, 1] + b1 * uv[i1, 1] + b2 * uv[i2, 1]
            o = tri_mat[t]
            m = L.MAT_BASE_COLOR
            ar, ag, ab = mats[o, m], mats[o, m + 1], mats[o, m + 2]
            # A noise material's albedo, specular factor and bump (renderer.procedural).
            noisy = use_noise and mats[o, L.MAT_NOISE] != 0.0
            if noisy:
                m = L.NZ_ALBEDO
                ar, ag, ab = nzbuf[y, x, m], nzbuf[y, x, m + 1], nzbuf[y, x, m + 2]
            has_tex = use_tex and slots[o, L.SLOT_DIFFUSE, L.SLOT_TEXTURE] >= 0.0
            fp = _NO_FP
            if has_tex:
                fp = slot_footprint(tex.meta, slots, o, L.SLOT_DIFFUSE, u, v)
                tr, tg, tb, _ = fetch(tex, int(slots[o, L.SLOT_DIFFUSE, L.SLOT_TEXTURE]), fp)
                ar, ag, ab = ar * tr, ag * tg, ab * tb
            # Normal map, then solid facets: before any lighting.
            nx, ny, nz, glint, edge, hint = detail_normal(
                nx, ny, nz, fl, px, py, pz, (b0, b1, b2), (i0, i1, i2), o, u, v, fp,
                has_tex and mat.nm_shares[o], geo, mat, tex, use_nm, use_facets, hint,
            )  # fmt: skip
            ks = mats[o, L.MAT_SPECULAR]
            if noisy:
                m = L.NZ_GRAD
                nx, ny, nz = bump(nx, ny, nz, nzbuf[y, x, m], nzbuf[y, x, m + 1],
                                  nzbuf[y, x, m + 2], fl)  # fmt: skip
                ks *= nzbuf[y, x, L.NZ_SPEC]
            ar, ag, ab = ar * edge, ag * edge, ab * edge
            crystal = use_crystal and mats[o, L.MAT_CRYSTAL] != 0.0
            if use_spec and slots[o, L.SLOT_SPECULAR, L.SLOT_TEXTURE] >= 0.0:
                if not (has_tex and mat.spec_shares[o]):  # else the diffuse footprint serves
                    fp = slot_footprint(tex.meta, slots, o, L.SLOT_SPECULAR, u, v)
                sr, _, _, _ = fetch(tex, int(slots[o, L.SLOT_SPECULAR, L.SLOT_TEXTURE]), fp)
                ks *= sr
            ka = mats[o, L.MAT_AMBIENT]
            kd = mats[o, L.MAT_DIFFUSE]
            shin = mats[o, L.MAT_SHININESS]
            cr = _0
            cg = _0
            cb = _0
            for li in range(0 if relit else lights.shape[0]):
                kind = int(lights[li, L.LIGHT_KIND])
                k = L.LIGHT_RGB
                lr, lg, lb = lights[li, k], lights[li, k + 1], lights[li, k + 2]
                if kind == L.LIGHT_AMBIENT:
                    cr += ka * lr * ar
                    cg += ka * lg * ag
                    cb += ka * lb * ab
                    continue
                lx, ly, lz, att = light_toward(lights, li, px, py, pz)
                if att == 0.0:
                    continue
                ndl = nx * lx + ny * ly + nz * lz
                if ndl <= 0.0:
                    continue
                sm = int(lights[li, L.LIGHT_MAP])
                if sm >= 0:  # shadowed: this light's share scales by the lit fraction
                    # The centre pass's flat value on the same triangle (shadow_reuse).
                    vis = -_1
                    if reuse.mode == REUSE and reuse.sid[y, x] == s:
                        vis = reuse.vis[reuse.channel[li], y, x]
                    if vis < 0.0:
                        vis = visibility(lit.maps, lit.blocks, lit.rows, sm, px, py, pz, gx, gy,
                                         gz, lx, ly, lz)  # fmt: skip
                        if reuse.mode == RECORD:
                            reuse.vis[reuse.channel[li], y, x] = vis
                    if vis <= 0.0:
                        continue
                    att *= vis
                hx, hy, hz = norm3(lx + vx, ly + vy, lz + vz)
                ndh = nx * hx + ny * hy + nz * hz
                # (n·h)^shininess, skipped where it is below SPEC_CUTOFF (invisible).
                spec = ks * _spec_pow(ndh, shin) if (ks > 0.0 and ndh > mat.spec_cut[o]) else _0
                if crystal and ndh > mat.glint_cut[o]:
                    # A glint: a very sharp lobe per facet on top of the highlight.
                    spec += (mats[o, L.MAT_SPARKLE] * glint
                             * ndh ** mats[o, L.MAT_SPARKLE_SHARPNESS])  # fmt: skip
                dif = kd * ndl
                cr += att * lr * (dif * ar + spec)
                cg += att * lg * (dif * ag + spec)
                cb += att * lb * (dif * ab + spec)
            # The crystal and toon passes (renderer.crystal, renderer.toon) read these.
            if crystal or relit:
                m = L.SURF_NORMAL
                nbuf[y, x, m], nbuf[y, x, m + 1], nbuf[y, x, m + 2] = nx, ny, nz
            if crystal:  # and the view vector: the composite needs no surface of its own
                m = L.SURF_VIEW
                nbuf[y, x, m], nbuf[y, x, m + 1], nbuf[y, x, m + 2] = vx, vy, vz
            if relit:
                abuf[y, x, 0], abuf[y, x, 1], abuf[y, x, 2] = ar, ag, ab
            out[y, x, 0], out[y, x, 1], out[y, x, 2] = cr, cg, cb
            if gbuf.want_alpha:
                alpha[y, x] = 1.0


def shade(smp, prep, gbuf: GBuffer, out: np.ndarray, reuse, cancel) -> None:
    """Shade every sample of a pass into ``out`` (float32 H×W×3), background included.

    Parameters
    ----------
    smp : renderer.bundles.Samples
    prep : renderer.pipeline.Prepared
        The render's bundles.
    gbuf : renderer.bundles.GBuffer
        Reads the noise samples; receives the coverage and, for the crystal and toon
        passes, the final normals, view vectors and albedos.
    out : float32 (H, W, 3)
    reuse : renderer.shadow_reuse.SampleShadows
        Record the shadow lookups (pixel-centre pass), reuse them (AA samples), or
        neither.
    cancel : uint8 (1,)
        Cancel flag polled per row.
    """
    parallel_items(_shade, smp.sid.shape[0], smp, prep.geometry, prep.textures,
                   prep.materials, prep.shadows, prep.look, prep.view, reuse, gbuf, out,
                   cancel)  # fmt: skip


@njit(**C.KERNEL)
def _surface_aovs(counter, smp, geo, tex, mat, lit, look, view, s_map, s_light, nzbuf, normal,
                  obj, shadow):
    sid = smp.sid
    tris, tri_mat, pos, nrm, uv = (geo.triangles, geo.tri_material, geo.positions, geo.normals,
                                   geo.uvs)  # fmt: skip
    mats, slots = mat.rows, mat.slots
    use_nm = look.flags[L.FLAG_NORMAL_MAP] != 0
    use_facets = look.flags[L.FLAG_SOLID_FACETS] != 0
    use_noise = look.flags[L.FLAG_NOISE] != 0
    while True:
        y = claim(counter)
        if y >= sid.shape[0]:
            return
        hint = no_hint()
        for x in range(sid.shape[1]):
            s = sid[y, x]
            if s < 0:
                normal[y, x, 0] = 0.0
                normal[y, x, 1] = 0.0
                normal[y, x, 2] = 0.0
                obj[y, x] = -1
                shadow[y, x] = np.nan
                continue
            t, b0, b1, b2 = original_barycentrics(s, smp.l1[y, x], smp.l2[y, x], smp.tri,
                                                  smp.bary)
            i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
            px, py, pz, nx, ny, nz, _, _, _, fl, gx, gy, gz = surface(
                b0, b1, b2, i0, i1, i2, pos, nrm, view.eye, view.fwd, view.ortho
            )
            o = tri_mat[t]
            if (use_nm and slots[o, L.SLOT_NORMAL, L.SLOT_TEXTURE] >= 0.0) or (
                use_facets and mats[o, L.MAT_FACETS] != 0.0
            ):
                u = b0 * uv[i0, 0] + b1 * uv[i1, 0] + b2 * uv[i2, 0]
                v = b0 * uv[i0, 1] + b1 * uv[i1, 1] + b2 * uv[i2, 1]
                nx, ny, nz, _, _, hint = detail_normal(
                    nx, ny, nz, fl, px, py, pz, (b0, b1, b2), (i0, i1, i2), o, u, v, _NO_FP,
                    False, geo, mat, tex, use_nm, use_facets, hint,
                )  # fmt: skip
            if use_noise and mats[o, L.MAT_NOISE] != 0.0:
                m = L.NZ_GRAD
                nx, ny, nz = bump(nx, ny, nz, nzbuf[y, x, m], nzbuf[y, x, m + 1],
                                  nzbuf[y, x, m + 2], fl)  # fmt: skip
            normal[y, x, 0], normal[y, x, 1], normal[y, x, 2] = nx, ny, nz
            obj[y, x] = geo.material_object[o]
            # The first shadowed light's lit fraction (1 without one).
            vis = _1
            if s_map >= 0:
                lx, ly, lz, att = light_toward(s_light, 0, px, py, pz)
                if att != 0.0:
                    vis = visibility(lit.maps, lit.blocks, lit.rows, s_map, px, py, pz, gx, gy,
                                     gz, lx, ly, lz)  # fmt: skip
            shadow[y, x] = vis


def surface_aovs(smp, prep, noise=NO_NOISE) -> dict:
    """The per-pixel AOVs of a pass's samples: ``normal``, ``object_id``, ``shadow``.

    ``normal`` is the world-space shading normal the shading pass used (0 on
    background), ``object_id`` the object index (-1 on background) and
    ``shadow`` the first shadowed light's visibility (1 = lit, NaN on background;
    1 everywhere when no light casts shadows). ``noise`` is the pass's noise samples
    (their bump).
    """
    lights = prep.shadows.lights
    mapped = np.flatnonzero(lights[:, L.LIGHT_MAP] >= 0)
    s_map = int(lights[mapped[0], L.LIGHT_MAP]) if len(mapped) else -1
    # The first shadowed light's row (a dummy when none: never read).
    s_light = lights[mapped[:1]] if len(mapped) else lights[:1]
    h, w = smp.sid.shape
    out = {
        "normal": buffers.empty((h, w, 3), np.float32),
        "object_id": buffers.empty((h, w), np.int32),
        "shadow": buffers.empty((h, w), np.float32),
    }
    parallel_items(_surface_aovs, h, smp, prep.geometry, prep.textures, prep.materials,
                   prep.shadows, prep.look, prep.view, s_map,
                   np.ascontiguousarray(s_light, np.float32), noise, out["normal"],
                   out["object_id"], out["shadow"])  # fmt: skip
    return out
