"""Output a user can trust and images to compare.

Save Image suggests the user output folder and the document's name, remembers size,
samples, format and folder, and says "Saved NAME — Show in folder"; an EXR holds RGBA,
depth, normal and object id; the turntable keeps the floor still; the render panel's
snapshot A/B split, exposure, false colour and histogram change what is drawn only;
Help lists every shortcut.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt, QTimer, QUrl
from PySide6.QtGui import QDesktopServices
from PySide6.QtWidgets import QApplication, QDialogButtonBox, QMessageBox

import crystal_studio as cs
from crystal_studio import display
from crystal_studio.batch.plan import frame_scene, plan_batch
from crystal_studio.presets import preset_path
from renderer.color import srgb8_to_linear, to_srgb8
from ui.dialogs import SaveImageDialog, TurntableDialog
from ui.dialogs.about import ShortcutsDialog, version
from ui.dialogs.save_image import FORMATS, OUTPUT_DIR_ENV
from ui.render_panel import RenderPanel
from ui.worker import RenderedFrame, rgb_to_qimage

from .conftest import wait_final
from .test_batch_dialogs import click_render, menu_action, wait_job
from .test_studio import qimage_array

ARTIFACTS = Path(os.environ.get("CRYSTAL_STUDIO_ARTIFACTS", "out/test-artifacts"))
EXR = next(k for k, v in FORMATS.items() if v == ".exr")


@pytest.fixture
def output_dir(tmp_path, monkeypatch):
    """The user output folder of these tests (not made yet: a save makes it)."""
    out = tmp_path / "Pictures" / "Crystal Studio"
    monkeypatch.setenv(OUTPUT_DIR_ENV, str(out))
    return out


def save_button(d):
    return d.buttons.button(QDialogButtonBox.StandardButton.Save)


def finished_export(qtbot, window, timeout=120000):
    qtbot.waitUntil(lambda: not window.exports, timeout=timeout)


# --- Save Image -----------------------------------------------------------------------------


def test_save_image_suggests_the_output_folder_and_remembers_the_last_choice(
        qtbot, studio, small_scene, tmp_path, output_dir, monkeypatch):
    scene_file = small_scene(name="gem-study.json")  # the asset folder is tmp_path
    w = studio(scene_file)
    d = w.save_image_dialog()
    qtbot.waitUntil(d.isVisible)
    assert Path(d.path.text()) == output_dir / "gem-study.png"  # not beside the scene
    assert (d.width_spin.value(), d.height_spin.value(), d.samples.value()) == (96, 72, 16)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    d.grab().save(str(ARTIFACTS / "save-image-dialog.png"))
    # The user picks a size, samples, EXR and another folder; Save renders and writes.
    d.width_spin.setValue(120)
    d.height_spin.setValue(90)
    d.samples.setValue(2)
    d.format.setCurrentText(EXR)
    assert Path(d.path.text()) == output_dir / "gem-study.exr"
    renders = tmp_path / "renders"
    renders.mkdir()
    d.path.setText(str(renders / "gem-study.exr"))
    qtbot.mouseClick(save_button(d), Qt.MouseButton.LeftButton)
    assert not d.isVisible()
    finished_export(qtbot, w)
    assert (renders / "gem-study.exr").is_file()
    # "Saved gem-study.exr — Show in folder", non-modal, in the status bar
    notice = w.saved_notice
    assert notice.isVisible() and notice.label.text() == "Saved gem-study.exr —"
    assert notice.folder_url() == QUrl.fromLocalFile(str(renders.resolve()))
    w.statusBar().grab().save(str(ARTIFACTS / "saved-notice.png"))
    opened = []
    monkeypatch.setattr(QDesktopServices, "openUrl", lambda url: opened.append(url) or True)
    qtbot.mouseClick(notice.button, Qt.MouseButton.LeftButton)
    assert [u.toLocalFile() for u in opened] == [str(renders.resolve())]
    # Opened again: the same size, samples, format and folder; a name that is not taken.
    d2 = w.save_image_dialog()
    qtbot.waitUntil(d2.isVisible)
    assert (d2.width_spin.value(), d2.height_spin.value(), d2.samples.value()) == (120, 90, 2)
    assert d2.format.currentText() == EXR
    assert Path(d2.path.text()) == renders / "gem-study-2.exr"
    d2.reject()
    # ... also in the next session (a new dialog on the same settings)
    again = SaveImageDialog(w.doc.scene, "other", w.settings, w)
    assert Path(again.path.text()) == renders / "other.exr" and again.samples.value() == 2
    again.deleteLater()


def test_save_image_into_the_default_folder_makes_it_and_refuses_a_missing_one(
        qtbot, studio, small_scene, tmp_path, output_dir):
    w = studio(small_scene(name="ring.json"))
    d = w.save_image_dialog()
    qtbot.waitUntil(d.isVisible)
    d.path.setText(str(tmp_path / "no" / "such" / "ring.png"))
    qtbot.mouseClick(save_button(d), Qt.MouseButton.LeftButton)
    assert d.isVisible() and "output folder does not exist" in d.error.text()
    d.path.setText(str(output_dir / "ring.png"))
    d.width_spin.setValue(32)
    d.height_spin.setValue(24)
    d.samples.setValue(1)
    qtbot.mouseClick(save_button(d), Qt.MouseButton.LeftButton)
    assert not d.isVisible()
    finished_export(qtbot, w)
    from PIL import Image

    with Image.open(output_dir / "ring.png") as im:
        assert im.size == (32, 24)
    assert w.saved_notice.label.text() == "Saved ring.png —"
    # the next suggestion is a new name; the old one is replaced only when the user says so
    d = w.save_image_dialog()
    qtbot.waitUntil(d.isVisible)
    assert Path(d.path.text()) == output_dir / "ring-2.png"
    d.path.setText(str(output_dir / "ring.png"))
    asked = []

    def answer_no():
        box = QApplication.activeModalWidget()
        if not isinstance(box, QMessageBox):
            QTimer.singleShot(50, answer_no)
            return
        asked.append(box.text())
        box.button(QMessageBox.StandardButton.No).click()

    QTimer.singleShot(50, answer_no)
    qtbot.mouseClick(save_button(d), Qt.MouseButton.LeftButton)
    assert asked == [f"ring.png exists in {output_dir}. Replace it?"]
    assert d.isVisible() and not w.exports  # nothing renders, the file stays
    d.reject()


def test_the_studio_writes_a_multilayer_exr_and_the_display_never_changes_it(
        qtbot, studio, small_scene, tmp_path):
    openexr = pytest.importorskip("OpenEXR")
    w = studio(small_scene())
    wait_final(qtbot, w)
    tools = w.panel.view_tools
    tools.set_exposure(3.0)  # what is shown is not what is saved
    tools.set_false_colour(True)
    out = tmp_path / "shot.exr"
    job = w.save_image(out, 40, 30, 1, show_progress=False)
    with qtbot.waitSignal(job.finished, timeout=120000) as blocker:
        pass
    assert blocker.args[0] is True, blocker.args
    with openexr.File(str(out), separate_channels=True) as f:
        ch = {k: v.pixels for k, v in f.channels().items()}
    assert sorted(ch) == ["A", "B", "G", "N.x", "N.y", "N.z", "R", "Z", "object_id"]
    assert not list(tmp_path.glob("shot.*.npy"))  # the layers are in the one file
    frame = cs.render(w.doc.scene, width=40, height=30, samples=1)
    np.testing.assert_array_equal(np.stack([ch["R"], ch["G"], ch["B"]], -1), frame.rgb)
    oid = ch["object_id"]
    np.testing.assert_array_equal(oid, frame.aovs["object_id"].astype(np.float32))
    surface, background = oid >= 0, oid < 0
    assert surface.any() and background.any()
    # one sample at pixel centres: coverage is exactly 1 on the surface, 0 elsewhere
    assert (ch["A"][surface] == 1.0).all() and (ch["A"][background] == 0.0).all()
    assert np.isinf(ch["Z"][background]).all() and np.isfinite(ch["Z"][surface]).all()
    n = np.stack([ch["N.x"], ch["N.y"], ch["N.z"]], -1)
    np.testing.assert_allclose(np.linalg.norm(n[surface], axis=-1), 1.0, atol=1e-3)
    np.testing.assert_array_equal(n, frame.aovs["normal"])
    # a PNG from the same window is the render's sRGB, whatever the view shows
    png = tmp_path / "shot.png"
    job = w.save_image(png, 40, 30, 1, show_progress=False)
    with qtbot.waitSignal(job.finished, timeout=120000):
        pass
    from PIL import Image

    with Image.open(png) as im:
        np.testing.assert_array_equal(np.asarray(im), to_srgb8(frame.rgb))


# --- turntable ------------------------------------------------------------------------------


def test_turntable_dialog_keeps_the_floor_still(qtbot, studio, tmp_path, output_dir):
    data = json.loads(preset_path("teapot-shadows").read_text(encoding="utf-8"))
    data["image"].update(width=64, height=48)
    data["shading"]["shadows"] = False  # a turning teapot's shadow would move on the floor
    data["shading"]["antialiasing"]["samples"] = 1
    path = tmp_path / "teapot-on-floor.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    w = studio(path)
    menu_action(w, "Render turntable…").trigger()
    d = w.findChild(TurntableDialog)
    assert d is not None and d.isVisible()
    assert Path(d.folder.text()) == (output_dir / "teapot-on-floor-turntable").resolve()
    items = [d.still.item(k) for k in range(d.still.count())]
    assert [i.text() for i in items] == ["0: teapot", "1: floor"]
    assert [i.checkState() for i in items] == [Qt.CheckState.Unchecked, Qt.CheckState.Checked]
    # an orbiting camera: nothing can stay still
    d.rotate.setCurrentIndex(1)
    assert not d.still.isEnabled() and "still" not in d.motion()["turntable"]
    d.rotate.setCurrentIndex(0)
    assert d.still.isEnabled() and d.motion()["turntable"]["still"] == [1]
    d.frames.setValue(3)
    d.mp4.setChecked(False)
    d.workers.setValue(1)
    click_render(qtbot, d)
    job = wait_job(qtbot, w)
    assert job.status == "ok", job.message
    out = output_dir / "teapot-on-floor-turntable"
    from PIL import Image

    imgs = []
    for k in (1, 2, 3):
        with Image.open(out / f"frame_{k:04d}.png") as im:
            imgs.append(np.asarray(im).astype(int))
    spec = json.loads((out / "batch.json").read_text(encoding="utf-8"))
    plan = plan_batch({"scene": data, "turntable": {"frames": 3, "still": [1]}})
    ids = [np.asarray(cs.render(frame_scene(j), width=64, height=48, samples=1)
                      .aovs["object_id"]) for j in plan.jobs]
    floor = np.logical_and.reduce([i == 1 for i in ids])
    teapot = np.logical_or.reduce([i == 0 for i in ids])
    assert floor.sum() > 500 and teapot.sum() > 100
    for k in (1, 2):
        np.testing.assert_array_equal(imgs[k][floor], imgs[0][floor])
        assert np.abs(imgs[k][teapot] - imgs[0][teapot]).sum() > 0
    assert all(not any(p.startswith("objects[1]") for p in f["overrides"])
               for f in spec["frames"])
    w.batch_done_dialog.close()


# --- comparisons in the render panel --------------------------------------------------------


def frame(rgb: np.ndarray, generation: int, final: bool = True) -> RenderedFrame:
    rgb = np.ascontiguousarray(rgb, dtype=np.float32)
    return RenderedFrame(image=rgb_to_qimage(rgb), rgb=rgb, pass_name="full", samples=1,
                         total_samples=1, elapsed_ms=1.0, final=final, generation=generation)


@pytest.fixture
def panel(qtbot):
    p = RenderPanel()
    qtbot.addWidget(p, before_close_func=lambda _p: (_p.view_tools.stop(), _p.stop()))
    p.resize(560, 420)
    p.show()
    qtbot.waitExposed(p)
    p.view.actual_size()  # 1:1: an image pixel is a screen pixel
    return p


def shown(panel) -> tuple[np.ndarray, int, int]:
    """The view's pixels, and where the image's top-left corner is."""
    arr = qimage_array(panel.view.grab().toImage())
    return arr, int(round(panel.view.offset.x())), int(round(panel.view.offset.y()))


def settle(qtbot, tools):
    """Wait for the display worker's newest result."""
    qtbot.waitUntil(lambda: not tools._worker.busy, timeout=5000)
    qtbot.wait(20)


def test_snapshot_a_left_of_the_divider_and_live_b_right(qtbot, panel):
    tools = panel.view_tools
    assert not tools.compare_button.isEnabled()  # nothing to compare yet
    a = np.full((60, 100, 3), (0.8, 0.1, 0.05), np.float32)
    b = np.full((60, 100, 3), (0.05, 0.2, 0.9), np.float32)
    panel.show_frame(frame(a, 0))
    assert tools.take_snapshot()
    panel.begin(1)
    panel.show_frame(frame(b, 1))
    assert tools.compare_button.isEnabled() and panel.view.compare_mode == "split"
    arr, x0, y0 = shown(panel)
    a8, b8 = tuple(to_srgb8(a[0, 0])), tuple(to_srgb8(b[0, 0]))
    assert tuple(arr[y0 + 40, x0 + 20]) == a8 and tuple(arr[y0 + 40, x0 + 80]) == b8
    # drag the divider from the middle to a quarter: A's columns shrink
    v = panel.view
    mid = QPoint(int(v.divider_x()), y0 + 30)
    qtbot.mousePress(v, Qt.MouseButton.LeftButton, pos=mid)
    qtbot.mouseMove(v, QPoint(x0 + 25, y0 + 30))
    qtbot.mouseRelease(v, Qt.MouseButton.LeftButton, pos=QPoint(x0 + 25, y0 + 30))
    assert v.split == pytest.approx(0.25, abs=0.02)
    assert v.offset.x() == x0  # the drag moved the divider, not the image
    arr, _, _ = shown(panel)
    assert tuple(arr[y0 + 40, x0 + 10]) == a8 and tuple(arr[y0 + 40, x0 + 40]) == b8
    # the toggle: A alone, then B alone
    tools.set_mode("a")
    arr, _, _ = shown(panel)
    assert tuple(arr[y0 + 40, x0 + 80]) == a8
    qtbot.mouseClick(tools.compare_button, Qt.MouseButton.LeftButton)  # was on: off
    assert v.compare_mode == "off"
    arr, _, _ = shown(panel)
    assert tuple(arr[y0 + 40, x0 + 10]) == b8


def test_exposure_plus_one_doubles_linear_values_on_screen_only(qtbot, panel):
    tools = panel.view_tools
    ramp = np.linspace(0.01, 0.45, 90, dtype=np.float32)
    rgb = np.repeat(np.stack([ramp, ramp * 0.5, ramp * 0.8], -1)[None], 40, axis=0)
    panel.show_frame(frame(rgb, 0))
    before = rgb.copy()
    tools.exposure.setValue(1.0)
    settle(qtbot, tools)
    arr, x0, y0 = shown(panel)
    screen = srgb8_to_linear(arr[y0:y0 + 40, x0:x0 + 90])
    np.testing.assert_allclose(screen, 2.0 * rgb, atol=0.006)
    # the render's values (readout, saved image) are the render's
    np.testing.assert_array_equal(panel.frame.rgb, before)
    np.testing.assert_array_equal(panel.readout_values(45, 20)["rgb"], before[20, 45])
    # a new frame is shown exposed as well
    panel.show_frame(frame(rgb * 0.5, 0))
    settle(qtbot, tools)
    arr, _, _ = shown(panel)
    np.testing.assert_allclose(srgb8_to_linear(arr[y0:y0 + 40, x0:x0 + 90]), rgb, atol=0.006)
    tools.exposure.setValue(0.0)
    settle(qtbot, tools)
    arr, _, _ = shown(panel)
    np.testing.assert_array_equal(arr[y0:y0 + 40, x0:x0 + 90], to_srgb8(rgb * 0.5))


def test_false_colour_of_a_known_image_and_its_legend(qtbot, panel):
    tools = panel.view_tools
    lums = [0.0, 2.0 ** -10, 0.18, 1.0, 4.0]  # black, ≤ 1/256, mid grey, white, clipped
    rgb = np.repeat(np.repeat(np.array(lums, np.float32), 20)[None, :, None], 30, axis=0)
    rgb = np.repeat(rgb, 3, axis=2)
    panel.show_frame(frame(rgb, 0))
    tools.false_colour_action.trigger()
    assert tools.false_colour and tools.legend.isVisible()
    settle(qtbot, tools)
    arr, x0, y0 = shown(panel)
    legend = dict(display.FALSE_COLOUR_LEGEND)
    want = ["0 black", "≤ 1/256", "0.18 mid grey", "1 white", "> 1 clipped"]
    got = [tuple(int(c) for c in arr[y0 + 15, x0 + 20 * k + 10]) for k in range(5)]
    assert got == [legend[w] for w in want]
    # the legend is drawn over the top-right corner of the view
    lg = tools.legend.geometry()
    assert lg.right() <= panel.view.width() and lg.top() < 20


def test_histogram_counts_of_the_shown_image(qtbot, panel):
    tools = panel.view_tools
    rgb = np.zeros((40, 50, 3), np.float32)
    rgb[:, :30] = 0.5   # 1200 pixels at 0.5
    rgb[:, 30:40] = 2.0  # 400 above 1 (clipped)
    panel.show_frame(frame(rgb, 0))
    tools.histogram_actions["luminance"].trigger()
    settle(qtbot, tools)
    assert tools.histogram_view.isVisible()
    h = tools.histogram_data
    assert h.channels == ("Y",) and int(h.counts.sum() + h.over.sum()) == 2000
    assert int(h.over[0]) == 400 and int(h.counts[0, 0]) == 400  # the black
    np.testing.assert_array_equal(h.counts, display.histogram(rgb).counts)
    # of the shown image: +1 stop takes the 0.5s to 1.0 (the last bin), not past it
    tools.set_exposure(1.0)
    settle(qtbot, tools)
    h = tools.histogram_data
    assert int(h.counts[0, -1]) == 1200 and int(h.over[0]) == 400
    tools.histogram_actions["rgb"].trigger()
    settle(qtbot, tools)
    assert tools.histogram_data.channels == ("R", "G", "B")
    tools.histogram_actions[None].trigger()
    assert not tools.histogram_view.isVisible() and tools.histogram_data is None


def test_comparison_screenshot(qtbot, studio, small_scene, tmp_path):
    """Split A | B with false colour and the histogram, for a person to look at."""
    w = studio(small_scene(samples=2, width=320, height=240), size=(1400, 900))
    wait_final(qtbot, w)
    tools = w.panel.view_tools
    assert tools.take_snapshot()
    generation = w.worker.generation
    w.doc.set("objects[0].material.base_color", [0.2, 0.9, 0.3])
    qtbot.waitUntil(lambda: w.worker.generation > generation, timeout=10000)
    wait_final(qtbot, w)
    w.panel.view.fit()
    # A (blue, the snapshot) left of the divider, B (green, live) right of it
    arr, x0, y0 = shown(w.panel)
    r = w.panel.view.image_rect()
    cy = int(r.center().y())
    left = arr[cy, int(r.left() + 0.42 * r.width())].astype(int)
    right = arr[cy, int(r.left() + 0.58 * r.width())].astype(int)
    assert left[2] > left[1] and right[1] > right[2], (left, right)
    tools.histogram_actions["rgb"].trigger()
    settle(qtbot, tools)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    w.panel.grab().save(str(ARTIFACTS / "compare-split-histogram.png"))
    tools.false_colour_action.trigger()
    tools.histogram_actions["luminance"].trigger()
    settle(qtbot, tools)
    w.panel.grab().save(str(ARTIFACTS / "compare-split-false-colour.png"))
    assert w.panel.view.splitting() and w.panel.view.display is not None


# --- help -----------------------------------------------------------------------------------


def test_help_lists_every_shortcut_and_about_names_the_version(qtbot, studio, small_scene):
    w = studio(small_scene())
    menu_action(w, "Keyboard shortcuts…", menu="Help").trigger()
    d = w.findChild(ShortcutsDialog)
    assert d is not None and d.isVisible()
    rows = dict(d.rows)
    assert rows["Edit ▸ Undo"] == "Ctrl+Z" and rows["View ▸ Re-render"] == "F5"
    assert rows["File ▸ Save Image"] == "Ctrl+E" and rows["Help ▸ Keyboard shortcuts"] == "F1"
    table = {d.table.item(r, 0).text(): d.table.item(r, 1).text()
             for r in range(d.table.rowCount())}
    assert table == rows
    # built from the actions: a new one is listed the next time
    from PySide6.QtGui import QAction, QKeySequence

    extra = QAction("Spin the gem", w)
    extra.setShortcut(QKeySequence("Ctrl+Alt+G"))
    w.addAction(extra)
    d.close()
    menu_action(w, "Keyboard shortcuts…", menu="Help").trigger()
    d2 = next(x for x in w.findChildren(ShortcutsDialog) if x.isVisible())
    assert ("Spin the gem", "Ctrl+Alt+G") in d2.rows
    d2.close()
    from ui.dialogs.about import about_text

    assert version() == cs.__version__ and version() in about_text()
