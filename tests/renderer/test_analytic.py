"""The renderer against closed forms and ray casting: coverage, depth, Lambert."""

from __future__ import annotations

import math

import numpy as np
import pytest

import renderer
from renderer import layout as L
from renderer.inputs import Camera, default_material, light_row

from .conftest import make_inputs, uv_sphere
from .oracles import camera_rays, ray_sphere

W = H = 400


def _cam(**kw):
    base = dict(
        position=(0.0, 0.0, 4.0),
        target=(0.0, 0.0, 0.0),
        up=(0.0, 1.0, 0.0),
        fov_y_deg=40.0,
        near=0.1,
        far=100.0,
    )
    base.update(kw)
    return Camera(**base)


@pytest.mark.parametrize(
    "cam",
    [
        _cam(),
        _cam(position=(1.5, 1.0, 3.0), target=(0.3, -0.2, 0.0), fov_y_deg=55.0),
        _cam(position=(0.0, 3.0, 0.5), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, -1.0)),
    ],
)
def test_sphere_coverage_and_depth_match_ray_casting(cam):
    p, n, uv, t = uv_sphere(192, 96)
    frame = renderer.render(make_inputs(p, n, uv, t, camera=cam), W, H, 1)
    dirs, fwd = camera_rays(W, H, cam.position, cam.target, cam.up, cam.fov_y_deg)
    hit = ray_sphere(cam.position, dirs, (0, 0, 0), 1.0)
    mask = np.isfinite(hit)
    ours = frame.aovs["object_id"] >= 0
    # Coverage: ≤ 0.5 % area error (a 192-gon loses about 0.02 %).
    assert abs(int(ours.sum()) - int(mask.sum())) <= 0.005 * mask.sum()
    assert (ours ^ mask).sum() <= 0.01 * mask.sum()
    # Depth AOV = distance along the forward axis at pixel centres.
    both = ours & mask
    ref = hit * (dirs @ fwd)
    err = np.abs(frame.aovs["depth"][both] - ref[both])
    # The 192×96 mesh sags up to ~3e-4 inside the true sphere (more at grazing angles).
    assert np.median(err) < 5e-4 and np.percentile(err, 99) < 5e-3
    assert np.all(np.isinf(frame.aovs["depth"][~ours]))
    assert np.all(frame.aovs["object_id"][~ours] == -1)
    assert np.all(np.isnan(frame.aovs["shadow"][~ours])) and np.all(frame.aovs["shadow"][ours] == 1)


def test_projected_disk_area_closed_form():
    # A unit sphere at distance d subtends sin α = 1/d; its image is a disk of radius
    # tan α / tan(fov/2) · H/2 pixels.
    p, n, uv, t = uv_sphere(256, 128)
    frame = renderer.render(make_inputs(p, n, uv, t, camera=_cam()), W, H, 1)
    alpha = math.asin(1 / 4.0)
    r_px = math.tan(alpha) / math.tan(math.radians(20)) * H / 2
    area = math.pi * r_px**2
    covered = (frame.aovs["object_id"] >= 0).sum()
    assert abs(covered - area) / area < 0.005


def test_lambert_at_sphere_centre_equals_closed_form():
    kd, ka, albedo, inten, amb = 0.7, 0.5, (0.9, 0.6, 0.3), 1.3, 0.2
    theta = math.radians(35)
    # Light travels at 35° from -Z in the XZ plane; at the centre pixel n = +Z, n·l = cos θ.
    direction = (-math.sin(theta), 0.0, -math.cos(theta))
    mat = default_material(base_color=albedo, ambient=ka, diffuse=kd, specular=0.0)
    lights = [
        light_row(L.LIGHT_DIRECTIONAL, intensity=inten, vector=direction),
        light_row(L.LIGHT_AMBIENT, intensity=amb),
    ]
    p, n, uv, t = uv_sphere(256, 128)
    frame = renderer.render(
        make_inputs(p, n, uv, t, camera=_cam(), lights=lights, material=mat), W + 1, H + 1, 1
    )  # odd size: a pixel centre on the axis
    c = frame.rgb[H // 2, W // 2]
    expect = np.array(albedo) * (kd * inten * math.cos(theta) + ka * amb)
    np.testing.assert_allclose(c, expect, rtol=2e-3)


def test_point_light_inverse_square():
    mat = default_material(base_color=(1, 1, 1), diffuse=1.0, specular=0.0)
    lights = [light_row(L.LIGHT_POINT, intensity=9.0, vector=(0, 0, 3.0), falloff=1.0)]
    p, n, uv, t = uv_sphere(256, 128)
    frame = renderer.render(
        make_inputs(p, n, uv, t, camera=_cam(), lights=lights, material=mat), W + 1, H + 1, 1
    )
    # Centre: surface at z = 1, light 2 away straight along n: 9 / 2² = 2.25.
    np.testing.assert_allclose(frame.rgb[H // 2, W // 2], 2.25, rtol=2e-3)


def test_orthographic_sphere_is_a_disk_of_known_radius():
    cam = Camera(
        position=(0, 0, 5),
        target=(0, 0, 0),
        up=(0, 1, 0),
        orthographic=True,
        ortho_height=4.0,
        near=0.1,
        far=100,
    )
    p, n, uv, t = uv_sphere(256, 128)
    frame = renderer.render(make_inputs(p, n, uv, t, camera=cam), W, H, 1)
    covered = (frame.aovs["object_id"] >= 0).sum()
    area = math.pi * (W / 4) ** 2  # radius 1 of a 4-unit-high view
    assert abs(covered - area) / area < 0.005
    # Ortho depth: 5 - sqrt(1 - r²) at the centre → 4.
    assert abs(frame.aovs["depth"][H // 2, W // 2] - 4.0) < 1e-3


def test_row_zero_is_the_top():
    p, n, uv, t = uv_sphere(32, 16, radius=0.3)
    p = p + np.array([0.0, 1.0, 0.0], np.float32)  # above the axis
    frame = renderer.render(make_inputs(p, n, uv, t, camera=_cam()), 64, 64, 1)
    rows = np.nonzero((frame.aovs["object_id"] >= 0).any(axis=1))[0]
    assert rows.max() < 32


def test_sphere_lit_from_the_right_is_bright_on_the_right():
    lights = [light_row(L.LIGHT_DIRECTIONAL, vector=(-1, 0, 0))]  # travels toward -X
    p, n, uv, t = uv_sphere(64, 32)
    frame = renderer.render(make_inputs(p, n, uv, t, camera=_cam(), lights=lights), 64, 64, 1)
    lum = frame.rgb.sum(-1)
    assert lum[32, 40:].mean() > 0.1 and lum[32, :24].max() == 0.0


def _plane_quad(size=3.0):
    p = np.array(
        [[-size, 0, -size], [size, 0, -size], [size, 0, size], [-size, 0, size]], np.float32
    )
    n = np.tile(np.array([[0, 1, 0]], np.float32), (4, 1))
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
    tris = np.array([[0, 3, 2], [0, 2, 1]], np.int32)  # counter-clockwise seen from +Y
    return p, n, uv, tris


def test_tilted_plane_depth_and_uv_are_perspective_correct():
    # A 1-channel texture equal to u: the rendered value must be u at the ray hit point,
    # which linear (not perspective-correct) interpolation gets visibly wrong.
    from renderer.inputs import Textures

    tex = np.tile(((np.arange(1024) + 0.5) / 1024).astype(np.float32), (4, 1))
    m, s = default_material(base_color=(1, 1, 1), ambient=1.0, diffuse=0.0, specular=0.0)
    s[L.SLOT_DIFFUSE, 0] = 0
    s[L.SLOT_DIFFUSE, 7] = L.WRAP_CLAMP
    cam = _cam(position=(-2.0, 1.0, 2.0), target=(1.0, 0.0, -1.0), fov_y_deg=60.0)
    p, n, uv, t = _plane_quad()
    inputs = make_inputs(
        p,
        n,
        uv,
        t,
        camera=cam,
        material=(m, s),
        lights=[light_row(L.LIGHT_AMBIENT, intensity=1.0)],
        textures=Textures.pack([tex]),
    )
    frame = renderer.render(inputs, 200, 150, 1)
    dirs, fwd = camera_rays(200, 150, cam.position, cam.target, cam.up, cam.fov_y_deg)
    t_hit = -cam.position[1] / dirs[..., 1]
    hit = np.asarray(cam.position) + t_hit[..., None] * dirs
    inside = (t_hit > 0) & (np.abs(hit[..., 0]) < 2.9) & (np.abs(hit[..., 2]) < 2.9)
    ours = frame.aovs["object_id"] >= 0
    assert inside.sum() > 5000 and np.all(ours[inside])
    depth_ref = t_hit * (dirs @ fwd)
    # Vertices snap to 1/256 pixel, which tilts this large plane by ~1e-5.
    np.testing.assert_allclose(frame.aovs["depth"][inside], depth_ref[inside], rtol=1e-4)
    u_ref = (hit[..., 0] + 3.0) / 6.0
    np.testing.assert_allclose(frame.rgb[..., 0][inside], u_ref[inside], atol=2e-3)


def test_tiny_up_vector_is_a_direction_not_parallel():
    from renderer.transforms import look_at

    a = look_at((0, 0, 4), (0, 0, 0), (1e-13, 0, 0))
    b = look_at((0, 0, 4), (0, 0, 0), (1, 0, 0))
    np.testing.assert_allclose(a, b, atol=1e-12)
