"""A render storm: 1 000 rapid edits through the real widgets while renders are in flight.

Slider drags (object rotation, light intensity), spin-box typing and arrow keys
(material shininess) change the scene the way a person does; the render worker
cancels and restarts under them. Afterwards the studio must show, pixel for pixel,
what ``crystal-studio render`` makes of the final scene, with no thread left over
and bounded memory growth.
"""

from __future__ import annotations

import ctypes
import gc
import random
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import Qt

import crystal_studio as cs
from crystal_studio.scene import save_scene, set_by_path

from .conftest import wait_final
from .test_studio import qimage_array

ROTATE = "objects[0].transform.rotate_deg[1]"
INTENSITY = "lights[0].intensity"
SHININESS = "objects[0].material.shininess"


def proc_status(key: str) -> int:
    """A number from /proc/self/status (``Threads``, or ``VmRSS`` in KiB)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise KeyError(key)


def resident_kib() -> int:
    """VmRSS after a full collection and glibc's ``malloc_trim``.

    The trim hands freed heap pages back to the system, so the figure follows live
    memory rather than the allocator's fragmentation (without it the RSS of a long
    test session swings by tens of MiB either way).
    """
    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: the plain figure
        pass
    return proc_status("VmRSS")


def editor(window, path: str):
    from ui.fields import FieldEditor

    return next(e for e in window.findChildren(FieldEditor) if e.path == path)


class Storm:
    """Edits the scene through its widgets, as fast as a person's hand at most."""

    def __init__(self, qtbot, window, seed: int):
        self.qtbot, self.w = qtbot, window
        self.rng = random.Random(seed)
        self.changes = 0
        window.doc.changed.connect(self._count)

    def _count(self, _paths) -> None:
        self.changes += 1

    def _pause(self) -> None:
        # Mostly no pause at all (events only), sometimes long enough for the 15 ms
        # render debounce to fire and a render to get going before the next edit (but
        # under the preview's 40 ms, whose VTK rebuilds would make the test minutes long).
        self.qtbot.wait(self.rng.choice((0, 0, 0, 1, 5, 20, 30)))

    def drag(self, path: str) -> None:
        slider = editor(self.w, path).slider
        slider.setSliderDown(True)  # sliderPressed: one undo step for the whole drag
        v = slider.value()
        for _ in range(self.rng.randint(3, 12)):
            v = max(slider.minimum(), min(slider.maximum(), v + self.rng.randint(-60, 60)))
            slider.setValue(v)
            self._pause()
        slider.setSliderDown(False)

    def type_shininess(self) -> None:
        spin = editor(self.w, SHININESS).spin
        spin.lineEdit().selectAll()
        # Every keystroke is an edit (keyboard tracking): "3", "37", "372".
        self.qtbot.keyClicks(spin.lineEdit(), str(self.rng.randint(2, 900)))
        self._pause()

    def arrows(self) -> None:
        spin = editor(self.w, SHININESS).spin
        key = self.rng.choice((Qt.Key.Key_Up, Qt.Key.Key_Down))
        for _ in range(self.rng.randint(1, 6)):
            self.qtbot.keyClick(spin, key)
            self._pause()

    def run(self, n_changes: int) -> None:
        goal = self.changes + n_changes
        actions = (lambda: self.drag(ROTATE), lambda: self.drag(INTENSITY),
                   self.type_shininess, self.arrows)
        while self.changes < goal:
            self.rng.choice(actions)()


def settle(qtbot, w):
    """Wait until the last edit's render is requested and has its final frame."""
    qtbot.waitUntil(lambda: not w._render_timer.isActive(), timeout=5000)
    return wait_final(qtbot, w, timeout=120000)


def running_qthreads() -> list:
    from ui.worker import LIVE_THREADS

    return [t for t in list(LIVE_THREADS) if t.isRunning()]


@pytest.mark.slow
def test_1000_rapid_edits_while_rendering_end_on_the_cli_image(qtbot, studio, small_scene,
                                                               tmp_path):
    from PIL import Image

    w = studio(small_scene(samples=16, width=200, height=150))
    started = []
    w.worker.renderStarted.connect(started.append)
    settle(qtbot, w)
    storm = Storm(qtbot, w, seed=8)
    storm.run(150)  # a short storm first: caches, buffer pools and kernel threads fill up
    settle(qtbot, w)
    rss0 = resident_kib()
    threads0, os_threads0 = threading.active_count(), proc_status("Threads")
    qthreads0 = len(running_qthreads())
    cancels0, starts0 = w.worker.cancel_count, len(started)

    storm.run(500)
    settle(qtbot, w)
    rss_half, starts_half = resident_kib(), len(started)
    storm.run(500)
    final = settle(qtbot, w)
    rss1 = resident_kib()
    print(f"storm: {storm.changes} edits, {len(started) - starts0} renders started, "
          f"{w.worker.cancel_count - cancels0} cancelled, threads {threads0} -> "
          f"{threading.active_count()} (OS {os_threads0} -> {proc_status('Threads')}), "
          f"RSS {rss0 / 1024:.0f} -> {rss_half / 1024:.0f} -> {rss1 / 1024:.0f} MiB")
    # The storm really overlapped renders: many were started and cancelled under it.
    assert storm.changes >= 1150
    assert len(started) - starts0 >= 50, "the edits came too fast for any render to start"
    assert w.worker.cancel_count - cancels0 >= 50
    # No thread growth: Python threads, QThreads and the process's OS threads.
    assert threading.active_count() == threads0
    assert len(running_qthreads()) == qthreads0
    assert proc_status("Threads") <= os_threads0
    # Bounded memory: the undo stack holds 1 000 small values, nothing keeps frames. A
    # kept 200×150 frame is about 0.5 MiB (float RGB plus its QImage), so keeping one per
    # render would grow the RSS by ~0.5 MiB × renders: over 100 MiB for the whole storm,
    # and for each half alone more than twice the bound below.
    frame_mib = 200 * 150 * (3 * 4 + 4) / 2**20
    grown_mib, second_half_mib = (rss1 - rss0) / 1024, (rss1 - rss_half) / 1024
    assert grown_mib < 64, f"RSS grew {grown_mib:.0f} MiB over the storm"
    half_leak_mib = (len(started) - starts_half) * frame_mib
    assert second_half_mib < max(16.0, half_leak_mib / 2), (
        f"RSS grew {second_half_mib:.0f} MiB over the last 500 edits "
        f"({len(started) - starts_half} renders)")

    # The final frame is the final scene, and it is what the command line renders.
    scene = w.doc.scene
    assert scene.objects[0].transform.rotate_deg[1] == editor(w, ROTATE).spin.value()
    assert final.generation == w.worker.generation
    ref = cs.render(scene)
    np.testing.assert_array_equal(final.rgb, ref.rgb)
    path = tmp_path / "final.json"
    save_scene(scene, path)
    out = tmp_path / "cli.png"
    subprocess.run([sys.executable, "-c", "import sys; from crystal_studio.cli import main; "
                    "sys.exit(main())", "render", str(path), "-o", str(out), "--quiet"],
                   check=True, timeout=600)
    shown = qimage_array(w.panel.view.image)
    with Image.open(out) as im:
        np.testing.assert_array_equal(shown, np.asarray(im.convert("RGB")))
    assert shown.std() > 5


def test_a_cancelled_render_emits_nothing_after_it_stops(qtbot, small_scene):
    from ui.worker import RenderWorker

    worker = RenderWorker(warm_up=False)
    events = []  # appended from the worker thread itself (direct connections)
    direct = Qt.ConnectionType.DirectConnection
    worker.frameReady.connect(
        lambda f: events.append(("final" if f.final else "frame", f.generation)), direct)
    worker.cancelled.connect(lambda g: events.append(("cancelled", g)), direct)
    worker.start()
    try:
        scene = cs.load_scene(small_scene(samples=256, width=200, height=150))
        first = worker.request(scene, 200, 150, 256)
        qtbot.waitUntil(lambda: ("frame", first) in events, timeout=60000)  # in flight
        second = worker.request(set_by_path(scene, "objects[0].material.shininess", 9.0),
                                200, 150, 2)
        qtbot.waitUntil(lambda: ("final", second) in events, timeout=60000)
    finally:
        assert worker.stop()
    assert not worker.isRunning()
    stopped = events.index(("cancelled", first))
    assert ("final", first) not in events
    assert all(g != first for _k, g in events[stopped + 1:])  # nothing after the cancel
    assert worker.cancel_count == 1
