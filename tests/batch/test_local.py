"""The default local cluster: task threads in this process, each frame on its share of cores.

Frames must equal the sequential renders bit for bit (the renderer's thread count never
changes a pixel), and a cancel must stop frames mid-render without leaving a file.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
import time

import numpy as np
import pytest
from PIL import Image

from crystal_studio.batch import plan_batch, run_batch
from crystal_studio.batch.cluster import render_threads
from crystal_studio.cli import main
from renderer.color import to_srgb8

from .conftest import turntable_spec
from .test_run import sequential


def _dask_threads() -> list[threading.Thread]:
    """Threads of a cluster left running (Dask-Offload is Dask's process-wide helper)."""
    return [t for t in threading.enumerate()
            if t.is_alive() and "Dask" in t.name and not t.name.startswith("Dask-Offload")]


def test_default_cluster_renders_in_this_process_bit_for_bit(tmp_path):
    spec = turntable_spec(frames=4)
    result = run_batch(spec, tmp_path, workers=2)
    assert result.ok and len(result.rendered) == 4
    assert {r.worker.rsplit(":", 1)[1] for r in result.rendered} == {str(os.getpid())}
    for job, res in zip(plan_batch(spec).jobs, result.rendered, strict=True):
        rgb = sequential(job.overrides)
        assert res.digest == hashlib.sha1(rgb.tobytes()).hexdigest(), job.name
        with Image.open(tmp_path / job.name) as im:
            np.testing.assert_array_equal(np.asarray(im), to_srgb8(rgb), err_msg=job.name)
    assert not _dask_threads(), "the cluster's threads should be gone"


def test_each_task_thread_gets_its_share_of_the_cores(monkeypatch):
    monkeypatch.delenv("CRYSTAL_STUDIO_THREADS", raising=False)
    cores = os.cpu_count() or 1
    assert render_threads(1) == cores
    assert render_threads(cores) == 1
    assert render_threads(4 * cores) == 1
    monkeypatch.setenv("CRYSTAL_STUDIO_THREADS", "3")  # set by hand: it wins
    assert render_threads(cores) == 3


def test_cancel_stops_running_frames_without_writing_them(tmp_path):
    # Frames of a minute or more each: the cancel lands while both task threads render,
    # and only a render stopped mid-frame lets the batch end with no frame written.
    spec = {**turntable_spec(frames=8), "width": 400, "height": 400, "samples": 1024}
    started = threading.Event()
    stop = threading.Event()
    seen = []

    def progress(p):
        seen.append(p)
        started.set()

    out = {}

    def run():
        out["result"] = run_batch(spec, tmp_path, workers=2, progress=progress, cancel=stop)

    th = threading.Thread(target=run)
    th.start()
    assert started.wait(60)
    time.sleep(0.5)  # into the first frames
    stop.set()
    th.join(120)
    assert not th.is_alive()
    result = out["result"]
    assert result.cancelled and not result.ok and not result.rendered and not result.failures
    assert sorted(p.name for p in tmp_path.iterdir()) == ["batch.json"]  # no frame, no temp
    assert not _dask_threads()
    # The next run renders every frame (nothing half-done is taken as finished).
    small = {**spec, "samples": 1, "width": 48, "height": 48}
    assert len(run_batch(small, tmp_path, workers=2).rendered) == 8


@pytest.mark.slow
def test_cli_threads_and_worker_processes_write_the_same_files(tmp_path, capsys):
    spec = tmp_path / "tt.json"
    spec.write_text(json.dumps(turntable_spec(frames=3)))
    assert main(["batch", str(spec), "-o", str(tmp_path / "threads"), "--workers", "2"]) == 0
    assert "on a local cluster of 2 render threads" in capsys.readouterr().err
    assert main(["batch", str(spec), "-o", str(tmp_path / "procs"), "--workers", "2",
                 "--processes"]) == 0
    err = capsys.readouterr().err
    assert "on a local cluster of 2 worker processes" in err
    assert "3 rendered, 0 skipped, 0 failed of 3 frames" in err
    threads, procs = (sorted((tmp_path / d).glob("frame_*.png")) for d in ("threads", "procs"))
    assert [p.name for p in threads] == [p.name for p in procs] == [
        "frame_0001.png", "frame_0002.png", "frame_0003.png"]
    assert all(a.read_bytes() == b.read_bytes() for a, b in zip(threads, procs, strict=True))
