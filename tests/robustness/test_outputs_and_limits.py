"""Hostile-but-realistic renders and outputs: refused up front, in one line, within seconds.

Each case runs through the command line (a subprocess with a timeout: exit code 1 or 2,
one ``crystal-studio: error:`` line naming the file or JSON path, no traceback) and
through the Python API (one :class:`~crystal_studio.errors.CrystalStudioError`):

- renders above the memory budget (a 16384² image; 1200 shadow-mapped lights) and scenes
  above the object limit (2000 spheres), with their environment overrides;
- output paths checked before the render (format, folder, a folder where a file goes);
- an image and its AOVs replaced together or not at all; stale temp files of a killed
  save cleaned by the next save into that folder;
- EXR output with the AOVs as channels (read back with the ``openexr`` package), PFM;
- batch specs: a contact sheet or video outside the output folder, a sweep grid of 10⁹
  combinations, a FIFO as the spec, and a resume that meets a truncated frame.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import crystal_studio as cs
from crystal_studio import budget
from crystal_studio.errors import CrystalStudioError, ImageError, SceneError

ROOT = Path(__file__).resolve().parents[2]
#: A refusal must come well within this (seconds), start-up included.
QUICK = 60


def run_cli(*args, env=None, cwd=None, timeout=QUICK) -> subprocess.CompletedProcess:
    environment = {**os.environ, **(env or {})}
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "crystal_studio.cli", *map(str, args)],
                          capture_output=True, text=True, env=environment, cwd=cwd,
                          timeout=timeout)
    proc.seconds = time.perf_counter() - t0
    return proc


def one_error_line(proc: subprocess.CompletedProcess, code: int = 1) -> str:
    """The single error line of a refused command (and no traceback)."""
    assert proc.returncode == code, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("crystal-studio: error:")]
    assert len(errors) == 1, proc.stderr
    return errors[0]


def preset(name="crystal-sphere") -> dict:
    return json.loads((ROOT / "presets" / f"{name}.json").read_text())


def write_scene(folder: Path, name: str, scene: dict) -> Path:
    path = folder / name
    path.write_text(json.dumps(scene))
    return path


def many_shadow_lights(n=1200) -> dict:
    scene = preset()
    scene["lights"] = [{"kind": "directional", "direction": [-1, -1 - 0.001 * i, -1],
                        "shadows": True} for i in range(n)]
    return scene


def many_spheres(n=2000) -> dict:
    scene = preset()
    sphere = scene["objects"][0]
    scene["objects"] = [{**sphere, "name": f"s{i}"} for i in range(n)]
    return scene


# --- memory, shadow maps, objects ---------------------------------------------------------


def test_a_huge_image_is_refused_up_front_naming_estimate_and_budget(tmp_path):
    proc = run_cli("render", "crystal-sphere", "-o", tmp_path / "x.png", "--size", "16384x16384")
    line = one_error_line(proc)
    assert "crystal-sphere: image: 16384×16384 pixels at 4 samples" in line
    assert "GiB" in line and "memory budget" in line and budget.MEMORY_ENV in line
    assert proc.seconds < QUICK and "samples 1/" not in proc.stderr  # nothing rendered
    assert not (tmp_path / "x.png").exists()


def test_the_memory_budget_through_the_api_and_its_override(monkeypatch):
    scene = cs.load_scene("crystal-sphere")
    with pytest.raises(budget.LimitError) as e:
        cs.render(scene, width=16384, height=16384)
    assert isinstance(e.value, SceneError) and "16384×16384" in str(e.value)
    with pytest.raises(budget.LimitError):
        next(cs.render_progressive(scene, 16384, 16384))
    monkeypatch.setenv(budget.MEMORY_ENV, "1M")
    with pytest.raises(budget.LimitError) as e:
        cs.render(scene, width=256, height=256, samples=1)
    assert "1.0 MiB" in str(e.value) and budget.MEMORY_ENV in str(e.value)
    monkeypatch.setenv(budget.MEMORY_ENV, "64G")
    assert budget.memory_budget() == (64 << 30, budget.MEMORY_ENV)
    assert budget.check_render(scene, 16384, 16384, 4) > 16384 * 16384 * 100


def test_many_shadowed_lights_are_refused_naming_the_lights(tmp_path):
    path = write_scene(tmp_path, "lights.json", many_shadow_lights())
    line = one_error_line(run_cli("render", path, "-o", tmp_path / "x.png"))
    assert f"{path}: lights: 1200 shadowed lights (lights[0], lights[1], lights[2] and 1197 " \
           "more) need 1200 shadow maps of 2048×2048: 18.8 GiB" in line
    assert "shading.shadow_map.resolution" in line
    with pytest.raises(budget.LimitError, match="1200 shadowed lights"):
        cs.render(cs.load_scene(path), width=32, height=32, samples=1)
    from crystal_studio.compile import compile_scene  # the studio's compile checks too

    with pytest.raises(budget.LimitError, match="1200 shadowed lights"):
        compile_scene(cs.load_scene(path))


def test_too_many_objects_are_refused_and_the_limit_can_be_raised(tmp_path):
    path = write_scene(tmp_path, "spheres.json", many_spheres(2000))
    line = one_error_line(run_cli("render", path, "-o", tmp_path / "x.png"))
    assert line.endswith(f"{path}: objects: 2000 objects; expected at most 1000 (set "
                         f"{budget.OBJECTS_ENV} to allow more)")
    small = write_scene(tmp_path, "two.json", many_spheres(2))
    line = one_error_line(run_cli("render", small, "-o", tmp_path / "x.png",
                                  env={budget.OBJECTS_ENV: "1"}))
    assert "2 objects; expected at most 1" in line
    proc = run_cli("render", small, "-o", tmp_path / "x.png", "--size", "16x16", "--aa", "1",
                   "--quiet", env={budget.OBJECTS_ENV: "2"}, timeout=300)
    assert proc.returncode == 0, proc.stderr


# --- outputs checked before the render ------------------------------------------------------


def test_outputs_are_checked_before_anything_renders(tmp_path):
    cases = [
        (tmp_path / "x.bmp", [], "unsupported output format '.bmp'"),
        (tmp_path / "no" / "x.png", [], "output folder does not exist"),
        (tmp_path / "file.txt" / "x.png", [], "expected an output folder, found a file"),
    ]
    (tmp_path / "file.txt").write_text("a file")
    (tmp_path / "y.depth.npy").mkdir()
    cases.append((tmp_path / "y.png", ["--aov", "depth"], "y.depth.npy: it is a folder"))
    if Path("/proc").is_dir():  # a folder that takes no new file, even for root
        cases.append((Path("/proc/x.png"), [], "/proc: cannot write in the output folder"))
    for out, extra, expected in cases:
        proc = run_cli("render", "crystal-sphere", "-o", out, "--size", "16x16", *extra)
        line = one_error_line(proc)
        assert expected in line, (out, line)
        assert "loading renderer kernels" not in proc.stderr, out  # refused before
    assert not (tmp_path / "y.png").exists()
    from crystal_studio.images import check_render_output

    with pytest.raises(ImageError, match="unsupported output format"):
        check_render_output(tmp_path / "x.gif")
    assert check_render_output(tmp_path / "ok.exr", ["depth"]) == tmp_path / "ok.exr"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_image_and_aovs_are_replaced_together_or_not_at_all(tmp_path):
    from crystal_studio.images import aov_path, save_render

    out = tmp_path / "shot.png"
    rgb = np.full((6, 8, 3), 0.5, np.float32)
    depth = np.ones((6, 8), np.float32)
    save_render(out, rgb * 0, {"depth": depth * 2})
    old_image, old_depth = out.read_bytes(), aov_path(out, "depth").read_bytes()
    # An AOV that cannot be written (an object array np.save refuses): nothing is replaced.
    with pytest.raises(ImageError) as e:
        save_render(out, rgb, {"depth": depth, "normal": np.array([object()] * 4)})
    assert "shot.normal.npy" in str(e.value) and "\n" not in str(e.value)
    assert out.read_bytes() == old_image and aov_path(out, "depth").read_bytes() == old_depth
    # An AOV target that is a folder: the rename fails after the image was renamed, and
    # the image is put back.
    aov_path(out, "shadow").mkdir()
    with pytest.raises(ImageError) as e:
        save_render(out, rgb, {"depth": depth, "shadow": depth})
    assert "shot.shadow.npy" in str(e.value)
    assert out.read_bytes() == old_image and aov_path(out, "depth").read_bytes() == old_depth
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "shot.depth.npy", "shot.png", "shot.shadow.npy"]  # no temp or backup file left
    # Nothing fails: all are replaced.
    aov_path(out, "shadow").rmdir()
    save_render(out, rgb, {"depth": depth, "shadow": depth})
    assert out.read_bytes() != old_image
    np.testing.assert_array_equal(np.load(aov_path(out, "depth")), depth)


def test_a_new_image_with_a_failing_aov_leaves_no_image(tmp_path):
    from crystal_studio.images import save_render

    out = tmp_path / "new.exr"
    (tmp_path / "new.depth.npy").mkdir()
    with pytest.raises(ImageError, match="new.depth.npy"):
        save_render(out, np.zeros((4, 4, 3), np.float32), {"depth": np.zeros((4, 4))})
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.depth.npy"]


_KILLED_SAVE = r"""
import os, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
from crystal_studio.images import save_image
os.replace = lambda *a, **k: os._exit(9)   # killed after the temp file, before the rename
save_image(sys.argv[2], np.zeros((4, 4, 3), np.float32))
"""


def test_stale_temp_files_of_a_killed_save_are_cleaned_by_the_next_save(tmp_path):
    from crystal_studio.images import save_image

    target = tmp_path / "render.png"
    proc = subprocess.run([sys.executable, "-c", _KILLED_SAVE, str(ROOT), str(target)],
                          capture_output=True, text=True, timeout=QUICK)
    assert proc.returncode == 9, proc.stderr
    (stray,) = [p for p in tmp_path.iterdir() if p.name.startswith(".render.png.")]
    assert stray.name.endswith(".tmp")
    old = time.time() - 600
    os.utime(stray, (old, old))
    fresh = tmp_path / ".other.png.abcd1234.tmp"  # a save that may still be running
    fresh.write_bytes(b"x")
    foreign = [tmp_path / ".notes.tmp", tmp_path / ".cache.abcd1234.json",
               tmp_path / "plain.png.abcd1234.tmp"]  # not our pattern: never touched
    for f in foreign:
        f.write_bytes(b"keep")
        os.utime(f, (old, old))
    save_image(tmp_path / "next.png", np.zeros((2, 2, 3), np.float32))
    assert not stray.exists()
    assert fresh.exists() and all(f.exists() for f in foreign)
    from crystal_studio.atomic import is_temp_name

    assert is_temp_name(".turntable.mp4.k2j4_9ab.mp4") and not is_temp_name(".x.png.abc.tmp")


# --- EXR and PFM from the command line -----------------------------------------------------


def test_cli_writes_exr_with_the_aovs_as_channels(tmp_path):
    openexr = pytest.importorskip("OpenEXR")
    out = tmp_path / "shot.exr"
    aovs = ["depth", "normal", "object_id", "shadow"]
    proc = run_cli("render", "teapot-shadows", "-o", out, "--size", "40x30", "--aa", "1",
                   *[a for name in aovs for a in ("--aov", name)], timeout=600)
    assert proc.returncode == 0, proc.stderr
    frame = cs.render(cs.load_scene("teapot-shadows"), width=40, height=30, samples=1)
    with openexr.File(str(out), separate_channels=True) as f:
        ch = {k: v.pixels for k, v in f.channels().items()}
    assert sorted(ch) == ["A", "B", "G", "N.x", "N.y", "N.z", "R", "Z", "object_id", "shadow"]
    assert all(v.dtype == np.float32 and v.shape == (30, 40) for v in ch.values())
    np.testing.assert_array_equal(ch["A"], frame.alpha)  # coverage: 1 on surfaces, 0 off
    assert set(np.unique(ch["A"])) >= {0.0, 1.0}
    rgb = np.stack([ch["R"], ch["G"], ch["B"]], axis=-1)
    np.testing.assert_array_equal(rgb, frame.rgb)  # linear float, not sRGB bytes
    np.testing.assert_array_equal(ch["Z"], frame.aovs["depth"])
    assert np.isinf(ch["Z"]).any() and np.isfinite(ch["Z"]).any()
    np.testing.assert_array_equal(np.stack([ch["N.x"], ch["N.y"], ch["N.z"]], -1),
                                  frame.aovs["normal"])
    np.testing.assert_array_equal(ch["object_id"], frame.aovs["object_id"].astype(np.float32))
    assert set(np.unique(ch["object_id"])) >= {-1.0, 0.0}
    np.testing.assert_array_equal(ch["shadow"], frame.aovs["shadow"])
    for name in aovs:  # the .npy files stay (a contract)
        a = np.load(tmp_path / f"shot.{name}.npy")
        np.testing.assert_array_equal(a, frame.aovs[name])


def test_cli_writes_pfm(tmp_path):
    from crystal_studio.hdr import load_pfm

    out = tmp_path / "shot.pfm"
    proc = run_cli("render", "crystal-sphere", "-o", out, "--size", "24x16", "--aa", "1",
                   "--quiet", timeout=600)
    assert proc.returncode == 0, proc.stderr
    frame = cs.render(cs.load_scene("crystal-sphere"), width=24, height=16, samples=1)
    np.testing.assert_array_equal(load_pfm(out), frame.rgb)


# --- batch specs ----------------------------------------------------------------------------


def tiny_turntable(frames=3, **extra) -> dict:
    return {"scene": "crystal-sphere", "width": 16, "height": 16, "samples": 1,
            "turntable": {"frames": frames}, **extra}


@pytest.mark.parametrize("extra, where", [
    ({"contact_sheet": {"path": "../escaped_sheet.png"}}, "contact_sheet.path"),
    ({"video": "../escaped.mp4"}, "video[0]"),
    ({"video": ["ok.gif", {"path": "/tmp/escaped.gif"}]}, "video[1]"),
])
def test_batch_outputs_outside_the_folder_are_refused(tmp_path, extra, where):
    from crystal_studio.batch import BatchError, run_batch

    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(tiny_turntable(**extra)))
    out = tmp_path / "out"
    line = one_error_line(run_cli("batch", spec, "-o", out))
    assert f"{spec}: {where}: expected a" in line and "inside the output folder" in line
    with pytest.raises(BatchError, match="inside the output folder"):
        run_batch(spec, out)
    assert not out.exists()  # refused before the folder was made
    assert not list(tmp_path.glob("escaped*"))


def test_a_link_out_of_the_output_folder_is_refused_before_rendering(tmp_path):
    from crystal_studio.batch import BatchError, run_batch

    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "link").symlink_to(elsewhere)
    spec = tiny_turntable(contact_sheet={"path": "link/sheet.png"})
    with pytest.raises(BatchError) as e:
        run_batch(spec, out)
    assert "outside the output folder" in str(e.value) and "contact_sheet.path" in str(e.value)
    assert not list(out.glob("frame_*")) and not list(elsewhere.iterdir())
    with pytest.raises(BatchError, match="overwrite the batch's own frame files"):
        run_batch(tiny_turntable(contact_sheet={"path": "frame_0001.png"}), out)
    with pytest.raises(BatchError, match="also written by video"):
        run_batch(tiny_turntable(video=["a.gif", "./a.gif"]), out)


def test_a_huge_sweep_grid_is_refused_before_planning(tmp_path):
    from crystal_studio.batch import BatchError, plan_batch

    grid = {"camera.fov_y_deg": list(range(1, 1001)),
            "objects[0].material.shininess": list(range(1, 1001)),
            "lights[0].intensity": list(range(1000))}
    spec = tmp_path / "sweep.json"
    spec.write_text(json.dumps({"scene": "crystal-sphere", "sweep": {"grid": grid}}))
    proc = run_cli("batch", spec, "-o", tmp_path / "out")
    line = one_error_line(proc)
    assert line.endswith(f"{spec}: sweep: 1000000000 combinations (1000 × 1000 × 1000); "
                         f"expected at most 100000 frames a batch (set {budget.FRAMES_ENV} "
                         "to allow more)")
    assert proc.seconds < QUICK
    t0 = time.perf_counter()
    with pytest.raises(BatchError, match="1000000000 combinations"):
        plan_batch(spec)
    assert time.perf_counter() - t0 < 5


def test_the_frame_limit_has_an_environment_override(monkeypatch):
    from crystal_studio.batch import BatchError, load_spec

    monkeypatch.setenv(budget.FRAMES_ENV, "5")
    with pytest.raises(BatchError, match="turntable.frames: expected at most 5 frames"):
        load_spec(tiny_turntable(frames=6))
    with pytest.raises(BatchError, match="sweep: 6 combinations"):
        load_spec({"scene": "crystal-sphere",
                   "sweep": {"grid": {"camera.fov_y_deg": [10, 20, 30],
                                      "lights[0].intensity": [1, 2]}}})
    monkeypatch.setenv(budget.FRAMES_ENV, "200000")
    assert load_spec(tiny_turntable(frames=150_000)).turntable.frames == 150_000


def test_a_fifo_as_the_spec_is_refused_not_waited_on(tmp_path):
    fifo = tmp_path / "spec.json"
    os.mkfifo(fifo)
    line = one_error_line(run_cli("batch", fifo, "-o", tmp_path / "out", timeout=30))
    assert f"{fifo}: cannot open: it is a named pipe (FIFO)" in line
    from crystal_studio.batch import BatchError, load_spec

    with pytest.raises(BatchError, match="named pipe"):
        load_spec(fifo)
    scene_fifo = tmp_path / "scene.json"
    os.mkfifo(scene_fifo)
    from crystal_studio.batch import plan_batch

    with pytest.raises(BatchError, match="scene: cannot open scene 'scene.json' .*named pipe"):
        plan_batch({**tiny_turntable(), "scene": "scene.json"}, base_dir=tmp_path)


def test_resume_renders_a_truncated_frame_again(tmp_path):
    from crystal_studio.batch import run_batch

    spec = tiny_turntable(frames=3, video=["t.gif"])
    first = run_batch(spec, tmp_path, workers=1)
    assert first.ok and len(first.rendered) == 3
    frame = tmp_path / "frame_0002.png"
    good = frame.read_bytes()
    frame.write_bytes(good[: len(good) // 2])  # a truncated frame, key still in batch.json
    again = run_batch(spec, tmp_path, workers=1)
    assert again.ok, again.failures
    assert [r.name for r in again.rendered] == ["frame_0002.png"]
    assert again.skipped == ["frame_0001.png", "frame_0003.png"]
    assert frame.read_bytes() == good
    with Image.open(tmp_path / "t.gif") as im:
        assert im.n_frames == 3


def test_an_unwritable_batch_output_is_refused_before_rendering(tmp_path):
    from crystal_studio.batch import BatchError, run_batch

    (tmp_path / "out").write_text("a file")
    t0 = time.perf_counter()
    with pytest.raises(BatchError, match="expected an output folder, found a file"):
        run_batch(tiny_turntable(), tmp_path / "out")
    out = tmp_path / "out2"
    (out / "t.mp4").mkdir(parents=True)
    with pytest.raises(BatchError, match="is a folder; expected a file name"):
        run_batch(tiny_turntable(video="t.mp4"), out)
    assert not list(out.glob("frame_*")) and time.perf_counter() - t0 < 30


def test_a_batch_above_the_memory_budget_is_refused_while_planning(monkeypatch):
    from crystal_studio.batch import BatchError, plan_batch

    monkeypatch.setenv(budget.MEMORY_ENV, "20M")  # the 16 MiB shadow map fits, 512² not
    with pytest.raises(BatchError) as e:
        plan_batch({**tiny_turntable(), "width": 512, "height": 512})
    assert "turntable: frame 1 (0°): image: 512×512 pixels" in str(e.value)


def test_errors_are_crystal_studio_errors():
    assert issubclass(budget.LimitError, CrystalStudioError)
