"""Batch turntable: the Dask path (crystal_studio.batch.run_batch) vs a plain sequential loop.

36 frames of crystal-sphere at 512×512 (the scene's 4 AA samples), each written as a PNG.
The sequential loop is what a script would do with the public API: apply the frame's
overrides, ``cs.render`` (all cores), ``save_image``. Timed against it:

- ``Dask, as the CLI runs it``: ``run_batch`` end to end, local cluster start and shut-down
  included: by default task threads in this process (one per core, each frame on
  cores / workers renderer threads), no process to spawn, kernels already loaded;
- ``Dask, worker processes``: the same with ``processes=True`` (``--processes``): one
  single-threaded worker process a core, each importing the renderer and loading its
  kernels;
- ``Dask, cluster warm``: ``run_batch`` on an in-process cluster started (and used for one
  small batch) before the clock starts;
- with ``--fresh`` (default on), each in a new Python process, start-up, imports and kernel
  loads from the cache included: ``python -c <the sequential loop>`` against the command line
  ``crystal-studio batch SPEC.json`` (as a user runs it).

This machine's speed swings within minutes and it is shared, so the variants run
interleaved (A B C D, A B C D, …) and the figures are medians; the overhead of each
variant is the median of its ratios to the sequential loop of the same round.

Goal (issue 9): the Dask path's overhead over the sequential loop ≤ 10 %.

Usage: ``.venv/bin/python bench/bench_batch.py [--frames 36] [--size 512] [--workers N]
[--rounds 3]``
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import warm_all

import crystal_studio as cs
from crystal_studio.batch import plan_batch, run_batch
from crystal_studio.batch.cluster import local_cluster, render_threads
from crystal_studio.images import save_image
from crystal_studio.scene import set_by_path


def sequential(spec: dict, outdir: Path) -> float:
    plan = plan_batch(spec)
    outdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    base = cs.load_scene(spec["scene"])
    for job in plan.jobs:
        scene = base
        for path, value in job.overrides:
            scene = set_by_path(scene, path, value)
        frame = cs.render(scene, width=job.width, height=job.height, samples=job.samples)
        save_image(outdir / job.name, frame.rgb)
    return time.perf_counter() - t0


def dask_run(spec: dict, outdir: Path, **options) -> float:
    t0 = time.perf_counter()
    result = run_batch(spec, outdir, **options)
    seconds = time.perf_counter() - t0
    if not result.ok:
        raise SystemExit(f"batch failed: {[f.error for f in result.failures]}")
    return seconds


#: The sequential loop as a script of its own (argv: spec JSON, output folder).
SEQUENTIAL_SCRIPT = """
import json, sys
from pathlib import Path
sys.path.insert(0, {bench!r})
from bench_batch import sequential
sequential(json.loads(sys.argv[1]), Path(sys.argv[2]))
"""


def fresh(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, *args], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=36)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--workers", type=int, default=None, help="default: one per core")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds (median)")
    ap.add_argument("--no-fresh", dest="fresh", action="store_false",
                    help="skip the runs in new processes")
    args = ap.parse_args(argv)
    spec = {"scene": "crystal-sphere", "width": args.size, "height": args.size,
            "turntable": {"frames": args.frames, "axis": [0, 1, 0], "degrees": 360}}
    n, cores = args.frames, os.cpu_count()
    workers = args.workers or cores
    tmp = Path(tempfile.mkdtemp(prefix="batch-bench-"))
    names = ("sequential loop", "Dask, as the CLI runs it", "Dask, worker processes",
             "Dask, cluster warm")
    fresh_names = ("new process: sequential", "new process: CLI batch")
    times: dict[str, list[float]] = {k: [] for k in names + (fresh_names if args.fresh else ())}
    spec_file = tmp / "spec.json"
    spec_file.write_text(json.dumps(spec))
    seq_script = SEQUENTIAL_SCRIPT.format(bench=str(Path(__file__).parent))
    cli = ["-c", "import sys; from crystal_studio.cli import main; sys.exit(main())", "batch",
           str(spec_file), "--workers", str(workers), "--quiet", "-o"]
    from distributed import Client

    try:
        warm_all()
        cs.render(cs.load_scene("crystal-sphere"), width=args.size, height=args.size)
        with (local_cluster(workers, processes=False) as cluster,
              Client(cluster, set_as_default=False) as client):
            warm = dict(client=client, render_threads=render_threads(workers))
            dask_run({**spec, "turntable": {"frames": 2 * workers}}, tmp / "warmup", **warm)
            for r in range(args.rounds):
                runs = {
                    names[0]: lambda d: sequential(spec, d),
                    names[1]: lambda d: dask_run(spec, d, workers=workers),
                    names[2]: lambda d: dask_run(spec, d, workers=workers, processes=True),
                    names[3]: lambda d: dask_run(spec, d, **warm),
                }
                if args.fresh:
                    runs[fresh_names[0]] = lambda d: fresh(["-c", seq_script, json.dumps(spec),
                                                            str(d)])
                    runs[fresh_names[1]] = lambda d: fresh([*cli, str(d)])
                for k, (name, fn) in enumerate(runs.items()):
                    out = tmp / f"r{r}-{k}"
                    times[name].append(fn(out))
                    shutil.rmtree(out, ignore_errors=True)
                print(f"  round {r + 1}: " + ", ".join(f"{t[-1]:.2f} s" for t in
                                                       times.values()), flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"crystal-sphere turntable, {n} frames {args.size}x{args.size}, "
          f"{cs.load_scene('crystal-sphere').shading.antialiasing.samples} spp, "
          f"{cores} cores, {workers} Dask workers, medians of {args.rounds} interleaved rounds")
    for base, group in ((names[0], names), (fresh_names[0], fresh_names)):
        if base not in times:
            continue
        seq = times[base]
        print(f"  {base:<26}  {statistics.median(seq):7.2f} s   "
              f"{n / statistics.median(seq):6.2f} frames/s")
        for name in group[1:]:
            t = statistics.median(times[name])
            over = 100.0 * statistics.median(a / b - 1.0 for a, b in zip(times[name], seq,
                                                                         strict=True))
            goal = (f"   goal ≤ 10 %: {'met' if over <= 10 else 'NOT met'}"
                    if name in (names[1], fresh_names[1]) else "")
            print(f"  {name:<26}  {t:7.2f} s   {n / t:6.2f} frames/s   overhead {over:+6.1f} %"
                  f"{goal}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
