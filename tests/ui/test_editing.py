"""Safe editing: the wheel edits only a focused field, Ctrl+Z undoes the document from a
focused field, undo labels read like the docks, reset to default, no control in two
docks, and the Material dock's header names the selected object."""

from __future__ import annotations

import pytest
from PySide6.QtCore import QPoint, QPointF, Qt, QTimer
from PySide6.QtGui import QContextMenuEvent, QWheelEvent
from PySide6.QtWidgets import QApplication, QMenu

from crystal_studio.presets import preset_path
from crystal_studio.scene import load_scene


def _wheel(widget, dy: int = -120) -> None:
    """One wheel tick over the middle of ``widget`` (-120: towards the user, scrolls down)."""
    centre = QPointF(widget.rect().center())
    glob = QPointF(widget.mapToGlobal(widget.rect().center()))
    event = QWheelEvent(centre, glob, QPoint(0, 0), QPoint(0, dy), Qt.MouseButton.NoButton,
                        Qt.KeyboardModifier.NoModifier, Qt.ScrollPhase.NoScrollPhase, False)
    QApplication.sendEvent(widget, event)


def _editor(dock_form, suffix):
    return next(e for e in dock_form.all_editors() if e.path.endswith(suffix))


def _activate(qtbot, w) -> None:
    """Make ``w`` the active window (keyboard focus needs one)."""
    w.activateWindow()
    w.raise_()
    qtbot.waitUntil(lambda: QApplication.activeWindow() is w, timeout=5000)


def _unfocus(qtbot, w) -> None:
    _activate(qtbot, w)
    focus = QApplication.focusWidget()
    if focus is not None:
        focus.clearFocus()
    assert QApplication.focusWidget() is None


def _focus(qtbot, widget) -> None:
    widget.setFocus(Qt.FocusReason.MouseFocusReason)
    qtbot.waitUntil(widget.hasFocus, timeout=5000)


def _values_widgets(w):
    """(name, widget, read) for a spin box, slider, combo, colour and vector component,
    a light's field and a primitive's parameter, across the docks."""
    mat = w.material_dock.form
    shin = _editor(mat, ".shininess")
    conv = _editor(mat, ".normal_map_convention")
    colour = _editor(mat, ".base_color")
    res = next(e for e in w.shading_dock.groups["shadows"].editors
               if e.path == "shading.shadow_map.resolution")
    rot = next(p for p in w.object_dock.findChildren(type(shin))
               if p.path == "objects[0].transform.rotate_deg[1]")
    segments = w.object_dock.params["segments"].editor
    from PySide6.QtWidgets import QAbstractSpinBox

    light_spin = next(s for s in w.lights_dock.findChildren(QAbstractSpinBox)
                      if s.isVisibleTo(w.lights_dock))
    return [
        ("shininess spin", shin.spin, shin.spin.value),
        ("shininess slider", shin.slider, shin.slider.value),
        ("shadow map resolution", res.spin, res.spin.value),
        ("normal map convention", conv.combo, conv.combo.currentIndex),
        ("base colour red", colour.spins[0], colour.spins[0].value),
        ("rotate Y slider", rot.slider, rot.slider.value),
        ("segments", segments, segments.value),
        ("a light's spin box", light_spin, light_spin.value),
    ]


def test_the_wheel_over_an_unfocused_field_changes_nothing_and_scrolls_the_dock(
        qtbot, studio, small_scene):
    w = studio(small_scene(), size=(1200, 700))
    _unfocus(qtbot, w)
    scene, count = w.doc.scene, w.doc.undo_stack.count()
    for name, widget, read in _values_widgets(w):
        assert widget.focusPolicy() != Qt.FocusPolicy.WheelFocus, name
        before = read()
        for _ in range(3):
            _wheel(widget)
            if getattr(widget, "lineEdit", lambda: None)() is not None:
                _wheel(widget.lineEdit())  # where a real wheel event lands first
        assert read() == before, f"the wheel changed the unfocused {name}"
    assert w.doc.scene is scene and w.doc.undo_stack.count() == count
    # ... and the dock under the cursor scrolls instead
    w.shading_dock.show()
    w.shading_dock.raise_()
    bar = w.shading_dock.scroll.verticalScrollBar()
    res = next(e for e in w.shading_dock.groups["shadows"].editors
               if e.path == "shading.shadow_map.resolution")
    qtbot.waitUntil(lambda: bar.maximum() > 0, timeout=5000)
    bar.setValue(0)
    _wheel(res.spin)
    assert bar.value() > 0
    assert w.doc.scene is scene


def test_the_wheel_over_a_focused_field_edits_it_in_one_undo_step(qtbot, studio, small_scene):
    w = studio(small_scene())
    _activate(qtbot, w)
    w.doc.set("objects[0].material.shininess", 40.0)
    for name, widget, read in _values_widgets(w):
        before, scene, count = read(), w.doc.scene, w.doc.undo_stack.count()
        _focus(qtbot, widget)
        _wheel(widget, dy=120 if "convention" not in name else -120)
        assert read() != before, f"the wheel did not change the focused {name}"
        assert w.doc.scene is not scene, name
        # one step (a spin box and its slider are one field: their ticks may merge)
        assert count <= w.doc.undo_stack.count() <= count + 1, name
    # the ticks of one wheel turn are one undo step: first old, last new value
    shin = _editor(w.material_dock.form, ".shininess")
    w.doc.set("objects[0].material.shininess", 40.0)
    count = w.doc.undo_stack.count()
    _focus(qtbot, shin.spin)
    for _ in range(5):
        _wheel(shin.spin)
        qtbot.wait(20)
    assert w.doc.scene.objects[0].material.shininess == 35.0
    assert w.doc.undo_stack.count() == count + 1
    assert w.doc.undo_stack.undoText() == "Shininess 40 → 35"


def _key(qtbot, key, mods=Qt.KeyboardModifier.ControlModifier) -> None:
    qtbot.keyClick(QApplication.focusWidget(), key, mods)


def test_ctrl_z_in_a_focused_field_undoes_the_document(qtbot, studio, small_scene):
    w = studio(small_scene())
    _activate(qtbot, w)
    w.doc.set("objects[0].material.shininess", 40.0)
    shin = _editor(w.material_dock.form, ".shininess")
    _focus(qtbot, shin.spin)
    shin.spin.selectAll()
    qtbot.keyClicks(shin.spin.lineEdit(), "35")
    qtbot.keyClick(shin.spin.lineEdit(), Qt.Key.Key_Return)
    assert w.doc.scene.objects[0].material.shininess == 35.0
    assert w.doc.undo_stack.undoText() == "Shininess 40 → 35"
    assert shin.spin.hasFocus()  # focus stays in the field
    _key(qtbot, Qt.Key.Key_Z)
    assert w.doc.scene.objects[0].material.shininess == 40.0
    assert shin.spin.value() == pytest.approx(40.0)
    _key(qtbot, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier
         | Qt.KeyboardModifier.ShiftModifier)
    assert w.doc.scene.objects[0].material.shininess == 35.0
    _key(qtbot, Qt.Key.Key_Z)
    _key(qtbot, Qt.Key.Key_Y)
    assert w.doc.scene.objects[0].material.shininess == 35.0
    assert shin.spin.hasFocus()

    # typing not yet committed: Ctrl+Z takes the typing back, the document stays
    index = w.doc.undo_stack.index()
    shin.spin.selectAll()
    qtbot.keyClicks(shin.spin.lineEdit(), "77")
    _key(qtbot, Qt.Key.Key_Z)
    assert w.doc.undo_stack.index() == index
    assert w.doc.scene.objects[0].material.shininess == 35.0
    assert "77" not in shin.spin.text()

    # a text field (the object's name) after Enter
    from ui.fields import StrEditor

    name = next(e for e in w.object_dock.findChildren(StrEditor)
                if e.path == "objects[0].name")
    _focus(qtbot, name.edit)
    name.edit.selectAll()
    qtbot.keyClicks(name.edit, "gem")
    qtbot.keyClick(name.edit, Qt.Key.Key_Return)
    assert w.doc.scene.objects[0].name == "gem"
    assert w.doc.undo_stack.undoText() == "Name crystal → gem"
    _key(qtbot, Qt.Key.Key_Z)
    assert w.doc.scene.objects[0].name == "crystal"


def test_undo_labels_read_like_the_docks(qtbot, studio, small_scene):
    w = studio(small_scene())
    stack = w.doc.undo_stack
    mat = w.material_dock.form
    w.doc.set("objects[0].material.shininess", 40.0)
    assert stack.undoText() == "Shininess 400 → 40"
    # a slider drag is one step: the first old value, the last new one
    shin = _editor(mat, ".shininess")
    count = stack.count()
    shin.slider.setSliderDown(True)
    for v in (shin.slider.value() + 5, shin.slider.value() + 20, shin.slider.value() + 40):
        shin.slider.setValue(v)
    shin.slider.setSliderDown(False)
    last = w.doc.scene.objects[0].material.shininess
    assert stack.count() == count + 1
    assert stack.undoText() == f"Shininess 40 → {last:g}"
    # a colour from the dialog (shown as the swatch's sRGB)
    _editor(mat, ".base_color").commit([1.0, 1.0, 1.0])
    assert stack.undoText().startswith("Base colour #") and stack.undoText().endswith(
        "→ #ffffff")
    # a shading switch, from its group
    w.shading_dock.groups["shadows"].setChecked(not w.doc.scene.shading.shadows)
    assert stack.undoText() in ("Shadows on → off", "Shadows off → on")
    # a light's direction
    w.doc.set("lights[0].direction", [0.0, -1.0, 0.0])
    assert stack.undoText().startswith("Light 0 direction (") and stack.undoText().endswith(
        "→ (0, -1, 0)")
    assert "objects[" not in stack.text(0) and not stack.undoText().startswith("Set ")


def test_the_first_edit_of_an_omitted_material_is_named_by_its_field(qtbot, small_scene):
    """The edit sets the whole material (the defaults plus one change); the label names
    the field edited, from the value in effect before."""
    from ui.docks.material import MaterialView
    from ui.document import QtDocument

    doc = QtDocument(load_scene(small_scene()))
    view = MaterialView(doc, 0, "")
    doc.set("objects[0].material", None)
    view.set("objects[0].material.shininess", 50.0)
    assert doc.undo_stack.undoText() == "Shininess 32 → 50"


def _pick_from_menu(object_name: str, picked: list) -> None:
    menu = QApplication.activePopupWidget()
    if not isinstance(menu, QMenu):
        QTimer.singleShot(50, lambda: _pick_from_menu(object_name, picked))
        return
    act = next((a for a in menu.actions() if a.objectName() == object_name), None)
    picked.append((act.text(), act.isEnabled()) if act is not None else None)
    if act is not None and act.isEnabled():
        act.trigger()
    menu.close()


def test_reset_to_default_from_the_field_or_its_label(qtbot, studio, small_scene):
    w = studio(small_scene())
    mat = w.material_dock.form
    shin = _editor(mat, ".shininess")
    w.doc.set("objects[0].material.shininess", 40.0)
    count = w.doc.undo_stack.count()
    # right-click the row's label: a real context-menu event through the guard
    label = mat.layout().labelForField(shin)
    assert label is not None and label.text() == "Shininess"
    picked: list = []
    QTimer.singleShot(50, lambda: _pick_from_menu("resetToDefault", picked))
    QApplication.sendEvent(label, QContextMenuEvent(QContextMenuEvent.Reason.Mouse,
                                                    label.rect().center()))
    assert picked == [("Reset to default (32)", True)]
    assert w.doc.scene.objects[0].material.shininess == 32.0
    assert shin.spin.value() == pytest.approx(32.0)
    assert w.doc.undo_stack.count() == count + 1
    assert w.doc.undo_stack.undoText() == "Shininess 40 → 32"
    # already the default: the action is there, disabled
    menu = shin.field_menu(shin.spin)
    act = next(a for a in menu.actions() if a.objectName() == "resetToDefault")
    assert not act.isEnabled()
    texts = [a.text().replace("&", "") for a in menu.actions()]
    assert "Copy" in " ".join(texts)  # the field's own actions stay, its text undo goes
    assert not any(t.startswith(("Undo", "Redo")) for t in texts)
    # over the editor itself (a spin box's line edit), a colour and a choice
    colour = _editor(mat, ".base_color")
    colour.commit([0.1, 0.2, 0.3])
    picked.clear()
    QTimer.singleShot(50, lambda: _pick_from_menu("resetToDefault", picked))
    edit = colour.spins[1]
    QApplication.sendEvent(edit, QContextMenuEvent(QContextMenuEvent.Reason.Mouse,
                                                   edit.rect().center()))
    assert picked and picked[0][0].startswith("Reset to default (#")
    assert tuple(w.doc.scene.objects[0].material.base_color) == pytest.approx((0.8, 0.8, 0.8))
    # a primitive's parameter (the Object dock), from its label
    seg = w.object_dock.params["segments"]
    assert w.doc.get("objects[0].mesh")["segments"] == 32
    picked.clear()
    QTimer.singleShot(50, lambda: _pick_from_menu("resetToDefault", picked))
    seg_label = seg.parentWidget().layout().labelForField(seg)
    QApplication.sendEvent(seg_label, QContextMenuEvent(QContextMenuEvent.Reason.Mouse,
                                                        seg_label.rect().center()))
    assert picked == [("Reset to default (64)", True)]
    assert w.doc.get("objects[0].mesh")["segments"] == 64
    assert w.doc.undo_stack.undoText() == "Mesh segments 32 → 64"
    conv = _editor(mat, ".normal_map_convention")
    conv.combo.setCurrentIndex(conv.combo.findData("directx"))
    conv.field_menu(conv.combo).actions()[0].trigger()
    assert w.doc.scene.objects[0].material.normal_map_convention == "opengl"


def _live_paths(dock) -> set[str]:
    from ui.fields import FieldEditor

    return {e.path for e in dock.findChildren(FieldEditor) if not e.retired}


def test_no_field_is_in_two_docks_and_the_map_links_lead_to_the_material_dock(
        qtbot, studio, small_scene):
    w = studio(small_scene())
    docks = [w.object_dock, w.camera_dock, w.lights_dock, w.material_dock, w.shading_dock]
    seen: dict[str, str] = {}
    for d in docks:
        for p in _live_paths(d):
            assert p not in seen, f"{p} is in the {seen[p]} and the {d.objectName()} dock"
            seen[p] = d.objectName()
    m = "objects[0].material"
    for slot in ("texture", "normal_map", "specular_map"):
        assert seen.get(f"{m}.{slot}") == "dockMaterial"
    group = w.shading_dock.groups["normal_mapping"]
    assert 'href="normal_map"' in group.material_links.text()
    w.shading_dock.raise_()
    group.material_links.linkActivated.emit("normal_map")
    ed = _editor(w.material_dock.form, ".normal_map")
    qtbot.waitUntil(lambda: not ed.visibleRegion().isEmpty(), timeout=3000)
    # the Material dock's link to the Shading dock still works
    w.material_dock.showFeature.emit("crystal")
    g = w.shading_dock.groups["crystal"]
    qtbot.waitUntil(lambda: not g.visibleRegion().isEmpty(), timeout=3000)


def test_the_material_header_follows_selection_renames_and_scene_changes(qtbot, studio,
                                                                       small_scene):
    w = studio(small_scene())
    dock = w.material_dock
    assert dock.header.title() == "Material of “crystal”"
    objs = w.doc.get("objects")
    w.doc.set("objects", [objs[0], {**objs[0], "name": "second"}])
    assert w.doc.undo_stack.undoText() == "Add object “second”"
    w.selection.set(1)
    assert dock.header.title() == "Material of “second”"
    w.doc.set("objects[1].name", "ball")
    assert dock.header.title() == "Material of “ball”"
    # a scene with one object comes in while the second is selected (a preset, an undo)
    w.doc.replace(load_scene(preset_path("marble-teapot")), "Apply preset marble-teapot")
    qtbot.wait(50)
    assert dock.header.title() == f"Material of “{w.doc.scene.objects[0].name}”"
    assert w.doc.undo_stack.undoText() == "Apply preset marble-teapot"
    w.doc.undo_stack.undo()  # the two objects again; the selection follows what is there
    qtbot.wait(50)
    names = [o.name for o in w.doc.scene.objects]
    assert dock.header.title() in {f"Material of “{n}”" for n in names}
    w.selection.set(0)
    assert dock.header.title() == "Material of “crystal”"
