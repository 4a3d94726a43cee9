"""The 3D preview as a viewport: material shading, DCC navigation, framing, placing lights
and the environment, no black window while it attaches, arrays off the GUI thread."""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from PySide6.QtCore import QEvent, QPoint, QPointF, Qt
from PySide6.QtGui import QMouseEvent, QWheelEvent
from PySide6.QtWidgets import QApplication

from crystal_studio import viewport as V
from crystal_studio.presets import preset_path

ARTIFACTS = Path(os.environ.get("CRYSTAL_STUDIO_ARTIFACTS", "out/test-artifacts"))


def _scene(tmp_path, objects, name="scene.json", **extra) -> Path:
    data = json.loads(preset_path("crystal-sphere").read_text(encoding="utf-8"))
    data["image"]["width"], data["image"]["height"] = 96, 72
    data["shading"]["antialiasing"]["samples"] = 1
    data["objects"] = objects
    data.update(extra)
    p = tmp_path / name
    p.write_text(json.dumps(data), encoding="utf-8")
    return p


def _board(tmp_path) -> Path:
    """A 2 × 2 board facing +Z with UVs, and a texture: top half red, bottom half blue."""
    img = np.zeros((64, 64, 3), np.uint8)
    img[:32] = (230, 20, 20)
    img[32:] = (20, 40, 230)
    Image.fromarray(img).save(tmp_path / "halves.png")
    (tmp_path / "board.obj").write_text(
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
        "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n", encoding="utf-8")
    return tmp_path / "board.obj"


def _sphere(name, x=0.0, colour=(0.8, 0.8, 0.8)) -> dict:
    return {"name": name, "mesh": {"primitive": "uv_sphere", "segments": 24, "rings": 12},
            "transform": {"translate": [x, 0, 0]}, "material": {"base_color": list(colour)}}


def _wait_drawn(qtbot, pv, timeout=30000) -> None:
    qtbot.waitUntil(lambda: not pv.busy and "mesh0" in pv.plotter.actors, timeout=timeout)
    qtbot.wait(50)


def _overlays_off(qtbot, pv) -> None:
    for box in (pv.show_t, pv.show_b, pv.show_n, pv.show_seams, pv.show_flips,
                pv.show_lights):
        box.setChecked(False)
    qtbot.waitUntil(lambda: not pv.busy and not any(
        n.startswith(("glyph_", "seams", "light")) for n in pv.plotter.actors), timeout=20000)


def _shot(pv, name: str) -> np.ndarray:
    pv.plotter.render()
    arr = np.ascontiguousarray(pv.plotter.screenshot(return_img=True)[..., :3])
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    Image.fromarray(arr).save(ARTIFACTS / name)
    return arr


def _mouse(widget, kind, pos, button=Qt.MouseButton.NoButton,
           buttons=Qt.MouseButton.NoButton, mods=Qt.KeyboardModifier.NoModifier) -> None:
    p = QPointF(*pos)
    ev = QMouseEvent(kind, p, widget.mapToGlobal(p), button, buttons, mods)
    QApplication.sendEvent(widget, ev)


def _drag(widget, start, end, button, mods=Qt.KeyboardModifier.NoModifier, steps=4) -> None:
    _mouse(widget, QEvent.Type.MouseButtonPress, start, button, button, mods)
    for k in range(1, steps + 1):
        t = k / steps
        pos = (start[0] + t * (end[0] - start[0]), start[1] + t * (end[1] - start[1]))
        _mouse(widget, QEvent.Type.MouseMove, pos, Qt.MouseButton.NoButton, button, mods)
    _mouse(widget, QEvent.Type.MouseButtonRelease, end, button, Qt.MouseButton.NoButton, mods)


def _camera(pv):
    c = pv.plotter.camera
    return (np.asarray(c.position, float), np.asarray(c.focal_point, float),
            np.asarray(c.up, float))


def _on_screen(pv, point) -> tuple[float, float]:
    """The VTK display position (x, y from the bottom) of a world point."""
    ren = pv.plotter.renderer
    ren.SetWorldPoint(*point, 1.0)
    ren.WorldToDisplay()
    x, y, _z = ren.GetDisplayPoint()
    return x, y


# --- shading -------------------------------------------------------------------------------


def test_the_preview_shows_the_colour_texture_on_the_uvs(qtbot, studio, tmp_path):
    _board(tmp_path)
    path = _scene(tmp_path, [{"name": "board", "mesh": {"path": "board.obj"},
                              "material": {"base_color": [1, 1, 1], "texture": "halves.png",
                                           "specular": 0.0}}])
    w = studio(path, size=(1400, 900))
    pv = w.preview
    _wait_drawn(qtbot, pv)
    _overlays_off(qtbot, pv)
    assert pv.plotter.actors["mesh0"].texture is not None
    pv.reset_view()
    qtbot.wait(100)
    img = _shot(pv, "viewport-textured-board.png").astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    red = (r > 70) & (r > 2.5 * np.maximum(g, b))
    blue = (b > 70) & (b > 2.5 * np.maximum(r, g))
    assert red.mean() > 0.05 and blue.mean() > 0.05, (red.mean(), blue.mean())
    ys = np.indices(red.shape)[0]
    assert ys[red].mean() < ys[blue].mean()  # the image's top half is at the board's top

    # Tinting with the base colour recolours the same actor (no new geometry).
    actor = pv.plotter.actors["mesh0"]
    w.doc.set("objects[0].material.base_color", [0.2, 1.0, 0.2])
    qtbot.waitUntil(lambda: not pv.busy and tuple(actor.prop.color)[0] < 0.6, timeout=10000)
    assert pv.plotter.actors["mesh0"] is actor
    np.testing.assert_allclose(tuple(actor.prop.color)[:3], V.texture_tint((0.2, 1.0, 0.2)),
                               atol=1 / 255)
    # The specular shows and follows the material, on the same actor.
    w.doc.set("objects[0].material.specular", 0.7)
    w.doc.set("objects[0].material.shininess", 80.0)
    qtbot.waitUntil(lambda: actor.prop.specular == pytest.approx(0.7), timeout=10000)
    assert actor.prop.specular_power == pytest.approx(20.0)
    assert pv.plotter.actors["mesh0"] is actor


def test_each_file_material_has_its_colour_smoothly_shaded(qtbot, studio, tmp_path):
    (tmp_path / "two.mtl").write_text("newmtl red\nKd 0.8 0.05 0.05\nKs 0.5 0.5 0.5\nNs 64\n"
                                      "newmtl green\nKd 0.05 0.7 0.05\n", encoding="utf-8")
    (tmp_path / "two.obj").write_text(
        "mtllib two.mtl\nv -1 -1 0\nv 0 -1 0\nv 0 1 0\nv -1 1 0\nv 0 -1 0\nv 1 -1 0\n"
        "v 1 1 0\nv 0 1 0\nvn 0 0 1\nusemtl red\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n"
        "usemtl green\nf 5//1 6//1 7//1\nf 5//1 7//1 8//1\n", encoding="utf-8")
    w = studio(_scene(tmp_path, [{"name": "two", "mesh": {"path": "two.obj"}}]))
    pv = w.preview
    qtbot.waitUntil(lambda: not pv.busy and "mesh0_1" in pv.plotter.actors, timeout=30000)
    red, green = pv.plotter.actors["mesh0"], pv.plotter.actors["mesh0_1"]
    np.testing.assert_allclose(tuple(red.prop.color)[:3], V.display_colour((0.8, 0.05, 0.05)),
                               atol=1 / 255)
    np.testing.assert_allclose(tuple(green.prop.color)[:3],
                               V.display_colour((0.05, 0.7, 0.05)), atol=1 / 255)
    assert red.prop.interpolation.name.lower() == "phong"
    assert red.prop.specular == pytest.approx(0.5) and red.prop.specular_power == 16.0
    _overlays_off(qtbot, pv)
    pv.reset_view()
    img = _shot(pv, "viewport-two-materials.png").astype(int)
    w2 = img.shape[1] // 2
    left, right = img[:, : w2 - 5], img[:, w2 + 5:]
    assert ((left[..., 0] > 2 * left[..., 1]) & (left[..., 0] > 60)).mean() > 0.05
    assert ((right[..., 1] > 2 * right[..., 0]) & (right[..., 1] > 60)).mean() > 0.05


# --- navigation ------------------------------------------------------------------------------


def test_f_frames_the_selected_object_and_reset_view_shows_everything(qtbot, studio, tmp_path):
    path = _scene(tmp_path, [_sphere("left", -2.0), _sphere("right", 3.0, (0.9, 0.2, 0.2))])
    w = studio(path, size=(1400, 900))
    pv = w.preview
    qtbot.waitUntil(lambda: not pv.busy and {"mesh0", "mesh1"} <= set(pv.plotter.actors),
                    timeout=30000)
    widget = pv.plotter.interactor
    w.activateWindow()
    widget.setFocus()
    qtbot.waitUntil(widget.hasFocus, timeout=5000)
    w.selection.set(1)
    _p, before, _u = _camera(pv)
    qtbot.keyClick(widget, Qt.Key.Key_F)  # the View menu's F (fit render) is overridden here
    p, f, _u = _camera(pv)
    np.testing.assert_allclose(f, (3.0, 0.0, 0.0), atol=1e-6)
    assert not np.allclose(f, before)
    # the sphere (radius 1) fills the view without being cut: its silhouette fits
    view = pv.plotter.renderer.GetSize()
    for q in ((4.0, 0, 0), (2.0, 0, 0), (3.0, 1.0, 0), (3.0, -1.0, 0)):
        x, y = _on_screen(pv, q)
        assert 0 <= x <= view[0] and 0 <= y <= view[1]
    assert np.linalg.norm(p - f) < 8.0  # close: the object fills the view

    # Orbit away, then Reset view: the render camera's direction, everything in sight,
    # the light arrows whole.
    assert pv.navigation.light_at(200, 200) is None  # an orbit, not a light's arrow
    _drag(widget, (200, 200), (320, 150), Qt.MouseButton.LeftButton)
    pv.reset_button.click()
    p, f, _u = _camera(pv)
    cam = w.doc.scene.camera
    want = np.asarray(cam.target, float) - np.asarray(cam.position, float)
    np.testing.assert_allclose((f - p) / np.linalg.norm(f - p), want / np.linalg.norm(want),
                               atol=1e-6)
    view = pv.plotter.renderer.GetSize()
    centre, radius = pv._scene_sphere()
    for j, light in enumerate(w.doc.scene.lights):
        if light.kind == "directional":
            start, d, length = V.light_arrow(light.direction, radius, centre)
            b = np.asarray(pv.plotter.actors[f"light{j}"].bounds).reshape(3, 2)
            for q in (start, start + d * length):  # the arrow drawn spans these
                assert np.all(b[:, 0] - 1e-3 * radius <= q)
                assert np.all(q <= b[:, 1] + 1e-3 * radius)
            for q in (start, start + d * length):
                x, y = _on_screen(pv, q)
                assert 0 <= x <= view[0] and 0 <= y <= view[1], (light, x, y, view)
    for q in ((-3.0, 0, 0), (4.0, 0, 0)):
        x, y = _on_screen(pv, q)
        assert 0 <= x <= view[0] and 0 <= y <= view[1]
    _shot(pv, "viewport-reset-view.png")


def test_middle_drag_pans_wheel_zooms_to_the_cursor_and_orbit_keeps_the_horizon_level(
        qtbot, studio, small_scene):
    w = studio(small_scene(), size=(1400, 900))
    pv = w.preview
    _wait_drawn(qtbot, pv)
    widget = pv.plotter.interactor
    cx, cy = widget.width() / 2, widget.height() / 2
    nav = pv.navigation

    # Middle-drag pans: the focal point moves, the point under the cursor follows it.
    p0, f0, _u = _camera(pv)
    grabbed = nav.world_at(cx, cy)
    _drag(widget, (cx, cy), (cx + 80, cy + 30), Qt.MouseButton.MiddleButton)
    p1, f1, _u = _camera(pv)
    assert np.linalg.norm(f1 - f0) > 1e-3
    np.testing.assert_allclose(p1 - p0, f1 - f0, atol=1e-9)  # a pan does not turn the view
    np.testing.assert_allclose(nav.world_at(cx + 80, cy + 30), grabbed, atol=1e-6)

    # The wheel zooms toward the point under the cursor, which stays under it.
    x, y = cx + 120, cy - 60
    under = nav.world_at(x, y)
    pos = QPointF(x, y)
    wheel = QWheelEvent(pos, widget.mapToGlobal(pos), QPoint(0, 0), QPoint(0, 240),
                        Qt.MouseButton.NoButton, Qt.KeyboardModifier.NoModifier,
                        Qt.ScrollPhase.NoScrollPhase, False)
    QApplication.sendEvent(widget, wheel)
    p2, f2, _u = _camera(pv)
    assert np.linalg.norm(p2 - f2) < np.linalg.norm(p1 - f1) / 1.2
    ray_before = (under - p1) / np.linalg.norm(under - p1)
    ray_after = (under - p2) / np.linalg.norm(under - p2)
    np.testing.assert_allclose(ray_after, ray_before, atol=1e-6)

    # Turntable orbit with "sync camera": the horizon stays level, even from a rolled
    # render camera; one drag is one undo step.
    w.doc.set("camera.up", [0.3, 1.0, 0.0])
    pv.sync.setChecked(True)
    p3, f3, u3 = _camera(pv)
    assert abs(u3[0]) > 0.1  # the preview shows the roll
    steps = w.doc.undo_stack.index()
    assert nav.light_at(cx, cy) is None
    _drag(widget, (cx, cy), (cx + 120, cy - 50), Qt.MouseButton.LeftButton, steps=6)
    p4, f4, u4 = _camera(pv)
    np.testing.assert_allclose(u4 / np.linalg.norm(u4), (0, 1, 0), atol=1e-9)
    np.testing.assert_allclose(f4, f3, atol=1e-9)
    assert np.linalg.norm(p4 - f4) == pytest.approx(np.linalg.norm(p3 - f3))
    assert not np.allclose(p4, p3)
    qtbot.waitUntil(lambda: tuple(w.doc.scene.camera.up) == (0.0, 1.0, 0.0), timeout=5000)
    cam = w.doc.scene.camera
    np.testing.assert_allclose(cam.position, p4, atol=1e-4)
    assert w.doc.undo_stack.index() == steps + 1
    # Dragging from one side to the other turns the camera about +Y: its height stays.
    pv.show_lights.setChecked(False)  # no light arrow to grab on the way
    _drag(widget, (cx - 100, cy), (cx + 100, cy), Qt.MouseButton.LeftButton)
    p5, _f5, u5 = _camera(pv)
    assert p5[1] == pytest.approx(p4[1], abs=1e-9)
    np.testing.assert_allclose(u5, (0, 1, 0), atol=1e-12)


def test_orbit_pan_and_zoom_never_run_vtks_own_style(qtbot, studio, small_scene):
    """VTK's trackball rolls the view and its keys quit or switch styles: the preview's
    navigation handles the mouse and keeps VTK's keys away from it."""
    w = studio(small_scene())
    pv = w.preview
    _wait_drawn(qtbot, pv)
    widget = pv.plotter.interactor
    before = _camera(pv)
    for key in (Qt.Key.Key_E, Qt.Key.Key_Q, Qt.Key.Key_J, Qt.Key.Key_3, Qt.Key.Key_W,
                Qt.Key.Key_R):
        qtbot.keyClick(widget, key)
    assert not pv.plotter._closed
    for a, b in zip(before, _camera(pv), strict=True):
        np.testing.assert_allclose(a, b)
    # A right-drag dollies toward the focal point.
    cx, cy = widget.width() / 2, widget.height() / 2
    _drag(widget, (cx, cy), (cx, cy - 60), Qt.MouseButton.RightButton)
    p, f, _u = _camera(pv)
    assert np.linalg.norm(p - f) < np.linalg.norm(before[0] - before[1])
    np.testing.assert_allclose(f, before[1])


# --- lights and the environment ------------------------------------------------------------


def test_the_hemisphere_places_a_directional_light_one_undo_step_per_drag(qtbot, studio,
                                                                          small_scene):
    w = studio(small_scene())
    dock = w.lights_dock
    assert dock.windowTitle() == "Lights && Environment"  # &&: a literal & in a title
    k = next(i for i, light in enumerate(w.doc.scene.lights) if light.kind == "directional")
    dock.list.setCurrentRow(k)
    ed = dock.direction
    assert ed is not None and ed.index == k
    old = tuple(w.doc.scene.lights[k].direction)
    length = float(np.linalg.norm(old))
    dock.raise_()
    qtbot.waitExposed(ed.dial)
    dial = ed.dial
    steps = w.doc.undo_stack.index()
    # Drag the handle to the right of the centre, half way to the rim: from +X, 60° up.
    start = dial.point_of(*V.angles_from_direction(old))
    end = dial.point_of(90.0, 60.0)
    _drag(dial, (start.x(), start.y()), (end.x(), end.y()), Qt.MouseButton.LeftButton)
    d = np.asarray(w.doc.scene.lights[k].direction)
    az, el = V.angles_from_direction(d)
    assert az == pytest.approx(90.0, abs=0.5) and el == pytest.approx(60.0, abs=0.5)
    assert np.linalg.norm(d) == pytest.approx(length, rel=1e-5)  # the length stays
    assert w.doc.undo_stack.index() == steps + 1  # the whole drag: one step
    assert ed.azimuth.value() == pytest.approx(az, abs=0.05)
    assert ed.elevation.value() == pytest.approx(el, abs=0.05)
    # The preview's light arrow follows.
    qtbot.waitUntil(lambda: w.preview._layer_keys.get("lights", (None,) * 4)[3]
                    == tuple(light.model_dump_json() for light in w.doc.scene.lights),
                    timeout=5000)
    w.doc.undo_stack.undo()
    np.testing.assert_allclose(w.doc.scene.lights[k].direction, old, atol=1e-9)
    assert ed.elevation.value() == pytest.approx(V.angles_from_direction(old)[1], abs=0.05)

    # The elevation slider: one drag, one step; typing an azimuth: one step.
    steps = w.doc.undo_stack.index()
    s = ed.elevation.slider
    s.setSliderDown(True)
    for v in (100, 200, 300):
        s.setValue(v)
    s.setSliderDown(False)
    assert V.angles_from_direction(w.doc.scene.lights[k].direction)[1] == pytest.approx(30.0)
    ed.azimuth.spin.setValue(-45.0)
    az, el = V.angles_from_direction(w.doc.scene.lights[k].direction)
    assert (az, el) == (pytest.approx(-45.0), pytest.approx(30.0))
    assert w.doc.undo_stack.index() == steps + 2
    w.doc.undo_stack.undo()
    w.doc.undo_stack.undo()
    np.testing.assert_allclose(w.doc.scene.lights[k].direction, old, atol=1e-9)


def test_a_lights_arrow_is_dragged_in_the_viewport(qtbot, studio, small_scene):
    w = studio(small_scene(), size=(1400, 900))
    pv = w.preview
    _wait_drawn(qtbot, pv)
    nav = pv.navigation
    widget = pv.plotter.interactor
    k = next(i for i, light in enumerate(w.doc.scene.lights) if light.kind == "directional")
    old = np.asarray(w.doc.scene.lights[k].direction, float)
    centre, radius = pv._scene_sphere()
    start, d, length = V.light_arrow(old, radius, centre)
    grab = nav.to_widget(start + 0.5 * length * d)  # the middle of its arrow
    assert nav.light_at(*grab) == k
    camera_before = _camera(pv)
    steps = w.doc.undo_stack.index()
    cx, cy = widget.width() / 2, widget.height() / 2
    target = (cx + 0.5 * (grab[0] - cx), cy - 0.6 * abs(grab[1] - cy) - 20)
    _drag(widget, grab, target, Qt.MouseButton.LeftButton, steps=5)
    new = np.asarray(w.doc.scene.lights[k].direction, float)
    assert not np.allclose(new, old)
    assert np.linalg.norm(new) == pytest.approx(np.linalg.norm(old), rel=1e-5)
    assert w.doc.undo_stack.index() == steps + 1  # one drag, one step
    for a, b in zip(camera_before, _camera(pv), strict=True):
        np.testing.assert_allclose(a, b)  # the view did not orbit
    # The light now comes from the point of its sphere under the cursor.
    o, u = nav.ray(*target)
    f = -new / np.linalg.norm(new)
    p = centre + 1.45 * radius * f
    off_ray = np.linalg.norm(np.cross(p - o, u))
    assert off_ray < 0.02 * radius
    # The Lights dock's dial follows; undo puts the light back.
    w.lights_dock.list.setCurrentRow(k)
    az, el = V.angles_from_direction(new)
    assert w.lights_dock.direction.azimuth.value() == pytest.approx(az, abs=0.05)
    w.doc.undo_stack.undo()
    np.testing.assert_allclose(w.doc.scene.lights[k].direction, old, atol=1e-9)


def test_the_environment_section_sets_the_scenes_environment(qtbot, studio, small_scene,
                                                             tmp_path, monkeypatch):
    from PySide6.QtWidgets import QFileDialog

    from ui.fields import FieldEditor

    w = studio(small_scene())
    env = w.lights_dock.environment
    assert env is not None and env.title() == "Environment"
    qtbot.waitUntil(lambda: not env.thumbnail_busy, timeout=20000)
    assert env.thumbnail.pixmap() is not None and not env.thumbnail.pixmap().isNull()
    assert "studio" in env.name.text()

    img = np.zeros((32, 64, 3), np.uint8)
    img[:, :32] = (250, 200, 40)
    Image.fromarray(img).save(tmp_path / "sky.png")
    monkeypatch.setattr(QFileDialog, "getOpenFileName",
                        staticmethod(lambda *a, **k: (str(tmp_path / "sky.png"), "")))
    steps = w.doc.undo_stack.index()
    env.browse.click()
    assert w.doc.scene.environment.image.path == str(tmp_path / "sky.png")
    assert env.name.text() == "sky.png" and env.clear.isEnabled()
    qtbot.waitUntil(lambda: not env.thumbnail_busy, timeout=20000)
    assert env._thumb is not None and tuple(env._thumb[10, 5]) == (250, 200, 40)

    editors = {e.path: e for e in env.findChildren(FieldEditor)}
    assert {"environment.rotation_deg", "environment.intensity"} <= set(editors)
    editors["environment.rotation_deg"].commit(90.0)
    editors["environment.intensity"].commit(2.5)
    e = w.doc.scene.environment
    assert e.rotation_deg == 90.0 and e.intensity == 2.5
    assert w.doc.undo_stack.index() == steps + 3
    env.clear.click()
    assert w.doc.scene.environment.image is None
    assert "studio" in env.name.text()
    w.doc.undo_stack.undo()
    assert w.doc.scene.environment.image.path == str(tmp_path / "sky.png")
    w.lights_dock.raise_()
    qtbot.wait(200)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    assert w.lights_dock.grab().save(str(ARTIFACTS / "lights-and-environment-dock.png"))


# --- threads and the window ----------------------------------------------------------------


def test_preview_arrays_are_computed_off_the_gui_thread(qtbot, studio, small_scene,
                                                        monkeypatch):
    import crystal_studio.glyphs as glyphs

    seen: list[str] = []
    real_arrays, real_frames = V.scene_arrays, glyphs.frames_of

    def arrays(*a, **k):
        seen.append(("arrays", threading.current_thread() is threading.main_thread()))
        return real_arrays(*a, **k)

    def frames(*a, **k):
        seen.append(("frames", threading.current_thread() is threading.main_thread()))
        return real_frames(*a, **k)

    monkeypatch.setattr(V, "scene_arrays", arrays)
    monkeypatch.setattr(glyphs, "frames_of", frames)
    w = studio(small_scene())
    pv = w.preview
    _wait_drawn(qtbot, pv)
    w.doc.set("objects[0].mesh", {"primitive": "teapot", "level": 3})
    qtbot.waitUntil(lambda: not pv.busy and pv._drawn[0].key[1][0].find("teapot") >= 0,
                    timeout=30000)
    assert ("arrays", False) in seen and ("frames", False) in seen
    assert not [s for s in seen if s[1]], f"ran on the GUI thread: {seen}"


def test_the_window_is_not_recreated_while_the_preview_attaches(qtbot, settings, small_scene,
                                                                monkeypatch):
    """Adding the first QOpenGLWidget (VTK's) to a shown window re-creates its native
    window, black until the GUI thread paints again (seconds, while VTK starts up):
    the window gets its OpenGL surface before it is first painted instead."""
    from PySide6.QtGui import QSurface

    from ui.image_view import ImageView
    from ui.main_window import MainWindow

    record = {}
    real, real_paint = MainWindow._create_preview, ImageView.paintEvent

    def create(self):
        if self.preview is None and not self._closing:
            record["before"] = int(self.winId())
            record["surface"] = self.windowHandle().surfaceType()
            real(self)
            record["after"] = int(self.winId())
        else:
            real(self)

    def paint(self, event):
        record.setdefault("first paint", int(self.window().winId()))
        real_paint(self, event)

    monkeypatch.setattr(MainWindow, "_create_preview", create)
    monkeypatch.setattr(ImageView, "paintEvent", paint)
    w = MainWindow(str(small_scene()), settings=settings, confirm_close=False)
    qtbot.addWidget(w, before_close_func=lambda _w: _w.shutdown())
    w.show()
    qtbot.waitUntil(lambda: w.preview is not None, timeout=60000)
    _wait_drawn(qtbot, w.preview)
    assert record["surface"] == QSurface.SurfaceType.OpenGLSurface
    # one native window from the first paint on: never re-created (never black)
    assert record["first paint"] == record["before"] == record["after"] == int(w.winId())
    w.shutdown()
