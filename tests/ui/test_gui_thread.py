"""The window only does window work: no heavy work on the GUI thread while files open.

A watchdog timer on the GUI thread fires every millisecond; the longest gap between two
firings is the longest the event loop was kept from running (a handler, a paint, a slot).
Other threads (render, open, thumbnails) hold the GIL at times; the test asks Python to
switch threads every 0.5 ms so that what is measured is the GUI thread's own work.

Opening a 405 000-triangle OBJ, applying a preset and dragging a slider must never stall
it for :data:`HEAVY_LIMIT_MS`: reading that mesh, its tangent frames or compiling the
scene on the GUI thread takes seconds, and fails this. The 60 Hz goal
(:data:`FRAME_LIMIT_MS`) is printed, not asserted: on Mesa llvmpipe (software GL) one VTK
preview frame alone takes 25–100 ms on two cores, and the docks' rebuild after a whole
scene change 100–700 ms (see the printed worst gaps and the phase they fell in).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from PySide6.QtCore import QTimer

from .conftest import wait_final, wait_opened

#: One frame at 60 Hz: the goal, printed with how many gaps exceed it.
FRAME_LIMIT_MS = 16.0
#: A stall this long is work that belongs in a worker thread (reading the test's mesh and
#: compiling its scene take 2–3 s on two cores; a dock rebuild under load up to ~0.7 s).
HEAVY_LIMIT_MS = 1000.0


class Watchdog:
    """Records the gaps between the firings of a 1 ms GUI-thread timer."""

    def __init__(self):
        self.timer = QTimer()
        self.timer.setInterval(1)
        self.timer.timeout.connect(self._tick)
        self.gaps: list[tuple[float, str]] = []
        self.phase = "start"
        self._last = None

    def _tick(self) -> None:
        now = time.perf_counter()
        if self._last is not None:
            self.gaps.append(((now - self._last) * 1e3, self.phase))
        self._last = now

    def __enter__(self):
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(0.0005)
        self.timer.start()
        return self

    def __exit__(self, *exc):
        self.timer.stop()
        sys.setswitchinterval(self._switch)

    def worst(self, n: int = 5) -> list[tuple[float, str]]:
        return sorted(self.gaps, reverse=True)[:n]


def _grid_obj(path, n: int) -> None:
    """An n × n quad grid (2 n² triangles) with UVs, as an OBJ."""
    u = np.linspace(0.0, 1.0, n + 1)
    x, y = np.meshgrid(u, u)
    z = 0.1 * np.sin(6 * x) * np.cos(5 * y)
    v = np.stack([x.ravel() - 0.5, y.ravel() - 0.5, z.ravel()], 1)
    i = np.arange(n)[None, :] + (n + 1) * np.arange(n)[:, None]
    a, b, c, d = (i + 1).ravel(), (i + 2).ravel(), (i + n + 3).ravel(), (i + n + 2).ravel()
    lines = [f"v {p[0]:.5f} {p[1]:.5f} {p[2]:.5f}" for p in v]
    lines += [f"vt {p[0] + 0.5:.5f} {p[1] + 0.5:.5f}" for p in v]
    for tri in ((a, b, c), (a, c, d)):
        lines += [f"f {p}/{p} {q}/{q} {r}/{r}" for p, q, r in zip(*tri, strict=True)]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")


def test_no_heavy_work_on_the_gui_thread_while_opening_applying_and_dragging(qtbot, studio,
                                                                     small_scene, tmp_path):
    w = studio(small_scene())
    wait_final(qtbot, w)
    # Once unmeasured on small inputs: what runs only the first time (a module compiled to
    # bytecode in a fresh clone, a VTK pipeline's first use) is the cold path, not this.
    small = tmp_path / "small.obj"
    _grid_obj(small, 8)
    _flows(qtbot, w, small, "toon-teapot", Watchdog())
    big = tmp_path / "grid.obj"
    _grid_obj(big, 450)  # 405 000 triangles: reading them takes ~2.5 s on this host
    with Watchdog() as dog:
        _flows(qtbot, w, big, "teapot-lamp", dog)
    worst = dog.worst()
    over = sum(g > FRAME_LIMIT_MS + 1.0 for g, _p in dog.gaps)
    print("\nGUI-thread gaps, worst 5 (ms, during):",
          ", ".join(f"{g:.1f} ({p})" for g, p in worst),
          f"of {len(dog.gaps)} ticks; {over} over {FRAME_LIMIT_MS:.0f} ms")
    assert len(dog.gaps) > 500
    assert worst[0][0] <= HEAVY_LIMIT_MS, worst


def _flows(qtbot, w, obj, preset: str, dog: Watchdog) -> None:
    """Open ``obj``, apply ``preset``, drag the shininess slider: each to its final frame."""
    dog.phase = "open OBJ"
    assert w.load_path(obj)
    wait_opened(qtbot, w, timeout=120000)
    wait_final(qtbot, w, timeout=120000)
    dog.phase = "apply preset"
    w.apply_preset(f"bundled:{preset}", _preset(preset))
    wait_opened(qtbot, w, timeout=120000)
    wait_final(qtbot, w, timeout=120000)
    dog.phase = "drag"
    form = w.material_dock.form
    shininess = next(e for e in form.editors if e.path.endswith("shininess"))
    for k in range(40):
        shininess.spin.setValue(20.0 + k)
        qtbot.wait(20)
    wait_final(qtbot, w, timeout=120000)


def _preset(name):
    from crystal_studio.presets import preset_path

    return preset_path(name)
