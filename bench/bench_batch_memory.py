"""Batch memory against the frame count: a long, tiny turntable through ``run_batch``.

A turntable of ``--frames`` frames (default 2 000) of ``crystal-sphere`` at ``--size`` pixels
a side (default 8×8, 1 sample) runs in a fresh Python process, as the CLI runs it: a local
cluster of task threads in that process, every frame written to a temporary folder, then the
contact sheet (``--sheet``, on by default) and optionally a GIF (``--video``). The child prints
its resident memory (``VmRSS`` from ``/proc/self/status``) after the first frame and at every
tenth of the run, and its peak (``resource.getrusage(RUSAGE_SELF).ru_maxrss``) at the end.

Memory should be flat in the frame count: what the run holds per frame (its result record,
a few hundred bytes) is all that may grow. The figures are printed, never asserted.

Usage: ``.venv/bin/python bench/bench_batch_memory.py [--frames 2000] [--size 8]
[--workers N] [--no-sheet] [--video]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, resource, sys, time
args = json.loads(sys.argv[1])
from crystal_studio.batch import run_batch

def rss_mib():
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")

marks = {1} | {max(1, args["frames"] * k // 10) for k in range(1, 11)}
samples = []
def progress(p):
    if p.finished in marks and (not samples or samples[-1][0] != p.finished):
        samples.append((p.finished, rss_mib()))

spec = {"scene": "crystal-sphere", "width": args["size"], "height": args["size"],
        "samples": 1, "turntable": {"frames": args["frames"]},
        "contact_sheet": args["sheet"], "video": ["turntable.gif"] if args["video"] else []}
t0 = time.perf_counter()
result = run_batch(spec, args["out"], workers=args["workers"], progress=progress)
seconds = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"ok": result.ok, "rendered": len(result.rendered), "seconds": seconds,
                  "samples": samples, "end_mib": rss_mib(), "peak_mib": peak}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--size", type=int, default=8)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--no-sheet", dest="sheet", action="store_false")
    ap.add_argument("--video", action="store_true", help="also write a GIF")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-batch-memory-") as tmp:
        child = {"frames": args.frames, "size": args.size, "workers": args.workers,
                 "sheet": args.sheet, "video": args.video, "out": os.path.join(tmp, "out")}
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(
            [str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
        proc = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(child)], env=env,
                              capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"the batch failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}")
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    print(f"turntable of {args.frames} frames at {args.size}×{args.size}, 1 sample, "
          f"contact sheet {'on' if args.sheet else 'off'}"
          f"{', GIF' if args.video else ''}: ok={res['ok']}, {res['rendered']} rendered in "
          f"{res['seconds']:.1f} s ({res['rendered'] / max(res['seconds'], 1e-9):.1f} frames/s)")
    print("frames done   RSS (MiB)")
    for n, mib in res["samples"]:
        print(f"{n:11d}   {mib:9.1f}")
    first = res["samples"][0][1] if res["samples"] else float("nan")
    last = res["samples"][-1][1] if res["samples"] else float("nan")
    print(f"RSS after the first frame {first:.1f} MiB, after the last {last:.1f} MiB "
          f"(growth {last - first:+.1f} MiB, "
          f"{(last - first) * 1024 / max(args.frames - 1, 1):+.2f} KiB a frame)")
    print(f"RSS at the end {res['end_mib']:.1f} MiB; peak RSS (ru_maxrss) "
          f"{res['peak_mib']:.1f} MiB")


if __name__ == "__main__":
    main()
