"""Start-up order: the window paints before Numba and VTK load, and the render follows.

The default preset, as `crystal-studio` with no argument opens it (a scene path given at
launch is compiled first, to report a bad file at once).

Run in a fresh interpreter (this test session has long imported both), on the same X
display as the other studio tests.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = r"""
import json, sys, time
T = {}

class FirstImport:  # records when Numba and VTK start to load
    def find_spec(self, name, path, target=None):
        if name in ("numba", "vtkmodules"):
            T.setdefault(name, time.perf_counter())
        return None

sys.meta_path.insert(0, FirstImport())
from PySide6.QtCore import QSettings, QTimer
from PySide6.QtWidgets import QApplication

app = QApplication([])
from ui.main_window import MainWindow

report = {"numba_before_window": "numba" in sys.modules}
w = MainWindow(None, settings=QSettings(sys.argv[1], QSettings.Format.IniFormat),
               confirm_close=False)
report["numba_after_constructor"] = "numba" in sys.modules
report["vtk_after_constructor"] = "vtkmodules" in sys.modules
w.show()

def at_paint():
    if "painted" not in w.startup:
        QTimer.singleShot(2, at_paint)
        return
    painted = w._t0 + w.startup["painted"]
    report["numba_before_paint"] = T.get("numba", painted + 1) < painted
    report["vtk_before_paint"] = T.get("vtkmodules", painted + 1) < painted
    w.worker.frameReady.connect(on_frame)

def on_frame(f):
    if f.final:
        report["final_pass"] = f.pass_name
        report["startup"] = {k: round(v, 3) for k, v in w.startup.items()}
        print(json.dumps(report), flush=True)
        w.close()
        app.quit()

QTimer.singleShot(0, at_paint)
QTimer.singleShot(580000, app.quit)
app.exec()
"""


def test_window_paints_before_numba_loads_then_the_final_frame_follows(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(tmp_path / "s.ini")],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600,
    )
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
    assert lines, f"no final frame; stderr:\n{out.stderr[-3000:]}"
    report = json.loads(lines[-1])
    assert report["numba_before_window"] is False
    assert report["numba_after_constructor"] is False
    assert report["vtk_after_constructor"] is False
    assert report["numba_before_paint"] is False
    assert report["vtk_before_paint"] is False
    assert report["final_pass"] == "aa"
    assert report["startup"]["painted"] < report["startup"]["final_frame"]
