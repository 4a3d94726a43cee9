"""Autosave sessions: locked while alive, found after a kill -9, removed on a clean exit."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import crystal_studio as cs
from crystal_studio import autosave as A
from crystal_studio.errors import SceneError
from crystal_studio.scene import set_by_path

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def data_dir(tmp_path, monkeypatch):
    data = tmp_path / "data"
    monkeypatch.setenv("CRYSTAL_STUDIO_DATA", str(data))
    return data


def test_root_follows_the_data_folder_override(data_dir):
    assert A.autosave_root() == data_dir / "autosave"


def test_a_live_session_is_not_an_orphan_and_a_clean_close_removes_it(data_dir):
    s = A.AutosaveSession()
    assert s.folder.parent == data_dir / "autosave"
    session = json.loads((s.folder / A.SESSION_FILE).read_text())
    assert session["pid"] == os.getpid() and session["format"] == A.FORMAT
    s.save(cs.load_scene("crystal-sphere"), None)
    assert s.path.is_file()
    # Another process (a second studio) sees it locked, so it offers nothing.
    out = subprocess.run([sys.executable, "-c", "from crystal_studio.autosave import "
                          "find_orphans; print(len(find_orphans()))"],
                         capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.stdout.strip() == "0"
    s.close()
    assert not s.folder.exists()
    s.close()  # idempotent


def test_saving_clearing_and_reloading_round_trip(data_dir, tmp_path):
    scene = set_by_path(cs.load_scene("crystal-sphere"), "objects[0].material.shininess", 123.0)
    s = A.AutosaveSession()
    s.save(scene, tmp_path / "gem.json")
    s.clear()
    assert not s.path.exists()
    s.save(scene, tmp_path / "gem.json")
    # Pretend the session died: let go of its lock without the clean exit.
    s._lock.release()
    (orphan,) = A.find_orphans()
    assert orphan.original == tmp_path / "gem.json" and orphan.title == "gem.json"
    assert orphan.pid == os.getpid()
    restored = orphan.load()
    assert restored == scene
    assert restored.base_dir == scene.base_dir and restored.source == "crystal-sphere"
    orphan.discard()
    assert not s.folder.exists() and A.find_orphans() == []


def test_an_ended_session_without_an_autosave_is_removed_quietly(data_dir):
    s = A.AutosaveSession()
    s._lock.release()
    assert A.find_orphans() == []
    assert not s.folder.exists()


def test_an_unreadable_autosave_is_reported_and_kept_aside(data_dir):
    s = A.AutosaveSession()
    s.path.write_text("{not json", encoding="utf-8")
    s._lock.release()
    (orphan,) = A.find_orphans()
    with pytest.raises(SceneError, match="autosave.json: cannot read the autosave"):
        orphan.load()
    kept = orphan.keep_broken()
    assert kept.name.endswith(".broken") and (kept / A.SCENE_FILE).read_text() == "{not json"
    assert A.find_orphans() == []  # never offered again, never deleted


def test_an_autosave_that_does_not_validate_names_the_file_and_the_path(data_dir):
    s = A.AutosaveSession()
    s.save(cs.load_scene("crystal-sphere"), None)
    data = json.loads(s.path.read_text())
    data["scene"]["camera"]["fov_y_deg"] = "wide"
    s.path.write_text(json.dumps(data), encoding="utf-8")
    s._lock.release()
    (orphan,) = A.find_orphans()
    with pytest.raises(SceneError) as err:
        orphan.load()
    assert str(s.path) in str(err.value) and "camera.fov_y_deg" in str(err.value)


def test_an_unwritable_data_folder_is_one_clear_error(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("CRYSTAL_STUDIO_DATA", str(blocker))
    with pytest.raises(SceneError, match="cannot create the autosave folder"):
        A.AutosaveSession()


def test_a_failing_autosave_write_keeps_the_previous_autosave(data_dir, monkeypatch):
    s = A.AutosaveSession()
    first = cs.load_scene("crystal-sphere")
    s.save(first, None)
    before = s.path.read_bytes()

    def full_disk(*_a, **_k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full_disk)
    with pytest.raises(SceneError, match="No space left"):
        s.save(set_by_path(first, "objects[0].material.shininess", 5.0), None)
    monkeypatch.undo()
    assert s.path.read_bytes() == before
    assert not [p for p in s.folder.iterdir() if p.name.endswith(".tmp")]
    s.close()


CHILD = textwrap.dedent("""
    import sys, time
    import crystal_studio as cs
    from crystal_studio.autosave import AutosaveSession
    from crystal_studio.scene import set_by_path
    s = AutosaveSession()
    s.save(set_by_path(cs.load_scene("crystal-sphere"), "camera.fov_y_deg", 33.0), sys.argv[1])
    print(s.folder, flush=True)
    time.sleep(600)
""")


def test_a_session_killed_with_sigkill_is_found_and_restores(data_dir, tmp_path):
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(tmp_path / "scene.json")],
                             stdout=subprocess.PIPE, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        folder = Path(child.stdout.readline().strip())
        assert A.find_orphans() == []  # alive: its lock is held
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(30)
        child.stdout.close()
    (orphan,) = A.find_orphans()
    assert orphan.folder == folder and orphan.pid == child.pid
    assert orphan.load().camera.fov_y_deg == 33.0
    orphan.release()
    (again,) = A.find_orphans()  # released undecided: still there for the next start
    again.discard()
    assert not folder.exists()
