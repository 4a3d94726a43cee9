"""Presets in parts: a preset's material, lighting or render settings on the current scene,
the material library, and what applying a preset does to the unsaved flag."""

from __future__ import annotations

import json

import numpy as np
from PySide6.QtCore import Qt

import crystal_studio as cs

from .conftest import wait_final, wait_opened

#: The user's own scene: a torus on a floor, their camera, a single lamp, small and fast.
MINE = {
    "image": {"width": 96, "height": 72, "background": {"color": [0.05, 0.05, 0.06]}},
    "camera": {"position": [0.0, 1.6, 3.2], "target": [0.0, 0.2, 0.0], "fov_y_deg": 40},
    "lights": [{"kind": "directional", "direction": [-0.5, -1, -0.4], "intensity": 1.0},
               {"kind": "ambient", "intensity": 0.2}],
    "objects": [
        {"name": "ring", "mesh": {"primitive": "torus", "segments": 48, "sides": 16},
         "transform": {"translate": [0, 0.35, 0], "rotate_deg": [60, 0, 0], "scale": 0.8},
         "material": {"base_color": [0.8, 0.05, 0.05], "specular": 0.1, "shininess": 8}},
        {"name": "floor", "mesh": {"primitive": "plane"}, "transform": {"scale": 3},
         "material": {"base_color": [0.3, 0.3, 0.3]}},
    ],
    "shading": {"shadows": False, "antialiasing": {"samples": 1}},
}


def _mine(tmp_path):
    p = tmp_path / "mine.json"
    p.write_text(json.dumps(MINE), encoding="utf-8")
    return p


def _click(qtbot, lst, item) -> None:
    lst.scrollToItem(item)
    qtbot.mouseClick(lst.viewport(), Qt.MouseButton.LeftButton,
                     pos=lst.visualItemRect(item).center())


def _menu_action(menu, text: str):
    return next(a for a in menu.actions() if a.text() == text)


def test_apply_material_only_keeps_the_mesh_and_the_render_changes(qtbot, studio, tmp_path):
    w = studio(_mine(tmp_path))
    before = w.doc.scene
    old = wait_final(qtbot, w)
    old_rgb, old_ids = old.rgb.copy(), np.array(old.aovs["object_id"])
    dock = w.presets_dock
    mode = dock.apply_mode
    mode.setCurrentIndex(mode.findText("Material → selected object"))
    _click(qtbot, dock.list, dock.items["bundled:marble-teapot"])
    wait_opened(qtbot, w)

    marble = cs.load_scene("marble-teapot").objects[0].material
    ring = w.doc.scene.objects[0]
    assert ring.material == marble
    assert ring.mesh == before.objects[0].mesh and ring.transform == before.objects[0].transform
    assert w.doc.scene.objects[1] == before.objects[1]
    assert w.doc.scene.camera == before.camera and w.doc.scene.lights == before.lights
    assert w.doc.undo_stack.undoText() == "Apply marble-teapot material to ring"
    assert w.doc.model.dirty and w.isWindowModified()

    qtbot.waitUntil(lambda: w.worker.generation > old.generation, timeout=5000)
    new = wait_final(qtbot, w)
    # Same mesh, same camera: the same silhouette, with other colours on the ring.
    assert np.array_equal(np.array(new.aovs["object_id"]), old_ids)
    on_ring = old_ids == 0
    assert on_ring.sum() > 200
    assert np.abs(new.rgb[on_ring] - old_rgb[on_ring]).mean() > 0.05
    # The marble is grey-white where the old material was red.
    assert new.rgb[on_ring][:, 1].mean() > 2 * old_rgb[on_ring][:, 1].mean()

    w.undo_action.trigger()
    assert w.doc.scene == before


def test_the_context_menu_applies_lighting_render_settings_or_the_whole_scene(
        qtbot, studio, tmp_path):
    w = studio(_mine(tmp_path))
    before = w.doc.scene
    dock = w.presets_dock
    item = dock.items["bundled:teapot-lamp"]
    menu = dock.preset_menu(item)
    assert [a.text() for a in menu.actions()] == [
        "Apply material to ring", "Apply material to all objects",
        "Apply lighting + environment", "Apply render settings", "Apply whole scene"]

    _menu_action(menu, "Apply lighting + environment").trigger()
    wait_opened(qtbot, w)
    lamp = cs.load_scene("teapot-lamp")
    assert w.doc.scene.lights == lamp.lights
    assert w.doc.scene.image.background == lamp.image.background
    assert w.doc.scene.objects == before.objects and w.doc.scene.camera == before.camera
    assert w.doc.undo_stack.undoText() == "Apply teapot-lamp lighting + environment"

    _menu_action(dock.preset_menu(dock.items["bundled:toon-teapot"]),
                 "Apply render settings").trigger()
    wait_opened(qtbot, w)
    assert w.doc.scene.shading == cs.load_scene("toon-teapot").shading
    assert w.doc.scene.lights == lamp.lights  # the lighting step stays
    assert (w.doc.scene.image.width, w.doc.scene.image.height) == (96, 72)
    assert w.doc.undo_stack.undoText() == "Apply toon-teapot render settings"

    _menu_action(dock.preset_menu(item), "Apply material to all objects").trigger()
    wait_opened(qtbot, w)
    assert [o.material for o in w.doc.scene.objects] == [lamp.objects[0].material] * 2
    assert w.doc.undo_stack.undoText() == "Apply teapot-lamp material to all objects"

    for _ in range(3):
        w.undo_action.trigger()
    assert w.doc.scene == before
    assert w.doc.model.path == _mine(tmp_path)  # Save still writes the user's file


def test_clicking_a_library_material_applies_it_to_the_selected_object(qtbot, studio,
                                                                        tmp_path):
    w = studio(_mine(tmp_path))
    before = w.doc.scene
    dock = w.presets_dock
    w.selection.set(1)  # the floor
    dock.tabs.setCurrentIndex(1)  # Materials: listed and rendered in the background
    assert "floor" in dock.target_label.text()
    qtbot.waitUntil(lambda: "bundled:grass#1" in dock.materials, timeout=30000)
    boulder = dock.materials["bundled:grass#1"]
    assert boulder.text().replace("\u200b", "") == "grass · boulder"
    _click(qtbot, dock.library, boulder)
    wait_opened(qtbot, w)
    grass = cs.load_scene("grass")
    assert w.doc.scene.objects[1].material == grass.objects[1].material
    assert w.doc.scene.objects[1].mesh == before.objects[1].mesh
    assert w.doc.scene.objects[0] == before.objects[0]
    assert w.doc.undo_stack.undoText() == "Apply grass (boulder) material to floor"
    # Every material got its sphere, rendered off the GUI thread; each looks different.
    qtbot.waitUntil(dock.library_thread.isFinished, timeout=180000)
    icons = [dock.library.item(i).icon().pixmap(96, 96).toImage()
             for i in range(dock.library.count())]
    placeholder = dock._placeholder().pixmap(96, 96).toImage()
    assert len(icons) >= len(cs.presets.list_presets())
    assert all(icon != placeholder for icon in icons)
    w.doc.undo_stack.undo()
    assert w.doc.scene == before


def test_a_whole_preset_on_a_fresh_untitled_window_leaves_it_clean(qtbot, studio):
    w = studio()  # the default preset, no file, nothing edited
    start = w.doc.scene
    w.apply_preset("bundled:marble-teapot", cs.presets.preset_path("marble-teapot"))
    wait_opened(qtbot, w)
    assert w.doc.scene == cs.load_scene("marble-teapot")
    assert not w.doc.model.dirty and not w.isWindowModified()
    assert "marble-teapot" in w.windowTitle()
    assert w.doc.undo_stack.undoText() == "Apply preset marble-teapot"
    w.apply_preset("bundled:grass", cs.presets.preset_path("grass"))  # browsing presets
    wait_opened(qtbot, w)
    assert not w.doc.model.dirty
    w.doc.undo_stack.undo()
    w.doc.undo_stack.undo()
    assert w.doc.scene == start  # undo is still there

    # After an edit the document holds the user's work: a preset is an unsaved change.
    w.doc.undo_stack.redo()
    assert w.doc.set("objects[0].material.shininess", 77.0)
    w.apply_preset("bundled:grass", cs.presets.preset_path("grass"))
    wait_opened(qtbot, w)
    assert w.doc.scene == cs.load_scene("grass")
    assert w.doc.model.dirty and w.isWindowModified()
    w.doc.undo_stack.undo()
    assert w.doc.scene.objects[0].material.shininess == 77.0


def test_a_part_of_a_preset_is_always_an_edit(qtbot, studio):
    w = studio()
    assert not w.doc.model.dirty
    w.apply_preset_part("bundled:toon-teapot", cs.presets.preset_path("toon-teapot"), "render")
    wait_opened(qtbot, w)
    assert w.doc.scene.shading.toon
    assert w.doc.model.dirty
