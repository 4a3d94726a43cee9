"""Normal mapping in the shading pass: analytic tilts on a plane, flat maps, frames, AOVs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import renderer
from renderer import layout as L
from renderer.inputs import Camera, Textures, default_flags, default_material, light_row
from renderer.transforms import uv_affine

from .conftest import make_inputs, uv_sphere

# A 2×2 quad in z = 0 facing +Z, u along +X and v along +Y, seen head-on.
QUAD_P = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
QUAD_UV = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
QUAD_T = np.array([[0, 1, 2], [0, 2, 3]])
CAM = Camera(position=(0.0, 0.0, 3.0), fov_y_deg=30.0)


def _inputs(
    m,
    *,
    strength=1.0,
    green=1.0,
    mode=L.TANGENT_VERTEX,
    tangent=(1, 0, 0, 1),
    uvs=QUAD_UV,
    affine=None,
    light=(0.0, 0.0, -1.0),
    nm=True,
    positions=QUAD_P,
):
    """The quad with a constant (already decoded) normal map m, lit by one light."""
    row, slots = default_material(base_color=(1, 1, 1), ambient=0, diffuse=1, specular=0)
    row[L.MAT_NORMAL_STRENGTH] = strength
    row[L.MAT_NORMAL_GREEN] = green
    row[L.MAT_TANGENT_MODE] = mode
    slots[L.SLOT_NORMAL, 0] = 0
    slots[L.SLOT_NORMAL, 1:7] = uv_affine() if affine is None else affine
    flags = default_flags()
    flags[L.FLAG_NORMAL_MAP] = int(nm)
    inputs = make_inputs(
        positions,
        np.tile([0, 0, 1], (4, 1)),
        uvs,
        QUAD_T,
        camera=CAM,
        material=(row, slots),
        lights=[light_row(L.LIGHT_DIRECTIONAL, vector=light)],
        textures=Textures.pack([np.broadcast_to(np.float32(m), (4, 4, 3))]),
        flags=flags,
    )
    if tangent is None:
        return inputs
    return dataclasses.replace(inputs, tangents=np.tile(np.float32(tangent), (4, 1)))


def _centre(inputs):
    frame = renderer.render(inputs, 33, 33, 1)
    return frame.rgb[16, 16, 0], frame.aovs["normal"][16, 16]


def _tilt(theta):
    return (math.sin(theta), 0.0, math.cos(theta))


@pytest.mark.parametrize("theta", [0.2, 0.6, 1.0])
def test_tilt_along_the_tangent_gives_lambert_of_the_tilted_normal(theta):
    # Light travelling along -Z: n·l = cos θ for a normal tilted by θ about Y.
    value, normal = _centre(_inputs(_tilt(theta)))
    assert value == pytest.approx(math.cos(theta), abs=1e-5)
    np.testing.assert_allclose(normal, _tilt(theta), atol=1e-5)


def test_strength_scales_the_tangential_part():
    t = 0.8
    s = 0.5
    want = np.array([s * math.sin(t), 0, math.cos(t)])
    want /= np.linalg.norm(want)
    _, normal = _centre(_inputs(_tilt(t), strength=s))
    np.testing.assert_allclose(normal, want, atol=1e-5)
    _, inverted = _centre(_inputs(_tilt(t), strength=-1.0))
    np.testing.assert_allclose(inverted, [-math.sin(t), 0, math.cos(t)], atol=1e-5)
    _, off = _centre(_inputs(_tilt(t), strength=0.0))
    np.testing.assert_array_equal(off, [0, 0, 1])


def test_green_channel_convention_and_handedness():
    m = (0.0, math.sin(0.5), math.cos(0.5))
    up = [0.0, math.sin(0.5), math.cos(0.5)]
    down = [0.0, -math.sin(0.5), math.cos(0.5)]
    np.testing.assert_allclose(_centre(_inputs(m))[1], up, atol=1e-5)  # OpenGL: +v is up
    np.testing.assert_allclose(_centre(_inputs(m, green=-1.0))[1], down, atol=1e-5)  # DirectX
    # A mirrored frame (sign -1) flips the bitangent B = sign · N × T.
    np.testing.assert_allclose(_centre(_inputs(m, tangent=(1, 0, 0, -1)))[1], down, atol=1e-5)


def test_the_tangent_is_made_orthogonal_to_the_normal():
    # A tangent leaning out of the surface still tilts within the surface's frame.
    value, normal = _centre(_inputs(_tilt(0.4), tangent=(1, 0, 3, 1)))
    np.testing.assert_allclose(normal, _tilt(0.4), atol=1e-5)


def test_per_fragment_frame_follows_the_uvs():
    m = _tilt(0.5)
    np.testing.assert_allclose(
        _centre(_inputs(m, mode=L.TANGENT_FRAGMENT, tangent=None))[1], _tilt(0.5), atol=1e-5
    )
    # u running along -X: T = -X; the bitangent stays +Y (a mirrored frame, sign -1).
    mirrored = QUAD_UV.copy()
    mirrored[:, 0] = 1 - mirrored[:, 0]
    _, n = _centre(_inputs(m, mode=L.TANGENT_FRAGMENT, tangent=None, uvs=mirrored))
    np.testing.assert_allclose(n, [-math.sin(0.5), 0, math.cos(0.5)], atol=1e-5)
    g = (0.0, math.sin(0.5), math.cos(0.5))
    _, n = _centre(_inputs(g, mode=L.TANGENT_FRAGMENT, tangent=None, uvs=mirrored))
    np.testing.assert_allclose(n, g, atol=1e-5)


def test_a_rotated_map_rotates_its_frame():
    # Rotating the map's UVs by 90° (u' = -v + 1, v' = u): +u' points along -v = -Y.
    _, n = _centre(_inputs(_tilt(0.5), affine=uv_affine(rotation_deg=90.0)))
    np.testing.assert_allclose(n, [0, -math.sin(0.5), math.cos(0.5)], atol=1e-5)


def test_missing_tangents_fall_back_to_a_frame_from_the_normal():
    # Zero tangents and zero-area UVs: a deterministic frame built from N; still unit, tilted.
    for inputs in (
        _inputs(_tilt(0.5), tangent=(0, 0, 0, 1)),
        _inputs(_tilt(0.5), mode=L.TANGENT_FRAGMENT, tangent=None, uvs=np.zeros((4, 2))),
    ):
        _, n = _centre(inputs)
        assert np.linalg.norm(n) == pytest.approx(1, abs=1e-5)
        assert n[2] == pytest.approx(math.cos(0.5), abs=1e-5)


def test_a_flat_map_is_the_unmapped_image_bit_for_bit():
    p, n, uv, t = uv_sphere(48, 24)
    row, slots = default_material(base_color=(0.9, 0.7, 0.5), specular=0.6, shininess=20)
    slots[L.SLOT_NORMAL, 0] = 0
    slots[L.SLOT_NORMAL, 1:7] = uv_affine(scale=(3, 2), rotation_deg=30)
    flags = default_flags()
    flags[L.FLAG_NORMAL_MAP] = 1
    tangents = np.zeros((len(p), 4), np.float32)
    tangents[:, 0], tangents[:, 3] = 1, 1
    lights = [light_row(L.LIGHT_DIRECTIONAL, vector=(-1, -1, -1)), light_row(L.LIGHT_AMBIENT)]
    flat = Textures.pack([np.broadcast_to(np.float32([0, 0, 1]), (8, 8, 3))])
    mapped = dataclasses.replace(
        make_inputs(p, n, uv, t, material=(row, slots), flags=flags, textures=flat, lights=lights),
        tangents=tangents,
    )
    plain = dataclasses.replace(mapped, flags=default_flags())
    for mode in (L.TANGENT_VERTEX, L.TANGENT_FRAGMENT):
        mats = mapped.materials.copy()
        mats[0, L.MAT_TANGENT_MODE] = mode
        a = renderer.render(dataclasses.replace(mapped, materials=mats), 64, 64, 3)
        b = renderer.render(plain, 64, 64, 3)
        np.testing.assert_array_equal(a.rgb, b.rgb)
        np.testing.assert_array_equal(a.aovs["normal"], b.aovs["normal"])


def test_normal_mapping_flag_off_ignores_the_map():
    value, normal = _centre(_inputs(_tilt(0.7), nm=False))
    assert value == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_array_equal(normal, [0, 0, 1])


def test_seen_from_behind_a_bump_is_a_dent():
    # The quad seen from -Z: the interpolated normal turns to -Z, the tilt turns with it.
    back = Camera(position=(0.0, 0.0, -3.0), fov_y_deg=30.0)
    inputs = dataclasses.replace(_inputs(_tilt(0.5), light=(0.0, 0.0, 1.0)), camera=back)
    _, n = _centre(inputs)
    np.testing.assert_allclose(n, [-math.sin(0.5), 0, -math.cos(0.5)], atol=1e-5)
