"""The crystal-studio command line: contracts of DESIGN.md, errors, exit codes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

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


# --- rendering a mesh file directly ----------------------------------------------------------

BLENDER = Path(__file__).resolve().parents[1] / "data" / "blender"

QUAD_PLY = (
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
    "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
    "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n"
)

TETRA = (((0, 0, 0), (0, 1, 0), (1, 0, 0)), ((0, 0, 0), (1, 0, 0), (0, 0, 1)),
         ((0, 0, 0), (0, 0, 1), (0, 1, 0)), ((1, 0, 0), (0, 1, 0), (0, 0, 1)))


def _ascii_stl(triangles) -> str:
    facets = []
    for tri in triangles:
        corners = "".join(f"vertex {x} {y} {z}\n" for x, y, z in tri)
        facets.append(f"facet normal 0 0 0\nouter loop\n{corners}endloop\nendfacet\n")
    return "solid t\n" + "".join(facets) + "endsolid t\n"


def _render_mesh(tmp_path, mesh, size="96x96", name="mesh.png"):
    out = tmp_path / name
    code = main(["render", str(mesh), "-o", str(out), "--size", size, "--aa", "1",
                 "--aov", "object_id", "--quiet"])
    assert code == 0
    with Image.open(out) as im:
        assert im.size == tuple(int(v) for v in size.split("x"))
    oid = np.load(tmp_path / f"{out.stem}.object_id.npy")
    assert oid.dtype == np.int32 and set(np.unique(oid)) <= {-1, 0}
    return oid


def _framed(oid, lo=0.1, hi=0.9):
    """The object covers a sensible part of the image and keeps off its border."""
    covered = (oid == 0).mean()
    assert lo < covered < hi, covered
    border = np.r_[oid[0], oid[-1], oid[:, 0], oid[:, -1]]
    assert (border == -1).all()


def test_render_an_obj_directly_frames_it(tmp_path, capsys):
    oid = _render_mesh(tmp_path, BLENDER / "multimat.obj")
    _framed(oid)
    rows, cols = np.nonzero(oid == 0)  # roughly centred
    assert abs(rows.mean() - 48) < 12 and abs(cols.mean() - 48) < 12
    assert capsys.readouterr().err == ""


def test_render_a_glb_directly_and_a_wide_size_sets_the_aspect(tmp_path):
    _framed(_render_mesh(tmp_path, BLENDER / "baked_lowpoly.glb", size="160x64"), lo=0.05)


def test_render_a_ply_stl_and_mesh_json_written_here(tmp_path):
    from crystal_studio.mesh import load_mesh
    from crystal_studio.mesh.meshjson import save_mesh_json

    ply, stl, mj = tmp_path / "quad.ply", tmp_path / "tetra.stl", tmp_path / "ball.json"
    ply.write_text(QUAD_PLY, encoding="ascii")
    stl.write_text(_ascii_stl(TETRA), encoding="ascii")
    save_mesh_json(mj, load_mesh({"primitive": "icosphere"}))
    for mesh in (ply, stl, mj):
        _framed(_render_mesh(tmp_path, mesh, size="64x64", name=f"{mesh.stem}.png"), lo=0.05)


@pytest.mark.parametrize("name", ["missing.obj", "missing.glb"])
def test_a_missing_mesh_file_is_one_line_naming_it(tmp_path, capsys, name):
    code = main(["render", str(tmp_path / name), "-o", str(tmp_path / "x.png"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code != 0 and len(err.splitlines()) == 1 and name in err
    assert err.startswith("crystal-studio: error: ")
    assert not (tmp_path / "x.png").exists()


def test_a_malformed_mesh_file_is_one_line_naming_it(tmp_path, capsys):
    bad = tmp_path / "broken.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nf 1 2 7\n", encoding="utf-8")
    assert main(["render", str(bad), "-o", str(tmp_path / "x.png"), "--quiet"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "broken.obj" in err


def test_render_help_names_mesh_files(capsys):
    with pytest.raises(SystemExit):
        main(["render", "--help"])
    out = capsys.readouterr().out
    assert ".glb" in out and "mesh" in out


def test_output_into_a_closed_pipe_is_not_a_traceback():
    import subprocess

    # `crystal-studio schema | head -1`: the reader goes away after one line.
    cli = Path(sys.executable).with_name("crystal-studio")
    proc = subprocess.Popen([str(cli), "schema"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) in (0, 141)
    assert "Traceback" not in err and "BrokenPipe" not in err
