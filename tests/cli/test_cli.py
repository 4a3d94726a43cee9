"""The crystal-studio command line: contracts of DESIGN.md, errors, exit codes."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from crystal_studio.cli import main

SPHERE_SCENE = {
    "schema_version": 1,
    "image": {"width": 64, "height": 48, "background": {"color": [0.0, 0.0, 0.0]}},
    "camera": {"position": [0, 0, 4], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40},
    "lights": [{"kind": "ambient", "color": [1, 1, 1], "intensity": 1.0}],
    "objects": [
        {
            "name": "ball",
            "mesh": {"primitive": "uv_sphere"},
            "material": {
                "base_color": [0.5, 0.5, 0.5],
                "ambient": 1.0,
                "diffuse": 0.0,
                "specular": 0.0,
            },
        }
    ],
}


def write_scene(tmp_path, data=SPHERE_SCENE, name="scene.json"):
    p = tmp_path / name
    p.write_text(json.dumps(data))
    return p


def test_render_preset_with_every_aov(tmp_path, capsys):
    out = tmp_path / "cs.png"
    args = ["render", "crystal-sphere", "-o", str(out), "--size", "64x48", "--aa", "2", "--quiet"]
    for a in ("depth", "normal", "shadow", "object_id"):
        args += ["--aov", a]
    assert main(args) == 0
    with Image.open(out) as im:
        assert im.size == (64, 48) and im.mode == "RGB"
    depth = np.load(tmp_path / "cs.depth.npy")
    normal = np.load(tmp_path / "cs.normal.npy")
    shadow = np.load(tmp_path / "cs.shadow.npy")
    oid = np.load(tmp_path / "cs.object_id.npy")
    assert depth.shape == (48, 64) and depth.dtype == np.float32
    assert normal.shape == (48, 64, 3) and normal.dtype == np.float32
    assert shadow.dtype == np.float32 and oid.dtype == np.int32
    bg = oid == -1
    assert bg.any() and (~bg).any()
    assert np.all(np.isinf(depth[bg])) and np.all(depth[~bg] > 0)
    assert np.all(normal[bg] == 0) and np.allclose(
        np.linalg.norm(normal[~bg], axis=-1), 1, atol=1e-4
    )
    assert np.all(np.isnan(shadow[bg])) and np.all((shadow[~bg] >= 0) & (shadow[~bg] <= 1))
    assert capsys.readouterr().err == ""


def test_png_is_srgb_encoded(tmp_path):
    scene = write_scene(tmp_path)
    out = tmp_path / "grey.png"
    assert main(["render", str(scene), "-o", str(out), "--quiet"]) == 0
    px = np.asarray(Image.open(out))
    assert tuple(px[24, 32]) == (188, 188, 188)  # linear 0.5 → sRGB 188
    assert tuple(px[0, 0]) == (0, 0, 0)


def test_scene_relative_mesh_path_and_progress_on_stderr(tmp_path, capsys):
    (tmp_path / "tri.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n")
    data = json.loads(json.dumps(SPHERE_SCENE))
    data["objects"][0]["mesh"] = {"path": "tri.obj"}
    scene = write_scene(tmp_path, data)
    out = tmp_path / "tri.png"
    assert main(["render", str(scene), "-o", str(out), "--aa", "3"]) == 0
    err = capsys.readouterr().err
    assert "samples 3/3" in err and "wrote" in err


def test_presets_and_schema(capsys):
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    assert "crystal-sphere" in out and "(default)" in out
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    props = schema["properties"]
    for key in ("schema_version", "image", "camera", "lights", "objects", "shading"):
        assert key in props


def test_mesh_inspect_text_and_json(tmp_path, capsys):
    obj = tmp_path / "quad.obj"
    obj.write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "f 1/1 2/2 3/3 4/4\nf 1/1 2/2 5/1\n"
    )
    assert main(["mesh", "inspect", str(obj), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["triangle_count"] == 3 and stats["has_uvs"] is True
    assert stats["has_normals"] is False and stats["degenerate_triangles"] == 1
    assert main(["mesh", "inspect", str(obj)]) == 0
    text = capsys.readouterr().out
    assert "triangles" in text and "3" in text


def test_no_command_or_a_path_opens_the_studio(monkeypatch):
    import sys
    import types

    calls = []
    fake = types.ModuleType("ui.app")
    fake.run = lambda path=None: calls.append(path) or 0
    monkeypatch.setitem(sys.modules, "ui.app", fake)
    assert main([]) == 0
    assert main(["scene.json"]) == 0
    assert main(["open", "head.obj"]) == 0
    assert calls == [None, "scene.json", "head.obj"]


def test_open_without_qt_is_one_line_and_exit_1(monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "ui.app", None)  # import fails like a missing PySide6
    assert main(["open"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "crystal-studio render" in err


@pytest.mark.parametrize(
    "content, expect",
    [
        (
            '{"objects": [{"transform": {"rotate_deg": [0, "x", 0]}}]}',
            "objects[0].transform.rotate_deg",
        ),
        ('{"camera": {"fov_y_deg": 500}}', "camera.fov_y_deg"),
        ('{"lights": [{"kind": "laser"}]}', "lights[0]"),
        ('{"objects": [ }', "line 1"),
        ('{"schema_version": 9}', "schema_version"),
        ('{"objects": [{"mesh": {"path": "missing.obj"}}]}', "objects[0].mesh"),
        ('{"objects": [{"material": {"texture": "nope.png"}}]}', "objects[0].material.texture"),
    ],
)
def test_bad_scene_is_one_line_and_exit_1(tmp_path, capsys, content, expect):
    scene = tmp_path / "bad.json"
    scene.write_text(content)
    code = main(["render", str(scene), "-o", str(tmp_path / "x.png"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 1
    assert len(err.splitlines()) == 1 and err.startswith("crystal-studio: error: ")
    assert expect in err and "bad.json" in err
    assert not (tmp_path / "x.png").exists()


def test_malformed_obj_reports_file_and_line(tmp_path, capsys):
    obj = tmp_path / "broken.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 abc\nf 1 2 3\n")
    assert main(["mesh", "inspect", str(obj)]) == 1
    err = capsys.readouterr().err
    assert "broken.obj" in err and "line 3" in err and len(err.strip().splitlines()) == 1


def test_unknown_preset_and_missing_output_folder(tmp_path, capsys):
    assert main(["render", "no-such-look", "-o", str(tmp_path / "a.png")]) == 1
    assert "crystal-sphere" in capsys.readouterr().err  # lists the known presets
    assert main(["render", "crystal-sphere", "-o", str(tmp_path / "nope" / "a.png")]) == 1
    assert "does not exist" in capsys.readouterr().err
    assert main(["render", "crystal-sphere", "-o", str(tmp_path / "a.bmp")]) == 1


def test_usage_errors_exit_2_as_a_process(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "crystal_studio.cli",
            "render",
            "crystal-sphere",
            "-o",
            str(tmp_path / "a.png"),
            "--size",
            "big",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "WxH" in r.stderr
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "crystal_studio.cli",
            "render",
            "nope.json",
            "-o",
            str(tmp_path / "a.png"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1
