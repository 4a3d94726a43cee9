"""The studio window end to end: renders, edits, presets, undo, export, errors, close."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import QMimeData, QPoint, QPointF, Qt, QUrl
from PySide6.QtGui import QDropEvent

import crystal_studio as cs
from renderer.color import to_srgb8

from .conftest import wait_final, wait_opened

ARTIFACTS = Path(os.environ.get("CRYSTAL_STUDIO_ARTIFACTS", "out/test-artifacts"))


def qimage_array(img) -> np.ndarray:
    from PySide6.QtGui import QImage

    img = img.convertToFormat(QImage.Format.Format_RGB888)
    w, h, bpl = img.width(), img.height(), img.bytesPerLine()
    return np.frombuffer(img.constBits(), np.uint8, count=bpl * h).reshape(h, bpl)[:, : 3 * w] \
        .reshape(h, w, 3).copy()


def test_default_preset_final_frame_equals_cli_render(qtbot, studio, tmp_path):
    from PIL import Image

    w = studio()
    assert w.doc.scene == cs.load_scene("crystal-sphere")
    final = wait_final(qtbot, w, timeout=120000)
    passes = [p for g, p, _s in w.panel.frames_shown if g == final.generation]
    assert passes[0] == "preview" and "full" in passes and passes[-1] == "aa"
    ref = cs.render(cs.load_scene("crystal-sphere"))
    assert final.rgb.shape == ref.rgb.shape == (800, 800, 3)
    np.testing.assert_array_equal(final.rgb, ref.rgb)
    shown = qimage_array(w.panel.view.image)
    np.testing.assert_array_equal(shown, to_srgb8(np.clip(ref.rgb, 0, 1)))
    assert shown.std() > 5  # not a blank image
    # … and the command line's render of the same preset, pixel for pixel.
    out = tmp_path / "cli.png"
    subprocess.run([sys.executable, "-c", "import sys; from crystal_studio.cli import main; "
                    "sys.exit(main())", "render", "crystal-sphere", "-o", str(out),
                    "--aov", "depth", "--quiet"], check=True, timeout=600)
    with Image.open(out) as im:
        np.testing.assert_array_equal(shown, np.asarray(im.convert("RGB")))
    np.testing.assert_array_equal(final.aovs["depth"], np.load(tmp_path / "cli.depth.npy"))


def test_toggling_a_shading_flag_cancels_and_rerenders(qtbot, studio, small_scene):
    w = studio(small_scene(samples=256, width=200, height=150))
    cancelled = []
    w.worker.cancelled.connect(cancelled.append)
    qtbot.waitUntil(lambda: bool(w.panel.frames_shown), timeout=60000)
    first = w.worker.generation
    assert w.panel.final_frame is None  # still rendering its 256 samples
    group = w.shading_dock.groups["shadows"]
    assert group.isChecked()
    group.setChecked(False)  # what a click on the group's switch does
    assert w.doc.scene.shading.shadows is False
    qtbot.waitUntil(lambda: w.worker.generation > first, timeout=5000)
    final = wait_final(qtbot, w)
    assert w.worker.cancel_count >= 1
    assert final.generation > first
    qtbot.waitUntil(lambda: first in cancelled, timeout=5000)  # the old render stopped
    assert max(n for g, _p, n in w.panel.frames_shown if g == first) < 256
    # Nothing of the cancelled render was shown after the new one started.
    gens = [g for g, _p, _s in w.panel.frames_shown]
    assert gens == sorted(gens)


def test_clicking_a_preset_applies_it_at_once(qtbot, studio, small_scene):
    w = studio(small_scene())
    assert w.doc.scene.image.width == 96
    lst = w.presets_dock.list
    item = w.presets_dock.items["bundled:crystal-sphere"]
    assert item.text().replace("\u200b", "") == "crystal-sphere"
    lst.scrollToItem(item)
    rect = lst.visualItemRect(item)
    gen = w.worker.generation
    qtbot.mouseClick(lst.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
    assert w.opening  # read and checked off the GUI thread
    wait_opened(qtbot, w)
    assert w.doc.scene == cs.load_scene("crystal-sphere")
    qtbot.waitUntil(lambda: w.worker.generation > gen, timeout=5000)  # rendering it now
    assert w.doc.model.dirty
    w.doc.undo_stack.undo()
    assert w.doc.scene.image.width == 96


def test_undo_redo_restore_values_and_a_drag_is_one_step(qtbot, studio, small_scene):
    w = studio(small_scene())
    form = w.material_dock.form
    shininess = next(e for e in form.editors if e.path.endswith("shininess"))
    before = w.doc.scene.objects[0].material.shininess
    shininess.spin.setValue(100.0)
    assert w.doc.scene.objects[0].material.shininess == 100.0
    assert "*" in w.windowTitle() or w.isWindowModified()
    w.undo_action.trigger()
    assert w.doc.scene.objects[0].material.shininess == before
    assert shininess.spin.value() == before  # the widget followed the model
    w.redo_action.trigger()
    assert w.doc.scene.objects[0].material.shininess == 100.0

    specular = next(e for e in form.editors if e.path.endswith(".specular"))
    spec_before = w.doc.scene.objects[0].material.specular
    count = w.doc.undo_stack.count()
    specular.slider.setSliderDown(True)  # emits sliderPressed
    for v in (100, 300, 500, 700):
        specular.slider.setValue(v)
    specular.slider.setSliderDown(False)
    assert w.doc.undo_stack.count() == count + 1
    assert w.doc.scene.objects[0].material.specular == pytest.approx(0.7)
    w.doc.undo_stack.undo()
    assert w.doc.scene.objects[0].material.specular == spec_before


def test_save_image_at_1600_from_a_small_window(qtbot, studio, small_scene, tmp_path):
    from PIL import Image

    w = studio(small_scene(), size=(600, 400))
    for d in w.docks:  # a window that small shows the preview and the render, no docks
        d.toggleViewAction().trigger()
    w.layout().activate()  # the new, smaller minimum size first
    w.resize(600, 400)
    qtbot.waitUntil(lambda: (w.width(), w.height()) == (600, 400), timeout=5000)
    assert w.panel.view.width() < 600 and w.panel.view.height() < 400
    out = tmp_path / "big.png"
    job = w.save_image(out, 1600, 1600, 1, show_progress=False)
    with qtbot.waitSignal(job.finished, timeout=120000) as blocker:
        pass
    assert blocker.args[0] is True, blocker.args
    with Image.open(out) as im:
        assert im.size == (1600, 1600)
    pfm = tmp_path / "hdr.pfm"
    job = w.save_image(pfm, 64, 48, 1, show_progress=False)
    with qtbot.waitSignal(job.finished, timeout=60000):
        pass
    from crystal_studio.hdr import load_pfm

    assert load_pfm(pfm).shape == (48, 64, 3)


def _drop(window, path: Path) -> None:
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(path))])
    event = QDropEvent(QPointF(100, 100), Qt.DropAction.CopyAction, mime,
                       Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier)
    window.dropEvent(event)
    _wait_opened(window)


def _wait_opened(window, timeout_s: float = 60.0) -> None:
    """Let the window finish reading what was dropped (files open off the GUI thread)."""
    import time

    from PySide6.QtWidgets import QApplication

    t0 = time.monotonic()
    while window.opening and time.monotonic() - t0 < timeout_s:
        QApplication.processEvents()
        time.sleep(0.005)
    assert not window.opening, "still opening after a minute"


def test_a_malformed_obj_dropped_shows_an_error_and_keeps_the_scene(qtbot, studio, small_scene,
                                                                     tmp_path):
    w = studio(small_scene())
    wait_final(qtbot, w)
    before = w.doc.scene
    shown = w.panel.final_frame
    bad = tmp_path / "broken.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nf 1 2 7\n", encoding="utf-8")
    _drop(w, bad)
    assert w.last_error is not None and "broken.obj" in w.last_error
    assert w._error_box is not None and w._error_box.isVisible()
    assert w.doc.scene == before
    assert w.panel.final_frame is shown
    assert any(level == "error" for level, _m in w.log.entries)
    # A good OBJ dropped afterwards replaces the mesh.
    good = tmp_path / "tri.obj"
    good.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n",
                    encoding="utf-8")
    _drop(w, good)
    assert w.doc.scene.objects[0].mesh.path.endswith("tri.obj")


def test_closing_during_a_render_stops_every_thread(qtbot, studio, small_scene):
    w = studio(small_scene(samples=256, width=320, height=240))
    qtbot.waitUntil(lambda: any(p != "preview" for _g, p, _n in w.panel.frames_shown),
                    timeout=60000)
    assert w.worker.isRunning() and w.panel.final_frame is None  # a render in flight
    w.panel.view.hovered.emit(10, 10)  # the readout's worker thread runs too
    assert w.panel.aov_worker.isRunning()
    w.close()
    assert not w.worker.isRunning()
    assert w.preview.plotter._closed
    from ui.worker import LIVE_THREADS

    assert not [t for t in LIVE_THREADS if t.isRunning()]


def test_camera_edit_moves_the_preview_when_synced(qtbot, studio, small_scene):
    w = studio(small_scene())
    w.preview.sync.setChecked(True)
    w.doc.set("camera.position", [0.0, 2.0, 5.0])
    assert tuple(round(v, 4) for v in w.preview.plotter.camera.position) == (0.0, 2.0, 5.0)
    # And the other way: the preview's camera, pushed, becomes the render camera (one step).
    w.preview.plotter.camera.position = (1.0, 1.0, 4.0)
    w.preview._orbit_id = 0
    w.preview._on_interaction()
    w.preview._push_camera()
    assert w.doc.scene.camera.position == (1.0, 1.0, 4.0)


def test_window_screenshot_artifact(qtbot, studio):
    """Save the whole window (VTK area included) for a person to look at."""
    w = studio(size=(1600, 1000))
    wait_final(qtbot, w, timeout=120000)
    qtbot.wait(300)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    shot = w.grab()
    # QWidget.grab() leaves the VTK area blank: paint the interactor's own screenshot over it.
    from PySide6.QtGui import QImage, QPainter

    arr = np.ascontiguousarray(w.preview.plotter.screenshot(return_img=True)[..., :3])
    vtk = QImage(arr.data, arr.shape[1], arr.shape[0], 3 * arr.shape[1],
                 QImage.Format.Format_RGB888).copy()
    widget = w.preview.plotter.interactor
    top_left = widget.mapTo(w, QPoint(0, 0))
    p = QPainter(shot)
    p.drawImage(top_left, vtk.scaled(widget.width(), widget.height()))
    p.end()
    path = ARTIFACTS / "studio-window.png"
    assert shot.save(str(path))
    assert path.stat().st_size > 10000


def test_lights_add_remove_and_export_preset(qtbot, studio, small_scene):
    w = studio(small_scene())
    n = len(w.doc.scene.lights)
    w.lights_dock.add_light("point")
    assert len(w.doc.scene.lights) == n + 1 and w.doc.scene.lights[-1].kind == "point"
    w.lights_dock.remove_light(0)
    assert len(w.doc.scene.lights) == n
    w.doc.undo_stack.undo()
    w.doc.undo_stack.undo()
    assert len(w.doc.scene.lights) == n
    wait_final(qtbot, w)
    from ui.dialogs import ExportPresetDialog
    from ui.docks.presets import THUMB, thumbnail_cache_dir

    d = ExportPresetDialog("", "somewhere", w, thumbnail=w.current_thumbnail())
    assert d.thumbnail.pixmap().width() == THUMB  # the render on screen, shown
    d.deleteLater()
    path = w.export_preset("My Ruby", "a test look")
    assert path is not None and path.name == "my-ruby.json"
    saved = cs.load_scene(path)
    assert saved.description == "a test look"
    assert "user:my-ruby" in w.presets_dock.items
    # its thumbnail is the render on screen, cached where the dock looks first
    from PySide6.QtGui import QImage

    thumb = QImage(str(thumbnail_cache_dir() / f"{saved.content_hash()}_{THUMB}.png"))
    assert (thumb.width(), thumb.height()) == (THUMB, THUMB)
    shown = w.panel.frame.image
    assert thumb.pixelColor(THUMB // 2, THUMB // 2).isValid()
    assert abs(thumb.pixelColor(THUMB // 2, THUMB // 2).red()
               - shown.pixelColor(shown.width() // 2, shown.height() // 2).red()) < 40


@pytest.mark.parametrize("wide", [True, False])
def test_dock_layout_is_saved_and_restored(qtbot, studio, small_scene, monkeypatch, wide):
    """A wide screen has Shading in its own right column; a laptop screen (the test's
    800×600 Xvfb screen) has it as a tab beside Material, so the render gets the width."""
    from PySide6.QtWidgets import QDockWidget

    import ui.main_window as mw

    if wide:
        monkeypatch.setattr(mw, "COMPACT_WIDTH", 100)
        monkeypatch.setattr(mw, "COMPACT_HEIGHT", 100)

    def default_place(win) -> bool:
        if wide:
            return win.dockWidgetArea(win.shading_dock) == Qt.DockWidgetArea.RightDockWidgetArea
        return win.shading_dock in win.tabifiedDockWidgets(win.material_dock)

    w = studio(small_scene())
    names = [d.objectName() for d in w.findChildren(QDockWidget)]
    assert len(names) == len(set(names)) == len(w.docks) and all(names)
    assert default_place(w)
    w.addDockWidget(Qt.DockWidgetArea.BottomDockWidgetArea, w.shading_dock)
    w.log.toggleViewAction().trigger()
    assert not w.log.toggleViewAction().isChecked()
    w.close()  # saves the layout in the (test's own) QSettings
    again = studio(small_scene())
    assert again.dockWidgetArea(again.shading_dock) == Qt.DockWidgetArea.BottomDockWidgetArea
    assert not again.log.toggleViewAction().isChecked()
    again.reset_layout()
    assert default_place(again)
    assert all(d.toggleViewAction().isChecked() for d in again.docks)
