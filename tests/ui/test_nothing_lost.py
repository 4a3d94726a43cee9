"""Nothing the user made is lost: the close prompt, autosaves, and restoring after a kill -9.

The message boxes are the real ones; a timer waits for each to appear and clicks
its button, as a person would (and saves a screenshot of it).
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from PySide6.QtCore import QTimer
from PySide6.QtWidgets import (
    QApplication,
    QFileDialog,
    QLineEdit,
    QMessageBox,
    QPushButton,
)

import crystal_studio as cs
from crystal_studio.autosave import SCENE_FILE, autosave_root, find_orphans
from crystal_studio.scene import load_scene

from .test_studio import ARTIFACTS

ROOT = Path(__file__).resolve().parents[2]
Button = QMessageBox.StandardButton


def when_shown(name, act, tries: int = 500):
    """Call ``act(widget)`` once the modal widget named ``name`` (or of class ``name``)
    is up, polling every 20 ms."""
    seen = []

    def poll(left=tries):
        box = QApplication.activeModalWidget()
        if box is not None and box.isVisible() and (
                isinstance(box, name) if isinstance(name, type) else box.objectName() == name):
            seen.append(box)
            act(box)
        elif left:
            QTimer.singleShot(20, lambda: poll(left - 1))

    QTimer.singleShot(0, poll)
    return seen


def click(button, shot: str | None = None):
    def act(box):
        if shot:
            ARTIFACTS.mkdir(parents=True, exist_ok=True)
            box.grab().save(str(ARTIFACTS / shot))
        b = box.button(button) if isinstance(button, Button) else box.findChild(
            QPushButton, button)
        b.click()

    return act


def shininess_editor(w):
    from ui.fields import FieldEditor

    return next(e for e in w.findChildren(FieldEditor)
                if e.path == "objects[0].material.shininess")


def edit(w, value=77.0):
    shininess_editor(w).spin.setValue(value)  # what typing in the spin box does
    assert w.doc.model.dirty and w.isWindowModified()


def session_folder(w) -> Path:
    return w.autosave.session.folder


# --- the close prompt -------------------------------------------------------------------

def test_close_cancel_keeps_the_window_and_the_changes(qtbot, studio, small_scene):
    path = small_scene()
    w = studio(path, confirm_close=True)
    edit(w)
    seen = when_shown("unsavedChangesBox", click(Button.Cancel, "close-prompt.png"))
    assert w.close() is False
    assert seen, "no prompt was shown"
    box = seen[0]
    assert "small.json" in box.text()
    assert {box.standardButton(b) for b in box.buttons()} == {Button.Save, Button.Discard,
                                                              Button.Cancel}
    assert w.isVisible() and w.doc.model.dirty
    assert w.doc.scene.objects[0].material.shininess == 77.0
    assert session_folder(w).is_dir()  # still this session's, still autosaving


def test_close_discard_closes_and_leaves_the_file_and_no_autosave(qtbot, studio, small_scene):
    path = small_scene()
    before = path.read_bytes()
    w = studio(path, confirm_close=True)
    edit(w)
    folder = session_folder(w)
    when_shown("unsavedChangesBox", click(Button.Discard))
    assert w.close() is True
    assert path.read_bytes() == before
    assert not folder.exists() and find_orphans() == []


def test_close_save_writes_the_file_then_closes(qtbot, studio, small_scene):
    path = small_scene()
    w = studio(path, confirm_close=True)
    edit(w, 55.0)
    when_shown("unsavedChangesBox", click(Button.Save))
    assert w.close() is True
    assert cs.load_scene(path).objects[0].material.shininess == 55.0


def _answer_save_as(name: Path | None):
    """Cancel the Save As dialog, or type ``name`` into its file name box and press Save.

    Typing, not ``selectFile``: Qt's ``selectFile`` leaves the box alone while it has the
    keyboard focus, and ``accept()`` with an empty box keeps the dialog open (which
    hung CI once the window manager-less Xvfb gave the dialog focus in time).
    """

    def act(dialog):
        if name is None:
            dialog.reject()
            return
        box = dialog.findChild(QLineEdit, "fileNameEdit")
        box.setText(str(name))
        dialog.accept()
        assert not dialog.isVisible(), f"the Save As dialog did not take {name}"

    return act


def test_close_save_of_an_untitled_scene_asks_for_a_name(qtbot, studio, tmp_path):
    w = studio(confirm_close=True)  # the default preset: no file yet
    edit(w, 42.0)
    # Save, then cancel the Save As dialog: nothing is closed or lost.
    when_shown("unsavedChangesBox", click(Button.Save))
    when_shown(QFileDialog, _answer_save_as(None))
    assert w.close() is False
    assert w.isVisible() and w.doc.model.dirty
    # Save again and give a name: written there, then closed.
    target = tmp_path / "mine.json"
    when_shown("unsavedChangesBox", click(Button.Save))
    when_shown(QFileDialog, _answer_save_as(target))
    assert w.close() is True
    assert cs.load_scene(target).objects[0].material.shininess == 42.0


def test_a_failed_save_on_close_keeps_the_window_and_the_old_file(qtbot, studio, small_scene,
                                                                   monkeypatch):
    path = small_scene()
    before = path.read_bytes()
    w = studio(path, confirm_close=True)
    edit(w, 66.0)

    def full_disk(*_a, **_k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full_disk)  # the save fails as on a full disk
    when_shown("unsavedChangesBox", click(Button.Save))
    assert w.close() is False
    monkeypatch.undo()
    assert w.isVisible() and w.doc.model.dirty
    assert "No space left" in (w.last_error or "")
    assert path.read_bytes() == before
    assert not [p for p in path.parent.iterdir() if p.name.endswith(".tmp")]


# --- autosave ---------------------------------------------------------------------------

def test_autosave_while_dirty_cleared_on_save_removed_on_close(qtbot, studio, small_scene,
                                                               settings):
    settings.setValue("autosave/interval_s", 0.2)
    path = small_scene()
    w = studio(path)
    auto = w.autosave.path
    assert auto.parent.parent == autosave_root()
    assert not auto.exists()  # nothing unsaved yet
    edit(w, 91.0)
    qtbot.waitUntil(auto.exists, timeout=5000)
    data = json.loads(auto.read_text(encoding="utf-8"))
    assert data["original"] == str(path)
    assert cs.load_scene(data["scene"]).objects[0].material.shininess == 91.0
    assert w.save()
    assert not auto.exists()  # saved: nothing to restore
    edit(w, 92.0)
    qtbot.waitUntil(auto.exists, timeout=5000)
    w.doc.undo_stack.undo()  # back to the saved state
    assert not w.doc.model.dirty and not auto.exists()
    folder = auto.parent
    w.close()
    assert not folder.exists()


CHILD = textwrap.dedent("""
    import json, sys
    from PySide6.QtCore import QSettings, QTimer
    from PySide6.QtWidgets import QApplication
    app = QApplication(sys.argv[:1])
    settings = QSettings(sys.argv[2], QSettings.Format.IniFormat)
    settings.setValue("autosave/interval_s", 0.3)
    from crystal_studio.scene.io import scene_to_dict
    from ui.fields import FieldEditor
    from ui.main_window import MainWindow
    w = MainWindow(sys.argv[1], settings=settings)
    w.show()

    def edit():
        eds = {e.path: e for e in w.findChildren(FieldEditor)}
        eds["objects[0].material.shininess"].spin.setValue(123.0)
        rot = eds["objects[0].transform.rotate_deg[1]"].slider
        rot.setSliderDown(True)
        for v in range(rot.value(), rot.value() + 200, 40):
            rot.setValue(v)
        rot.setSliderDown(False)

    def report():
        if w.autosave.session.saved_at is None:
            QTimer.singleShot(50, report)
            return
        print(json.dumps(scene_to_dict(w.doc.scene)), flush=True)

    QTimer.singleShot(300, edit)
    QTimer.singleShot(400, report)
    app.exec()
""")


def _crash_a_studio(path: Path, tmp_path: Path) -> dict:
    """Run a studio in a child process, edit, wait for its autosave, kill -9 it."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(path),
                              str(tmp_path / "child-settings.ini")],
                             stdout=subprocess.PIPE, text=True, env=env)
    try:  # wait for its line, but not for ever: a stuck child fails the test
        ready, _, _ = select.select([child.stdout], [], [], 120)
        line = child.stdout.readline() if ready else ""
    finally:
        child.send_signal(signal.SIGKILL)
        assert child.wait(60) == -signal.SIGKILL
        child.stdout.close()
    assert line, "the child studio never autosaved"
    return json.loads(line)


@pytest.mark.slow
def test_after_a_kill_9_the_next_start_offers_and_restores_the_edit(qtbot, studio,
                                                                   small_scene, tmp_path):
    path = small_scene()
    edited = load_scene(_crash_a_studio(path, tmp_path), base_dir=path.parent)
    assert edited.objects[0].material.shininess == 123.0
    assert edited.objects[0].transform.rotate_deg[1] != 0
    (orphan,) = find_orphans()
    old_folder = orphan.folder
    orphan.release()

    seen = when_shown("restoreAutosaveBox", click("restoreButton", "restore-offer.png"))
    w = studio()  # a fresh start on the default preset
    qtbot.waitUntil(lambda: bool(seen), timeout=10000)
    assert "small.json" in seen[0].text()
    qtbot.waitUntil(lambda: w.doc.scene == edited, timeout=5000)
    assert w.doc.model.path == path and w.doc.model.dirty
    assert w.windowTitle().startswith("small.json") and w.isWindowModified()
    assert w.doc.scene.base_dir == path.parent
    # This session holds the work now; the crashed one's copy is gone.
    assert w.autosave.path.exists() and not old_folder.exists()
    assert find_orphans() == []
    w.doc.undo_stack.undo()  # nothing to undo into: still unsaved
    assert w.doc.model.dirty


@pytest.mark.slow
def test_discarding_the_offer_deletes_the_autosave(qtbot, studio, small_scene, tmp_path):
    path = small_scene()
    _crash_a_studio(path, tmp_path)
    (orphan,) = find_orphans()
    old_folder = orphan.folder
    assert (old_folder / SCENE_FILE).exists()
    orphan.release()
    seen = when_shown("restoreAutosaveBox", click("discardButton"))
    w = studio()
    qtbot.waitUntil(lambda: bool(seen), timeout=10000)
    qtbot.waitUntil(lambda: not old_folder.exists(), timeout=5000)
    assert w.doc.scene == cs.load_scene("crystal-sphere") and not w.doc.model.dirty
    assert find_orphans() == []
