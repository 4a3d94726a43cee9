"""The render panel tells the truth: a stale image is dimmed and says why, compiling never
holds up a scene whose kernels are ready, a drag keeps showing coarse frames, a new scene
starts fitted, and the window quits at once even while kernels compile.

A compile is made slow by holding it, not by timing: :class:`HeldCompiler` is the studio's
:class:`~ui.worker.KernelCompiler` with the noise group's compile replaced by one that ends
when the test sets a :class:`threading.Event` (the seam is ``start_compile``).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import Qt

import crystal_studio as cs
import ui.worker as uw
from crystal_studio.scene import set_by_path

from .conftest import wait_final
from .test_render_storm import editor
from .test_studio import ARTIFACTS, qimage_array

ROOT = Path(__file__).resolve().parents[2]
#: A material slider whose edits re-render without touching the 3D preview.
IOR = "objects[0].material.crystal.ior"


class HeldCompile:
    """A compile that is still running until ``gate`` is set (then it succeeded)."""

    def __init__(self, gate: threading.Event):
        self.gate = gate
        self.killed = False

    def poll(self):
        return 0 if self.gate.is_set() else (-9 if self.killed else None)

    def kill(self):
        self.killed = True


class HeldCompiler(uw.KernelCompiler):
    """The studio's compiler, except that ``group`` counts as not compiled and its compile
    ends only when ``gate`` is set; every other group compiles as in the studio."""

    def __init__(self, gate: threading.Event, group: str = "noise"):
        self.gate, self.group = gate, group
        super().__init__(start_compile=self._start,
                         is_cached=lambda g: g != group and uw.group_cached(g))

    def _start(self, group: str, background: bool):
        if group == self.group:
            return HeldCompile(self.gate)
        return self.start_child(group, background)


@pytest.fixture
def held(monkeypatch):
    """The noise group's compile, held until the returned event is set."""
    gate = threading.Event()
    monkeypatch.setattr(uw, "make_compiler", lambda: HeldCompiler(gate))
    yield gate
    gate.set()


def small(name: str, width: int = 96, height: int = 72, samples: int = 2):
    """A bundled preset at a small size (fast to render)."""
    s = cs.load_scene(name)
    for path, value in (("image.width", width), ("image.height", height),
                        ("shading.antialiasing.samples", samples)):
        s = set_by_path(s, path, value)
    return s


def seconds_in(text: str) -> int:
    return int(re.search(r"… (\d+) s", text).group(1))


def test_a_stale_render_shows_the_compile_it_waits_for_and_ready_scenes_still_render(
        qtbot, studio, held, small_scene):
    w = studio(small_scene())
    panel = w.panel
    first = wait_final(qtbot, w)
    assert "done in" in panel.status.text() and not panel.view.dimmed
    sphere = qimage_array(panel.view.image)

    # Marble needs the noise kernels, whose compile is held: the sphere stays on screen,
    # dimmed, saying what it waits for, and the seconds tick.
    w.doc.replace(small("marble-teapot"), "Apply preset marble-teapot")
    qtbot.waitUntil(lambda: panel.busy_message.startswith(
        "compiling marble/wood noise shader (first use)…"), timeout=10000)
    assert panel.view.dimmed and panel.view.message == panel.busy_message
    assert panel.status.text() == panel.busy_message  # no "done" anywhere
    assert panel.frame.generation == first.generation < w.worker.generation
    t0 = seconds_in(panel.busy_message)
    qtbot.waitUntil(lambda: seconds_in(panel.busy_message) >= t0 + 1, timeout=3000)
    qtbot.wait(300)  # the overlay painted
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    panel.grab().save(str(ARTIFACTS / "render-compiling.png"))
    dimmed = qimage_array(panel.view.grab().toImage()).astype(float)
    panel.view.dimmed = False
    plain = qimage_array(panel.view.grab().toImage()).astype(float)
    panel.view.dimmed = True
    assert dimmed.mean() < 0.7 * plain.mean()  # visibly darker

    # A scene whose kernels are ready renders at once, the compile held all along.
    w.doc.replace(small("crystal-sphere"), "Apply preset crystal-sphere")
    final = wait_final(qtbot, w, timeout=30000)
    assert not held.is_set()
    assert not panel.view.dimmed and panel.busy_message == ""
    assert re.search(r"done in \d+\.\d\d s", panel.status.text())
    assert w.worker.compiler.missing(["noise"])  # still compiling in the background

    # Re-render always does something visible: at once the status says so.
    gen = w.worker.generation
    qtbot.mouseClick(panel.rerender_button, Qt.MouseButton.LeftButton)
    assert w.worker.generation == gen + 1 and panel.status.text().startswith("rendering…")
    wait_final(qtbot, w)

    # Back to marble: "compiling" again, the seconds counted from the compile's start.
    asked = time.monotonic()
    w.doc.replace(small("marble-teapot"), "Apply preset marble-teapot")
    qtbot.waitUntil(lambda: panel.busy_message.startswith("compiling marble"), timeout=10000)
    assert panel.view.dimmed and seconds_in(panel.busy_message) >= t0 + 1
    qtbot.wait(500)
    held.set()  # the compile ends: marble renders and replaces the old image
    final = wait_final(qtbot, w, timeout=120000)
    assert final.generation == w.worker.generation > first.generation
    assert not panel.view.dimmed and panel.busy_message == ""
    total = float(re.search(r"done in (\d+\.\d\d) s", panel.status.text()).group(1))
    assert total >= 0.5 and total <= time.monotonic() - asked + 0.05  # request → final
    assert panel.last_total_s == pytest.approx(total, abs=0.01)
    assert not np.array_equal(qimage_array(panel.view.image), sphere)


def test_a_drag_shows_coarse_frames_before_release(qtbot, studio, small_scene):
    # Large enough that its coarse pass (~15 ms idle, some 100 ms on two busy cores) is
    # about as long as the edits come (~30 ms): if each edit stopped the running render,
    # few frames or none would land until the release.
    w = studio(small_scene(samples=4, width=800, height=600))
    panel = w.panel
    wait_final(qtbot, w)
    slider = editor(w, IOR).slider
    shown0 = len(panel.frames_shown)
    gen0 = w.worker.generation
    slider.setSliderDown(True)
    t0 = time.monotonic()
    v, step = slider.value(), 15  # 1.5 % of the range (0.03): a new value each time
    landed = []  # (seconds into the drag, generation) of each frame shown while dragging
    seen = shown0
    while time.monotonic() - t0 < 1.5:
        v = v + step if slider.minimum() <= v + step <= slider.maximum() else v - step
        slider.setValue(v)
        qtbot.wait(20)
        for g, _p, _n in panel.frames_shown[seen:]:
            landed.append((time.monotonic() - t0, g))
        seen = len(panel.frames_shown)
    requests = w.worker.generation - gen0
    slider.setSliderDown(False)
    gens = sorted({g for _t, g in landed if g > gen0})
    print(f"drag: {requests} requests, frames of {len(gens)} of them shown while dragging "
          f"at {[round(t, 2) for t, _g in landed]}")
    assert requests >= 10  # the edits really streamed (~40 on an idle machine)
    assert len(gens) >= 3, "the render froze during the drag"
    times = [t for t, g in landed if g > gen0]
    assert max(np.diff([0.0, *times, 1.5])) < 1.0  # no long freeze (~0.3 s on 2 busy cores)
    # The last edit renders in full after the release.
    final = wait_final(qtbot, w)
    assert final.generation == w.worker.generation
    assert w.doc.get(IOR) == editor(w, IOR).spin.value()


def test_zoom_resets_when_a_preset_replaces_the_scene(qtbot, studio, small_scene):
    from crystal_studio.presets import preset_path

    w = studio(small_scene())
    view = w.panel.view
    wait_final(qtbot, w)
    view.actual_size()
    view.zoom = 3.0  # zoomed in, as the wheel leaves it
    view.fit_mode = False
    w.doc.set("objects[0].material.shininess", 33.0)  # an edit keeps the zoom
    wait_final(qtbot, w)
    assert not view.fit_mode and view.zoom == 3.0
    gen, before = w.worker.generation, w.doc.scene
    w.apply_preset("bundled:marble-teapot", preset_path("marble-teapot"))
    qtbot.waitUntil(lambda: w.doc.scene is not before, timeout=30000)  # made off the GUI thread
    assert w.doc.scene.source == "marble-teapot"
    assert view.fit_mode
    qtbot.waitUntil(lambda: view.image is not None and view.image.width() == 800
                    and w.panel.frame.generation > gen, timeout=120000)
    fit = min(view.width() / view.image.width(), view.height() / view.image.height())
    assert view.zoom == pytest.approx(fit)


QUIT_SCRIPT = r"""
import json, os, sys, time
from PySide6.QtCore import QSettings, QTimer
from PySide6.QtWidgets import QApplication
import ui.worker as uw

# The noise, toon, readout and Voronoi groups count as not compiled, and their children
# compile for real into an empty cache folder: a background compile runs at the close.
EMPTY = sys.argv[2]
uw.make_compiler = lambda: uw.KernelCompiler(
    is_cached=lambda g: g not in ("noise", "toon", "aovs", "voronoi") and uw.group_cached(g),
    env=dict(os.environ, NUMBA_CACHE_DIR=EMPTY))
app = QApplication([])
from ui.main_window import MainWindow

w = MainWindow(None, settings=QSettings(sys.argv[1], QSettings.Format.IniFormat),
               confirm_close=False)
w.show()

def close_when_compiling():
    c = w.worker.compiler
    running = c.pids()
    if not running or w.preview is None:
        QTimer.singleShot(50, close_when_compiling)
        return
    t = time.time()
    w.close()  # closeEvent: settings saved, every thread stopped, compiles killed
    print(json.dumps({"children": running, "closed_at": t, "close_s": time.time() - t}),
          flush=True)

QTimer.singleShot(0, close_when_compiling)
QTimer.singleShot(120000, app.quit)
app.exec()
"""


def test_the_window_quits_at_once_while_kernels_compile(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-c", QUIT_SCRIPT, str(tmp_path / "s.ini"),
                             str(tmp_path / "empty-cache")], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=180)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    exited = time.time()
    lines = [ln for ln in out.splitlines() if ln.startswith("{")]
    assert lines, f"never closed; stderr:\n{err[-3000:]}"
    report = json.loads(lines[-1])
    took = exited - report["closed_at"]
    print(f"quit: the process ended {took:.2f} s after the close, which took "
          f"{report['close_s']:.2f} s ({len(report['children'])} compiles running)")
    assert proc.returncode == 0, err[-3000:]
    assert report["close_s"] < 1.0  # nothing waits for a compile or a render
    # The rest is the interpreter's, Qt's and VTK's teardown: 1.1-1.8 s on 2 busy cores.
    assert took < 3.0, f"the process lived {took:.1f} s after the window closed"
    for pid in report["children"]:  # the compiles were killed, not left running
        assert not Path(f"/proc/{pid}").exists() or "zombie" in Path(
            f"/proc/{pid}/status").read_text().lower(), pid
    # The killed compiles are marked partial in their cache, so the next start redoes them.
    assert list((tmp_path / "empty-cache").rglob("warm-*.partial"))
