"""Rasterization rules: fill rule on shared edges, near-plane clipping, culling."""

from __future__ import annotations

import numpy as np
import pytest

import renderer
from renderer.clip import setup_triangles
from renderer.inputs import Camera, default_flags
from renderer.raster import VisibilityBuffer, bin_triangles, rasterize
from renderer.vertex import to_clip

from .conftest import make_inputs
from .oracles import camera_rays

# Orthographic camera mapping world x, y ∈ [-1, 1] onto an N×N image exactly.
N = 16
ORTHO = Camera(
    position=(0, 0, 5), target=(0, 0, 0), up=(0, 1, 0), orthographic=True, ortho_height=2.0
)


def coverage(positions, tris, width=N, height=N, camera=ORTHO, cull=False):
    """Visibility buffer of a set of triangles: (sid, screen-triangle → input triangle)."""
    clip, depth = to_clip(
        np.asarray(positions, np.float32), camera.view(), camera.projection(width / height)
    )
    st = setup_triangles(
        clip, depth, np.asarray(tris, np.int32), width, height, camera.near, camera.far, cull
    )
    vb = VisibilityBuffer(height, width)
    rasterize(st, bin_triangles(st), vb, camera.far)
    lut = np.append(st.tri, -1)  # sid -1 → -1
    tri_of = lut[vb.sid]
    return vb, tri_of


def px(x):
    """Pixel coordinate → world coordinate of the ortho camera."""
    return x / N * 2 - 1


def test_quad_split_in_two_covers_every_pixel_exactly_once():
    # Corners on pixel boundaries; the diagonal passes exactly through pixel centres.
    a, b, c, d = (px(2), -px(2)), (px(10), -px(2)), (px(10), -px(10)), (px(2), -px(10))
    pos = np.array([[*a, 0], [*b, 0], [*c, 0], [*d, 0]], np.float32)
    t1, t2 = [[0, 3, 2]], [[0, 2, 1]]
    _, m1 = coverage(pos, t1)
    _, m2 = coverage(pos, t2)
    one, two = m1 >= 0, m2 >= 0
    assert not np.any(one & two), "a pixel was written by both triangles"
    expect = np.zeros((N, N), bool)
    expect[2:10, 2:10] = True
    np.testing.assert_array_equal(one | two, expect)
    # Rendering both at once gives the same set, each pixel owned by one triangle.
    _, both = coverage(pos, t1 + t2)
    np.testing.assert_array_equal(both >= 0, expect)


def test_fan_of_shared_edges_has_no_gaps_or_overlaps():
    rng = np.random.default_rng(3)
    n = 64
    # A fan around a centre on a pixel centre, rim vertices on sub-pixel positions.
    ang = np.sort(rng.uniform(0, 2 * np.pi, 13))
    rim = np.stack([np.cos(ang), np.sin(ang)], -1) * 0.8
    centre = np.array([[px(32.5 * N / n), px(32.5 * N / n)]])
    pts = np.concatenate([centre, rim])
    pos = np.column_stack([pts, np.zeros(len(pts))]).astype(np.float32)
    tris = [[0, i, i % 13 + 1] for i in range(1, 14)]
    total = np.zeros((n, n), int)
    for tri in tris:
        _, m = coverage(pos, [tri], n, n)
        total += m >= 0
    _, union = coverage(pos, tris, n, n)
    assert total.max() == 1, "overlap on a shared edge"
    np.testing.assert_array_equal(total == 1, union >= 0)
    # No gaps: the union is the polygon's pixel set (its area in pixels, to a boundary band).
    area = 0.5 * abs(
        np.dot(rim[:, 0], np.roll(rim[:, 1], -1)) - np.dot(rim[:, 1], np.roll(rim[:, 0], -1))
    )
    area_px = area * (n / 2) ** 2
    assert abs((union >= 0).sum() - area_px) < 2 * n


def test_winding_and_backface_culling():
    ccw = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0, 0.5, 0]], np.float32)
    _, front = coverage(ccw, [[0, 1, 2]], cull=True)
    _, back = coverage(ccw, [[0, 2, 1]], cull=True)
    _, back_kept = coverage(ccw, [[0, 2, 1]], cull=False)
    assert (front >= 0).sum() > 20
    assert (back >= 0).sum() == 0
    np.testing.assert_array_equal(front >= 0, back_kept >= 0)


def test_triangle_crossing_the_near_plane_renders_its_visible_part():
    # A floor triangle reaching behind the camera: its visible part must match ray casting.
    cam = Camera(
        position=(0, 1, 0), target=(0, 0.2, -3), up=(0, 1, 0), fov_y_deg=70, near=0.1, far=100
    )
    pos = np.array([[-30, 0, 10], [30, 0, 10], [0, 0, -30]], np.float32)
    nrm = np.tile([[0, 1, 0]], (3, 1)).astype(np.float32)
    uv = np.zeros((3, 2), np.float32)
    frame = renderer.render(
        make_inputs(pos, nrm, uv, np.array([[0, 1, 2]]), camera=cam), 120, 90, 1
    )
    dirs, fwd = camera_rays(120, 90, cam.position, cam.target, cam.up, cam.fov_y_deg)
    t = np.where(dirs[..., 1] < 0, -1.0 / np.minimum(dirs[..., 1], -1e-12), np.inf)
    hit = np.asarray(cam.position) + t[..., None] * dirs
    # Inside the triangle (x between the edges through (±30, 10) and (0, -30)).
    z = hit[..., 2]
    half_width = 30 * (z + 30) / 40
    ref = np.isfinite(t) & (z <= 10) & (z >= -30) & (np.abs(hit[..., 0]) <= half_width)
    ref &= t * (dirs @ fwd) <= cam.far
    ours = frame.aovs["object_id"] >= 0
    assert ref.sum() > 3000
    assert (ours ^ ref).sum() <= 0.002 * ref.size + 120  # a one-pixel band at the horizon
    both = ours & ref
    np.testing.assert_allclose(frame.aovs["depth"][both], (t * (dirs @ fwd))[both], rtol=1e-3)


def test_triangle_entirely_behind_the_camera_is_invisible():
    pos = np.array([[-1, -1, 6], [1, -1, 6], [0, 1, 6]], np.float32)  # camera at z = 4
    frame = renderer.render(
        make_inputs(pos, np.tile([[0, 0, 1]], (3, 1)), np.zeros((3, 2)), np.array([[0, 1, 2]])),
        32,
        32,
        1,
    )
    assert (frame.aovs["object_id"] >= 0).sum() == 0


def test_nearest_triangle_wins_and_far_plane_clips():
    near_tri = np.array([[-1, -1, 1], [1, -1, 1], [0, 1, 1]], np.float32)
    far_tri = near_tri * np.array([2, 2, 1], np.float32) - np.array([0, 0, 2], np.float32)
    pos = np.concatenate([far_tri, near_tri])
    n = np.tile([[0, 0, 1]], (6, 1)).astype(np.float32)
    inputs = make_inputs(
        pos,
        n,
        np.zeros((6, 2)),
        np.array([[0, 1, 2], [3, 4, 5]]),
        tri_material=np.array([0, 1]),
        materials=np.tile(
            make_inputs(pos, n, np.zeros((6, 2)), np.array([[0, 1, 2]])).materials, (2, 1)
        ),
        slots=np.tile(
            make_inputs(pos, n, np.zeros((6, 2)), np.array([[0, 1, 2]])).slots, (2, 1, 1)
        ),
    )
    frame = renderer.render(inputs, 64, 64, 1)
    assert frame.aovs["object_id"][32, 32] == 1
    assert abs(frame.aovs["depth"][32, 32] - 3.0) < 1e-5
    cam = Camera(far=4.5)
    inputs2 = make_inputs(pos, n, np.zeros((6, 2)), np.array([[0, 1, 2]]), camera=cam)
    frame2 = renderer.render(inputs2, 64, 64, 1)  # the far triangle (depth 6) is beyond far
    assert (frame2.aovs["object_id"] >= 0).sum() == 0


def test_culling_flag_reaches_the_renderer():
    pos = np.array([[-1, -1, 0], [0, 1, 0], [1, -1, 0]], np.float32)  # clockwise: back
    n = np.tile([[0, 0, 1]], (3, 1))
    on = renderer.render(
        make_inputs(
            pos, n, np.zeros((3, 2)), np.array([[0, 1, 2]]), flags=default_flags(cull_back=1)
        ),
        32,
        32,
        1,
    )
    off = renderer.render(make_inputs(pos, n, np.zeros((3, 2)), np.array([[0, 1, 2]])), 32, 32, 1)
    assert (on.aovs["object_id"] >= 0).sum() == 0
    assert (off.aovs["object_id"] >= 0).sum() > 50
    # Seen from behind, the shading normal is flipped toward the viewer.
    assert np.allclose(off.aovs["normal"][16, 16], [0, 0, 1], atol=1e-6)


@pytest.mark.parametrize("size", [(1, 1), (7, 3), (33, 65)])
def test_odd_sizes_and_tile_borders(size):
    w, h = size
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32) * 3
    n = np.tile([[0, 0, 1]], (4, 1))
    frame = renderer.render(
        make_inputs(pos, n, np.zeros((4, 2)), np.array([[0, 1, 2], [0, 2, 3]])), w, h, 1
    )
    assert frame.rgb.shape == (h, w, 3)
    assert np.all(frame.aovs["object_id"] == 0)
