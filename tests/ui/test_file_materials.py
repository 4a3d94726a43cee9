"""The Material dock edits a mesh file's own materials (Blender's multi-material OBJ)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from crystal_studio.presets import preset_path

from .conftest import wait_final

BLENDER = Path(__file__).resolve().parents[1] / "data" / "blender"


@pytest.fixture
def multimat_scene(tmp_path):
    data = json.loads(preset_path("crystal-sphere").read_text(encoding="utf-8"))
    data["image"]["width"], data["image"]["height"] = 96, 72
    data["shading"]["antialiasing"]["samples"] = 1
    obj = data["objects"][0]
    obj["mesh"] = {"path": str(BLENDER / "multimat.obj")}
    obj.pop("material", None)  # the file's own materials
    p = tmp_path / "multimat.json"
    p.write_text(json.dumps(data), encoding="utf-8")
    return p


def _editor(w, suffix):
    return next(e for e in w.material_dock.form.editors if e.path.endswith(suffix))


def test_the_picker_edits_one_file_material_as_a_patch(qtbot, studio, multimat_scene):
    w = studio(multimat_scene)
    wait_final(qtbot, w)  # the worker has loaded the mesh: its materials are known
    dock = w.material_dock
    qtbot.waitUntil(lambda: dock.picker is not None, timeout=5000)
    names = [dock.picker.itemData(k) for k in range(dock.picker.count())]
    assert names == ["", "Red", "GreenChecker", "BlueGlassBumps"]
    assert dock.picker.currentData() == "Red"  # the file's first, not "whole object"
    assert dock.form is not None
    # The form shows the file's values: Kd 0.8 0 0, Ns 640, Ks 0.9.
    assert _editor(w, ".shininess").spin.value() == pytest.approx(640)
    assert dock.view.get(_editor(w, ".base_color").path) == pytest.approx([0.8, 0, 0])
    count = w.doc.undo_stack.count()
    _editor(w, ".shininess").spin.setValue(100.0)
    obj = w.doc.scene.objects[0]
    assert obj.material is None
    assert obj.material_patch("Red") == {"shininess": 100.0}  # only what changed
    assert w.doc.undo_stack.count() == count + 1
    # Another file material: its own values; the first keeps its patch.
    dock.picker.setCurrentIndex(dock.picker.findData("BlueGlassBumps"))
    assert dock.view.get(_editor(w, ".base_color").path) == pytest.approx([0, 0, 0.8])
    assert _editor(w, ".shininess").spin.value() == pytest.approx(40, abs=1e-3)
    w.undo_action.trigger()
    assert w.doc.scene.objects[0].materials == {}


def test_editing_the_whole_object_replaces_the_file_materials_and_undoes(qtbot, studio,
                                                                          multimat_scene):
    w = studio(multimat_scene)
    wait_final(qtbot, w)
    dock = w.material_dock
    qtbot.waitUntil(lambda: dock.picker is not None, timeout=5000)
    dock.picker.setCurrentIndex(dock.picker.findData(""))
    assert w.doc.scene.objects[0].material is None  # picking edits nothing
    assert not w.doc.model.dirty
    _editor(w, ".shininess").spin.setValue(77.0)
    mat = w.doc.scene.objects[0].material
    assert mat is not None and mat.shininess == 77.0 and mat.base_color == (0.8, 0.8, 0.8)
    w.undo_action.trigger()
    assert w.doc.scene.objects[0].material is None


def test_a_primitive_without_a_material_edits_the_default_one(qtbot, studio, small_scene,
                                                              tmp_path):
    data = json.loads(small_scene().read_text(encoding="utf-8"))
    data["objects"][0].pop("material")
    p = tmp_path / "plain.json"
    p.write_text(json.dumps(data), encoding="utf-8")
    w = studio(p)
    assert w.material_dock.picker is None  # a primitive has no file materials
    assert _editor(w, ".shininess").spin.value() == pytest.approx(32)
    _editor(w, ".shininess").spin.setValue(50.0)
    assert w.doc.scene.objects[0].material.shininess == 50.0


def test_the_shading_dock_edits_the_picked_file_material(qtbot, studio, multimat_scene):
    w = studio(multimat_scene)
    wait_final(qtbot, w)
    qtbot.waitUntil(lambda: w.material_dock.picker is not None, timeout=5000)
    w.material_dock.picker.setCurrentIndex(w.material_dock.picker.findData("GreenChecker"))
    group = w.shading_dock.groups["crystal"]
    paths = {e.path for e in group.editors}
    assert 'objects[0].materials["GreenChecker"].crystal.enabled' in paths
    enabled = next(e for e in group.editors if e.path.endswith("crystal.enabled"))
    enabled.commit(True)
    obj = w.doc.scene.objects[0]
    assert obj.material is None
    assert obj.material_patch("GreenChecker") == {"crystal": {"enabled": True}}


def test_the_dock_lists_the_file_maps_and_whether_they_were_found(qtbot, studio, tmp_path):
    import shutil

    from PySide6.QtWidgets import QLabel

    for name in ("multimat.obj", "multimat.mtl", "bumps_normal.png"):
        shutil.copy(BLENDER / name, tmp_path / name)  # checker.png missing
    data = json.loads(preset_path("crystal-sphere").read_text(encoding="utf-8"))
    data["image"]["width"], data["image"]["height"] = 64, 48
    data["objects"][0]["mesh"] = {"path": str(tmp_path / "multimat.obj")}
    data["objects"][0].pop("material")
    (tmp_path / "s.json").write_text(json.dumps(data), encoding="utf-8")
    w = studio(tmp_path / "s.json")
    wait_final(qtbot, w)
    dock = w.material_dock
    qtbot.waitUntil(lambda: dock.picker is not None, timeout=5000)
    dock.picker.setCurrentIndex(dock.picker.findData("GreenChecker"))
    text = dock.findChild(QLabel, "fileMaps").text()
    assert text == "From the file: colour: checker.png — not found, not used"
    dock.picker.setCurrentIndex(dock.picker.findData("BlueGlassBumps"))
    assert dock.findChild(QLabel, "fileMaps").text() == "From the file: normal: bumps_normal.png"


@pytest.mark.parametrize("name", ["pipe.json", "pipe.obj", "pipe.glb"])
def test_opening_a_named_pipe_is_refused_at_once_and_keeps_the_scene(qtbot, studio,
                                                                     small_scene, tmp_path,
                                                                     name):
    import os
    import time

    w = studio(small_scene())
    before = w.doc.scene
    fifo = tmp_path / name
    os.mkfifo(fifo)
    t0 = time.monotonic()
    assert not w.load_path(fifo)  # would block for ever if the file were opened
    assert time.monotonic() - t0 < 10
    assert "named pipe (FIFO)" in w.last_error and str(fifo) in w.last_error
    assert w.doc.scene == before


def test_the_picker_appears_once_the_mesh_is_loaded_later(qtbot, tmp_path):
    import shutil

    from PySide6.QtCore import QTimer

    import crystal_studio as cs
    from crystal_studio.mesh import clear_mesh_cache, load_mesh
    from ui.docks.material import MaterialDock
    from ui.docks.object import ObjectSelection
    from ui.document import QtDocument

    clear_mesh_cache()
    for name in ("multimat.obj", "multimat.mtl", "checker.png", "bumps_normal.png"):
        shutil.copy(BLENDER / name, tmp_path / name)
    spec = {"path": str(tmp_path / "multimat.obj")}
    doc = QtDocument(cs.load_scene({"objects": [{"name": "m", "mesh": spec}]}))
    dock = MaterialDock(doc, ObjectSelection())
    qtbot.addWidget(dock)
    assert dock.picker is None  # not loaded: "Reading the mesh's materials…"
    # As the render worker would, a second later (several polls of the dock).
    QTimer.singleShot(1000, lambda: load_mesh(spec, doc.scene.base_dir))
    qtbot.waitUntil(lambda: dock.picker is not None, timeout=10000)
    assert dock.picker.currentData() == "Red"
