"""Studio start-up: seconds from launch until the main window is mapped on the X server.

Launches ``crystal-studio`` (default preset, warm Numba cache) several times under an
X display (its own Xvfb unless ``--display`` names one) and polls ``xwininfo`` every
10 ms for the window titled "Crystal Studio". The peer, measured in the same run, is
a bare PySide6 QMainWindow (the cost of Python + Qt alone). Goal (issue 4): ≤ 2 s.

    .venv/bin/python bench/bench_studio_startup.py [--runs 5] [--display :77]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from _common import start_xvfb

ROOT = Path(__file__).resolve().parents[1]
PEER = (
    "from PySide6.QtWidgets import QApplication, QMainWindow\n"
    "app = QApplication([])\n"
    "w = QMainWindow(); w.setWindowTitle('Crystal Studio peer'); w.resize(1600, 1000)\n"
    "w.show(); app.exec()\n"
)


def _mapped(env: dict, title: str) -> bool:
    out = subprocess.run(["xwininfo", "-root", "-tree"], env=env, capture_output=True,
                         text=True).stdout
    return any(title in line and "(has no name)" not in line for line in out.splitlines())


def time_to_window(cmd: list[str], env: dict, title: str, timeout: float = 60.0) -> float:
    """Seconds from ``Popen(cmd)`` until a window whose name contains ``title`` exists."""
    if _mapped(env, title):
        raise RuntimeError(f"a window {title!r} is already open on {env['DISPLAY']}")
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        while time.perf_counter() - t0 < timeout:
            if _mapped(env, title):
                return time.perf_counter() - t0
            if proc.poll() is not None:
                raise RuntimeError(f"{cmd} exited with {proc.returncode} before a window")
            time.sleep(0.01)
        raise TimeoutError(f"no window {title!r} after {timeout} s")
    finally:
        proc.kill()
        proc.wait()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--display", help="use this X display instead of starting Xvfb")
    args = ap.parse_args()

    env = dict(os.environ)
    xvfb = None
    if args.display:
        env["DISPLAY"] = args.display
    else:
        xvfb, env["DISPLAY"] = start_xvfb("1600x1000x24")
    studio = [sys.executable, "-m", "crystal_studio.cli"]
    peer = [sys.executable, "-c", PEER]
    try:
        # One launch first, untimed: fills the Numba cache and the OS file cache.
        time_to_window(studio, env, "Crystal Studio", timeout=300.0)
        ours, base = [], []
        for _ in range(args.runs):  # interleaved, so a slow spell hits both
            ours.append(time_to_window(studio, env, "Crystal Studio"))
            base.append(time_to_window(peer, env, "Crystal Studio peer"))
    finally:
        if xvfb is not None:
            xvfb.kill()
    m, p = statistics.median(ours), statistics.median(base)
    print(f"studio window mapped: median {m:.2f} s, best {min(ours):.2f} s "
          f"(runs: {', '.join(f'{t:.2f}' for t in ours)})")
    print(f"bare QMainWindow peer: median {p:.2f} s, best {min(base):.2f} s")
    print(f"ratio studio / peer: {m / p:.2f}; goal: studio ≤ 2 s")


if __name__ == "__main__":
    main()
