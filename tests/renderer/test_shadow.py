"""Shadow maps against exact ray-cast visibility, acne, PCF, ambient-only shadow, the frame."""

from __future__ import annotations

import numpy as np
import pytest

import crystal_studio as cs
from crystal_studio.scene import set_by_path
from renderer import layout as L
from renderer.shadow import bounding_sphere, light_frame, shadow_maps, visibility
from tests.renderer.oracles import camera_rays, ray_sphere

W = H = 240
CAM = {"position": [0.0, 5.0, 6.0], "target": [0.0, 0.3, 0.0], "up": [0, 1, 0], "fov_y_deg": 40}
BALL_C, BALL_R = np.array([0.0, 1.3, 0.0]), 0.6
FLOOR = 4.0  # half-size of the floor (a plane of 2 scaled by 4)


def _scene(direction, pcf="3x3", objects=("ball", "floor"), ambient=0.1, light=None,
           centre=BALL_C, **shadow):
    objs = {
        "ball": {"name": "ball", "mesh": {"primitive": "uv_sphere", "segments": 96, "rings": 48},
                 "transform": {"translate": np.asarray(centre).tolist(), "scale": BALL_R},
                 "material": {"base_color": [0.8, 0.3, 0.3], "specular": 0.0}},
        "floor": {"name": "floor", "mesh": {"primitive": "plane"}, "transform": {"scale": FLOOR},
                  "material": {"base_color": [0.8, 0.8, 0.8], "specular": 0.0}},
    }
    return cs.load_scene({
        "image": {"width": W, "height": H, "background": {"color": [0, 0, 0]}},
        "camera": CAM,
        "lights": [light or {"kind": "directional", "direction": list(direction), "shadows": True},
                   {"kind": "ambient", "intensity": ambient}],
        "objects": [objs[k] for k in objects],
        "shading": {"shadows": True, "shadow_map": {"pcf": pcf, **shadow}},
    })


def _first_hits(centre=BALL_C):
    """Per pixel: the camera ray's first hit p, whether it hit (ball or floor) and the ball."""
    d, _ = camera_rays(W, H, CAM["position"], CAM["target"], (0, 1, 0), CAM["fov_y_deg"])
    eye = np.array(CAM["position"], float)
    t_ball = ray_sphere(eye, d.reshape(-1, 3), centre, BALL_R).reshape(H, W)
    t_floor = np.where(d[..., 1] < 0, -eye[1] / np.where(d[..., 1] < 0, d[..., 1], -1), np.inf)
    p_floor = eye + t_floor[..., None] * d
    on_floor = np.isfinite(t_floor) & (np.abs(p_floor[..., [0, 2]]) <= FLOOR).all(-1)
    t_floor = np.where(on_floor, t_floor, np.inf)
    t = np.minimum(t_ball, t_floor)
    p = eye + np.where(np.isfinite(t), t, 0)[..., None] * d
    return p, np.isfinite(t), t_ball < t_floor


def _oracle(direction, centre=BALL_C):
    """Per pixel: 0 background, 1 lit, 2 shadowed, by exact ray casting."""
    p, hit, hit_ball = _first_hits(centre)
    to_light = -np.asarray(direction, float) / np.linalg.norm(direction)
    # A ball point is shadowed when it faces away from the light; a floor point when the
    # ray toward the light meets the ball.
    n_ball = (p - centre) / BALL_R
    blocked = np.isfinite(_rays_from(p.reshape(-1, 3), to_light, centre)).reshape(H, W)
    shadowed = np.where(hit_ball, n_ball @ to_light < 0, blocked)
    return np.where(hit, np.where(shadowed, 2, 1), 0)


def _rays_from(points, direction, centre=BALL_C):
    # Distance along +direction from each point to the ball (inf on a miss).
    oc = points - centre
    b = oc @ direction
    c = (oc * oc).sum(-1) - BALL_R**2
    disc = b * b - c
    t = -b - np.sqrt(np.maximum(disc, 0))
    return np.where((disc >= 0) & (t > 1e-6), t, np.inf)


def _band(cls, r=2):
    # Pixels within r (Chebyshev) of a pixel of another class.
    band = np.zeros(cls.shape, bool)
    pad = np.pad(cls, r, mode="edge")
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            band |= pad[r + dy : r + dy + H, r + dx : r + dx + W] != cls
    return band


@pytest.mark.parametrize("direction", [(0, -1, 0), (0.6, -1, 0.3), (-1, -0.7, -0.4)])
def test_shadow_classification_matches_ray_casting(direction):
    frame = cs.render(_scene(direction), samples=1)
    oracle = _oracle(direction)
    shadow = frame.aovs["shadow"]
    covered = oracle > 0
    assert np.array_equal(np.isfinite(shadow), covered | (np.isfinite(shadow) & ~covered))
    judge = covered & ~_band(oracle) & np.isfinite(shadow)
    ours = np.where(shadow < 0.5, 2, 1)
    agree = (ours[judge] == oracle[judge]).mean()
    assert judge.sum() > 0.3 * W * H
    assert (oracle[judge] == 2).sum() > 200  # a real shadow is being judged
    assert agree >= 0.995, agree


def test_disk_under_a_ball_lit_straight_down():
    # Straight down: the shadow on the floor is the disk of the ball's radius under it.
    frame = cs.render(_scene((0, -1, 0)), samples=1)
    floor = frame.aovs["object_id"] == 1
    d, _ = camera_rays(W, H, CAM["position"], CAM["target"], (0, 1, 0), CAM["fov_y_deg"])
    eye = np.array(CAM["position"], float)
    p = eye + (-eye[1] / np.minimum(d[..., 1], -1e-9))[..., None] * d
    r = np.hypot(p[..., 0] - BALL_C[0], p[..., 2] - BALL_C[2])
    dark = floor & (frame.aovs["shadow"] < 0.5)
    assert dark.sum() > 300
    assert np.percentile(r[dark], 99) < BALL_R + 0.05
    ring = floor & (np.abs(r - BALL_R) > 0.05)  # away from the edge
    assert np.array_equal(dark[ring], (r < BALL_R)[ring])


@pytest.mark.parametrize("direction", [(0, -1, 0), (0.5, -1, 0), (1.7, -1, 0.2)])
def test_lit_plane_has_no_acne(direction):
    frame = cs.render(_scene(direction, pcf="off", objects=("floor",)), samples=1)
    floor = frame.aovs["object_id"] == 0
    assert floor.sum() > 0.3 * W * H
    assert np.all(frame.aovs["shadow"][floor] == 1.0)


def test_without_biases_a_lit_plane_shows_acne():
    # The check above can fail: with every bias off, self-shadowing speckles appear.
    scene = _scene((1.7, -1, 0.2), pcf="off", objects=("floor",), bias=0.0, slope_bias=0.0,
                   normal_offset=0.0)
    frame = cs.render(scene, samples=1)
    floor = frame.aovs["object_id"] == 0
    assert (frame.aovs["shadow"][floor] < 1.0).mean() > 0.01


def test_pcf_softens_edges_monotonically():
    partial = {}
    for pcf in ("off", "3x3", "5x5"):
        s = cs.render(_scene((0.6, -1, 0.3), pcf=pcf), samples=1).aovs["shadow"]
        s = s[np.isfinite(s)]
        partial[pcf] = int(((s > 0) & (s < 1)).sum())
    assert partial["off"] == 0
    assert 0 < partial["3x3"] < partial["5x5"]
    s = cs.render(_scene((0.6, -1, 0.3), pcf="poisson", poisson_radius=3.0), samples=1)
    p = s.aovs["shadow"][np.isfinite(s.aovs["shadow"])]
    assert ((p > 0) & (p < 1)).sum() > partial["3x3"]


def test_shadowed_pixels_keep_ambient_only():
    lit = cs.render(_scene((0, -1, 0), pcf="off"), samples=1)
    dark = lit.aovs["shadow"] == 0
    assert dark.sum() > 300
    no_sun = set_by_path(_scene((0, -1, 0), pcf="off"), "lights[0].intensity", 0.0)
    ambient_only = cs.render(no_sun, samples=1)
    assert np.allclose(lit.rgb[dark], ambient_only.rgb[dark], atol=1e-6)
    assert np.all(lit.rgb[dark] > 0)  # ambient stays


def test_shadows_off_or_light_without_shadows_leave_all_lit():
    a = cs.render(set_by_path(_scene((0, -1, 0)), "shading.shadows", False), samples=1)
    b = cs.render(set_by_path(_scene((0, -1, 0)), "lights[0].shadows", False), samples=1)
    for f in (a, b):
        s = f.aovs["shadow"]
        assert np.all(s[np.isfinite(s)] == 1.0)


def test_light_frame_is_stable_under_rotation_and_snapped():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(500, 3)) * [1.0, 0.3, 0.6] + [0.4, 1.0, -0.2]
    c0, r0 = bounding_sphere(pts)
    th = 0.7
    rot = np.array([[np.cos(th), 0, np.sin(th)], [0, 1, 0], [-np.sin(th), 0, np.cos(th)]])
    c1, r1 = bounding_sphere((pts - c0) @ rot.T + c0)
    assert abs(r1 - r0) < 1e-9 and np.allclose(c1, c0)
    view, proj, far, texel = light_frame((0.3, -1, 0.2), c0, r0, 1024)
    centre = view[:3, :3] @ c0 + view[:3, 3]  # the snapped look-at point in view space
    assert abs(texel - 2 * r0 * (1 + 4 / 1024) / 1024) < 1e-6
    # The image-plane offset of the true centre is within half a texel of the grid's.
    assert np.all(np.abs(centre[:2]) <= 0.5 * texel + 1e-9)
    # Every point projects inside the map, nearer than the far plane.
    clip = (proj @ view @ np.c_[pts, np.ones(len(pts))].T).T
    assert np.all(np.abs(clip[:, :2]) < 1) and np.all(np.abs(clip[:, 2]) < 1)
    assert far > 0


def test_lookup_outside_the_map_is_lit():
    from crystal_studio.compile import compile_scene

    inputs = compile_scene(_scene((0, -1, 0)))
    sm = shadow_maps(inputs)
    assert sm.count == 1
    up = (0.0, 1.0, 0.0)
    far_away = visibility(sm.maps, sm.blocks, sm.rows, 0, 50.0, 0.0, 50.0, *up, *up)
    under_ball = visibility(sm.maps, sm.blocks, sm.rows, 0, 0.0, 0.0, 0.0, *up, *up)
    assert far_away == 1.0 and under_ball == 0.0


@pytest.mark.parametrize("pcf", ["3x3", "5x5", "poisson"])
def test_block_ranges_decide_pcf_exactly(pcf):
    # Skipping the taps where the blocks' depth range decides them changes nothing.
    from crystal_studio.compile import compile_scene
    from renderer.shadow import NO_BLOCKS, block_ranges

    inputs = compile_scene(_scene((0.6, -1, 0.3), pcf=pcf, resolution=512))
    sm = shadow_maps(inputs)
    blocks = block_ranges(sm.maps)
    assert blocks.shape == (1, 64, 64, 2)
    rng = np.random.default_rng(9)
    p = np.c_[rng.uniform(-4, 4, 4000), rng.uniform(0, 2, 4000), rng.uniform(-4, 4, 4000)]
    p[:2000] = np.c_[rng.uniform(-0.5, 2, 2000), np.zeros(2000), rng.uniform(-0.8, 1.6, 2000)]
    fast, slow = [], []
    for x, y, z in p.astype(np.float32):
        up = (0.0, 1.0, 0.0)
        fast.append(visibility(sm.maps, blocks, sm.rows, 0, x, y, z, *up, *up))
        slow.append(visibility(sm.maps, NO_BLOCKS, sm.rows, 0, x, y, z, *up, *up))
    fast, slow = np.array(fast), np.array(slow)
    assert np.array_equal(fast, slow)
    assert ((slow > 0) & (slow < 1)).sum() > 20 and (slow == 0).sum() > 200


# ---------------------------------------------------------------- point lights (cube maps)


def _point(position, falloff="none"):
    return {"kind": "point", "position": list(position), "falloff": falloff, "shadows": True}


def _point_oracle(light):
    """Per pixel: 0 background, 1 lit, 2 shadowed, by exact ray casting toward ``light``."""
    p, hit, hit_ball = _first_hits()
    L = np.asarray(light, float)
    to_l = L - p
    dist = np.linalg.norm(to_l, axis=-1)
    u = to_l / np.maximum(dist, 1e-12)[..., None]
    # The segment p → L meets the ball (floor points); a ball point facing away is dark.
    oc = p - BALL_C
    b = (oc * u).sum(-1)
    c = (oc * oc).sum(-1) - BALL_R**2
    disc = b * b - c
    t_hit = -b - np.sqrt(np.maximum(disc, 0))
    blocked = (disc >= 0) & (t_hit > 1e-6) & (t_hit < dist)
    n_ball = oc / BALL_R
    shadowed = np.where(hit_ball, (n_ball * u).sum(-1) < 0, blocked)
    return np.where(hit, np.where(shadowed, 2, 1), 0)


@pytest.mark.parametrize("light", [(0.0, 3.2, 0.0), (1.5, 2.6, 0.8), (-2.5, 1.5, -1.0)])
def test_point_light_shadow_classification_matches_ray_casting(light):
    frame = cs.render(_scene(None, light=_point(light)), samples=1)
    oracle = _point_oracle(light)
    shadow = frame.aovs["shadow"]
    judge = (oracle > 0) & ~_band(oracle) & np.isfinite(shadow)
    ours = np.where(shadow < 0.5, 2, 1)
    assert judge.sum() > 0.3 * W * H
    assert (oracle[judge] == 2).sum() > 200
    agree = (ours[judge] == oracle[judge]).mean()
    assert agree >= 0.995, agree


def test_point_light_overhead_casts_the_cone_disk():
    # L at height h over the ball's centre c: the shadow cone has sin(α) = R / (h - c_y),
    # so the disk on the floor has radius h·tan(α), larger than the ball (unlike the sun).
    h = 3.2
    frame = cs.render(_scene(None, light=_point((0.0, h, 0.0))), samples=1)
    alpha = np.arcsin(BALL_R / (h - BALL_C[1]))
    radius = h * np.tan(alpha)
    floor = frame.aovs["object_id"] == 1
    d, _ = camera_rays(W, H, CAM["position"], CAM["target"], (0, 1, 0), CAM["fov_y_deg"])
    eye = np.array(CAM["position"], float)
    p = eye + (-eye[1] / np.minimum(d[..., 1], -1e-9))[..., None] * d
    r = np.hypot(p[..., 0], p[..., 2])
    dark = floor & (frame.aovs["shadow"] < 0.5)
    ring = floor & (np.abs(r - radius) > 0.06)
    assert radius > BALL_R + 0.2
    assert np.array_equal(dark[ring], (r < radius)[ring])


@pytest.mark.parametrize("pcf", ["off", "5x5", "poisson"])
def test_point_light_low_over_a_plane_lights_it_all_across_the_cube_seams(pcf):
    # 0.4 over a floor 8 wide: the floor is seen through the -Y face and all four side
    # faces; no acne and no seam between faces may darken it.
    scene = _scene(None, pcf=pcf, objects=("floor",), light=_point((0.3, 0.4, -0.2)))
    frame = cs.render(scene, samples=1)
    floor = frame.aovs["object_id"] == 0
    assert floor.sum() > 0.3 * W * H
    assert np.all(frame.aovs["shadow"][floor] == 1.0)


def test_point_light_maps_are_six_faces_and_every_direction_has_its_face():
    from crystal_studio.compile import compile_scene

    inputs = compile_scene(_scene(None, light=_point((0.5, 3.0, 0.2))))
    sm = shadow_maps(inputs)
    assert sm.count == 6 and sm.lights[0, L.LIGHT_MAP] == 0
    assert np.all(sm.rows[:, L.SMAP_CUBE] == 1.0)
    assert np.allclose(sm.rows[:, L.SMAP_LIGHT : L.SMAP_LIGHT + 3], (0.5, 3.0, 0.2))
    # Points all round the light: a point just outside the ball, seen from the light
    # through the ball, is dark; the same direction with the point in front is lit.
    rng = np.random.default_rng(4)
    lamp = np.array([0.5, 3.0, 0.2])
    lit_all = []
    for _ in range(300):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        q = (lamp + 0.05 * u).astype(np.float32)  # nearer the light than any caster
        g = (-u).astype(np.float32)
        lit_all.append(visibility(sm.maps, sm.blocks, sm.rows, 0, *q, *g, *g))
    assert np.all(np.array(lit_all) == 1.0)
    behind = (BALL_C + (BALL_C - lamp) / np.linalg.norm(BALL_C - lamp) * (BALL_R + 0.3))
    g = ((lamp - behind) / np.linalg.norm(lamp - behind)).astype(np.float32)
    assert visibility(sm.maps, sm.blocks, sm.rows, 0, *behind.astype(np.float32), *g, *g) == 0.0


@pytest.mark.parametrize("size", [512, 777])
def test_depth_only_raster_equals_the_general_pipeline(size):
    # The orthographic depth-only path (renderer.shadow_raster) against the renderer's
    # own vertex / clip / raster stages on the same light frame: same texels covered
    # (same snapping and fill rule), same depths to float32 rounding.
    from crystal_studio.compile import compile_scene
    from renderer.shadow import render_depth
    from renderer.shadow_raster import render_depth_ortho

    inputs = compile_scene(set_by_path(_scene((0.6, -1, 0.3)),
        "objects[0].mesh", {"primitive": "teapot", "level": 6}))
    c, r = bounding_sphere(inputs.positions)
    view, proj, far, _ = light_frame((0.6, -1, 0.3), c, r, size)
    ref = render_depth(inputs.positions, inputs.triangles, view, proj, size, far)
    got = render_depth_ortho(inputs.positions, inputs.triangles, view, proj, size)
    assert np.array_equal(np.isfinite(got), np.isfinite(ref))
    both = np.isfinite(ref)
    assert both.mean() > 0.3
    assert np.allclose(got[both], ref[both], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("direction", [(0.8, -1, 0.3), (-1.2, -0.6, 0.5)])
def test_ball_resting_on_the_floor_shadow_starts_at_the_contact(direction):
    # No peter-panning: with the ball touching the floor, the floor's shadow meets the
    # ball; the classification agrees with ray casting right up to the contact point.
    centre = np.array([0.0, BALL_R, 0.0])
    frame = cs.render(_scene(direction, centre=centre), samples=1)
    oracle = _oracle(direction, centre)
    shadow = frame.aovs["shadow"]
    judge = (oracle > 0) & ~_band(oracle) & np.isfinite(shadow)
    ours = np.where(shadow < 0.5, 2, 1)
    assert (ours[judge] == oracle[judge]).mean() >= 0.995
    # Floor pixels near the contact (within 0.35 of it) on the shadow side are dark.
    d, _ = camera_rays(W, H, CAM["position"], CAM["target"], (0, 1, 0), CAM["fov_y_deg"])
    eye = np.array(CAM["position"], float)
    p = eye + (-eye[1] / np.minimum(d[..., 1], -1e-9))[..., None] * d
    near_contact = (frame.aovs["object_id"] == 1) & (np.hypot(p[..., 0], p[..., 2]) < 0.35)
    near_contact &= judge & (oracle == 2)
    assert near_contact.sum() > 20
    assert np.all(ours[near_contact] == 2)


@pytest.mark.parametrize("size", [64, 61, 8, 3])
def test_block_ranges_equal_the_per_block_min_and_max(size):
    # Oracle: nanmin / nanmax of each B×B block, the edge blocks cut by the map's edge.
    from renderer.shadow import BLOCK, block_ranges

    rng = np.random.default_rng(size)
    maps = rng.uniform(1, 5, (2, size, size)).astype(np.float32)
    maps[rng.random(maps.shape) < 0.3] = np.inf  # texels nothing covers
    maps[1, : size // 2] = np.inf  # whole blocks empty
    got = block_ranges(maps)
    b = -(-size // BLOCK)
    assert got.shape == (2, b, b, 2)
    for m in range(2):
        for by in range(b):
            for bx in range(b):
                blk = maps[m, by * BLOCK:(by + 1) * BLOCK, bx * BLOCK:(bx + 1) * BLOCK]
                assert got[m, by, bx, 0] == blk.min() and got[m, by, bx, 1] == blk.max()


def test_a_cancelled_build_is_not_kept_and_an_uncancelled_one_is():
    from crystal_studio.compile import compile_scene
    from renderer import shadow

    inputs = compile_scene(_scene((0.3, -1, 0.2), resolution=512))
    shadow._cache.clear()
    flag = np.ones(1, np.uint8)  # cancelled before the build starts
    stopped = shadow.shadow_maps(inputs, flag)
    assert not shadow._cache  # nothing incomplete is kept for the next render
    # … and no light points at the incomplete map.
    assert (stopped.lights[:, L.LIGHT_MAP] == -1).all()
    full = shadow.shadow_maps(inputs, np.zeros(1, np.uint8))
    assert len(shadow._cache) == 1 and np.isfinite(full.maps).any()
    assert shadow.shadow_maps(inputs).maps is full.maps  # kept for the next render
