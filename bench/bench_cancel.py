"""Cancel latency of the studio's render worker: crystal-sphere at 800×800, warm.

The time from an edit (``RenderWorker.request`` with a new scene, which cancels the
running render) to the worker being done with the old render (its ``cancelled``
signal, emitted by the worker thread as its render loop returns), measured through
the real :class:`ui.worker.RenderWorker` with direct (same-thread) connections.

Three moments, each ``--trials`` times at a random delay into the phase:

- ``start``:   right after a request (compile, shadow maps, preview pass);
- ``full``:    after the preview frame, during the full-resolution pass;
- ``aa``:      after the full frame, during the anti-aliasing waves.

Each edit turns the object by a little (so the shadow maps change too) or changes
the material's shininess, alternately. Goal (issue 8): ≤ 150 ms at 800×800.

Usage: ``.venv/bin/python bench/bench_cancel.py [--trials 15] [--samples 16] [--size 800]``
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import threading
import time

from _common import warm_all

import crystal_studio as cs
from crystal_studio.scene import set_by_path
from renderer.threads import N_THREADS

GOAL_MS = 150.0


class Probe:
    """Records, from the worker thread, when each generation's frames and cancel happen."""

    def __init__(self):
        self.cond = threading.Condition()
        self.frames: dict[int, list[str]] = {}
        self.cancelled: dict[int, float] = {}
        self.finished: set[int] = set()

    def frame(self, f) -> None:
        with self.cond:
            self.frames.setdefault(f.generation, []).append(f.pass_name)
            if f.final:
                self.finished.add(f.generation)
            self.cond.notify_all()

    def cancel(self, generation: int) -> None:
        t = time.perf_counter()
        with self.cond:
            self.cancelled[generation] = t
            self.cond.notify_all()

    def wait(self, pred, timeout: float = 120.0) -> bool:
        with self.cond:
            return self.cond.wait_for(pred, timeout)


def edited(scene: cs.Scene, k: int) -> cs.Scene:
    if k % 2:
        return set_by_path(scene, "objects[0].transform.rotate_deg", [0.0, 0.7 * k, 0.0])
    return set_by_path(scene, "objects[0].material.shininess", 300.0 + k % 200)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=15)
    ap.add_argument("--samples", type=int, default=16,
                    help="AA samples (more than the preset's 4, so the AA phase lasts)")
    ap.add_argument("--size", type=int, default=800)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()

    from PySide6.QtCore import QCoreApplication, Qt

    from ui.worker import RenderWorker

    _app = QCoreApplication.instance() or QCoreApplication(sys.argv[:1])
    rng = random.Random(args.seed)
    base = cs.load_scene("crystal-sphere")
    size, n = args.size, args.samples
    t0 = time.perf_counter()
    warm_all()
    print(f"kernels ready in {time.perf_counter() - t0:.1f} s; {N_THREADS} kernel threads")

    # Phase lengths, to place the cancels inside them.
    t = time.perf_counter()
    marks = {}
    for f in cs.render_progressive(base, size, size, n):
        marks.setdefault(f.pass_name, time.perf_counter() - t)
    phase_len = {"start": marks["preview"], "full": marks["full"] - marks["preview"],
                 "aa": marks.get("aa", marks["full"]) - marks["full"]}
    print(f"crystal-sphere {size}×{size}, {n} samples: preview after "
          f"{marks['preview'] * 1e3:.0f} ms, full after {marks['full'] * 1e3:.0f} ms, first "
          f"AA wave after {marks.get('aa', float('nan')) * 1e3:.0f} ms")

    probe = Probe()
    worker = RenderWorker(warm_up=False)
    direct = Qt.ConnectionType.DirectConnection
    worker.frameReady.connect(probe.frame, direct)
    worker.cancelled.connect(probe.cancel, direct)
    worker.start()
    after = {"start": None, "full": "preview", "aa": "full"}
    results: dict[str, list[float]] = {}
    k = 0
    try:
        for phase, prev in after.items():
            lat = results[phase] = []
            missed = 0
            while len(lat) < args.trials and missed < 3 * args.trials:
                k += 1
                gen = worker.request(edited(base, k), size, size, n)
                if prev is not None and not probe.wait(
                        lambda g=gen, p=prev: p in probe.frames.get(g, ())):
                    raise SystemExit(f"no {prev} frame in 120 s")
                time.sleep(rng.uniform(0.0, 0.8) * phase_len[phase])
                t_edit = time.perf_counter()
                k += 1
                worker.request(edited(base, k), size, size, n)  # the edit
                probe.wait(lambda g=gen: g in probe.cancelled or g in probe.finished)
                passes = probe.frames.get(gen, [])
                # Count only cancels that landed in the intended phase (the worker emits
                # no frame once its token is cancelled, so ``passes`` tells the phase).
                in_phase = {"start": passes == [], "full": passes == ["preview"],
                            "aa": "full" in passes}[phase]
                if gen in probe.cancelled and in_phase:
                    lat.append((probe.cancelled[gen] - t_edit) * 1e3)
                    continue
                missed += 1
            worker.cancel()
    finally:
        worker.stop()

    print(f"{'phase':<8}{'trials':>7}{'median ms':>11}{'max ms':>9}")
    worst = 0.0
    for phase, lat in results.items():
        if not lat:
            print(f"{phase:<8}{0:>7}")
            continue
        worst = max(worst, max(lat))
        print(f"{phase:<8}{len(lat):>7}{statistics.median(lat):>11.1f}{max(lat):>9.1f}")
    verdict = "met" if worst <= GOAL_MS else "MISSED"
    print(f"worst {worst:.1f} ms; goal ≤ {GOAL_MS:.0f} ms: {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
