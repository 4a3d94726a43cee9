"""Toon bands, X-Toon detail and outlines against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

import crystal_studio as cs
from renderer import layout as L
from renderer.toon import band_of, xtoon_detail
from tests.renderer.oracles import camera_rays

W = H = 200
CAM = {"position": [0.0, 0.0, 4.0], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40}


def _scene(shading, light=(0, 0, -1)):
    return cs.load_scene({
        "image": {"width": W, "height": H, "background": {"color": [0, 0, 0]}},
        "camera": CAM,
        "lights": [{"kind": "directional", "direction": list(light)}],
        "objects": [{"name": "ball", "mesh": {"primitive": "uv_sphere", "segments": 128,
                                               "rings": 64},
                     "material": {"base_color": [1, 1, 1], "diffuse": 1.0, "specular": 0.0,
                                  "ambient": 0.0}}],
        "shading": {"shadows": False, **shading},
    })


def test_xtoon_detail_closed_forms():
    rng = np.random.default_rng(2)
    for _ in range(300):
        z, zmin, r = rng.uniform(0.5, 20), rng.uniform(0.3, 5), rng.uniform(1.01, 50)
        ndv, vdr = rng.uniform(-1, 1), rng.uniform(-1, 1)
        ro, s = rng.uniform(0.1, 8), rng.uniform(1, 100)
        lr = np.float32(math.log(r))
        d = xtoon_detail(L.XTOON_DEPTH, np.float32(z), np.float32(zmin), lr, 0.0, 0.0, 1.0, 1.0)
        assert d == pytest.approx(np.clip(1 - math.log(z / zmin) / math.log(r), 0, 1), abs=1e-5)
        d = xtoon_detail(L.XTOON_ORIENTATION, 1.0, 1.0, lr, np.float32(ndv), 0.0,
                         np.float32(ro), 1.0)
        assert d == pytest.approx(abs(ndv) ** ro, abs=1e-5)
        d = xtoon_detail(L.XTOON_HIGHLIGHT, 1.0, 1.0, lr, 0.0, np.float32(vdr), 1.0,
                         np.float32(s))
        assert d == pytest.approx(abs(vdr) ** s, abs=1e-5)


def test_band_of_counts_thresholds_below():
    from renderer.inputs import toon_row

    row = toon_row(mode=L.TOON_MODE_TOON, thresholds=(0.2, 0.5, 0.8), tones=(0.1, 0.4, 0.7, 1.0))
    for t, k in [(0.0, 0), (0.2, 0), (0.21, 1), (0.5, 1), (0.79, 2), (0.81, 3), (1.0, 3)]:
        assert band_of(np.float32(t), row) == k


def _view_terms(frame):
    d, _ = camera_rays(W, H, CAM["position"], CAM["target"], (0, 1, 0), CAM["fov_y_deg"])
    n = frame.aovs["normal"].astype(np.float64)
    on = frame.aovs["object_id"] == 0
    return n, -d, on


def test_toon_bands_follow_the_thresholds_and_tones():
    thr, tones = (0.2, 0.5, 0.8), (0.1, 0.4, 0.7, 1.0)
    shading = {"toon": True, "toon_style": {"bands": 4, "thresholds": list(thr),
                                            "tones": list(tones), "specular": False},
               "outlines": {"enabled": False}}
    light = np.array([1.0, 0.0, -1.0])
    frame = cs.render(_scene(shading, light=light), samples=1)
    n, _, on = _view_terms(frame)
    ndl = n @ (-light / np.linalg.norm(light))
    band = (ndl[..., None] > np.array(thr)).sum(-1)
    expect = np.array(tones)[band]
    clear = on & (np.abs(ndl[..., None] - np.array(thr)).min(-1) > 0.02)
    got = frame.rgb[..., 0]
    assert clear.sum() > 0.2 * W * H
    assert np.mean(np.abs(got[clear] - expect[clear]) < 1e-4) > 0.995
    assert len(np.unique(np.round(got[on], 4))) == 4


def test_xtoon_orientation_detail_reads_the_texture_row(tmp_path):
    # A texture black below D = 0.5 and white above: the lit sphere is white where
    # |n·v|^r > 0.5, i.e. near its centre, black towards the silhouette.
    img = np.zeros((64, 64, 3), np.uint8)
    img[:32] = 255  # top rows are D near 1
    Image.fromarray(img).save(tmp_path / "step.png")
    r = 2.0
    shading = {"xtoon": True, "xtoon_style": {"texture": str(tmp_path / "step.png"),
                                              "detail": "orientation", "orientation_r": r},
               "outlines": {"enabled": False}}
    frame = cs.render(_scene(shading), samples=1)
    n, v, on = _view_terms(frame)
    d = np.abs((n * v).sum(-1)) ** r
    clear = on & (np.abs(d - 0.5) > 0.06)
    white = frame.rgb[..., 1] > 0.5
    assert clear.sum() > 0.2 * W * H
    assert np.mean(white[clear] == (d[clear] > 0.5)) > 0.995
    assert white[on].any() and (~white[on]).any()


def test_outlines_ring_the_silhouette():
    shading = {"toon": True, "toon_style": {"specular": False},
               "outlines": {"enabled": True, "width": 3.0, "color": [1.0, 0.0, 0.0]}}
    frame = cs.render(_scene(shading), samples=1)
    plain = cs.render(_scene({**shading, "outlines": {"enabled": False}}), samples=1)
    red = (frame.rgb[..., 0] > 0.99) & (frame.rgb[..., 1] < 0.01)
    # Distance of each pixel centre from the sphere's projected outline.
    ys, xs = np.mgrid[0:H, 0:W] + 0.5
    on = plain.aovs["object_id"] == 0
    cy, cx = ys[on].mean(), xs[on].mean()
    radius = math.sqrt(on.sum() / math.pi)
    dist = np.abs(np.hypot(xs - cx, ys - cy) - radius)
    assert np.all(red[dist < 0.7])  # every pixel on the silhouette is outline
    assert not red[dist > 3.0].any()  # nothing far from it is
    assert np.array_equal(frame.rgb[dist > 3.0], plain.rgb[dist > 3.0])
