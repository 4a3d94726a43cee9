"""Shading pass: each visible sample shaded exactly once (Blinn-Phong).

Radiance, with albedo a (base colour × texture), light radiance L, unit
normal n, unit light direction l (toward the light), view v and h = (l+v)/|l+v|:

    c = Σ_ambient k_a L a + Σ_lights L [k_d a max(n·l, 0) + k_s (n·h)^shininess [n·l > 0]]

Point lights fall off as 1/d² unless their falloff is off. The shading normal
lies in the hemisphere of the geometric normal turned toward the viewer,
so a surface seen from behind is lit as its back side.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import buffers
from . import config as C
from .aa import NO_JITTER
from .background import background_at
from .crystal import composite, uses_crystal, view_of
from .facets import no_hint, solid_facet
from .frame import cancel_flag
from .procedural import bump, noise_samples, uses_noise
from .shadow import ShadowMaps, shadow_maps, visibility
from .shadow_reuse import RECORD, REUSE, SampleShadows
from .surface import light_toward, norm3, original_barycentrics, surface
from .tangent import normal_mapped
from .texture import fetch, same_footprint, slot_footprint
from .threads import claim, parallel_items
from .toon import outline, stylize, uses_toon
from .warm import wait as _wait_for_warm_up

# Shading runs in float32 (the arrays' type): its divisions and square roots are about
# a third cheaper than float64's. Constants are float32 too, or they would promote.
_0 = np.float32(0.0)
_1 = np.float32(1.0)


_NO_FP = (0, 0, 0, 0, _0, _0, _0, _0)


@njit(**C.INLINE)
def detail_normal(
    nx,
    ny,
    nz,
    fl,
    px,
    py,
    pz,
    bary,
    corners,
    o,
    u,
    v,
    fp,
    fp_shared,
    pos,
    uv,
    tan,
    mats,
    slots,
    tex_f32,
    tex_u8,
    tex_luts,
    tex_meta,
    xf,
    use_nm,
    use_facets,
    hint,
):
    """The shading and AOV passes' detail on top of the surface normal n.

    Material o's normal map (filtered over ``fp`` when ``fp_shared``, the diffuse
    footprint, else over its own), then its solid facets. Returns the new normal,
    the glint strength (1; with facets 3 h³ for the facet's random h in [0, 1), so a
    few facets glint brightly), the edge brightness and the facet search's hint for
    the next sample of the row (``renderer.facets.worley_near``). ``bary`` and
    ``corners`` are the sample's barycentrics and its triangle's vertex indices.
    (At most 30 arguments: CPython passes more as one tuple, which Numba cannot inline.)
    """
    b0, b1, b2 = bary
    i0, i1, i2 = corners
    if use_nm and slots[o, C.SLOT_NORMAL, 0] >= 0.0:
        nfp = fp if fp_shared else slot_footprint(tex_meta, slots, o, C.SLOT_NORMAL, u, v)
        nx, ny, nz = normal_mapped(
            nx,
            ny,
            nz,
            fl,
            b0,
            b1,
            b2,
            i0,
            i1,
            i2,
            o,
            pos,
            uv,
            tan,
            mats,
            slots,
            tex_f32,
            tex_u8,
            tex_luts,
            tex_meta,
            nfp,
        )
    glint = _1
    edge = _1
    if use_facets and mats[o, C.MAT_FACETS] != 0.0:
        nx, ny, nz, cell, edge, hint = solid_facet(
            px,
            py,
            pz,
            nx,
            ny,
            nz,
            xf,
            o,
            mats[o, C.MAT_INV_CELL],
            mats[o, C.MAT_TAN_TILT],
            int(mats[o, C.MAT_FACET_SEED]),
            mats[o, C.MAT_BEVEL],
            mats[o, C.MAT_EDGE_DARK],
            hint,
        )
        glint = np.float32(3.0) * cell * cell * cell
    return nx, ny, nz, glint, edge, hint


@njit(**C.INLINE)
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
def _shade(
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
    uv,
    tri_obj,
    mats,
    slots,
    tex_f32,
    tex_u8,
    tex_luts,
    tex_meta,
    lights,
    flags,
    bg,
    eye,
    fwd,
    ortho,
    full_w,
    full_h,
    spec_cut,
    glint_cut,
    spec_shares,
    nm_shares,
    tan,
    xf,
    smaps,
    sblocks,
    srows,
    vis_mode,
    vis_sid,
    vis_buf,
    vis_chan,
    all_gbuf,
    nbuf,
    abuf,
    use_noise,
    nzbuf,
    out,
    want_alpha,
    alpha,
    cancel,
):
    height, width = sid.shape
    use_tex = flags[C.FLAG_TEXTURE] != 0
    use_spec = flags[C.FLAG_SPECULAR_MAP] != 0
    use_nm = flags[C.FLAG_NORMAL_MAP] != 0
    use_crystal = flags[C.FLAG_CRYSTAL] != 0
    use_facets = flags[C.FLAG_SOLID_FACETS] != 0
    bg_mode = int(bg[0])
    while True:
        y = claim(counter)
        if y >= height or cancel[0]:
            return
        hint = no_hint()
        for x in range(width):
            s = sid[y, x]
            if vis_mode == RECORD:  # -1 for each light that looks no map up here
                for c in range(vis_buf.shape[0]):
                    vis_buf[c, y, x] = -_1
            if s < 0:
                if bg_mode == C.BG_COLOR:
                    out[y, x, 0], out[y, x, 1], out[y, x, 2] = bg[1], bg[2], bg[3]
                else:
                    sx = x + 0.5
                    sy = y + 0.5
                    if use_jitter:
                        sx += jitter[y, x, 0]
                        sy += jitter[y, x, 1]
                    r, g, b = background_at(
                        bg,
                        tex_f32,
                        tex_u8,
                        tex_luts,
                        tex_meta,
                        sx * bg_scale_x,
                        sy * bg_scale_y,
                        full_w,
                        full_h,
                    )
                    out[y, x, 0], out[y, x, 1], out[y, x, 2] = r, g, b
                if want_alpha:
                    alpha[y, x] = 0.0
                continue
            t, b0, b1, b2 = original_barycentrics(s, l1buf[y, x], l2buf[y, x], st_tri, st_bary)
            i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
            px, py, pz, nx, ny, nz, vx, vy, vz, fl, gx, gy, gz = surface(
                b0, b1, b2, i0, i1, i2, pos, nrm, eye, fwd, ortho
            )
            u = b0 * uv[i0, 0] + b1 * uv[i1, 0] + b2 * uv[i2, 0]
            v = b0 * uv[i0, 1] + b1 * uv[i1, 1] + b2 * uv[i2, 1]
            o = tri_obj[t]
            ar, ag, ab = mats[o, C.MAT_BASE_R], mats[o, C.MAT_BASE_G], mats[o, C.MAT_BASE_B]
            # A noise material's albedo, specular factor and bump (renderer.procedural).
            noisy = use_noise and mats[o, C.MAT_NOISE] != 0.0
            if noisy:
                ar, ag, ab = nzbuf[y, x, 0], nzbuf[y, x, 1], nzbuf[y, x, 2]
            has_tex = use_tex and slots[o, C.SLOT_DIFFUSE, 0] >= 0.0
            fp = (0, 0, 0, 0, _0, _0, _0, _0)
            if has_tex:
                fp = slot_footprint(tex_meta, slots, o, C.SLOT_DIFFUSE, u, v)
                tr, tg, tb, _ = fetch(
                    tex_f32, tex_u8, tex_luts, tex_meta, int(slots[o, C.SLOT_DIFFUSE, 0]), fp
                )
                ar, ag, ab = ar * tr, ag * tg, ab * tb
            # Normal map, then solid facets: before any lighting.
            nm_fp = has_tex and nm_shares[o]
            nx, ny, nz, glint, edge, hint = detail_normal(
                nx,
                ny,
                nz,
                fl,
                px,
                py,
                pz,
                (b0, b1, b2),
                (i0, i1, i2),
                o,
                u,
                v,
                fp,
                nm_fp,
                pos,
                uv,
                tan,
                mats,
                slots,
                tex_f32,
                tex_u8,
                tex_luts,
                tex_meta,
                xf,
                use_nm,
                use_facets,
                hint,
            )
            if noisy:
                nx, ny, nz = bump(nx, ny, nz, nzbuf[y, x, 4], nzbuf[y, x, 5], nzbuf[y, x, 6], fl)
                ks = mats[o, C.MAT_SPECULAR] * nzbuf[y, x, 3]
            else:
                ks = mats[o, C.MAT_SPECULAR]
            ar, ag, ab = ar * edge, ag * edge, ab * edge
            crystal = use_crystal and mats[o, C.MAT_CRYSTAL] != 0.0
            if use_spec and slots[o, C.SLOT_SPECULAR, 0] >= 0.0:
                if not (has_tex and spec_shares[o]):  # else the diffuse footprint serves
                    fp = slot_footprint(tex_meta, slots, o, C.SLOT_SPECULAR, u, v)
                sr, _, _, _ = fetch(
                    tex_f32, tex_u8, tex_luts, tex_meta, int(slots[o, C.SLOT_SPECULAR, 0]), fp
                )
                ks *= sr
            ka = mats[o, C.MAT_AMBIENT]
            kd = mats[o, C.MAT_DIFFUSE]
            shin = mats[o, C.MAT_SHININESS]
            cr = _0
            cg = _0
            cb = _0
            # With toon or X-Toon the toon pass relights every sample: no lights here.
            for li in range(0 if all_gbuf else lights.shape[0]):
                kind = int(lights[li, 0])
                lr, lg, lb = lights[li, 1], lights[li, 2], lights[li, 3]
                if kind == C.LIGHT_AMBIENT:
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
                m = int(lights[li, C.LIGHT_MAP])
                if m >= 0:  # shadowed: this light's share scales by the lit fraction
                    # The centre pass's flat value on the same triangle (shadow_reuse).
                    vis = -_1
                    if vis_mode == REUSE and vis_sid[y, x] == s:
                        vis = vis_buf[vis_chan[li], y, x]
                    if vis < 0.0:
                        vis = visibility(
                            smaps, sblocks, srows, m, px, py, pz, gx, gy, gz, lx, ly, lz
                        )
                        if vis_mode == RECORD:
                            vis_buf[vis_chan[li], y, x] = vis
                    if vis <= 0.0:
                        continue
                    att *= vis
                hx, hy, hz = norm3(lx + vx, ly + vy, lz + vz)
                ndh = nx * hx + ny * hy + nz * hz
                # (n·h)^shininess, skipped where it is below SPEC_CUTOFF (invisible).
                spec = ks * _spec_pow(ndh, shin) if (ks > 0.0 and ndh > spec_cut[o]) else _0
                if crystal and ndh > glint_cut[o]:
                    # A glint: a very sharp lobe per facet on top of the highlight.
                    spec += mats[o, C.MAT_SPARKLE] * glint * ndh ** mats[o, C.MAT_SPARKLE_EXP]
                dif = kd * ndl
                cr += att * lr * (dif * ar + spec)
                cg += att * lg * (dif * ag + spec)
                cb += att * lb * (dif * ab + spec)
            # The crystal and toon passes (renderer.crystal, renderer.toon) read these.
            if crystal or all_gbuf:
                nbuf[y, x, 0], nbuf[y, x, 1], nbuf[y, x, 2] = nx, ny, nz
            if crystal:  # and the view vector: the composite needs no surface of its own
                nbuf[y, x, 3], nbuf[y, x, 4], nbuf[y, x, 5] = vx, vy, vz
            if all_gbuf:
                abuf[y, x, 0], abuf[y, x, 1], abuf[y, x, 2] = ar, ag, ab
            out[y, x, 0], out[y, x, 1], out[y, x, 2] = cr, cg, cb
            if want_alpha:
                alpha[y, x] = 1.0


def _spec_cutoffs(materials: np.ndarray, column: int = C.MAT_SHININESS) -> np.ndarray:
    # n·h below c gives (n·h)^s < SPEC_CUTOFF: c = SPEC_CUTOFF^(1/s).
    shin = np.maximum(materials[:, column].astype(np.float64), 1e-6)
    return np.ascontiguousarray(C.SPEC_CUTOFF ** (1.0 / shin), dtype=np.float32)


_DUMMYF = np.zeros((1, 1), np.float32)
_DUMMY3 = np.zeros((1, 1, 3), np.float32)


def shade(
    vbuf,
    tris,
    inputs,
    out: np.ndarray,
    *,
    jitter=None,
    bg_scale=(1.0, 1.0),
    full_size=None,
    alpha=None,
    cancel=None,
    shadows: ShadowMaps | None = None,
    sample_shadows: SampleShadows | None = None,
) -> None:
    """Shade every sample of a visibility buffer into ``out`` (float32 H×W×3).

    Parameters
    ----------
    vbuf : renderer.raster.VisibilityBuffer
    tris : renderer.clip.ScreenTriangles
    inputs : renderer.inputs.RenderInputs
    out : float32 (H, W, 3)
        Radiance per sample, background included.
    jitter : float32 (H, W, 2), optional
        The sample offsets the buffer was rasterized with (for the background).
    bg_scale : (float, float)
        Pixel scale to full resolution (preview passes).
    full_size : (int, int), optional
        Full-resolution (width, height) for the background; defaults to ``out``'s.
    alpha : float32 (H, W), optional
        Receives the coverage of each sample (1 geometry, 0 background).
    cancel : uint8 (1,), optional
        Cancel flag polled per row.
    shadows : renderer.shadow.ShadowMaps, optional
        The render's shadow maps (made here when not given).
    sample_shadows : renderer.shadow_reuse.SampleShadows, optional
        Record the lookups (pixel-centre pass) or reuse them (AA samples); neither
        when not given.
    """
    _wait_for_warm_up("shade")
    ss = sample_shadows if sample_shadows is not None else SampleShadows()
    if shadows is None:
        shadows = shadow_maps(inputs)  # on a cold cache it may be compiling in a second process
    h, w = vbuf.sid.shape
    fw, fh = full_size if full_size is not None else (w, h)
    eye, fwd = view_of(inputs.camera)
    flag = cancel_flag(cancel)
    crystal = uses_crystal(inputs)
    toon = uses_toon(inputs)
    # Per sample: the final normal (crystal and toon passes), with crystal also v.
    nbuf = buffers.empty((h, w, 6 if crystal else 3), np.float32) if crystal or toon else _DUMMY3
    abuf = buffers.empty((h, w, 3), np.float32) if toon else _DUMMY3
    nzbuf = noise_samples(vbuf, tris, inputs, flag)
    parallel_items(
        _shade,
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
        inputs.uvs,
        inputs.tri_object,
        inputs.materials,
        inputs.slots,
        *inputs.textures.texels,
        inputs.textures.meta,
        shadows.lights,
        inputs.flags,
        inputs.background,
        eye,
        fwd,
        bool(inputs.camera.orthographic),
        float(fw),
        float(fh),
        _spec_cutoffs(inputs.materials),
        _spec_cutoffs(inputs.materials, C.MAT_SPARKLE_EXP),
        same_footprint(inputs.slots, inputs.textures.meta, C.SLOT_DIFFUSE, C.SLOT_SPECULAR),
        same_footprint(inputs.slots, inputs.textures.meta, C.SLOT_DIFFUSE, C.SLOT_NORMAL),
        inputs.tangents,
        inputs.object_xf,
        shadows.maps,
        shadows.blocks,
        shadows.rows,
        ss.mode,
        ss.sid,
        ss.vis,
        ss.channel,
        toon,
        nbuf,
        abuf,
        uses_noise(inputs),
        nzbuf,
        out,
        alpha is not None,
        _DUMMYF if alpha is None else alpha,
        flag,
    )
    if toon and not flag[0]:
        stylize(vbuf, tris, inputs, shadows, nbuf, abuf, out, cancel=flag)
    if crystal and not flag[0]:
        composite(vbuf, tris, inputs, nbuf, out, jitter=jitter, bg_scale=bg_scale,
                  full_size=(fw, fh), cancel=flag)
    if toon and not flag[0]:
        outline(vbuf, inputs, nbuf, out, jitter=jitter, scale=float(bg_scale[0]), cancel=flag)


@njit(**C.KERNEL)
def _surface_aovs(
    counter,
    sid,
    l1buf,
    l2buf,
    st_tri,
    st_bary,
    tris,
    pos,
    nrm,
    uv,
    tan,
    tri_obj,
    mats,
    slots,
    tex_f32,
    tex_u8,
    tex_luts,
    tex_meta,
    flags,
    xf,
    eye,
    fwd,
    ortho,
    smaps,
    sblocks,
    srows,
    s_map,
    s_light,
    use_noise,
    nzbuf,
    normal,
    obj,
    shadow,
):
    use_nm = flags[C.FLAG_NORMAL_MAP] != 0
    use_facets = flags[C.FLAG_SOLID_FACETS] != 0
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
            t, b0, b1, b2 = original_barycentrics(s, l1buf[y, x], l2buf[y, x], st_tri, st_bary)
            i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
            px, py, pz, nx, ny, nz, _, _, _, fl, gx, gy, gz = surface(
                b0, b1, b2, i0, i1, i2, pos, nrm, eye, fwd, ortho
            )
            o = tri_obj[t]
            if (use_nm and slots[o, C.SLOT_NORMAL, 0] >= 0.0) or (
                use_facets and mats[o, C.MAT_FACETS] != 0.0
            ):
                u = b0 * uv[i0, 0] + b1 * uv[i1, 0] + b2 * uv[i2, 0]
                v = b0 * uv[i0, 1] + b1 * uv[i1, 1] + b2 * uv[i2, 1]
                nx, ny, nz, _, _, hint = detail_normal(
                    nx,
                    ny,
                    nz,
                    fl,
                    px,
                    py,
                    pz,
                    (b0, b1, b2),
                    (i0, i1, i2),
                    o,
                    u,
                    v,
                    _NO_FP,
                    False,
                    pos,
                    uv,
                    tan,
                    mats,
                    slots,
                    tex_f32,
                    tex_u8,
                    tex_luts,
                    tex_meta,
                    xf,
                    use_nm,
                    use_facets,
                    hint,
                )
            if use_noise and mats[o, C.MAT_NOISE] != 0.0:
                nx, ny, nz = bump(nx, ny, nz, nzbuf[y, x, 4], nzbuf[y, x, 5], nzbuf[y, x, 6], fl)
            normal[y, x, 0], normal[y, x, 1], normal[y, x, 2] = nx, ny, nz
            obj[y, x] = o
            # The first shadowed light's lit fraction (1 without one).
            vis = _1
            if s_map >= 0:
                lx, ly, lz, att = light_toward(s_light, 0, px, py, pz)
                if att != 0.0:
                    vis = visibility(smaps, sblocks, srows, s_map, px, py, pz, gx, gy, gz,
                                     lx, ly, lz)
            shadow[y, x] = vis


def surface_aovs(vbuf, tris, inputs, shadows: ShadowMaps | None = None) -> dict:
    """The per-pixel AOVs of a visibility buffer: ``normal``, ``object_id``, ``shadow``.

    ``normal`` is the world-space shading normal the shading pass used (0 on
    background), ``object_id`` the object index (-1 on background) and
    ``shadow`` the first shadowed light's visibility (1 = lit, NaN on background;
    1 everywhere when no light casts shadows). ``shadows`` are the render's maps
    (made here when not given).
    """
    _wait_for_warm_up("aovs")
    if shadows is None:
        shadows = shadow_maps(inputs)
    mapped = np.flatnonzero(shadows.lights[:, C.LIGHT_MAP] >= 0)
    s_map = int(shadows.lights[mapped[0], C.LIGHT_MAP]) if len(mapped) else -1
    # The first shadowed light's row (a dummy when none: never read).
    s_light = shadows.lights[mapped[:1]] if len(mapped) else shadows.lights[:1]
    h, w = vbuf.sid.shape
    eye, fwd = view_of(inputs.camera)
    out = {
        "normal": buffers.empty((h, w, 3), np.float32),
        "object_id": buffers.empty((h, w), np.int32),
        "shadow": buffers.empty((h, w), np.float32),
    }
    parallel_items(
        _surface_aovs,
        h,
        vbuf.sid,
        vbuf.l1,
        vbuf.l2,
        tris.tri,
        tris.bary,
        inputs.triangles,
        inputs.positions,
        inputs.normals,
        inputs.uvs,
        inputs.tangents,
        inputs.tri_object,
        inputs.materials,
        inputs.slots,
        *inputs.textures.texels,
        inputs.textures.meta,
        inputs.flags,
        inputs.object_xf,
        eye,
        fwd,
        bool(inputs.camera.orthographic),
        shadows.maps,
        shadows.blocks,
        shadows.rows,
        s_map,
        np.ascontiguousarray(s_light, np.float32),
        uses_noise(inputs),
        noise_samples(vbuf, tris, inputs, cancel_flag(None)),
        out["normal"],
        out["object_id"],
        out["shadow"],
    )
    return out
