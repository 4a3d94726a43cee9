"""Noise materials: the pattern kernel against a NumPy oracle, the bump, and renders that
must not change (noise unused, constant noise) or must (colour, bump)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import crystal_studio as cs
from crystal_studio.errors import SceneError
from crystal_studio.textures import fbm3, pnoise3, turbulence3
from renderer import layout as L
from renderer.inputs import noise_row
from renderer.procedural import bump, patterns_at

RNG = np.random.default_rng(11)
A, B, CC = np.array([0.9, 0.85, 0.8]), np.array([0.5, 0.45, 0.4]), np.array([0.1, 0.12, 0.2])


def _smooth(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0, 1)
    ds = np.where((t > 0) & (t < 1), 6 * t * (1 - t) / (e1 - e0), 0.0)
    return t * t * (3 - 2 * t), ds


def _lerp(t, a, b):
    return a + np.asarray(t)[:, None] * (b - a)


def _oracle(kind, q, s=2.0, f=1.5, w=2.0, k=3.0, octs=3):
    """The pattern formulas of renderer.procedural's docstring, in float64 NumPy."""
    x, y, z = q.T
    if kind == L.NOISE_MARBLE:
        n, gn = turbulence3(x, y, z, octaves=octs, gradient=True)
        phi = np.pi * (f * (x + 0.6 * y) / s + w * n)
        m = 1 - np.abs(np.sin(phi))
        h = m**k
        dv = -k * m ** (k - 1) * np.sign(np.sin(phi)) * np.cos(phi) * np.pi
        g = dv[:, None] * (np.array([f / s, 0.6 * f / s, 0]) + w * gn)
        col = _lerp(h, _lerp(np.clip(n, 0, 1), A, B), CC)
    elif kind == L.NOISE_WOOD:
        n, gn = fbm3(x, y, z, octaves=octs, gradient=True)
        rad = np.hypot(x, z)
        rho = f * rad / s + w * n
        base = 0.5 * (1 + np.cos(2 * np.pi * rho))
        h = base**k
        dr = -k * base ** (k - 1) * np.pi * np.sin(2 * np.pi * rho)
        g = dr[:, None] * (f * np.stack([x / rad, 0 * x, z / rad], 1) / s + w * gn)
        grain = pnoise3(8 * x, 0.5 * y, 8 * z)
        col = _lerp(0.35 * np.clip(0.5 + grain, 0, 1), _lerp(h, A, B), CC)
    elif kind == L.NOISE_GRASS:
        n, _ = fbm3(x, y, z, octaves=octs, gradient=True)
        b1, g1 = fbm3(f * x, f * y, f * z, octaves=1, gradient=True)
        f2, o2 = 2.7 * f, 17.31
        b2, g2 = fbm3(f2 * x + o2, f2 * y + o2, f2 * z, octaves=1, gradient=True)
        h = 0.6 * b1 + 0.4 * b2
        g = 0.6 * f * g1 + 0.4 * f2 * g2
        col = _lerp(np.clip(0.5 + h, 0, 1) ** k, _lerp(np.clip(0.5 + w * n, 0, 1), A, B), CC)
    else:
        n, gn = fbm3(x, y, z, octaves=octs, gradient=True)
        soft = 0.3 / k
        td, tl = 0.25 - 0.4 * f, 0.25 - 0.4 * w
        d, dd = _smooth(td, td + soft, n)
        lt, dl = _smooth(tl, tl + soft, -n)
        h = d - 0.5 * lt
        g = (dd + 0.5 * dl)[:, None] * gn
        col = _lerp(d, _lerp(lt, A, B), CC)
    return col, h, g


@pytest.mark.parametrize(
    "kind, f, w",
    [(L.NOISE_MARBLE, 1.5, 2.0), (L.NOISE_WOOD, 6.0, 0.8), (L.NOISE_GRASS, 9.0, 1.5),
     (L.NOISE_GRANITE, 0.5, 0.4)],
    ids=["marble", "wood", "grass", "granite"],
)
def test_each_pattern_matches_its_numpy_oracle(kind, f, w):
    q = RNG.uniform(-3, 3, (4000, 3)).astype(np.float32).astype(np.float64)
    row = noise_row(kind, scale=2.0, octaves=3, color_a=A, color_b=B, color_c=CC, frequency=f,
                    warp=w, sharpness=3.0)
    got = patterns_at(row, q)
    col, h, g = _oracle(kind, q, f=f, w=w)
    np.testing.assert_allclose(got[:, :3], col, atol=2e-4)
    np.testing.assert_allclose(got[:, 3], h, atol=2e-4)
    # Gradients are steep near thin veins and rings: compare relative to their size.
    scale = 1 + np.abs(g).max(axis=1, keepdims=True)
    assert np.abs((got[:, 4:] - g) / scale).max() < 2e-3


@pytest.mark.parametrize("kind", [L.NOISE_MARBLE, L.NOISE_WOOD, L.NOISE_GRASS,
                                  L.NOISE_GRANITE], ids=["marble", "wood", "grass", "granite"])
def test_uv_space_patterns_tile_across_the_texture_borders(kind):
    # u = 0 meets u = 1 and v = 0 meets v = 1, with a scale and frequencies that are
    # not whole (UV space rounds them); colour, height and slope all continue.
    row = noise_row(kind, space=L.SPACE_UV, scale=3.3, octaves=4, frequency=2.4, warp=0.7,
                    sharpness=2.0, color_a=A, color_b=B, color_c=CC)
    t = np.linspace(0, 1, 97)
    zero, one = np.zeros_like(t), np.ones_like(t)
    for a, b in [((zero, t), (one, t)), ((t, zero), (t, one))]:
        pa = patterns_at(row, np.stack([*a, zero], 1), uv=True)
        pb = patterns_at(row, np.stack([*b, zero], 1), uv=True)
        np.testing.assert_allclose(pa, pb, atol=2e-4)
    # ... and the border is not a constant: the pattern varies along it.
    assert np.ptp(pa[:, 3]) > 0.05


def test_the_pattern_gradient_is_the_height_slope():
    # ∇h from the kernel against central differences of its own h.
    q = RNG.uniform(-2, 2, (2000, 3))
    row = noise_row(L.NOISE_GRANITE, octaves=4, frequency=0.6, warp=0.5, sharpness=1.5)
    g = patterns_at(row, q)[:, 4:]
    e = 1e-3
    for axis in range(3):
        d = np.zeros(3)
        d[axis] = e
        fd = (patterns_at(row, q + d)[:, 3].astype(np.float64)
              - patterns_at(row, q - d)[:, 3]) / (2 * e)
        assert np.median(np.abs(fd - g[:, axis])) < 1e-2


def test_bump_of_zero_gradient_leaves_the_normal_and_tilts_otherwise():
    n = np.float32([0.2, 0.3, 0.9327379])
    one = np.float32(1)
    assert bump(*n, np.float32(0), np.float32(0), np.float32(0), one) == tuple(n)
    # n' = normalize(n - (G - (G·n) n)): a gradient along n changes nothing either.
    got = np.array(bump(*n, *(np.float32(0.7) * n), one))
    np.testing.assert_allclose(got, n / np.linalg.norm(n), atol=1e-6)
    g = np.float32([0.3, -0.1, 0.05])
    want = n - (g - g.dot(n) * n)
    np.testing.assert_allclose(bump(*n, *g, one), want / np.linalg.norm(want), atol=1e-6)
    # Seen from behind (n turned, fl = -1) the same bump is the front's n' reversed.
    np.testing.assert_allclose(bump(*-n, *g, -one), -want / np.linalg.norm(want), atol=1e-6)


def test_a_bump_seen_from_behind_is_the_front_bump_reversed():
    # The bumped floor plane (y = 0) from above and from below (mirrored cameras: column
    # x of one sees the point of column W-1-x of the other): the back's shading normal
    # is the front's reversed, as the back of a raised surface must be.
    def plane(y):
        return cs.load_scene({
            "schema_version": 1,
            "image": {"width": 48, "height": 48, "background": {"color": [0, 0, 0]}},
            "camera": {"position": [0, y, 0], "target": [0, 0, 0], "up": [0, 0, -1]},
            "lights": [{"kind": "ambient", "intensity": 1.0}],
            "objects": [{"mesh": {"primitive": "plane"}, "transform": {"scale": 3.0},
                         "material": {"noise": dict(MARBLE, bump=0.3)}}],
            "shading": {"antialiasing": {"samples": 1}},
        })

    front = cs.render(plane(2.5), samples=1).aovs["normal"]
    back = cs.render(plane(-2.5), samples=1).aovs["normal"][:, ::-1]
    flat = np.abs(front[..., 1])
    assert (flat > 0).all() and flat.min() < 0.97  # fills the frame and is bumped
    np.testing.assert_allclose(back, -front, atol=2e-3)


def _ball(mat_noise=None, **shading):
    mat = {"base_color": [0.6, 0.5, 0.4], "diffuse": 0.8, "specular": 0.5, "shininess": 32}
    if mat_noise is not None:
        mat["noise"] = mat_noise
    return cs.load_scene({
        "schema_version": 1,
        "image": {"width": 64, "height": 64, "background": {"color": [0, 0, 0]}},
        "camera": {"position": [0, 0.5, 3.5], "target": [0, 0, 0]},
        "lights": [{"kind": "directional", "direction": [-1, -1, -1], "intensity": 1.0},
                   {"kind": "ambient", "intensity": 0.2}],
        "objects": [{"mesh": {"primitive": "uv_sphere"}, "material": mat,
                     "transform": {"rotate_deg": [10, 20, 0], "scale": 1.1}}],
        "shading": {"antialiasing": {"samples": 1}, **shading},
    })


MARBLE = {"enabled": True, "pattern": "marble", "scale": 2.0, "frequency": 2.0, "warp": 2.0,
          "sharpness": 6.0, "color_a": [0.9, 0.9, 0.9], "color_b": [0.6, 0.6, 0.6],
          "color_c": [0.1, 0.1, 0.2], "specular_variation": 0.5, "bump": 0.05}


def test_noise_that_does_nothing_changes_no_bit():
    off = cs.render(_ball(), samples=1)
    idle = dict(MARBLE, color_amount=0.0, specular_variation=0.0, bump=0.0)
    on = cs.render(_ball(idle), samples=1)
    np.testing.assert_array_equal(on.rgb, off.rgb)
    np.testing.assert_array_equal(on.aovs["normal"], off.aovs["normal"])


@pytest.mark.parametrize("pattern", ["marble", "wood", "grass", "granite"])
def test_a_constant_pattern_leaves_the_normal_unchanged(pattern):
    # Marble with no veins and no warp has h = (1 - |sin 0|)^k = 1 everywhere: ∇h = 0.
    # Grass with frequency 0 samples the blade noise at the origin (a lattice point: 0).
    # Wood with no rings and no warp: h = 1. Granite with both thresholds out of reach: 0.
    const = {"marble": dict(frequency=0.0, warp=0.0), "wood": dict(frequency=0.0, warp=0.0),
             "grass": dict(frequency=0.0, warp=0.0),
             "granite": dict(frequency=0.0, warp=0.0, sharpness=64.0)}[pattern]
    if pattern == "granite":  # τ = 0.25 with n bounded well below it by one octave's range
        const["octaves"] = 1
        const["scale"] = 0.01
    off = cs.render(_ball(), samples=1)
    on = cs.render(_ball(dict(MARBLE, pattern=pattern, bump=1.5, **const)), samples=1)
    np.testing.assert_array_equal(on.aovs["normal"], off.aovs["normal"])


def test_colour_and_bump_drive_the_render():
    off = cs.render(_ball(), samples=1)
    flat = cs.render(_ball(dict(MARBLE, bump=0.0)), samples=1)
    bumped = cs.render(_ball(MARBLE), samples=1)
    hit = off.alpha > 0
    assert np.abs(flat.rgb - off.rgb)[hit].mean() > 0.02
    np.testing.assert_array_equal(flat.aovs["normal"], off.aovs["normal"])
    dn = np.abs(bumped.aovs["normal"] - off.aovs["normal"])[hit]
    assert dn.max() > 0.05
    # The shading switch turns it off for the whole scene.
    np.testing.assert_array_equal(cs.render(_ball(MARBLE, noise=False), samples=1).rgb,
                                  off.rgb)


def test_an_ambient_only_constant_marble_is_its_vein_colour():
    scene = _ball(dict(MARBLE, frequency=0.0, warp=0.0))
    data = scene.model_dump(mode="json")
    data["lights"] = [{"kind": "ambient", "intensity": 1.0}]
    frame = cs.render(cs.load_scene(data), samples=1)
    hit = frame.alpha > 0
    np.testing.assert_allclose(frame.rgb[hit], np.broadcast_to(MARBLE["color_c"],
                                                                frame.rgb[hit].shape), atol=1e-6)


def test_object_space_noise_moves_with_the_object():
    # Moving object, camera and light together by the same offset gives the same image.
    a = _ball(MARBLE)
    d = a.model_dump(mode="json")
    shift = np.array([3.0, -1.0, 2.0])
    d["objects"][0]["transform"]["translate"] = list(shift)
    d["camera"]["position"] = list(np.array(d["camera"]["position"]) + shift)
    d["camera"]["target"] = list(np.array(d["camera"]["target"]) + shift)
    b = cs.load_scene(d)
    fa, fb = cs.render(a, samples=1), cs.render(b, samples=1)
    assert np.abs(fa.rgb - fb.rgb).mean() < 2e-3


def test_uv_space_noise_renders_and_differs_from_object_space():
    obj = cs.render(_ball(MARBLE), samples=1)
    uv = cs.render(_ball(dict(MARBLE, space="uv", scale=4.0)), samples=1)
    hit = obj.alpha > 0
    assert np.isfinite(uv.rgb).all() and np.abs(uv.rgb - obj.rgb)[hit].mean() > 0.01
    assert np.abs(uv.aovs["normal"]).sum() > 0


def test_seeds_give_the_same_render_and_different_ones_differ():
    a = cs.render(_ball(dict(MARBLE, seed=4)), samples=1).rgb
    np.testing.assert_array_equal(a, cs.render(_ball(dict(MARBLE, seed=4)), samples=1).rgb)
    assert not np.array_equal(a, cs.render(_ball(dict(MARBLE, seed=5)), samples=1).rgb)


def test_bad_noise_values_name_their_json_path():
    bad = copy.deepcopy(MARBLE)
    bad["pattern"] = "cheese"
    with pytest.raises(SceneError, match=r"objects\[0\]\.material\.noise\.pattern"):
        _ball(bad)
    with pytest.raises(SceneError, match=r"objects\[0\]\.material\.noise\.octaves"):
        _ball(dict(MARBLE, octaves=0))
