"""Normal mapping end to end: tangent frames from the mesh, transforms, seams."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

import crystal_studio as cs
from crystal_studio.scene import set_by_path
from renderer.vertex import transform_tangents

THETA = 0.35  # the map tilts every normal by this angle toward +u


def _tilt_map(path):
    x, z = math.sin(THETA), math.cos(THETA)
    rgb = [round(127 * x + 128), 128, round(127 * z + 128)]
    Image.new("RGB", (8, 8), tuple(rgb)).save(path)


def _scene(tmp_path, tangents, camera_z=-4.0, **material):
    _tilt_map(tmp_path / "tilt.png")
    return cs.load_scene(
        {
            "image": {"width": 96, "height": 96, "background": {"color": [0, 0, 0]}},
            "camera": {"position": [0, 0, camera_z], "target": [0, 0, 0], "fov_y_deg": 40},
            "lights": [{"kind": "ambient", "intensity": 1.0}],
            "objects": [
                {
                    "mesh": {"primitive": "uv_sphere", "segments": 64, "rings": 32},
                    "tangents": tangents,
                    "material": {"normal_map": str(tmp_path / "tilt.png"), **material},
                }
            ],
        }
    )


@pytest.mark.parametrize("tangents", ["seed", "per_fragment", "mikktspace"])
def test_a_tilt_map_turns_normals_toward_du_and_stays_continuous_across_the_seam(
    tmp_path, tangents
):
    # The sphere's seam (u = 0 = 1) faces -Z: look at it from there.
    frame = cs.render(_scene(tmp_path, tangents), samples=1)
    n = frame.aovs["normal"]
    hit = frame.aovs["object_id"] >= 0
    # On the equator ∂P/∂u runs along the circle of latitude, so the mapped normal leans
    # within the horizontal plane.
    row = 48
    cols = np.nonzero(hit[row])[0]
    mid = cols[len(cols) // 4 : 3 * len(cols) // 4]
    assert np.all(np.abs(n[row, mid, 1]) < 0.1)
    # Continuity: no jump between neighbouring columns bigger than elsewhere on the row.
    jumps = np.linalg.norm(np.diff(n[row, mid], axis=0), axis=1)
    assert jumps.max() < 3 * np.median(jumps) + 1e-3
    # At the seam (image centre) N = -Z and ∂P/∂u = -X (longitude φ grows toward -X
    # there), so the mapped normal is cos θ N + sin θ T = (-sin θ, 0, -cos θ).
    np.testing.assert_allclose(n[row, 48], [-math.sin(THETA), 0, -math.cos(THETA)], atol=0.03)


def test_mirrored_transform_keeps_the_bitangent_handedness():
    t = np.array([[1.0, 0, 0]])
    mirror = np.diag([-1.0, 1, 1, 1])
    out = transform_tangents(t, np.array([1.0]), mirror)
    np.testing.assert_allclose(out, [[-1, 0, 0, -1]])
    out = transform_tangents(t, np.array([-1.0]), np.diag([2.0, 2, 2, 1]))
    np.testing.assert_allclose(out, [[1, 0, 0, -1]])


def test_normal_mapping_flag_and_strength(tmp_path):
    scene = _scene(tmp_path, "mikktspace")
    mapped = cs.render(scene, samples=1).aovs["normal"]
    off = cs.render(set_by_path(scene, "shading.normal_mapping", False), samples=1).aovs["normal"]
    zero = cs.render(set_by_path(scene, "objects[0].material.normal_strength", 0.0), samples=1)
    np.testing.assert_array_equal(zero.aovs["normal"], off)
    assert np.abs(mapped - off).max() > 0.2
