"""Texture sampling against a NumPy oracle; sRGB encode/decode."""

from __future__ import annotations

import numpy as np
import pytest

from renderer import layout as L
from renderer.color import linear_to_srgb, srgb8_to_linear, srgb_to_linear, to_srgb8
from renderer.inputs import Texture8, Textures
from renderer.texture import sample_many
from renderer.transforms import uv_affine

from .oracles import bilinear


@pytest.mark.parametrize("channels", [1, 3, 4])
@pytest.mark.parametrize("wrap", ["repeat", "clamp"])
def test_bilinear_matches_numpy_oracle(channels, wrap):
    rng = np.random.default_rng(channels)
    img = rng.random((7, 11, channels), dtype=np.float32)
    other = rng.random((3, 5, 3), dtype=np.float32)
    tex = Textures.pack([other, img])  # index 1: exercises the offsets
    u = rng.uniform(-2.5, 3.5, 5000)
    v = rng.uniform(-2.5, 3.5, 5000)
    mode = L.WRAP_REPEAT if wrap == "repeat" else L.WRAP_CLAMP
    ours = sample_many(tex, 1, u, v, mode)
    ref = bilinear(img, u, v, wrap)
    if channels == 1:
        ref = np.repeat(ref, 3, axis=1)
    np.testing.assert_allclose(ours[:, :3], ref[:, :3], atol=1e-5)
    if channels == 4:
        np.testing.assert_allclose(ours[:, 3], ref[:, 3], atol=1e-5)
    else:
        assert np.all(ours[:, 3] == 1.0)


def test_texel_centres_reproduce_texels_and_v_is_up():
    img = np.arange(12, dtype=np.float32).reshape(3, 4, 1)
    tex = Textures.pack([img])
    # Texel (x=1, y=0) is the top row: v = 1 - 0.5/3.
    out = sample_many(tex, 0, [1.5 / 4], [1 - 0.5 / 3], L.WRAP_CLAMP)
    assert out[0, 0] == pytest.approx(img[0, 1, 0])
    out = sample_many(tex, 0, [3.5 / 4], [0.5 / 3], L.WRAP_CLAMP)
    assert out[0, 0] == pytest.approx(img[2, 3, 0])


def test_uv_affine_scale_offset_rotation():
    a = uv_affine((2.0, 3.0), (0.25, -0.5), 90.0)
    u, v = 0.1, 0.2
    uu = a[0] * u + a[1] * v + a[2]
    vv = a[3] * u + a[4] * v + a[5]
    # Scale → (0.2, 0.6), offset → (0.45, 0.1), rotate 90° about (0.5, 0.5) → (0.9, 0.45).
    assert (uu, vv) == pytest.approx((0.9, 0.45), abs=1e-6)
    assert uv_affine().tolist() == [1, 0, 0, 0, 1, 0]


def test_srgb_round_trip_and_known_values():
    x = np.linspace(0, 1, 1001, dtype=np.float32)
    np.testing.assert_allclose(srgb_to_linear(linear_to_srgb(x)), x, atol=2e-6)
    assert linear_to_srgb(np.float32(0.5)) == pytest.approx(0.735357, abs=1e-5)
    assert srgb8_to_linear(np.array([0, 128, 255], np.uint8)).tolist() == pytest.approx(
        [0.0, 0.215861, 1.0], abs=1e-5
    )
    assert to_srgb8(np.array([0.0, 0.5, 1.0, 2.0])).tolist() == [0, 188, 255, 255]


def test_same_footprint_flags_slots_with_one_transform_and_size():
    from renderer.inputs import default_material
    from renderer.texture import same_footprint

    tex = Textures.pack([np.zeros((4, 8, 3)), np.zeros((4, 8, 1)), np.zeros((8, 8, 1))])
    rows = []
    for spec_tex, spec_scale in [(1, 1.0), (2, 1.0), (1, 2.0), (-1, 1.0)]:
        _, s = default_material()
        s[L.SLOT_DIFFUSE, 0] = 0
        s[L.SLOT_SPECULAR, 0] = spec_tex
        s[L.SLOT_SPECULAR, 1] = spec_scale
        rows.append(s)
    flags = same_footprint(np.array(rows), tex.meta, L.SLOT_DIFFUSE, L.SLOT_SPECULAR)
    assert flags.tolist() == [1, 0, 0, 0]  # same size and UVs; other size; other scale; none


def test_shared_footprint_renders_like_separate_sampling(monkeypatch):
    import renderer
    import renderer.pipeline as pipeline
    from renderer.inputs import default_material, light_row

    from .conftest import make_inputs, uv_sphere

    rng = np.random.default_rng(5)
    tex = Textures.pack([rng.random((16, 32, 3), np.float32), rng.random((16, 32, 1), np.float32)])
    m, s = default_material(specular=1.0, shininess=20)
    s[L.SLOT_DIFFUSE, 0], s[L.SLOT_SPECULAR, 0] = 0, 1
    p, n, uv, t = uv_sphere(32, 16)
    inputs = make_inputs(
        p,
        n,
        uv,
        t,
        material=(m, s),
        textures=tex,
        lights=[light_row(L.LIGHT_DIRECTIONAL, vector=(-1, -1, -1))],
    )
    shared = renderer.render(inputs, 48, 48, 1).rgb
    monkeypatch.setattr(pipeline, "same_footprint", lambda *a: np.zeros(1, np.int32))
    separate = renderer.render(inputs, 48, 48, 1).rgb
    np.testing.assert_array_equal(shared, separate)


@pytest.mark.parametrize("channels", [1, 3, 4])
@pytest.mark.parametrize("wrap", [L.WRAP_REPEAT, L.WRAP_CLAMP])
def test_8bit_texels_sample_exactly_like_their_decoded_floats(channels, wrap):
    rng = np.random.default_rng(channels)
    texels = rng.integers(0, 256, (9, 13, channels), dtype=np.uint8)
    lut = np.sort(rng.random(256)).astype(np.float32)  # any table, e.g. sRGB decoding
    decoded = lut[texels].astype(np.float32)
    if channels == 4:
        decoded[..., 3] = texels[..., 3] / np.float32(255.0)  # alpha decodes linearly
    as_bytes = Textures.pack([np.zeros((2, 2, 3)), Texture8(texels, lut)])
    as_floats = Textures.pack([np.zeros((2, 2, 3)), decoded])
    assert as_bytes.data8.nbytes < as_floats.data.nbytes
    u, v = rng.uniform(-1.5, 2.5, 500), rng.uniform(-1.5, 2.5, 500)
    a = sample_many(as_bytes, 1, u, v, wrap)
    b = sample_many(as_floats, 1, u, v, wrap)
    np.testing.assert_array_equal(a, b)


def test_identical_tables_are_stored_once():
    lut = (np.linspace(0, 1, 256) ** 2).astype(np.float32)
    t = Texture8(np.zeros((2, 2, 3), np.uint8), lut)
    packed = Textures.pack([t, Texture8(np.ones((3, 3, 1), np.uint8), lut.copy()), t])
    # Table 0 is always the linear one (alpha); the shared table comes next.
    assert len(packed.luts) == 2 and list(packed.meta[:, 5]) == [1, 1, 1]
    assert list(packed.meta[:, 0]) == [0, 12, 21]


def test_fast_atan2_matches_numpy_everywhere():
    # The environment lookup's polynomial atan2 against NumPy's over every quadrant, the
    # axes, the diagonals and the origin: within a few float32 ulps of π.
    from renderer.crystal import fast_atan2_many

    rng = np.random.default_rng(2)
    y = np.concatenate([rng.normal(size=20000), [0, 0, 0, 1, -1, 1, -1, 0, 3e-30]])
    x = np.concatenate([rng.normal(size=20000), [0, 1, -1, 0, 0, 1, -1, -2, 1]])
    y, x = y.astype(np.float32), x.astype(np.float32)
    got = fast_atan2_many(y, x)
    want = np.arctan2(y.astype(np.float64), x.astype(np.float64))
    want[(x == 0) & (y == 0)] = 0.0
    assert np.max(np.abs(got - want)) < 1e-6
    # The asin form the lookup uses: asin t = atan2(t, √(1 - t²)).
    t = np.linspace(-1, 1, 4001).astype(np.float32)
    s = fast_atan2_many(t, np.sqrt(1 - t * t))
    assert np.max(np.abs(s - np.arcsin(t.astype(np.float64)))) < 1e-6
