"""Fixtures for the studio tests (pytest-qt under a real Xvfb through pytest-xvfb).

Every test here fails if it leaves a worker QThread running or a pyvista
interactor open. Windows use a throw-away QSettings file and preset folder.
"""

from __future__ import annotations

import gc
import json
import time

import pytest

from crystal_studio.presets import preset_path


@pytest.fixture(autouse=True)
def _user_dirs(tmp_path, monkeypatch):
    monkeypatch.setenv("CRYSTAL_STUDIO_USER_PRESETS", str(tmp_path / "user-presets"))
    # the user data folder (autosaves): never the real one
    monkeypatch.setenv("CRYSTAL_STUDIO_DATA", str(tmp_path / "user-data"))
    # the user output folder (Save Image, turntables): never ~/Pictures
    monkeypatch.setenv("CRYSTAL_STUDIO_OUTPUT_DIR", str(tmp_path / "user-output"))


@pytest.fixture(autouse=True)
def no_leaks(qapp):
    """Fail a test that leaks a running QThread or an open interactor."""
    from pyvista.plotting.plotter import _ALL_PLOTTERS

    from ui.worker import LIVE_THREADS

    before = set(_ALL_PLOTTERS)
    yield
    qapp.processEvents()
    gc.collect()
    running = [t for t in list(LIVE_THREADS) if t.isRunning()]
    open_plotters = [k for k, p in _ALL_PLOTTERS.items()
                     if k not in before and not getattr(p, "_closed", True)]
    for t in running:  # do not let one leak break the following tests
        t.requestInterruption()
        getattr(t, "stop", lambda: None)()
        t.wait(5000)
    assert not running, f"QThreads still running after the test: {running}"
    assert not open_plotters, f"interactors left open: {open_plotters}"


MODAL_LIMIT_S = 60.0


@pytest.fixture(autouse=True)
def no_stuck_modals(qapp):
    """Fail, instead of hanging, a test that leaves a modal dialog up.

    A test answers each dialog it opens with a timer; if that answer never lands, the
    dialog's ``exec()`` would wait for ever. A timer that fires inside any event loop,
    nested ones included, rejects a modal widget that has been up for MODAL_LIMIT_S
    and the test fails, naming it.
    """
    from PySide6.QtCore import QTimer
    from PySide6.QtWidgets import QApplication, QDialog

    stuck: list[str] = []
    seen: list = [None, 0.0]  # the modal widget now up, and since when

    def check():
        box = QApplication.activeModalWidget()
        now = time.monotonic()
        if box is not seen[0]:
            seen[:] = [box, now]
        elif box is not None and now - seen[1] > MODAL_LIMIT_S:
            stuck.append(f"{type(box).__name__} {box.objectName()!r} "
                         f"titled {box.windowTitle()!r}")
            if isinstance(box, QDialog):
                box.reject()
            else:
                box.close()
            seen[:] = [None, now]

    timer = QTimer()
    timer.timeout.connect(check)
    timer.start(500)
    yield
    timer.stop()
    assert not stuck, (f"modal dialogs left up for {MODAL_LIMIT_S:.0f} s, "
                       f"rejected by the test harness: {stuck}")


@pytest.fixture
def settings(tmp_path):
    from PySide6.QtCore import QSettings

    return QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)


@pytest.fixture
def small_scene(tmp_path):
    """The default preset at 96×72 with 2 samples (fast), as a scene file."""

    def make(samples: int = 2, width: int = 96, height: int = 72, name: str = "small.json"):
        data = json.loads(preset_path("crystal-sphere").read_text(encoding="utf-8"))
        data["image"]["width"], data["image"]["height"] = width, height
        data["shading"]["antialiasing"]["samples"] = samples
        data["objects"][0]["mesh"] = {"primitive": "uv_sphere", "segments": 32, "rings": 16}
        p = tmp_path / name
        p.write_text(json.dumps(data), encoding="utf-8")
        return p

    return make


@pytest.fixture
def studio(qtbot, settings):
    """``studio(path)`` → a shown MainWindow; closed (threads stopped) at teardown."""
    from ui.main_window import MainWindow

    windows = []

    def open_window(path=None, size=(1200, 800), confirm_close=False):
        w = MainWindow(None if path is None else str(path), settings=settings,
                       confirm_close=confirm_close)
        qtbot.addWidget(w, before_close_func=lambda _w: _w.shutdown())
        w.resize(*size)
        w.show()
        qtbot.waitExposed(w)
        qtbot.waitUntil(lambda: w.preview is not None, timeout=30000)
        windows.append(w)
        return w

    yield open_window
    for w in windows:
        w.shutdown()


def wait_final(qtbot, window, timeout=60000):
    """Wait for the final frame of the newest render."""
    qtbot.waitUntil(lambda: window.panel.final_frame is not None
                    and window.panel.final_frame.generation == window.worker.generation,
                    timeout=timeout)
    return window.panel.final_frame


def wait_opened(qtbot, window, timeout=60000):
    """Wait until the window has finished opening (files are read off the GUI thread)."""
    qtbot.waitUntil(lambda: not window.opening, timeout=timeout)
