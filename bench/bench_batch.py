"""Batch turntable: the Dask path (crystal_studio.batch.run_batch) vs a plain sequential loop.

36 frames of crystal-sphere at 512×512 (the scene's 4 AA samples), each written as a PNG.
The sequential loop is what a script would do with the public API: apply the frame's
overrides, ``cs.render``, ``save_image``. The Dask path runs the same frames on a
LocalCluster (one single-threaded worker process a core, each render given
cores / workers threads), timed twice: end to end (cluster start, worker imports and
kernel loads included) and on a cluster already started and warmed by one batch.

Goal (issue 9): the Dask path's overhead over the sequential loop ≤ 10 %.

Usage: ``.venv/bin/python bench/bench_batch.py [--frames 36] [--size 512] [--workers N]``
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

import crystal_studio as cs
import renderer
from crystal_studio.batch import plan_batch, run_batch
from crystal_studio.batch.cluster import local_cluster
from crystal_studio.images import save_image


def sequential(spec: dict, outdir: Path) -> float:
    plan = plan_batch(spec)
    outdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    base = cs.load_scene(spec["scene"])
    for job in plan.jobs:
        scene = base
        for path, value in job.overrides:
            scene = scene.copy_with(path, value)
        frame = cs.render(scene, width=job.width, height=job.height, samples=job.samples)
        save_image(outdir / job.name, frame.rgb)
    return time.perf_counter() - t0


def dask_run(spec: dict, outdir: Path, client=None, workers=None) -> float:
    t0 = time.perf_counter()
    result = run_batch(spec, outdir, client=client, workers=workers)
    seconds = time.perf_counter() - t0
    if not result.ok:
        raise SystemExit(f"batch failed: {[f.error for f in result.failures]}")
    return seconds


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=36)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--workers", type=int, default=None, help="default: one per core")
    args = ap.parse_args(argv)
    spec = {"scene": "crystal-sphere", "width": args.size, "height": args.size,
            "turntable": {"frames": args.frames, "axis": [0, 1, 0], "degrees": 360}}
    n, cores = args.frames, os.cpu_count()
    workers = args.workers or cores
    tmp = Path(tempfile.mkdtemp(prefix="batch-bench-"))
    try:
        renderer.warm_up()
        cs.render(cs.load_scene("crystal-sphere"), width=args.size, height=args.size)
        seq = sequential(spec, tmp / "seq")
        cold = dask_run(spec, tmp / "cold", workers=workers)
        from distributed import Client

        with local_cluster(workers) as cluster, Client(cluster, set_as_default=False) as client:
            dask_run({**spec, "turntable": {"frames": 2 * workers}}, tmp / "warmup",
                     client=client)
            warm = dask_run(spec, tmp / "warm", client=client)
        seq2 = sequential(spec, tmp / "seq2")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    base = min(seq, seq2)
    print(f"crystal-sphere turntable, {n} frames {args.size}x{args.size}, "
          f"{cs.load_scene('crystal-sphere').shading.antialiasing.samples} spp, "
          f"{cores} cores, {workers} Dask workers")
    print(f"  sequential loop         {seq:7.2f} s, again {seq2:7.2f} s   "
          f"{n / base:6.2f} frames/s (best)")
    for name, t in (("Dask, cluster started", cold), ("Dask, cluster warm", warm)):
        over = 100.0 * (t / base - 1.0)
        print(f"  {name:<22}  {t:7.2f} s   {n / t:6.2f} frames/s   overhead {over:+6.1f} %"
              f"   goal ≤ 10 %: {'met' if over <= 10 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
