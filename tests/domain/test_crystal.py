"""Crystal looks: Fresnel limits, the crystal composite, solid facets (cells, rotation, seed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import crystal_studio as cs
from crystal_studio.scene import set_by_path
from renderer.crystal import f0_from_ior, schlick
from renderer.facets import JITTER, _point


def test_fresnel_limits():
    f0 = f0_from_ior(1.5)
    assert f0 == pytest.approx(0.04)
    assert schlick(np.float32(f0), np.float32(1.0)) == pytest.approx(f0)  # head-on: F0
    assert schlick(np.float32(f0), np.float32(0.0)) == pytest.approx(1.0)  # grazing: 1
    assert f0_from_ior(1.0) == 0.0
    c = np.linspace(0, 1, 11, dtype=np.float32)
    f = np.array([schlick(np.float32(f0), x) for x in c])
    assert np.all(np.diff(f) < 0)  # falls monotonically toward normal incidence


def _scene(material, objects_extra=None, background=None, camera=None, **over):
    data = {
        "image": {
            "width": 64,
            "height": 64,
            "background": background or {"color": [0.2, 0.4, 0.6]},
        },
        "camera": camera or {"position": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 40},
        "lights": [{"kind": "ambient", "intensity": 0.0}],
        "objects": [
            {
                "mesh": {"primitive": "uv_sphere", "segments": 64, "rings": 32},
                "material": material,
                **(objects_extra or {}),
            }
        ],
    }
    data.update(over)
    return cs.load_scene(data)


def test_a_clear_crystal_shows_the_background_times_one_minus_fresnel():
    # Transparency 1, no reflection, no refraction shift: c = (1 - F) bg, F = F0 head-on.
    mat = {
        "base_color": [1, 0, 0],
        "crystal": {
            "enabled": True,
            "ior": 1.5,
            "reflection": 0.0,
            "refraction": 0.0,
            "transparency": 1.0,
            "sparkle": 0.0,
        },
    }
    frame = cs.render(_scene(mat), samples=1)
    centre = frame.rgb[32, 32]
    np.testing.assert_allclose(centre, (1 - 0.04) * np.array([0.2, 0.4, 0.6]), rtol=2e-3)
    # Towards the rim F grows, so less background comes through.
    row = frame.rgb[32]
    hit = np.nonzero(frame.aovs["object_id"][32] >= 0)[0]
    assert row[hit[1], 2] < row[32, 2]
    # The crystal switch in shading turns it back into a plain (black: no light) surface.
    plain = cs.render(_scene(mat, shading={"crystal": False}), samples=1)
    assert plain.rgb[32, 32].max() == 0.0


def test_the_environment_shows_in_the_reflection():
    mat = {
        "base_color": [0, 0, 0],
        "crystal": {"enabled": True, "transparency": 0.0, "reflection": 1.0, "sparkle": 0.0},
    }
    lit = cs.render(_scene(mat), samples=1).rgb
    dark = cs.render(_scene(mat, environment={"intensity": 0.0}), samples=1).rgb
    assert dark[32, 32].max() == 0.0 and lit.max() > 0.05


def _facet_scene(rotate=(0, 0, 0), camera=None, seed=0, bevel=0.0, light=(0.3, -1, 0.2)):
    mat = {
        "facets": {"enabled": True, "cell_size": 0.4, "tilt_deg": 25, "bevel": bevel, "seed": seed}
    }
    return cs.load_scene(
        {
            "image": {"width": 96, "height": 96},
            "camera": camera
            or {"position": [0, 4, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 40},
            "lights": [{"kind": "directional", "direction": list(light)}],
            "objects": [
                {
                    "mesh": {"primitive": "plane"},
                    "material": mat,
                    "transform": {"rotate_deg": list(rotate)},
                }
            ],
        }
    )


def _nearest_cells(points, seed):
    """Slow oracle: the cell of the nearest feature point, by brute force over 5³ cells."""
    out = []
    for q in points:
        c = np.floor(q).astype(int)
        best, arg = np.inf, None
        for dx in range(-2, 3):
            for dy in range(-2, 3):
                for dz in range(-2, 3):
                    cell = c + (dx, dy, dz)
                    f = np.array(_point(*map(int, cell), seed), np.float64)
                    d = np.sum((f - q) ** 2)
                    if d < best:
                        best, arg = d, tuple(cell)
        out.append(arg)
    return out


def test_solid_facets_are_constant_per_cell_on_a_plane():
    assert 0 < JITTER < 1
    frame = cs.render(_facet_scene(), samples=1)
    n = frame.aovs["normal"]
    hit = frame.aovs["object_id"] >= 0
    # World positions of the pixels on the plane y = 0 from the depth AOV are not needed:
    # the camera looks straight down, so pixel (row, col) maps linearly to (x, z).
    ys, xs = np.nonzero(hit)
    half = 4 * math.tan(math.radians(20))
    px = (xs + 0.5) / 96 * 2 * half - half
    pz = (ys + 0.5) / 96 * 2 * half - half
    pick = np.random.default_rng(0).choice(len(xs), 300, replace=False)
    cells = _nearest_cells(np.stack([px, 0 * px, pz], 1)[pick] / 0.4, 0)
    groups = {}
    for k, c in zip(pick, cells, strict=True):
        groups.setdefault(c, []).append(n[ys[k], xs[k]])
    constant = [np.ptp(np.array(g), axis=0).max() < 1e-5 for g in groups.values() if len(g) > 1]
    assert len(groups) >= 10 and np.mean(constant) > 0.95  # a few pixels sit on cell borders
    means = np.array([np.mean(g, axis=0) for g in groups.values()])
    assert len(np.unique(means.round(4), axis=0)) > 0.8 * len(means)  # cells differ
    tilt = np.degrees(np.arccos(np.clip(means[:, 1], -1, 1)))
    assert tilt.max() <= 25.0 + 1e-3 and tilt.mean() > 3


def test_solid_facets_stick_to_the_object_when_it_rotates():
    # Turning the object, camera and light together by one rotation changes nothing.
    a = cs.render(_facet_scene(), samples=1)
    r = 35.0
    t = math.radians(r)
    rot = np.array([[math.cos(t), 0, math.sin(t)], [0, 1, 0], [-math.sin(t), 0, math.cos(t)]])
    cam = {
        "position": [0.0, 4.0, 0.0],
        "target": [0, 0, 0],
        "fov_y_deg": 40,
        "up": list(rot @ [0, 0, -1]),
    }
    light = rot @ np.array([0.3, -1, 0.2])
    b = cs.render(_facet_scene(rotate=(0, r, 0), camera=cam, light=light), samples=1)
    hit = (a.aovs["object_id"] >= 0) & (b.aovs["object_id"] >= 0)
    na = a.aovs["normal"][hit] @ rot.T
    nb = b.aovs["normal"][hit]
    close = np.linalg.norm(na - nb, axis=1) < 1e-3
    assert close.mean() > 0.97  # all but pixels right on a cell border
    np.testing.assert_allclose(np.abs(a.rgb - b.rgb).mean(), 0, atol=2e-3)


def test_facets_are_deterministic_by_seed():
    a = cs.render(_facet_scene(seed=3), samples=2).rgb
    b = cs.render(_facet_scene(seed=3), samples=2).rgb
    c = cs.render(_facet_scene(seed=4), samples=2).rgb
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 0.05


def test_side_by_side_objects_keep_their_own_facets():
    # Two faceted planes meeting in every image row, the right one turned half a turn
    # about z so that both have object point (1, 0, z) at the seam: the same cells on
    # either side, with different seeds. What the shading pass carries along a row (the
    # cell search, the last facet) must not leak from one object into the other: each
    # plane's pixels equal its render alone.
    def scene(which):
        objects = []
        for k, (x, turn, seed) in enumerate(((-1.0, 0, 3), (1.0, 180, 8))):
            if k in which:
                facets = {"enabled": True, "cell_size": 0.4, "tilt_deg": 25, "seed": seed}
                objects.append({
                    "name": f"plane{k}",
                    "mesh": {"primitive": "plane"},
                    "material": {"facets": facets},
                    "transform": {"translate": [x, 0, 0], "rotate_deg": [0, 0, turn]},
                })  # fmt: skip
        return cs.load_scene({
            "image": {"width": 96, "height": 96},
            "camera": {"position": [0, 4, 0], "target": [0, 0, 0], "up": [0, 0, -1],
                       "fov_y_deg": 40},
            "lights": [{"kind": "directional", "direction": [0.3, -1, 0.2]}],
            "objects": objects,
        })  # fmt: skip

    both = cs.render(scene((0, 1)), samples=1)
    ids = both.aovs["object_id"]
    assert (ids == 0).sum() > 1000 and (ids == 1).sum() > 1000
    for k in (0, 1):
        alone = cs.render(scene((k,)), samples=1)
        mask = ids == k
        np.testing.assert_array_equal(both.rgb[mask], alone.rgb[mask])
        np.testing.assert_array_equal(both.aovs["normal"][mask], alone.aovs["normal"][mask])


def test_a_generated_voronoi_normal_map_renders_and_zero_tilt_is_flat():
    flat = {
        "normal_map": {"voronoi": {"cells": 8, "tilt_deg": 0, "edge_width": 0.0, "resolution": 64}}
    }
    lit = [{"kind": "directional", "direction": [-1, -1, -1]}]
    with_map = cs.render(_scene(flat, lights=lit), samples=1).rgb
    without = cs.render(_scene({}, lights=lit), samples=1).rgb
    np.testing.assert_array_equal(with_map, without)
    bumpy = {"normal_map": {"voronoi": {"cells": 8, "tilt_deg": 20, "resolution": 64}}}
    assert np.abs(cs.render(_scene(bumpy, lights=lit), samples=1).rgb - without).max() > 0.05


def test_solid_facets_work_on_a_mesh_without_uvs(tmp_path):
    # An STL has no UVs: the object-space facets and the crystal look still apply.
    from .test_stl import Mode, _cube_stl

    _cube_stl(tmp_path / "cube.stl", Mode.BINARY)
    assert cs.load_mesh(str(tmp_path / "cube.stl")).uvs is None
    mat = {"facets": {"enabled": True, "cell_size": 0.3, "tilt_deg": 20, "bevel": 0.0},
           "crystal": {"enabled": True}}
    scene = cs.load_scene({
        "image": {"width": 64, "height": 64},
        "camera": {"position": [0, 0, 5], "target": [0, 0, 0], "fov_y_deg": 30},
        "lights": [{"kind": "directional", "direction": [0, 0, -1]}],
        "objects": [{"mesh": {"path": str(tmp_path / "cube.stl")}, "material": mat}],
    })
    n = cs.render(scene, samples=1).aovs["normal"][24:40, 24:40].reshape(-1, 3)
    plain = cs.render(set_by_path(scene, "shading.solid_facets", False), samples=1)
    m = plain.aovs["normal"][24:40, 24:40].reshape(-1, 3)
    lean = np.degrees(np.arccos(np.clip(np.sum(n * m, axis=1), -1, 1)))
    assert lean.max() <= 20 + 1e-2 and np.percentile(lean, 90) > 2  # facets lean, ≤ tilt
