"""Render turntable… / Render sweep…: filled in through their widgets, run, compared with
``run_batch`` of the same spec file for file; cancel, bad input and a failing frame."""

from __future__ import annotations

import json
import threading
from pathlib import Path

from PySide6.QtCore import Qt
from PySide6.QtGui import QDesktopServices
from PySide6.QtWidgets import QDialogButtonBox, QPushButton

from crystal_studio.batch import run_batch
from crystal_studio.scene.io import scene_to_dict
from ui.dialogs import SweepDialog, TurntableDialog

TETRAHEDRON = "v 1 1 1\nv -1 -1 1\nv -1 1 -1\nv 1 -1 -1\nf 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\n"


def menu_action(window, text, menu="Render"):
    for top in window.menuBar().actions():
        if top.text().replace("&", "") == menu:
            for a in top.menu().actions():
                if a.text().replace("&", "") == text:
                    return a
    raise AssertionError(f"no entry {text!r} in the {menu} menu")


def open_dialog(qtbot, window, text, cls):
    menu_action(window, text).trigger()
    d = window.findChild(cls)
    assert d is not None and d.isVisible()
    return d


def button(widget, text) -> QPushButton:
    return next(b for b in widget.findChildren(QPushButton) if b.text() == text)


def click_render(qtbot, d):
    qtbot.mouseClick(d.buttons.button(QDialogButtonBox.StandardButton.Ok),
                     Qt.MouseButton.LeftButton)


def wait_job(qtbot, window, timeout=180000):
    qtbot.waitUntil(lambda: getattr(window, "last_batch", None) is not None, timeout=5000)
    job = window.last_batch
    qtbot.waitUntil(lambda: job.status is not None, timeout=timeout)
    return job


def files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def dask_threads():
    return [t for t in threading.enumerate()
            if "Dask" in t.name and not t.name.startswith("Dask-Offload")]


def no_new_dask_threads(qtbot, before):
    """Wait until every Dask thread the batch started has ended (threads left by earlier
    tests, e.g. a process cluster's nanny watchers, are in ``before``)."""
    qtbot.waitUntil(lambda: not set(dask_threads()) - before, timeout=10000)


def test_turntable_dialog_renders_the_edited_scene_as_run_batch_does(
        qtbot, studio, small_scene, tmp_path, monkeypatch):
    path = small_scene()
    w = studio(path)
    before = set(dask_threads())
    assert w.doc.set("objects[0].material.shininess", 8.0)  # an unsaved edit
    d = open_dialog(qtbot, w, "Render turntable…", TurntableDialog)
    d.frames.setValue(3)
    d.axis_choice.setCurrentText("X")
    d.axis_choice.activated.emit(d.axis_choice.currentIndex())
    assert [s.value() for s in d.axis] == [1.0, 0.0, 0.0]
    d.degrees.setValue(90.0)
    d.width_spin.setValue(40)
    d.height_spin.setValue(32)
    d.samples.setValue(1)
    d.mp4.setChecked(False)
    d.gif.setChecked(True)
    d.fps.setValue(10)
    d.folder.setText(str(tmp_path / "tt"))
    d.workers.setValue(2)
    click_render(qtbot, d)
    job = wait_job(qtbot, w)
    assert job.status == "ok", job.message
    no_new_dask_threads(qtbot, before)
    # The same spec, written by hand, through the engine.
    spec = {"scene": scene_to_dict(w.doc.scene), "width": 40, "height": 32, "samples": 1,
            "turntable": {"frames": 3, "axis": [1, 0, 0], "degrees": 90},
            "video": [{"path": "turntable.gif", "fps": 10}]}
    ref = run_batch(spec, tmp_path / "ref", base_dir=path.parent, workers=1)
    assert ref.ok
    got, want = files(tmp_path / "tt"), files(tmp_path / "ref")
    assert sorted(got) == ["batch.json", "frame_0001.png", "frame_0002.png", "frame_0003.png",
                           "turntable.gif"]
    assert got == want
    # It was the edited scene, not the file on disk.
    saved = run_batch({**spec, "scene": json.loads(path.read_text())}, tmp_path / "saved",
                      base_dir=path.parent, workers=1)
    assert saved.ok and (tmp_path / "saved" / "frame_0001.png").read_bytes() != \
        got["frame_0001.png"]
    # The summary opens the output folder.
    done = w.batch_done_dialog
    assert done.isVisible() and "3 frames rendered" in job.message
    opened = []
    monkeypatch.setattr(QDesktopServices, "openUrl", lambda url: opened.append(url) or True)
    qtbot.mouseClick(done.open_folder, Qt.MouseButton.LeftButton)
    assert [u.toLocalFile() for u in opened] == [str((tmp_path / "tt").resolve())]
    assert done.open_sheet is None  # no contact sheet was asked for
    done.close()


def test_sweep_dialog_offers_numeric_fields_and_writes_the_grid_and_sheet(
        qtbot, studio, small_scene, tmp_path, monkeypatch):
    path = small_scene()
    w = studio(path)
    d = open_dialog(qtbot, w, "Render sweep…", SweepDialog)
    row = d.rows[0]
    offered = [row.path.itemText(k) for k in range(row.path.count())]
    assert "objects[0].material.shininess" in offered and "camera.fov_y_deg" in offered
    assert "lights[0].intensity" in offered and "image.width" not in offered  # set by the spec
    k = offered.index("objects[0].material.shininess")
    assert row.path.itemData(k, Qt.ItemDataRole.ToolTipRole).startswith("1 … 10000")
    row.path.setCurrentText("objects[0].material.shininess")
    assert row.range_label.text().startswith("1 … 10000")
    assert row.mode.currentData() == "range" and d.frame_count.text() == "= 5 frames"
    row.mode.setCurrentIndex(row.mode.findData("list"))
    qtbot.keyClicks(row.values, "8, 64")
    qtbot.mouseClick(button(d, "Add parameter"), Qt.MouseButton.LeftButton)
    fov = d.rows[1]
    fov.path.setCurrentText("camera.fov_y_deg")
    fov.start.setValue(30)
    fov.stop.setValue(50)
    fov.count.setValue(2)
    assert d.frame_count.text() == "= 4 frames"
    d.thumbnail.setValue(64)
    d.width_spin.setValue(40)
    d.height_spin.setValue(32)
    d.samples.setValue(1)
    d.folder.setText(str(tmp_path / "sweep"))
    d.workers.setValue(2)
    click_render(qtbot, d)
    job = wait_job(qtbot, w)
    assert job.status == "ok", job.message
    spec = {"scene": scene_to_dict(w.doc.scene), "width": 40, "height": 32, "samples": 1,
            "sweep": {"grid": {"objects[0].material.shininess": [8, 64],
                               "camera.fov_y_deg": [30.0, 50.0]}},
            "contact_sheet": {"thumbnail": 64}}
    assert run_batch(spec, tmp_path / "ref", base_dir=path.parent, workers=2).ok
    got, want = files(tmp_path / "sweep"), files(tmp_path / "ref")
    assert "contact_sheet.png" in got and len([n for n in got if n.startswith("frame_")]) == 4
    assert got == want
    done = w.batch_done_dialog
    assert done.preview.pixmap() is not None and not done.preview.pixmap().isNull()
    opened = []
    monkeypatch.setattr(QDesktopServices, "openUrl", lambda url: opened.append(url) or True)
    qtbot.mouseClick(done.open_sheet, Qt.MouseButton.LeftButton)
    assert [u.toLocalFile() for u in opened] == [
        str((tmp_path / "sweep" / "contact_sheet.png").resolve())]
    done.close()


def test_bad_input_is_refused_in_the_dialog_before_anything_runs(qtbot, studio, small_scene,
                                                                 tmp_path):
    w = studio(small_scene())
    d = open_dialog(qtbot, w, "Render sweep…", SweepDialog)
    d.folder.setText(str(tmp_path / "out"))
    row = d.rows[0]

    def refused(expected: str) -> None:
        click_render(qtbot, d)
        assert d.isVisible() and d.error.isVisible()
        assert expected in d.error.text(), d.error.text()
        assert getattr(w, "last_batch", None) is None
        assert not (tmp_path / "out").exists()

    row.path.setCurrentText("objects[0].material.shinyness")
    row.set_values("8, 64")
    refused('sweep.grid["objects[0].material.shinyness"][0]: '
            "objects[0].material.shinyness: unknown key 'shinyness'")
    row.path.setCurrentText("objects[0].material.shininess")
    row.values.setText("8, -3")
    refused('sweep.grid["objects[0].material.shininess"][1]: objects[0].material.shininess:')
    row.values.setText("  ")
    refused("parameter 1: values of objects[0].material.shininess: expected at least one "
            "value, found none")
    row.values.setText("8, 64,")
    refused("parameter 1: values of objects[0].material.shininess: expected numbers or JSON "
            "values separated by commas")
    row.path.setCurrentText("objects[0]..shininess")
    refused("invalid path 'objects[0]..shininess'")
    row.path.setCurrentText("objects[0].material.shininess")
    row.values.setText("8, 64")
    d.add_row("objects[0].material.shininess")
    refused("parameter 2: objects[0].material.shininess is already swept above")
    d.remove_row(d.rows[1])
    d.scheduler.setText("nonsense")
    assert not d.workers.isEnabled()
    refused("nonsense: expected a scheduler address tcp://HOST:PORT or a scheduler file")
    d.scheduler.setText("")
    d.folder.setText("")
    refused("output folder: expected a folder")
    d.reject()
    t = open_dialog(qtbot, w, "Render turntable…", TurntableDialog)
    t.folder.setText(str(tmp_path / "out"))
    for s in t.axis:
        s.setValue(0.0)
    assert t.axis_choice.currentText() == "Custom"
    click_render(qtbot, t)
    assert t.isVisible() and "axis: expected a direction" in t.error.text()
    # A folder where the video would go: refused here, before any frame renders.
    t.axis[1].setValue(1.0)  # the Y axis again
    (tmp_path / "busy" / "turntable.mp4").mkdir(parents=True)
    t.folder.setText(str(tmp_path / "busy"))
    t.mp4.setChecked(True)
    click_render(qtbot, t)
    assert t.isVisible() and t.error.isVisible()
    assert "turntable.mp4" in t.error.text() and "folder" in t.error.text(), t.error.text()
    assert not list((tmp_path / "busy").glob("frame_*"))
    t.reject()


def test_cancel_stops_the_batch_cleanly(qtbot, studio, small_scene, tmp_path):
    w = studio(small_scene())
    before = set(dask_threads())
    d = open_dialog(qtbot, w, "Render turntable…", TurntableDialog)
    d.frames.setValue(8)
    d.width_spin.setValue(300)
    d.height_spin.setValue(300)
    d.samples.setValue(1024)  # a minute or more a frame: only a mid-frame stop is quick
    d.folder.setText(str(tmp_path / "tt"))
    d.workers.setValue(2)
    click_render(qtbot, d)
    qtbot.waitUntil(lambda: getattr(w, "last_batch", None) is not None, timeout=5000)
    job = w.last_batch
    qtbot.waitUntil(lambda: job.last_progress is not None, timeout=60000)
    assert job.dialog.isVisible() and "0 / 8 frames" in job.dialog.labelText()
    qtbot.wait(500)
    qtbot.mouseClick(button(job.dialog, "Cancel"), Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: job.status is not None, timeout=120000)
    assert job.status == "cancelled" and job.result.cancelled
    assert "turntable cancelled: 0 of 8 frames" in job.message
    assert sorted(p.name for p in (tmp_path / "tt").iterdir()) == ["batch.json"]
    assert not job.is_running() and job not in w.exports
    no_new_dask_threads(qtbot, before)
    assert getattr(w, "batch_done_dialog", None) is None


def test_a_failing_frame_is_shown_by_name(qtbot, studio, tmp_path):
    mesh = tmp_path / "tet.obj"
    mesh.write_text(TETRAHEDRON)
    scene = tmp_path / "tet.json"
    scene.write_text(json.dumps({"image": {"width": 48, "height": 48},
                                 "objects": [{"mesh": {"path": "tet.obj"}}]}))
    w = studio(scene)
    mesh.unlink()  # gone after the studio loaded it
    d = open_dialog(qtbot, w, "Render sweep…", SweepDialog)
    d.rows[0].path.setCurrentText("objects[0].material.shininess")
    d.rows[0].set_values("8, 64")
    d.samples.setValue(1)
    d.folder.setText(str(tmp_path / "out"))
    click_render(qtbot, d)
    job = wait_job(qtbot, w)
    assert job.status == "failed"
    box = w._error_box
    assert box is not None and box.isVisible() and box.windowTitle() == "Render sweep failed"
    text = box.text()
    assert text.startswith("2 of 2 frames failed in ")
    assert "frame frame_0001.png (shininess=8) after 2 attempts: ResourceError:" in text
    assert "tet.obj: mesh not found" in text
    assert not list((tmp_path / "out").glob("*.png"))
