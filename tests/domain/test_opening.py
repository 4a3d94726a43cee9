"""Opening paths as the studio does (Qt-free): scene files, meshes, presets, images."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import crystal_studio as cs
from crystal_studio.errors import CrystalStudioError, ImageError
from crystal_studio.mesh.meshjson import read_mesh_json
from crystal_studio.opening import (
    check_openable,
    document_name,
    export_object_mesh,
    is_image_path,
    open_path,
    texture_edit,
)

DATA = Path(__file__).resolve().parents[1] / "data" / "blender"


def _scene_file(tmp_path, **edit) -> Path:
    data = {"image": {"width": 32, "height": 24},
            "objects": [{"name": "ball", "mesh": {"primitive": "icosphere", "subdivisions": 1},
                         **edit}]}
    p = tmp_path / "my scene.json"
    p.write_text(json.dumps(data), encoding="utf-8")
    return p


def test_a_scene_file_opens_under_its_own_path(tmp_path):
    p = _scene_file(tmp_path)
    opened = open_path(p)
    assert opened.kind == "scene" and opened.path == p and opened.name == "my scene.json"
    assert opened.scene.objects[0].name == "ball"


def test_a_mesh_opens_untitled_named_after_the_mesh_keeping_the_base_lights(tmp_path):
    base = cs.load_scene("teapot-lamp")
    opened = open_path(DATA / "multimat.obj", base)
    assert opened.kind == "mesh" and opened.path is None  # Save never overwrites the old file
    assert opened.name == "multimat.obj"
    assert opened.scene.lights == base.lights
    assert opened.scene.objects[0].mesh.path == str((DATA / "multimat.obj").resolve())


def test_a_preset_name_opens_untitled():
    opened = open_path("marble-teapot", check=False)
    assert opened.kind == "preset" and opened.path is None and opened.name == "marble-teapot"


def test_a_missing_texture_is_reported_when_checked(tmp_path):
    p = _scene_file(tmp_path, material={"texture": "nowhere.png"})
    with pytest.raises(CrystalStudioError) as err:
        open_path(p)
    assert "nowhere.png" in str(err.value) and "objects[0].material.texture" in str(err.value)
    assert open_path(p, check=False).kind == "scene"  # unchecked: the render will say it


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX FIFOs")
def test_check_openable_refuses_pipes_and_folders_but_not_preset_names(tmp_path):
    fifo = tmp_path / "scene.json"
    os.mkfifo(fifo)
    with pytest.raises(CrystalStudioError, match="named pipe"):
        check_openable(fifo)
    with pytest.raises(CrystalStudioError, match=str(tmp_path)):
        check_openable(tmp_path)
    with pytest.raises(CrystalStudioError, match="no such file"):
        check_openable(tmp_path / "gone.obj")
    check_openable("crystal-sphere")  # a preset name: looked up by open_path
    check_openable(_scene_file(tmp_path))


def test_texture_edit_decodes_first(tmp_path):
    scene = cs.load_scene("crystal-sphere")
    good = tmp_path / "red.png"
    Image.fromarray(np.full((4, 4, 3), (200, 0, 0), np.uint8)).save(good)
    assert is_image_path(good) and not is_image_path(tmp_path / "x.obj")
    assert texture_edit(scene, 0, good) == ("objects[0].material.texture", str(good.resolve()))
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    with pytest.raises(ImageError, match="bad.png"):
        texture_edit(scene, 0, bad)
    with pytest.raises(CrystalStudioError, match="no object"):
        texture_edit(scene, 3, good)


def test_export_object_mesh_round_trips_with_frames(tmp_path):
    scene = cs.load_scene("crystal-sphere")
    out = tmp_path / "ball.json"
    msg = export_object_mesh(scene, 0, out, "mikktspace")
    assert str(out) in msg and "tangents mikktspace" in msg
    mesh = read_mesh_json(out)
    assert mesh.has_tangents and mesh.triangle_count > 0
    n = int(msg.split("(")[1].split()[0])
    assert n == mesh.vertex_count
    with pytest.raises(CrystalStudioError, match="folder does not exist"):
        export_object_mesh(scene, 0, tmp_path / "no" / "ball.json")
    with pytest.raises(CrystalStudioError, match="no stored tangent frames"):
        export_object_mesh(scene, 0, out, "file")
    with pytest.raises(CrystalStudioError, match="no object"):
        export_object_mesh(scene, 5, out)


def test_document_name():
    scene = cs.load_scene("crystal-sphere")
    assert document_name(None, scene) == "crystal-sphere"
    assert document_name(Path("/a/b/c.json"), scene) == "c.json"
