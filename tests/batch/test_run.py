"""Batches on a real 2-worker LocalCluster (processes over loopback TCP).

Every frame image is compared, bit for bit, with a sequential render in this process
(which runs two render threads where each worker runs one).
"""

from __future__ import annotations

import hashlib
import json
import os
import threading

import numpy as np
import pytest
from PIL import Image

import crystal_studio as cs
from crystal_studio.batch import plan_batch, run_batch
from crystal_studio.batch.assemble import SHEET_BACKGROUND
from crystal_studio.batch.manifest import MANIFEST
from crystal_studio.cli import main
from crystal_studio.scene import set_by_path
from renderer.color import to_srgb8

from .conftest import turntable_spec

#: Read at import, before the session's cluster starts (it must put the variable back).
_threads_before_the_cluster = os.environ.get("CRYSTAL_STUDIO_THREADS")
TETRAHEDRON = "v 1 1 1\nv -1 -1 1\nv -1 1 -1\nv 1 -1 -1\nf 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\n"


def sequential(job_overrides, scene="crystal-sphere", size=(48, 48), samples=1):
    """The frame a user gets from the public API, one render after another."""
    s = cs.load_scene(scene)
    for path, value in job_overrides:
        s = set_by_path(s, path, value)
    return cs.render(s, width=size[0], height=size[1], samples=samples).rgb


def png(path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im)


def mtimes(folder):
    return {p.name: p.stat().st_mtime_ns for p in folder.glob("frame_*.png")}


def test_turntable_on_two_workers_equals_sequential_renders_bit_for_bit(tmp_path, client):
    spec = turntable_spec(frames=12, video=["turntable.mp4", "turntable.gif"])
    result = run_batch(spec, tmp_path, client=client)
    assert result.ok and len(result.rendered) == 12 and not result.skipped
    assert len({r.worker for r in result.rendered}) == 2, "both workers should render"
    images = []
    for job, res in zip(plan_batch(spec).jobs, result.rendered, strict=True):
        rgb = sequential(job.overrides)
        assert res.digest == hashlib.sha1(rgb.tobytes()).hexdigest(), job.name  # float32 bits
        img = png(tmp_path / job.name)
        np.testing.assert_array_equal(img, to_srgb8(rgb), err_msg=job.name)
        images.append(img)
    assert not np.array_equal(images[0], images[1])  # it turns
    import imageio.v3 as iio

    assert iio.imread(tmp_path / "turntable.mp4").shape == (12, 48, 48, 3)
    assert iio.imread(tmp_path / "turntable.gif").shape[:3] == (12, 48, 48)
    manifest = json.loads((tmp_path / MANIFEST).read_text())
    assert [f["file"] for f in manifest["frames"]] == [f"frame_{k:04d}.png" for k in range(1, 13)]


def test_resume_skips_finished_frames(tmp_path, client):
    spec = turntable_spec(frames=4)
    assert run_batch(spec, tmp_path, client=client).ok
    before = mtimes(tmp_path)
    (tmp_path / "frame_0003.png").unlink()
    seen = []
    result = run_batch(spec, tmp_path, client=client, progress=seen.append)
    assert [r.name for r in result.rendered] == ["frame_0003.png"]
    assert result.skipped == ["frame_0001.png", "frame_0002.png", "frame_0004.png"]
    after = mtimes(tmp_path)
    assert {k: v for k, v in after.items() if k != "frame_0003.png"} == {
        k: v for k, v in before.items() if k != "frame_0003.png"}  # untouched
    assert seen[0].skipped == 3 and seen[-1].finished == 4 and seen[-1].eta == 0
    # Everything done: nothing is submitted, so no scheduler is even contacted.
    again = run_batch(spec, tmp_path, scheduler="tcp://127.0.0.1:9")
    assert again.ok and not again.rendered and len(again.skipped) == 4
    # A changed spec makes every old frame stale; a folder without a manifest is not trusted.
    wider = run_batch(turntable_spec(frames=4, width=40), tmp_path, client=client)
    assert len(wider.rendered) == 4 and png(tmp_path / "frame_0001.png").shape == (48, 40, 3)
    (tmp_path / MANIFEST).unlink()
    assert len(run_batch(turntable_spec(frames=4, width=40), tmp_path,
                         client=client).rendered) == 4


def mesh_sweep(tmp_path, bad: str) -> dict:
    return {"scene": "crystal-sphere", "width": 48, "height": 48, "samples": 1,
            "sweep": {"list": [{"objects[0].mesh": {"primitive": "icosphere"}},
                               {"objects[0].mesh": {"path": bad}},
                               {"objects[0].mesh": {"primitive": "cube"}},
                               {"objects[0].mesh": {"primitive": "uv_sphere"}}]}}


def test_failed_frame_is_reported_and_the_rest_complete(tmp_path, client, capsys):
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(mesh_sweep(tmp_path, str(tmp_path / "no-such-mesh.obj"))))
    out = tmp_path / "out"
    args = ["batch", str(spec), "-o", str(out), "--scheduler", client.scheduler.address]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert ("crystal-studio: error: frame frame_0002.png (mesh={\"path\":" in err
            and "failed after 2 attempts: ResourceError:" in err and "no-such-mesh.obj" in err)
    assert "3 rendered, 0 skipped, 1 failed of 4 frames" in err
    assert sorted(p.name for p in out.glob("frame_*.png")) == [
        "frame_0001.png", "frame_0003.png", "frame_0004.png"]
    assert not (out / "contact_sheet.png").exists()  # not with a frame missing
    # The same through the API: the failure, its attempts and the others' success.
    result = run_batch(spec, out, client=client)
    assert [(f.name, f.attempts) for f in result.failures] == [("frame_0002.png", 2)]
    assert "ResourceError" in result.failures[0].error and result.failures[0].details
    assert len(result.skipped) == 3 and not result.ok


def test_a_retry_that_succeeds_is_no_failure(tmp_path, client):
    mesh = tmp_path / "late.obj"  # appears after the first attempt (a slow network share)
    seen = []

    def progress(p):
        seen.append(p)
        if p.retried and not mesh.exists():
            mesh.write_text(TETRAHEDRON)

    result = run_batch(mesh_sweep(tmp_path, str(mesh)), tmp_path / "out", client=client,
                       progress=progress)
    assert result.ok and len(result.rendered) == 4 and seen[-1].retried == 1
    rgb = sequential([("objects[0].mesh", {"path": str(mesh)})])
    np.testing.assert_array_equal(png(tmp_path / "out" / "frame_0002.png"), to_srgb8(rgb))


def test_two_parameter_sweep_writes_the_grid_and_contact_sheet(tmp_path, client):
    colors = [[0.8, 0.1, 0.1], [0.1, 0.8, 0.1]]
    fovs = [25, 40, 60]
    spec = {"scene": "crystal-sphere", "width": 48, "height": 40, "samples": 1, "sweep": {
        "grid": {"objects[0].material.base_color": colors, "camera.fov_y_deg": fovs}}}
    result = run_batch(spec, tmp_path, client=client, collect=True)  # the client writes
    assert result.ok and [p.name for p in result.outputs] == ["contact_sheet.png"]
    frames = {}
    for k, (c, f) in enumerate((c, f) for c in colors for f in fovs):
        name = f"frame_{k + 1:04d}.png"
        rgb = sequential([("objects[0].material.base_color", c), ("camera.fov_y_deg", f)],
                         size=(48, 40))
        frames[name] = png(tmp_path / name)
        np.testing.assert_array_equal(frames[name], to_srgb8(rgb), err_msg=name)
    labels = [json.loads((tmp_path / MANIFEST).read_text())["frames"][k]["label"]
              for k in range(6)]
    assert labels[4] == "base_color=[0.1, 0.8, 0.1], fov_y_deg=40"
    # 2 rows (colours) × 3 columns (fields of view); 4 px gaps, a 16 px caption under each.
    sheet = png(tmp_path / "contact_sheet.png")
    assert sheet.shape == (4 + 2 * (40 + 16 + 4), 4 + 3 * (48 + 4), 3)
    for k, name in enumerate(sorted(frames)):
        r, c = divmod(k, 3)
        x, y = 4 + c * 52, 4 + r * 60
        np.testing.assert_array_equal(sheet[y:y + 40, x:x + 48], frames[name], err_msg=name)
        caption = sheet[y + 40:y + 56, x:x + 48]
        assert (caption != SHEET_BACKGROUND).any(), f"no caption under {name}"
    assert (sheet[0:4] == SHEET_BACKGROUND).all()


def test_cancel_stops_the_batch_and_keeps_finished_frames(tmp_path, client):
    stop = threading.Event()

    def progress(p):
        if p.rendered >= 2:
            stop.set()

    result = run_batch(turntable_spec(frames=24), tmp_path, client=client,
                       progress=progress, cancel=stop)
    assert result.cancelled and not result.ok and 2 <= len(result.rendered) < 24
    assert all((tmp_path / r.name).exists() for r in result.rendered)
    rest = run_batch(turntable_spec(frames=24), tmp_path, client=client)
    assert rest.ok and len(rest.skipped) >= 2
    assert len(rest.skipped) + len(rest.rendered) == 24


@pytest.mark.slow
def test_cli_starts_a_local_cluster(tmp_path, capsys):
    spec = tmp_path / "tt.json"
    spec.write_text(json.dumps(turntable_spec(frames=2)))
    assert main(["batch", str(spec), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert "2 rendered, 0 skipped, 0 failed of 2 frames" in err
    assert sorted(os.listdir(tmp_path / "tt")) == [MANIFEST, "frame_0001.png", "frame_0002.png"]


def test_cli_usage_errors(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["batch", "x.json", "--scheduler", "tcp://127.0.0.1:9", "--workers", "2"])
    assert info.value.code == 2
    assert main(["batch", str(tmp_path / "missing.json")]) == 1
    assert capsys.readouterr().err.strip().endswith("missing.json: cannot open: no such file")
    spec = tmp_path / "tt.json"
    spec.write_text(json.dumps(turntable_spec(frames=2)))
    assert main(["batch", str(spec), "--scheduler", "nonsense", "--quiet"]) == 1
    assert capsys.readouterr().err == (
        "crystal-studio: error: nonsense: expected a scheduler address tcp://HOST:PORT or a "
        "scheduler file (.json)\n")


def _render_threads():
    import renderer.threads

    return renderer.threads.N_THREADS


def test_local_workers_share_the_cores_and_leave_this_process_alone(client):
    want = int(_threads_before_the_cluster or max(1, (os.cpu_count() or 1) // 2))
    assert set(client.run(_render_threads).values()) == {want}  # a value set by hand wins
    assert os.environ.get("CRYSTAL_STUDIO_THREADS") == _threads_before_the_cluster
