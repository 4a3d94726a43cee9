"""Scene → RenderInputs: caching per stage, paths, MTL maps, transforms, the Python API."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from PIL import Image

import crystal_studio as cs
from crystal_studio import compile as comp
from crystal_studio.scene import load_scene, set_by_path
from renderer.transforms import model_matrix


def _scene(**over):
    data = {
        "image": {"width": 65, "height": 65, "background": {"color": [0, 0, 0]}},
        "lights": [{"kind": "directional", "direction": [0, 0, -1], "intensity": 1.0}],
        "objects": [
            {
                "mesh": {"primitive": "uv_sphere", "segments": 128, "rings": 64},
                "material": {
                    "base_color": [0.6, 0.5, 0.4],
                    "diffuse": 0.9,
                    "specular": 0.0,
                    "ambient": 0.0,
                },
            }
        ],
    }
    data.update(over)
    return data


def test_api_contract():
    scene = cs.load_scene("crystal-sphere")
    frame = cs.render(scene, width=48, height=40, samples=2)
    assert frame.rgb.shape == (40, 48, 3) and frame.rgb.dtype == np.float32
    assert set(frame.aovs) == {"depth", "normal", "shadow", "object_id"}
    frames = list(cs.render_progressive(scene, width=48, height=40, samples=2))
    assert frames[-1].final and frames[0].pass_name == "preview"
    tok = cs.CancelToken()
    tok.cancel()
    assert list(cs.render_progressive(scene, cancel=tok)) == []
    assert issubclass(cs.SceneError, cs.CrystalStudioError)
    mesh = cs.load_mesh({"primitive": "uv_sphere", "segments": 8, "rings": 4})
    assert mesh.triangles.shape[1] == 3


def test_lambert_end_to_end_matches_closed_form():
    frame = cs.render(_scene(), samples=1)
    # Centre pixel: n = +Z, light straight on: kd · albedo · 1.
    np.testing.assert_allclose(frame.rgb[32, 32], np.array([0.6, 0.5, 0.4]) * 0.9, rtol=2e-3)


def test_editing_a_light_does_not_rebuild_geometry():
    scene = load_scene(_scene())
    comp.compile_scene(scene)
    before = dict(comp.stats)
    scene = set_by_path(scene, "lights[0].intensity", 0.5)
    scene = set_by_path(scene, "image.background.color", (0.1, 0.2, 0.3))
    inputs = comp.compile_scene(scene)
    assert comp.stats == before
    assert inputs.lights[0, 1] == pytest.approx(0.5)
    scene = set_by_path(scene, "objects[0].transform.translate", (0.1, 0.0, 0.0))
    comp.compile_scene(scene)
    assert comp.stats["geometry"] == before["geometry"] + 1


def test_transform_is_t_r_s_with_x_then_y_then_z():
    m = model_matrix((1, 2, 3), (90, 90, 0), 2.0)
    # S then Rx(90) then Ry(90) then T on the point (0, 1, 0):
    # S → (0, 2, 0); Rx(90) → (0, 0, 2); Ry(90) → (2, 0, 0); T → (3, 2, 3).
    p = m @ np.array([0, 1, 0, 1.0])
    np.testing.assert_allclose(p[:3], [3, 2, 3], atol=1e-12)
    scene = load_scene(
        _scene(
            objects=[
                {
                    "mesh": {"primitive": "plane"},
                    "transform": {"rotate_deg": [90, 0, 0], "translate": [0, 0, -1]},
                }
            ]
        )
    )
    frame = cs.render(scene, samples=1)
    # The XZ plane rotated 90° about X faces +Z: seen head-on at depth 5.
    assert frame.aovs["depth"][32, 32] == pytest.approx(5.0, abs=1e-4)
    np.testing.assert_allclose(frame.aovs["normal"][32, 32], [0, 0, 1], atol=1e-5)


def test_texture_is_srgb_decoded_and_resolved_next_to_the_scene(tmp_path):
    Image.new("RGB", (4, 4), (128, 128, 128)).save(tmp_path / "grey.png")
    data = _scene(lights=[{"kind": "ambient", "intensity": 1.0}])
    data["objects"][0]["material"] = {
        "base_color": [1, 1, 1],
        "ambient": 1.0,
        "diffuse": 0.0,
        "specular": 0.0,
        "texture": "grey.png",
    }
    (tmp_path / "s.json").write_text(json.dumps(data))
    frame = cs.render(tmp_path / "s.json", samples=1)
    assert frame.rgb[32, 32, 0] == pytest.approx(0.2158605, abs=1e-5)
    data["shading"] = {"texture_mapping": False}
    (tmp_path / "s.json").write_text(json.dumps(data))
    assert cs.render(tmp_path / "s.json", samples=1).rgb[32, 32, 0] == pytest.approx(1.0)


def test_uv_scale_tiles_the_texture(tmp_path):
    img = np.zeros((2, 2, 3), np.uint8)
    img[:, 1] = 255  # left half black, right half white
    Image.fromarray(img).save(tmp_path / "halves.png")
    plane = {
        "mesh": {"primitive": "plane"},
        "transform": {"rotate_deg": [90, 0, 0]},
        "material": {
            "base_color": [1, 1, 1],
            "ambient": 1.0,
            "diffuse": 0,
            "specular": 0,
            "texture": {"path": "halves.png", "scale": [2, 1]},
        },
    }
    data = _scene(
        objects=[plane],
        lights=[{"kind": "ambient", "intensity": 1.0}],
        camera={"position": [0, 0, 5], "projection": "orthographic", "ortho_height": 0.25},
    )  # 64×8 px show 2 × 0.25 units
    (tmp_path / "p.json").write_text(json.dumps(data))
    frame = cs.render(tmp_path / "p.json", width=64, height=8, samples=1)
    row = frame.rgb[4, :, 0]
    # Two repeats across the plane: dark, bright, dark, bright quarters (bilinear blur aside).
    q = [row[i * 16 + 4 : i * 16 + 12].mean() for i in range(4)]
    assert q[0] < 0.3 and q[1] > 0.7 and q[2] < 0.3 and q[3] > 0.7


def test_mtl_maps_are_used_when_the_scene_names_none(tmp_path):
    Image.new("RGB", (2, 2), (255, 0, 0)).save(tmp_path / "red.png")
    (tmp_path / "m.mtl").write_text("newmtl red\nKd 1 1 1\nmap_Kd red.png\n")
    (tmp_path / "q.obj").write_text(
        "mtllib m.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "usemtl red\nf 1/1 2/2 3/3 4/4\n"
    )
    data = _scene(
        objects=[
            {
                "mesh": {"path": "q.obj"},
                "material": {"base_color": [1, 1, 1], "ambient": 1, "diffuse": 0, "specular": 0},
            }
        ],
        lights=[{"kind": "ambient", "intensity": 1.0}],
    )
    (tmp_path / "s.json").write_text(json.dumps(data))
    c = cs.render(tmp_path / "s.json", samples=1).rgb[32, 32]
    np.testing.assert_allclose(c, [1, 0, 0], atol=1e-6)


def test_missing_texture_names_scene_path_and_file(tmp_path):
    data = _scene()
    data["objects"][0]["material"]["texture"] = "gone.png"
    (tmp_path / "s.json").write_text(json.dumps(data))
    with pytest.raises(cs.CrystalStudioError) as e:
        cs.render(tmp_path / "s.json")
    msg = str(e.value)
    assert "s.json" in msg and "objects[0].material.texture" in msg and "gone.png" in msg


def test_corrupt_texture_is_an_image_error(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\nthis is not a png")
    data = _scene()
    data["objects"][0]["material"]["texture"] = "bad.png"
    (tmp_path / "s.json").write_text(json.dumps(data))
    with pytest.raises(cs.ImageError, match="bad.png"):
        cs.render(tmp_path / "s.json")


def test_invisible_objects_and_empty_scenes_render_background():
    data = _scene()
    data["objects"][0]["visible"] = False
    frame = cs.render(load_scene(data), samples=2)
    assert np.all(frame.aovs["object_id"] == -1) and np.all(frame.rgb == 0)
    frame = cs.render(load_scene(_scene(objects=[])), samples=1)
    assert np.all(frame.alpha == 0)


def test_two_objects_get_their_own_ids_and_materials():
    objs = [
        {
            "mesh": {"primitive": "uv_sphere"},
            "transform": {"translate": [-1.2, 0, 0], "scale": 0.8},
            "material": {"base_color": [1, 0, 0], "specular": 0},
        },
        {
            "mesh": {"primitive": "cube"},
            "transform": {"translate": [1.2, 0, 0], "scale": 0.5, "rotate_deg": [20, 30, 0]},
            "material": {"base_color": [0, 1, 0], "specular": 0},
        },
    ]
    frame = cs.render(load_scene(_scene(objects=objs)), width=128, height=64, samples=1)
    oid = frame.aovs["object_id"]
    assert (oid == 0).sum() > 100 and (oid == 1).sum() > 100
    assert frame.rgb[oid == 0][:, 1].max() == 0 and frame.rgb[oid == 1][:, 0].max() == 0
    # Depth at the sphere's centre pixel: 4 - 0.8 along the axis through (-1.2, 0, 0).
    ys, xs = np.nonzero(oid == 0)
    d = frame.aovs["depth"][int(ys.mean()), int(xs.mean())]
    assert 3.1 < d < 3.35 and not math.isnan(d)


def test_object_id_is_the_index_into_objects_even_with_hidden_objects():
    objs = [
        {"name": "hidden", "visible": False, "mesh": {"primitive": "cube"}},
        {
            "name": "ball",
            "mesh": {"primitive": "uv_sphere"},
            "material": {"base_color": [0, 1, 0], "specular": 0},
        },
    ]
    frame = cs.render(load_scene(_scene(objects=objs)), width=32, height=32, samples=1)
    assert set(np.unique(frame.aovs["object_id"])) == {-1, 1}
    assert frame.rgb[16, 16, 1] > 0 and frame.rgb[16, 16, 0] == 0  # ball's own material


def test_transform_beyond_float32_is_a_scene_error():
    objs = [{"mesh": {"primitive": "cube"}, "transform": {"translate": [1e39, 0, 0]}}]
    with pytest.raises(cs.SceneError, match=r"objects\[0\]\.transform"):
        cs.render(load_scene(_scene(objects=objs)), width=8, height=8)


def test_a_folder_named_like_a_preset_does_not_hide_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "crystal-sphere").mkdir()
    assert cs.load_scene("crystal-sphere").objects


@pytest.mark.parametrize("tangents", ["seed", "per_fragment", "mikktspace"])
def test_a_flat_normal_map_file_changes_nothing(tmp_path, tangents):
    Image.new("RGB", (8, 8), (128, 128, 255)).save(tmp_path / "flat.png")
    Image.new("RGB", (8, 8), (200, 90, 240)).save(tmp_path / "bumpy.png")
    data = _scene()
    data["lights"].append({"kind": "ambient", "intensity": 0.2})
    data["objects"][0]["tangents"] = tangents
    data["objects"][0]["material"].update(specular=0.5, shininess=16)
    (tmp_path / "plain.json").write_text(json.dumps(data))
    data["objects"][0]["material"]["normal_map"] = "flat.png"
    (tmp_path / "flat.json").write_text(json.dumps(data))
    data["objects"][0]["material"]["normal_map"] = "bumpy.png"
    (tmp_path / "bumpy.json").write_text(json.dumps(data))
    plain = cs.render(tmp_path / "plain.json", samples=2)
    flat = cs.render(tmp_path / "flat.json", samples=2)
    np.testing.assert_array_equal(flat.rgb, plain.rgb)
    assert not np.array_equal(cs.render(tmp_path / "bumpy.json", samples=2).rgb, plain.rgb)
