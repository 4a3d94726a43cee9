"""Rendering a mesh file directly: mesh detection, camera framing and the mesh scene."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import crystal_studio as cs
from crystal_studio.errors import CrystalStudioError
from crystal_studio.framing import frame_camera, is_mesh_json, is_mesh_path, mesh_scene
from crystal_studio.mesh import load_mesh
from crystal_studio.mesh.meshjson import save_mesh_json
from crystal_studio.scene import Camera, set_by_path

DATA = Path(__file__).resolve().parents[1] / "data" / "blender"
MULTIMAT = DATA / "multimat.obj"

QUAD_XZ = "v -2 0 -1\nv 2 0 -1\nv 2 0 1\nv -2 0 1\nf 1 2 3\nf 1 3 4\n"


# --- a NumPy oracle of the camera: look-at view, OpenGL perspective --------------------------


def _view(cam: dict) -> np.ndarray:
    """World → view (camera looks down -Z): rows are the camera's right, up and back axes."""
    eye, target, up = (np.asarray(cam[k], dtype=np.float64) for k in ("position", "target", "up"))
    back = (eye - target) / np.linalg.norm(eye - target)
    right = np.cross(up, back)
    right /= np.linalg.norm(right)
    m = np.eye(4)
    m[:3, :3] = np.stack([right, np.cross(back, right), back])
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def _project(cam: dict, aspect: float, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(NDC x y, view depth) of world points: x = x_v / (-z_v tan(fov/2) aspect), y alike."""
    v = (_view(cam) @ np.c_[points, np.ones(len(points))].T).T[:, :3]
    depth = -v[:, 2]
    t = math.tan(math.radians(cam["fov_y_deg"]) / 2)
    return np.c_[v[:, 0] / (depth * t * aspect), v[:, 1] / (depth * t)], depth


def _sphere_points(centre, radius, n=20000) -> np.ndarray:
    """Points spread evenly over a sphere (Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = k * math.pi * (3 - math.sqrt(5))
    r = np.sqrt(1 - z * z)
    return np.asarray(centre) + radius * np.c_[r * np.cos(phi), r * np.sin(phi), z]


BOXES = {
    "cube": ((-1, -1, -1), (1, 1, 1)),
    "long-offset": ((-10, 2, 3), (30, 4, 5)),
    "tall": ((0, -50, 0), (1, 50, 1)),
    "tiny-far": ((100, -50, 20), (100.001, -49.999, 20.002)),
    "flat-xz": ((-2, 0, -1), (2, 0, 1)),
    "line-x": ((-3, 1, 1), (5, 1, 1)),
}


@pytest.mark.parametrize("fov", [15.0, 40.0, 90.0, 120.0])
@pytest.mark.parametrize("aspect", [0.5, 1.0, 16 / 9, 3.0])
@pytest.mark.parametrize("box", list(BOXES), ids=list(BOXES))
def test_the_bounding_sphere_projects_inside_the_image_and_fills_it(box, aspect, fov):
    lo, hi = (np.asarray(b, dtype=np.float64) for b in BOXES[box])
    cam = frame_camera(lo, hi, fov_y_deg=fov, aspect=aspect)
    Camera.model_validate(cam)  # a valid scene camera
    centre, radius = (lo + hi) / 2, np.linalg.norm(hi - lo) / 2
    ndc, depth = _project(cam, aspect, _sphere_points(centre, radius))
    assert np.abs(ndc).max() <= 1.0  # inside the image, both ways
    # Tight: in the limiting direction the sphere reaches most of the way to the edge
    # (the margin is small; a wide lens leaves more room around a sphere).
    reach = max(np.abs(ndc[:, 0]).max(), np.abs(ndc[:, 1]).max())
    assert reach > (0.85 if fov <= 40 else 0.7)
    assert 0 < cam["near"] < depth.min() and depth.max() < cam["far"]
    np.testing.assert_allclose(cam["target"], centre)
    assert cam["up"] == [0.0, 1.0, 0.0] and cam["fov_y_deg"] == fov


def test_the_view_is_three_quarter_from_the_front_right_a_little_above():
    cam = frame_camera((-1, -1, -1), (1, 1, 1))
    d = np.subtract(cam["position"], cam["target"])
    d /= np.linalg.norm(d)
    assert d[0] > 0.3 and d[2] > 0.3  # right of, and in front of (+Z), the object
    assert 0.2 < d[1] < 0.6  # a little above: 10°…40° of elevation
    # A flat box is seen at an angle whatever plane it lies in, never edge on.
    for normal in np.eye(3):
        assert abs(d @ normal) > 0.3


def test_a_point_still_gives_a_valid_camera():
    cam = frame_camera((2, 3, 4), (2, 3, 4), aspect=1.5)
    Camera.model_validate(cam)
    np.testing.assert_allclose(cam["target"], (2, 3, 4))
    assert 0 < cam["near"] < cam["far"]
    assert np.isfinite(cam["position"]).all() and cam["position"] != cam["target"]


def test_a_view_along_up_picks_another_up():
    Camera.model_validate(frame_camera((-1, -1, -1), (1, 1, 1), direction=(0, 1, 0)))
    Camera.model_validate(frame_camera((-1, -1, -1), (1, 1, 1), direction=(0, -2, 0)))


@pytest.mark.parametrize("kwargs", [{"fov_y_deg": 0}, {"fov_y_deg": 180}, {"aspect": 0},
                                    {"aspect": float("nan")}, {"direction": (0, 0, 0)}])
def test_bad_framing_arguments_raise(kwargs):
    with pytest.raises(ValueError):
        frame_camera((0, 0, 0), (1, 1, 1), **kwargs)


def test_non_finite_bounds_raise():
    with pytest.raises(ValueError, match="finite"):
        frame_camera((0, 0, float("inf")), (1, 1, 1))


# --- which paths are meshes ------------------------------------------------------------------


def test_is_mesh_path_by_suffix_or_mesh_json(tmp_path):
    for name in ("a.obj", "b.PLY", "c.stl", "d.gltf", "e.GLB", "missing/f.obj"):
        assert is_mesh_path(tmp_path / name), name
    mj = tmp_path / "sphere.json"
    save_mesh_json(mj, load_mesh({"primitive": "uv_sphere", "segments": 8, "rings": 4}))
    assert is_mesh_json(mj) and is_mesh_path(mj) and is_mesh_path(str(mj))
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps({"objects": []}), encoding="utf-8")
    for path in (scene, tmp_path / "missing.json", "crystal-sphere", tmp_path / "x.png"):
        assert not is_mesh_path(path), path
    bad = tmp_path / "bad.json"
    bad.write_text("{not json", encoding="utf-8")
    assert not is_mesh_json(bad)


# --- the mesh scene --------------------------------------------------------------------------


def test_mesh_scene_alone_has_the_file_its_materials_a_framed_camera_and_default_lights():
    scene = mesh_scene(MULTIMAT, width=320, height=160)
    (obj,) = scene.objects
    assert obj.mesh.path == str(MULTIMAT) and Path(obj.mesh.path).is_absolute()
    assert obj.material is None  # the MTL's materials apply per face
    assert obj.transform.translate == (0, 0, 0) and obj.transform.scale == 1.0
    assert (scene.image.width, scene.image.height) == (320, 160)
    lo, hi = load_mesh(MULTIMAT).bounds
    cam = scene.camera.model_dump(mode="json")
    assert cam == {**frame_camera(lo, hi, aspect=2.0), "projection": "perspective",
                   "ortho_height": 2.0}
    assert scene.image.background.mode == "gradient"
    kinds = [light.kind for light in scene.lights]
    assert kinds.count("directional") == 2 and kinds.count("ambient") == 1
    key, fill = (li for li in scene.lights if li.kind == "directional")
    assert key.shadows and not fill.shadows and fill.intensity < key.intensity
    # The key comes from the camera's side of the object and from above.
    to_eye = np.subtract(cam["position"], cam["target"])
    from_key = -np.asarray(key.direction)
    assert from_key @ to_eye / np.linalg.norm(from_key) / np.linalg.norm(to_eye) > 0.3
    assert key.direction[1] < 0
    assert scene.base_dir == MULTIMAT.parent


def test_mesh_scene_keeps_the_base_scenes_lights_background_environment_and_shading(tmp_path):
    base = cs.load_scene("crystal-sphere")
    base = set_by_path(base, "lights", [{"kind": "point", "position": [1, 5, 2], "intensity": 3},
                                     {"kind": "ambient", "intensity": 0.3}])
    base = set_by_path(base, "image.background", {"color": [0.2, 0.1, 0.05]})
    base = set_by_path(base, "environment.intensity", 2.5)
    base = set_by_path(base, "shading.toon", True)
    base = set_by_path(base, "image", {**base.image.model_dump(mode="json"), "width": 300,
                                    "height": 200})
    scene = mesh_scene(MULTIMAT, base=base)
    assert scene.lights == base.lights
    assert scene.image == base.image  # size and background
    assert scene.environment == base.environment and scene.shading == base.shading
    assert scene.base_dir == base.base_dir  # the base's own files resolve as before
    assert scene.source == str(MULTIMAT.resolve())  # the document is named after the mesh
    (obj,) = scene.objects
    assert obj.material is None  # the file has materials: they apply
    assert scene.camera.fov_y_deg == base.camera.fov_y_deg
    assert scene.camera.target == pytest.approx((0, 0, 0))
    assert base.objects[0].material is not None
    # A mesh without materials keeps the base's material (the look stays).
    quad = tmp_path / "quad.obj"
    quad.write_text(QUAD_XZ, encoding="utf-8")
    plain = mesh_scene(quad, base=base)
    assert plain.objects[0].material == base.objects[0].material
    assert plain.objects[0].name == "quad"


def test_a_flat_mesh_renders_framed_inside_the_image(tmp_path):
    quad = tmp_path / "quad.obj"
    quad.write_text(QUAD_XZ, encoding="utf-8")
    frame = cs.render(mesh_scene(quad, width=48, height=32), samples=1)
    oid = frame.aovs["object_id"]
    covered = oid == 0
    assert 0.05 < covered.mean() < 0.9  # seen at an angle, not edge on
    border = np.r_[oid[0], oid[-1], oid[:, 0], oid[:, -1]]
    assert (border == -1).all()


def test_a_point_mesh_gives_a_valid_scene(tmp_path):
    point = tmp_path / "point.obj"
    point.write_text("v 1 2 3\nv 1 2 3\nv 1 2 3\nf 1 2 3\n", encoding="utf-8")
    scene = mesh_scene(point)
    assert scene.camera.target == pytest.approx((1, 2, 3))
    assert 0 < scene.camera.near < scene.camera.far


def test_bad_mesh_files_raise_our_error_naming_the_file(tmp_path):
    with pytest.raises(CrystalStudioError, match="missing.obj"):
        mesh_scene(tmp_path / "missing.obj")
    bad = tmp_path / "broken.ply"
    bad.write_text("ply\nformat ascii 1.0\nelement vertex x\nend_header\n", encoding="utf-8")
    with pytest.raises(CrystalStudioError, match="broken.ply"):
        mesh_scene(bad)


@pytest.mark.parametrize("far", [1e30, 3e6])
def test_a_mesh_too_big_to_frame_names_the_mesh_not_the_camera(tmp_path, far):
    path = tmp_path / "huge.obj"
    path.write_text(f"v 0 0 0\nv {far} 0 0\nv 0 {far} 0\nf 1 2 3\n", encoding="utf-8")
    with pytest.raises(CrystalStudioError) as err:
        mesh_scene(path)
    text = str(err.value)
    assert str(path) in text and "the mesh spans" in text and "1e+06" in text, text
    assert "camera.position" not in text


def test_a_mesh_of_1e5_units_still_frames(tmp_path):
    path = tmp_path / "big.obj"
    path.write_text("v 0 0 0\nv 1e5 0 0\nv 0 1e5 0\nf 1 2 3\n", encoding="utf-8")
    scene = mesh_scene(path)
    assert max(abs(x) for x in scene.camera.position) < 1e6
