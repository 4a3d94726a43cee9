"""The studio on a fresh install: seconds from launch to the default preset's final frame.

Launches the studio (``crystal-studio`` with no argument: the default preset) in a new
process with an empty Numba cache, under an X display (its own Xvfb unless
``--display`` names one), and reads what it reports: when the window first painted,
the "compiling…" messages the render panel showed and when, and when the first and the
final frame arrived. Wall time from the launch to the final frame, CPU time and peak
RSS of the whole process tree (the compile children included) come from ``wait4``.
Goal (issue 18), 2 cores: final frame ≤ 40 s from launch. A second, warm launch is the
peer (the same studio on the cache the first one filled).

    .venv/bin/python bench/bench_studio_cold.py [--display :77] [--warm-runs 1]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import start_xvfb

ROOT = Path(__file__).resolve().parents[1]
GOAL_S = 40.0

SCRIPT = r"""
import json, sys, time
t_launch = float(sys.argv[2])
from PySide6.QtCore import QSettings, QTimer
from PySide6.QtWidgets import QApplication
app = QApplication([])
from ui.main_window import MainWindow
w = MainWindow(None, settings=QSettings(sys.argv[1], QSettings.Format.IniFormat),
               confirm_close=False)
shown = []
# (*m: an older studio's signal carries no message)
w.worker.warming.connect(lambda *m: shown.append((round(time.time() - t_launch, 2),
                                                  m[0] if m else "compiling")))
def on_frame(f):
    if f.final:
        out = {"final_s": time.time() - t_launch, "pass": f.pass_name,
               "startup": {k: round(v, 2) for k, v in w.startup.items()},
               "messages": shown, "status": w.panel.status.text()}
        print("REPORT " + json.dumps(out), flush=True)
        w.close()
        app.quit()
w.worker.frameReady.connect(on_frame)
w.show()
QTimer.singleShot(590000, app.quit)
app.exec()
"""


def launch(env: dict) -> dict:
    cmd = [sys.executable, "-c", SCRIPT, env["_SETTINGS"], repr(time.time())]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=env["PYTHONPATH"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    report = None
    for line in proc.stdout:
        if line.startswith("REPORT "):
            report = json.loads(line[7:])
    _, status, ru = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if report is None:
        raise RuntimeError(f"the studio exited ({proc.returncode}) without a final frame")
    report.update(wall_s=time.perf_counter() - t0, cpu_s=ru.ru_utime + ru.ru_stime,
                  peak_gib=ru.ru_maxrss / 2**20)
    return report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--display", help="use this X display instead of starting Xvfb")
    ap.add_argument("--warm-runs", type=int, default=1)
    ap.add_argument("--tree", type=Path, default=ROOT,
                    help="the checkout to launch (another one gives a before/after)")
    args = ap.parse_args(argv)
    xvfb = None
    env = dict(os.environ, PYTHONPATH=str(args.tree.resolve()))
    if args.display:
        env["DISPLAY"] = args.display
    else:
        xvfb, env["DISPLAY"] = start_xvfb()
    try:
        with tempfile.TemporaryDirectory(prefix="cs-studio-cold-") as tmp:
            env.update(NUMBA_CACHE_DIR=os.path.join(tmp, "numba"),
                       CRYSTAL_STUDIO_TEXTURE_CACHE=os.path.join(tmp, "textures"),
                       CRYSTAL_STUDIO_DATA=os.path.join(tmp, "data"),
                       _SETTINGS=os.path.join(tmp, "studio.ini"))
            print(f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}", flush=True)
            cold = launch(env)
            warm = [launch(env) for _ in range(args.warm_runs)]
    finally:
        if xvfb is not None:
            xvfb.kill()
            xvfb.wait()
    print(f"cold (empty cache): final frame {cold['final_s']:6.1f} s after launch   "
          f"goal ≤ {GOAL_S:.0f} s   {'ok' if cold['final_s'] <= GOAL_S else 'MISSED'}")
    print(f"  window painted {cold['startup'].get('painted', float('nan')):.1f} s after "
          f"its construction; process tree CPU {cold['cpu_s']:.1f} s, peak RSS "
          f"{cold['peak_gib']:.2f} GiB")
    for t, m in cold["messages"]:
        print(f"  {t:6.1f} s  panel: {m}")
    for i, w in enumerate(warm):
        print(f"warm run {i + 1}: final frame {w['final_s']:6.1f} s after launch "
              f"(CPU {w['cpu_s']:.1f} s)")
    print(f"load at the end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
