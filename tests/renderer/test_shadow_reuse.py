"""AA samples reuse the pixel-centre pass's shadow visibility only where it is flat."""

from __future__ import annotations

import numpy as np
import pytest

from crystal_studio.compile import compile_scene
from renderer import render_progressive
from renderer.pipeline import Pass, prepare
from renderer.raster import VisibilityBuffer
from renderer.shadow_reuse import REUSE, SampleShadows, flat_visibility
from renderer.vertex import to_clip
from tests.renderer.test_shadow import H, W, _scene


def _flat_oracle(v):
    # U = V where V is 0 or 1 and equals every in-image 8-neighbour, else -1 (edge
    # padding repeats the border, which adds no new values).
    out = np.full(v.shape, -1.0, np.float32)
    for c in range(v.shape[0]):
        pad = np.pad(v[c], 1, mode="edge")
        eq = (v[c] == 0) | (v[c] == 1)
        for dy in range(3):
            for dx in range(3):
                eq &= pad[dy : dy + v.shape[1], dx : dx + v.shape[2]] == v[c]
        out[c][eq] = v[c][eq]
    return out


@pytest.mark.parametrize("shape", [(1, 37, 53), (2, 8, 9), (1, 1, 5), (3, 4, 1)])
def test_flat_visibility_equals_the_neighbourhood_oracle(shape):
    rng = np.random.default_rng(sum(shape))
    v = rng.choice(np.array([-1.0, 0.0, 0.5, 1.0], np.float32), size=shape, p=[.1, .2, .1, .6])
    v[:, : shape[1] // 2] = 1.0  # and flat blocks, so some U ≥ 0 survive
    v[:, -(shape[1] // 3) :, : shape[2] // 2] = 0.5  # but never a flat penumbra
    v[:, -(shape[1] // 3) :, shape[2] // 2 :] = 0.0
    got = flat_visibility(np.ascontiguousarray(v), np.zeros(1, np.uint8))
    assert np.array_equal(got, _flat_oracle(v))
    assert (got >= 0).any()
    assert not np.any(got == 0.5)


def _final(inputs, reuse):
    *_, last = render_progressive(inputs, W, H, 4, preview=False, shadow_reuse=reuse)
    assert last.final
    return last


LAMP = {"kind": "point", "position": [0.8, 3.0, 0.5], "intensity": 8.0, "shadows": True}


@pytest.mark.parametrize("light", [None, LAMP], ids=["sun", "lamp"])
@pytest.mark.parametrize("pcf", ["off", "3x3"])
def test_reusing_flat_visibility_gives_the_image_of_a_lookup_per_sample(pcf, light):
    # A ball's shadow on a floor: edge pixels look their samples up, flat ones reuse.
    inputs = compile_scene(_scene((0.6, -1, 0.3), pcf=pcf, light=light))
    a, b = _final(inputs, True), _final(inputs, False)
    assert np.array_equal(a.rgb, b.rgb)
    # The shadow edge is still anti-aliased: fractional values between its sides.
    lum = a.rgb.mean(axis=2)[a.aovs["object_id"] == 1]
    lit, dark = np.percentile(lum, 95), np.percentile(lum, 1)
    assert ((lum > dark + 0.05) & (lum < lit - 0.05)).sum() > 50


def test_a_wide_poisson_filter_differs_only_in_sub_pixel_speckles():
    # Where one pixel spans several texels (the far floor seen at a grazing angle), a
    # 16-tap disc of 3 texels catches acne speckles that all nine centres missed: the
    # documented sub-pixel difference. Few pixels, and few of them by a visible level.
    inputs = compile_scene(_scene(None, pcf="poisson", poisson_radius=3.0, light=LAMP))
    a, b = _final(inputs, True), _final(inputs, False)
    d = np.abs(a.rgb - b.rgb).max(axis=2)
    assert 0 < (d > 0).mean() < 0.03
    assert (d > 1 / 255).mean() < 1e-3
    assert d.max() < 0.06


def _centre_and_sample_one(inputs):
    cam = inputs.camera
    clip, depth = to_clip(inputs.positions, cam.view(), cam.projection(W / H))
    prep = prepare(inputs)
    flag = np.zeros(1, np.uint8)
    p = Pass(prep, W, H, clip, depth)
    rec = SampleShadows.record(prep.shadows.lights, H, W)
    p.sample(0, 0, flag, sample_shadows=rec)
    centre_sid = p.vbuf.sid.copy()
    p.vbuf = VisibilityBuffer(H, W)
    return p, rec, centre_sid, flag


def test_centre_pass_records_and_most_of_a_lit_floor_is_flat():
    inputs = compile_scene(_scene((0.6, -1, 0.3)))
    p, rec, centre_sid, flag = _centre_and_sample_one(inputs)
    v = rec.vis[0]
    assert np.all(v[centre_sid < 0] == -1.0)  # background looks nothing up
    floor = np.isin(centre_sid, np.flatnonzero(inputs.tri_material[p.tris.tri] == 1))
    assert set(np.unique(v[floor])) >= {0.0, 1.0}
    u = rec.for_samples(centre_sid, flag).vis[0]
    assert (u[floor] >= 0).mean() > 0.9
    assert (u[floor] < 0).any()  # the shadow's edge is not flat


def test_a_sample_on_the_centre_triangle_takes_the_reused_value():
    # Hand the shading pass a false U (everything shadowed): samples on their centre
    # sample's triangle take it (ambient only), all others look the map up.
    scene = _scene((0, -1, 0), objects=("floor",))
    inputs = compile_scene(scene)
    p, rec, centre_sid, flag = _centre_and_sample_one(inputs)
    lie = SampleShadows(REUSE, centre_sid, np.zeros_like(rec.vis), rec.channel)
    p.sample(1, 0, flag, sample_shadows=lie)
    dark = p.color.mean(axis=2)
    same = (p.vbuf.sid == centre_sid) & (p.vbuf.sid >= 0)
    other = (p.vbuf.sid != centre_sid) & (p.vbuf.sid >= 0)
    assert same.sum() > 0.3 * W * H and other.sum() > 0
    lit_level = np.median(dark[other])
    assert np.all(dark[same] < 0.3 * lit_level)
    assert np.all(dark[other] > 0.5 * lit_level)  # a straight-down sun lights all the floor
