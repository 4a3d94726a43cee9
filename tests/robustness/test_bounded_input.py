"""Hostile but realistic input is one line naming the file and the place, within seconds.

The red-team cases: integers of 5000 digits, JSON nested 300 to 100 000 levels deep,
finite but absurd numbers (a camera at 1e308), FIFOs, devices and giant files given as
inputs, a grey+alpha normal map, ``true`` as a triangle index, STL records past the
header's count. Each is replayed through the command line (``crystal-studio render X -o
out.png`` in a subprocess with a timeout and, for the memory cases, an 8 GB address-space
cap) and through the Python API: exit code 1, exactly one line on stderr naming the file
and the line or JSON path, no traceback.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from crystal_studio.errors import CrystalStudioError, ImageError, MeshError, SceneError

pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX only (FIFOs, rlimit)")

ROOT = Path(__file__).resolve().parents[2]
#: The red team's limits: an answer within this many seconds, in this much address space.
TIMEOUT_S = 60
MEMORY_CAP = 8 * 2**30
SCENE = {
    "image": {"width": 16, "height": 16},
    "lights": [{"kind": "ambient", "intensity": 1.0}],
    "objects": [{"mesh": {"primitive": "icosphere", "subdivisions": 1}}],
}
MESH_JSON = ('{"format": "crystal-studio-mesh", "version": 1, "positions": '
             '[[0, 0, 0], [1, 0, 0], [0, 1, 0]], "triangles": [[0, 1, %s]]}')
PLY = ("ply\nformat ascii 1.0\nelement vertex %s\nproperty float x\nproperty float y\n"
       "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
       "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")


def _command() -> list[str]:
    exe = Path(sys.executable).with_name("crystal-studio")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "crystal_studio.cli"]


def _cap_memory() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))


def cli(*args, cwd=None, timeout=TIMEOUT_S, env=None) -> subprocess.CompletedProcess:
    """Run ``crystal-studio ARGS`` capped at 8 GB of address space; fail past ``timeout``."""
    t0 = time.monotonic()
    try:
        r = subprocess.run([*_command(), *map(str, args)], capture_output=True, text=True,
                           timeout=timeout, cwd=cwd, preexec_fn=_cap_memory,
                           env={**os.environ, **(env or {})})
    except subprocess.TimeoutExpired:
        pytest.fail(f"crystal-studio {' '.join(map(str, args))} still running after "
                    f"{timeout} s")
    r.seconds = time.monotonic() - t0
    return r


def one_error_line(r: subprocess.CompletedProcess, *parts: str) -> str:
    """The single stderr line of a failed run; it names every one of ``parts``."""
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    lines = r.stderr.splitlines()
    assert r.returncode == 1, (r.returncode, r.stderr[-3000:])
    assert len(lines) == 1, r.stderr[-3000:]
    line = lines[0]
    assert line.startswith("crystal-studio: error: "), line
    for part in parts:
        assert part in line, (part, line)
    return line


def render(tmp_path, source, **kw) -> subprocess.CompletedProcess:
    return cli("render", source, "-o", tmp_path / "out.png", "--quiet", **kw)


def write(path: Path, text: str | bytes) -> Path:
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def scene_file(tmp_path, data, name="scene.json") -> Path:
    return write(tmp_path / name, json.dumps(data))


# --- 1. integers of 5000 digits ----------------------------------------------------------


def test_long_integer_in_a_scene(tmp_path):
    path = write(tmp_path / "scene.json", '{"camera": {"fov_y_deg": %s}}' % ("4" * 5000))
    r = render(tmp_path, path)
    one_error_line(r, str(path), "line 1", "column 26", "more than 300 digits",
                   "CRYSTAL_STUDIO_MAX_JSON_DIGITS")


def test_long_integer_in_a_mesh_json(tmp_path):
    path = write(tmp_path / "m.json", MESH_JSON % ("2" * 5000))
    r = render(tmp_path, path)
    one_error_line(r, str(path), "line 1", "more than 300 digits")


def test_long_integer_in_a_ply_header(tmp_path):
    path = write(tmp_path / "m.ply", PLY % ("3" * 5000))
    r = render(tmp_path, path)
    one_error_line(r, str(path), "line 3", "5000 digits", "at most 18")


@pytest.mark.parametrize("data, where", [
    ({"camera": {"fov_y_deg": 10**5000}}, "camera.fov_y_deg"),
    ({"camera": {"position": [0, 10**5000, 0]}}, "camera.position[1]"),
    ({"lights": [{"kind": "ambient", "intensity": -(10**5000)}]}, "lights[0].intensity"),
])
def test_long_integer_through_the_python_api(data, where):
    """A dict from Python can hold what JSON no longer lets through: still one SceneError."""
    from crystal_studio.scene import load_scene

    with pytest.raises(SceneError) as e:
        load_scene(data)
    assert e.value.location == where
    assert "found an integer of about 5001 digits" in e.value.message


def test_long_integer_in_a_batch_spec(tmp_path):
    from crystal_studio.batch.errors import BatchError
    from crystal_studio.batch.spec import load_spec

    path = write(tmp_path / "spec.json", '{"scene": "crystal-sphere", "turntable": '
                 '{"frames": %s}}' % ("9" * 5000))
    with pytest.raises(BatchError) as e:
        load_spec(path)
    assert str(e.value).startswith(f"{path}: line 1: invalid JSON: a number of more than")


# --- 2. deep nesting ---------------------------------------------------------------------


@pytest.mark.parametrize("levels", [300, 100_000])
def test_deep_scene(tmp_path, levels):
    path = write(tmp_path / "scene.json", '{"objects": ' + "[" * levels + "]" * levels + "}")
    r = render(tmp_path, path)
    one_error_line(r, str(path), "line 1", "column 76", "nested more than 64 levels",
                   "CRYSTAL_STUDIO_MAX_JSON_DEPTH")


@pytest.mark.parametrize("levels", [300, 100_000])
def test_deep_scene_without_json_suffix(tmp_path, levels):
    """A scene path without ``.json`` goes straight to the scene loader."""
    path = write(tmp_path / "scene", "[" * levels + "]" * levels)
    one_error_line(render(tmp_path, path), str(path), "line 1", "column 65", "nested")


@pytest.mark.parametrize("levels", [300, 100_000])
def test_deep_mesh_json(tmp_path, levels):
    path = write(tmp_path / "m.json", MESH_JSON.replace("[[0, 1, %s]]", "[" * levels + "]"
                                                        * levels))
    one_error_line(render(tmp_path, path), str(path), "line 1", "nested more than 64")


@pytest.mark.parametrize("levels", [300, 100_000])
def test_deep_batch_spec(tmp_path, levels):
    from crystal_studio.batch.errors import BatchError
    from crystal_studio.batch.spec import load_spec

    path = write(tmp_path / "spec.json", '{"scene": ' + "[" * levels + "]" * levels + "}")
    with pytest.raises(BatchError) as e:
        load_spec(path)
    assert str(e.value).startswith(f"{path}: line 1: invalid JSON: nested more than 64")


def test_depth_limit_can_be_raised(tmp_path):
    path = write(tmp_path / "scene", '{"objects": ' + "[" * 80 + "]" * 80 + "}")
    r = render(tmp_path, path, env={"CRYSTAL_STUDIO_MAX_JSON_DEPTH": "100"})
    one_error_line(r, str(path), "objects[0]", "expected an object")


# --- 3. finite but absurd numbers --------------------------------------------------------


@pytest.mark.parametrize("edit, where, allowed", [
    ({"camera": {"position": [1e308, 0, 4]}}, "camera.position[0]", "-1e6…1e6"),
    ({"lights": [{"kind": "ambient", "color": [1e308, 1, 1]}]}, "lights[0].color[0]", "0…1000"),
    ({"lights": [{"kind": "point", "intensity": 1e308}]}, "lights[0].intensity", "0…10000"),
])
def test_huge_numbers_through_the_cli(tmp_path, edit, where, allowed):
    path = scene_file(tmp_path, {**SCENE, **edit})
    r = render(tmp_path, path)
    one_error_line(r, str(path), where, f"allowed range {allowed}")
    assert "overflow" not in r.stderr


_O = {"mesh": {"primitive": "icosphere"}}


@pytest.mark.parametrize("data, where, text", [
    ({"camera": {"position": [0, -1e7, 4]}}, "camera.position[1]", "-1e6…1e6"),
    ({"camera": {"target": [1e300, 0, 0]}}, "camera.target[0]", "-1e6…1e6"),
    ({"camera": {"up": [0, 1e-9, 0]}}, "camera.up", "length at least 1e-6"),
    ({"camera": {"up": [0, 1e308, 0]}}, "camera.up[1]", "-1e6…1e6"),
    ({"camera": {"near": 1e-300}}, "camera.near", "1e-6…1e6"),
    ({"camera": {"far": 1e300}}, "camera.far", "1e-6…1e7"),
    ({"camera": {"near": 1e-5, "far": 1e6}}, "camera.far", "far ≤ 1e7 × near = 100"),
    ({"camera": {"position": [0, 0, 1e-300], "target": [0, 0, 0]}}, "camera.target",
     "at least 1e-6 away"),
    ({"camera": {"projection": "orthographic", "ortho_height": 1e300}}, "camera.ortho_height",
     "1e-6…1e6"),
    ({"camera": {"fov_y_deg": 1e300}}, "camera.fov_y_deg", "1…179"),
    ({"lights": [{"kind": "directional", "direction": [1e308, 0, 0]}]},
     "lights[0].direction[0]", "-1e6…1e6"),
    ({"lights": [{"kind": "directional", "intensity": 1e5}]}, "lights[0].intensity",
     "0…10000"),
    ({"lights": [{"kind": "point", "position": [0, 1e308, 0]}]}, "lights[0].position[1]",
     "-1e6…1e6"),
    ({"lights": [{"kind": "point", "color": [0, 0, 5000]}]}, "lights[0].color[2]", "0…1000"),
    ({"objects": [{**_O, "transform": {"translate": [2e6, 0, 0]}}]},
     "objects[0].transform.translate[0]", "-1e6…1e6"),
    ({"objects": [{**_O, "transform": {"rotate_deg": [0, 0, -1e300]}}]},
     "objects[0].transform.rotate_deg[2]", "-1e6…1e6"),
    ({"objects": [{**_O, "transform": {"scale": 1e300}}]}, "objects[0].transform.scale",
     "1e-6…1e6"),
    ({"objects": [{**_O, "transform": {"scale": [1, 1e-300, 1]}}]},
     "objects[0].transform.scale[1]", "1e-6…1e6"),
    ({"objects": [{**_O, "material": {"base_color": [1e308, 0, 0]}}]},
     "objects[0].material.base_color[0]", "0…1000"),
    ({"objects": [{**_O, "material": {"texture": {"path": "a.png", "scale": [1e9, 1]}}}]},
     "objects[0].material.texture.scale[0]", "-10000…10000"),
    ({"objects": [{**_O, "material": {"normal_map": {"path": "a.png", "offset": [0, 1e300]}}}]},
     "objects[0].material.normal_map.offset[1]", "-1e6…1e6"),
    ({"objects": [{**_O, "material": {"texture": {"path": "a.png", "rotation_deg": 1e300}}}]},
     "objects[0].material.texture.rotation_deg", "-1e6…1e6"),
    ({"objects": [{**_O, "material": {"crystal": {"tint": [1e308, 1, 1]}}}]},
     "objects[0].material.crystal.tint[0]", "0…1000"),
    ({"objects": [{**_O, "material": {"noise": {"offset": [1e308, 0, 0]}}}]},
     "objects[0].material.noise.offset[0]", "-1e6…1e6"),
    ({"objects": [{**_O, "material": {"noise": {"color_a": [1e308, 0, 0]}}}]},
     "objects[0].material.noise.color_a[0]", "0…1000"),
    ({"image": {"background": {"color": [1e308, 0, 0]}}}, "image.background.color[0]",
     "0…1000"),
    ({"image": {"background": {"gradient": {"top": [0, 1e4, 0]}}}},
     "image.background.gradient.top[1]", "0…1000"),
    ({"environment": {"rotation_deg": 1e308}}, "environment.rotation_deg", "-1e6…1e6"),
    ({"environment": {"intensity": 1e308}}, "environment.intensity", "0…100"),
    ({"shading": {"outlines": {"color": [1e308, 0, 0]}}}, "shading.outlines.color[0]",
     "0…1000"),
    ({"shading": {"xtoon_style": {"z_min": 1e300}}}, "shading.xtoon_style.z_min", "1e-6…1e7"),
    ({"shading": {"xtoon_style": {"r": 1e300}}}, "shading.xtoon_style.r", "1…1e7"),
    ({"shading": {"toon_style": {"bands": 2, "tones": [0, 1e300]}}}, "shading.toon_style",
     "0…1000"),
    ({"shading": {"antialiasing": {"seed": 10**200}}}, "shading.antialiasing.seed",
     "0…2147483647"),
])
def test_absurd_numbers_name_the_path_and_the_range(data, where, text):
    from crystal_studio.scene import load_scene

    with pytest.raises(SceneError) as e:
        load_scene(data, name_hint="s.json")
    assert e.value.location == where
    assert text in e.value.message
    assert str(e.value).startswith(f"s.json: {where}: ") and "expected" in e.value.message


def test_numbers_at_the_bounds_render_finite(tmp_path):
    """The largest allowed values still give finite pixels (nothing overflows float32)."""
    import crystal_studio as cs

    scene = cs.load_scene({
        "camera": {"position": [0, 0, 1e6], "target": [0, 0, -1e6], "near": 1, "far": 1e7},
        "lights": [{"kind": "directional", "direction": [1e6, -1e6, -1e6], "intensity": 1e4,
                    "color": [1e3, 1e3, 1e3]},
                   {"kind": "point", "position": [1e6, 1e6, 1e6], "intensity": 1e4,
                    "color": [1e3, 1e3, 1e3], "falloff": "none"},
                   {"kind": "ambient", "intensity": 1e4, "color": [1e3, 1e3, 1e3]}],
        "objects": [{"mesh": {"primitive": "icosphere", "subdivisions": 1},
                     "transform": {"scale": 1e5, "translate": [0, 0, 1e5],
                                   "rotate_deg": [1e6, -1e6, 1e6]},
                     "material": {"base_color": [1e3, 1e3, 1e3]}}],
        "image": {"background": {"color": [1e3, 1e3, 1e3]}},
    })
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # a NumPy overflow fails the test
        frame = cs.render(scene, width=16, height=16, samples=1)
    assert np.isfinite(frame.rgb).all()


def test_json_float_beyond_double_range(tmp_path):
    path = write(tmp_path / "scene", '{\n  "camera": {"near": 1e400}}')
    one_error_line(render(tmp_path, path), str(path), "line 2", "column 22", "1e400",
                   "beyond the range of a double")


def test_presets_stay_within_the_bounds():
    from crystal_studio.api import load_scene
    from crystal_studio.presets import list_presets

    for name in list_presets():
        load_scene(name)


# --- 4. FIFOs, devices, folders and giant files ------------------------------------------


@pytest.fixture
def fifo(tmp_path):
    def make(name: str) -> Path:
        p = tmp_path / name
        os.mkfifo(p)
        return p
    return make


@pytest.mark.parametrize("name", ["scene", "scene.json"])
def test_fifo_scene(tmp_path, fifo, name):
    path = fifo(name)
    one_error_line(render(tmp_path, path, timeout=8 if name.endswith(".json") else TIMEOUT_S),
                   str(path), "named pipe (FIFO)", "not a regular file")


@pytest.mark.parametrize("name", ["m.obj", "m.ply", "m.stl", "m.glb"])
def test_fifo_mesh(tmp_path, fifo, name):
    path = fifo(name)
    one_error_line(render(tmp_path, path), str(path))


def test_fifo_texture_and_environment(tmp_path, fifo):
    tex, env = fifo("t.png"), fifo("env.pfm")
    for edit, path in (
        ({"objects": [{**_O, "material": {"texture": str(tex)}}]}, tex),
        ({"objects": [{**_O, "material": {"normal_map": str(tex)}}]}, tex),
        ({"environment": {"image": str(env)},
          "objects": [{**_O, "material": {"crystal": {"enabled": True}}}]}, env),
        ({"image": {"background": {"image": {"path": str(tex)}}}}, tex),
    ):
        scene = scene_file(tmp_path, {**SCENE, **edit})
        one_error_line(render(tmp_path, scene), str(path), "is a named pipe (FIFO), not a "
                       "regular file")


def test_fifos_through_the_python_api(fifo):
    from crystal_studio.hdr import load_pfm
    from crystal_studio.images import load_image, load_texture
    from crystal_studio.mesh.meshjson import read_mesh_json
    from crystal_studio.mesh.obj import read_obj
    from crystal_studio.mesh.ply import read_ply
    from crystal_studio.mesh.stl import read_stl
    from crystal_studio.scene import load_scene

    for fn, name, error, what in [
        (load_scene, "s.json", SceneError, "open: it is a named pipe (FIFO), not a regular "
         "file; expected a scene file"),
        (read_mesh_json, "m.json", MeshError, "read: it is a named pipe (FIFO), not a "
         "regular file; expected a mesh file"),
        (read_obj, "m.obj", MeshError, "expected a mesh file"),
        (read_ply, "m.ply", MeshError, "expected a mesh file"),
        (read_stl, "m.stl", MeshError, "expected a mesh file"),
        (load_image, "i.png", ImageError, "open: it is a named pipe (FIFO), not a regular "
         "file; expected an image file"),
        (load_texture, "t.png", ImageError, "expected an image file"),
        (load_pfm, "e.pfm", ImageError, "expected an image file"),
    ]:
        path = fifo(name)
        t0 = time.monotonic()
        with pytest.raises(error) as e:
            fn(path)
        assert time.monotonic() - t0 < 5
        assert str(e.value).startswith(f"{path}: cannot ") and str(e.value).endswith(what)
        assert "named pipe (FIFO)" in str(e.value)


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
@pytest.mark.parametrize("how", ["device", "link", "link.json"])
def test_dev_zero_as_the_scene(tmp_path, how):
    if how == "device":
        path = Path("/dev/zero")
    else:
        path = tmp_path / ("zero.json" if how == "link.json" else "zero")
        path.symlink_to("/dev/zero")
    r = render(tmp_path, path, timeout=8 if how == "link.json" else TIMEOUT_S)
    line = one_error_line(r, str(path), "character device", "not a regular file")
    if how != "device":
        assert "(/dev/zero)" in line


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_dev_zero_as_mesh_texture_and_environment(tmp_path):
    for name in ("z.obj", "z.ply", "z.stl", "z.json"):
        (tmp_path / name).symlink_to("/dev/zero")
    from crystal_studio.hdr import load_pfm
    from crystal_studio.images import load_image
    from crystal_studio.mesh.meshjson import read_mesh_json
    from crystal_studio.mesh.obj import read_obj
    from crystal_studio.mesh.ply import read_ply
    from crystal_studio.mesh.stl import read_stl

    for fn, name in [(read_obj, "z.obj"), (read_ply, "z.ply"), (read_stl, "z.stl"),
                     (read_mesh_json, "z.json"), (load_image, "z.obj"), (load_pfm, "z.obj")]:
        with pytest.raises(CrystalStudioError, match="character device"):
            fn(tmp_path / name)


def test_folder_as_inputs(tmp_path):
    from crystal_studio.hdr import load_pfm
    from crystal_studio.images import load_image
    from crystal_studio.mesh.stl import read_stl

    folder = tmp_path / "d.stl"
    folder.mkdir()
    for fn in (read_stl, load_image, load_pfm):
        with pytest.raises(CrystalStudioError, match="it is a folder, not a file"):
            fn(folder)


@pytest.mark.parametrize("name", ["scene", "scene.json"])
def test_giant_all_zero_scene(tmp_path, name):
    """A sparse 10 GB file of zero bytes: refused by its size before a byte is read."""
    path = tmp_path / name
    with open(path, "wb") as fh:
        fh.truncate(10 * 2**30)
    r = render(tmp_path, path)
    one_error_line(r, str(path), "file is 10240 MiB", "scene files above 64 MiB are refused",
                   "CRYSTAL_STUDIO_MAX_JSON_BYTES")


def test_all_zero_scene_under_the_cap(tmp_path):
    path = tmp_path / "scene"
    path.write_bytes(b"\0" * 2**20)
    one_error_line(render(tmp_path, path), str(path), "line 1", "invalid JSON")


def test_scene_size_cap_can_be_changed(tmp_path):
    path = scene_file(tmp_path, SCENE, name="scene")
    r = render(tmp_path, path, env={"CRYSTAL_STUDIO_MAX_JSON_BYTES": "100"})
    one_error_line(r, str(path), "scene files above 100 bytes are refused")


def _pfm(path: Path, size: int, w: int = 1, h: int = 1) -> Path:
    with open(path, "wb") as fh:
        fh.write(f"PF\n{w} {h}\n-1.0\n".encode() + struct.pack("<3f", 1, 2, 3) * (w * h))
        fh.truncate(size)
    return path


def test_giant_pfm_environment(tmp_path):
    """3 GB behind a 1×1 header: refused by size (it used to take 6.5 GB)."""
    env = _pfm(tmp_path / "env.pfm", 3 * 2**30)
    scene = scene_file(tmp_path, {**SCENE, "environment": {"image": str(env)}, "objects": [
        {**_O, "material": {"crystal": {"enabled": True}}}]})
    one_error_line(render(tmp_path, scene), str(env), "file is 3072 MiB",
                   "image files above 1024 MiB are refused", "CRYSTAL_STUDIO_MAX_IMAGE_BYTES")


def test_pfm_reads_only_what_its_header_promises(tmp_path, monkeypatch):
    from crystal_studio import files
    from crystal_studio.hdr import load_pfm

    path = _pfm(tmp_path / "e.pfm", 200 * 2**20, w=2, h=1)
    reads = []
    real = files.open_input

    def spy(*a, **kw):
        fh = real(*a, **kw)
        read = fh.read

        def counted(n=-1):
            data = read(n)
            reads.append(len(data))
            return data
        fh.read = counted
        return fh

    monkeypatch.setattr(files, "open_input", spy)
    a = load_pfm(path)
    assert a.shape == (1, 2, 3) and a[0, 0].tolist() == [1, 2, 3]
    assert sum(reads) < 1024


def test_pfm_header_beyond_the_pixel_limit(tmp_path):
    from crystal_studio.hdr import load_pfm

    path = write(tmp_path / "e.pfm", b"PF\n100000 100000\n-1.0\n" + b"\0" * 64)
    with pytest.raises(ImageError, match=r"image is 100000×100000; expected at most \d+ pixels "
                       r"\(set CRYSTAL_STUDIO_MAX_IMAGE_PIXELS"):
        load_pfm(path)


def test_giant_mesh_file_is_refused_by_size(tmp_path):
    path = tmp_path / "m.stl"
    with open(path, "wb") as fh:
        fh.truncate(600 * 2**20)
    one_error_line(render(tmp_path, path), str(path), "file is 600 MiB",
                   "mesh files above 512 MiB are refused")


def test_bad_limit_variable_warns_and_keeps_the_default(tmp_path):
    path = write(tmp_path / "scene", "[" * 70 + "]" * 70)
    r = render(tmp_path, path, env={"CRYSTAL_STUDIO_MAX_JSON_DEPTH": "lots"})
    assert "Traceback" not in r.stderr and r.returncode == 1
    assert "CRYSTAL_STUDIO_MAX_JSON_DEPTH='lots': expected a positive whole number" in r.stderr
    assert "nested more than 64 levels" in r.stderr


# --- 5. smaller ones ---------------------------------------------------------------------


def test_grey_alpha_png_is_not_a_normal_map(tmp_path):
    from crystal_studio.images import load_texture

    nm = tmp_path / "nm.png"
    Image.new("LA", (4, 4), (128, 255)).save(nm)
    with pytest.raises(ImageError) as e:
        load_texture(nm, "normal")
    assert str(e.value) == (f"{nm}: normal map is a grey and alpha image (LA: 2 channels); "
                            "expected an RGB image")
    load_texture(nm, "srgb")  # still a fine colour texture
    scene = scene_file(tmp_path, {**SCENE, "objects": [
        {**_O, "material": {"normal_map": "nm.png"}}]})
    one_error_line(render(tmp_path, scene), str(nm), "grey and alpha", "expected an RGB image")


@pytest.mark.parametrize("positions, triangles, where", [
    ("[[0, 0, 0], [1, 0, 0], [0, 1, 0]]", "[[0, true, 2]]", "triangles[0][1]"),
    ("[[0, 0, 0], [1, 0, 0], [0, 1, 0]]", "[[false, 1, 2]]", "triangles[0][0]"),
    ("[[0, 0, 0], [1, true, 0], [0, 1, 0]]", "[[0, 1, 2]]", "positions[1][1]"),
])
def test_booleans_are_not_mesh_json_numbers(tmp_path, positions, triangles, where):
    from crystal_studio.mesh.meshjson import read_mesh_json

    path = write(tmp_path / "m.json", '{"format": "crystal-studio-mesh", "version": 1, '
                 f'"positions": {positions}, "triangles": {triangles}}}')
    with pytest.raises(MeshError) as e:
        read_mesh_json(path)
    assert e.value.location == where
    assert "found true" in e.value.message or "found false" in e.value.message
    one_error_line(render(tmp_path, path), str(path), where)


def test_extra_stl_records_warn_with_the_count(tmp_path):
    from crystal_studio.mesh.stl import read_stl

    tri = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0)
    path = write(tmp_path / "m.stl", b"\0" * 80 + struct.pack("<I", 1) + tri * 4)
    with pytest.warns(UserWarning, match=r"m\.stl: binary STL: the file holds 3 more "
                      r"triangle records after the 1 triangle its header counts; they are not "
                      r"read"):
        mesh = read_stl(path)
    assert mesh.triangle_count == 1
    r = cli("mesh", "inspect", path, "--json")
    assert r.returncode == 0, r.stderr
    assert "warning: " in r.stderr and "3 more triangle records" in r.stderr


def test_stl_with_odd_trailing_bytes_warns(tmp_path):
    from crystal_studio.mesh.stl import read_stl

    tri = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0)
    path = write(tmp_path / "m.stl", b"\0" * 80 + struct.pack("<I", 1) + tri + b"\n" * 7)
    with pytest.warns(UserWarning, match="7 more bytes"):
        read_stl(path)


# --- the reader itself -------------------------------------------------------------------


def test_load_json_limits_and_locations():
    from crystal_studio.jsonio import load_json

    assert load_json('{"a": [1, 2.5, "x[[[\\"]]]"], "b": NaN}', source="s")["a"][2] == 'x[[["]]]'
    assert load_json(b'\xef\xbb\xbf{"a": 1}') == {"a": 1}
    assert load_json("[" * 64 + "]" * 64) is not None
    with pytest.raises(CrystalStudioError, match=r"^s: line 1: .*nested more than 64"):
        load_json("[" * 65 + "]" * 65, source="s")
    assert load_json("[" * 80 + "]" * 80, max_depth=80) is not None
    with pytest.raises(CrystalStudioError, match=r"line 3: .*more than 5 digits \(column 2\)$"):
        load_json('[\n1,\n 123456,\n"1234567"]', max_digits=5)
    assert load_json('["1234567", 12345]', max_digits=5) == ["1234567", 12345]
    with pytest.raises(CrystalStudioError, match=r"line 1: .*-2e999 is beyond"):
        load_json('{"s": "2e999", "n": -2e999}')
    assert load_json('[1e308, 1e-400, "1e999"]') == [1e308, 0.0, "1e999"]
    with pytest.raises(CrystalStudioError, match="is refused"):
        load_json("[1, 2, 3]", max_bytes=4)
    with pytest.raises(CrystalStudioError, match=r"line 1: invalid JSON: Expecting value"):
        load_json('{"a": }')


def test_load_json_chunks_agree(monkeypatch):
    """The pre-scan runs in chunks: brackets, escapes and digits across chunk ends."""
    from crystal_studio import jsonio

    doc = json.dumps({"s": 'a\\"[[[' * 50, "n": [[[[1, 2, 3]]]] * 40, "d": "9" * 400,
                      "m": [list(range(30))] * 10})
    deep = "[" * 70 + "]" * 70
    for chunk in (1, 3, 7, 64, 1 << 23):
        monkeypatch.setattr(jsonio, "_CHUNK", chunk)
        assert jsonio.load_json(doc) == json.loads(doc)
        with pytest.raises(CrystalStudioError, match="column 65"):
            jsonio.load_json(deep)
        with pytest.raises(CrystalStudioError, match="more than 300 digits"):
            jsonio.load_json("[" + "7" * 301 + "]")


def test_load_json_is_fast_on_a_big_mesh_document():
    from crystal_studio.jsonio import load_json

    rng = np.random.default_rng(0)
    text = json.dumps({"positions": rng.random((100_000, 3)).tolist(),
                       "triangles": rng.integers(0, 100_000, (200_000, 3)).tolist()})
    t0 = time.perf_counter()
    json.loads(text)
    plain = time.perf_counter() - t0
    t0 = time.perf_counter()
    load_json(text)
    bounded = time.perf_counter() - t0
    assert bounded < 3 * plain + 0.5, (plain, bounded)


def test_the_readme_lists_every_limit():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for name in ("CRYSTAL_STUDIO_MAX_JSON_DEPTH", "CRYSTAL_STUDIO_MAX_JSON_DIGITS",
                 "CRYSTAL_STUDIO_MAX_JSON_BYTES", "CRYSTAL_STUDIO_MAX_IMAGE_BYTES",
                 "CRYSTAL_STUDIO_MAX_IMAGE_PIXELS", "CRYSTAL_STUDIO_MAX_MESH_BYTES",
                 "CRYSTAL_STUDIO_MAX_TRIANGLES"):
        assert name in readme, name



# --- names the system refuses ------------------------------------------------------------


@pytest.mark.parametrize("args", [
    ("mesh", "inspect", "x" * 5000 + ".obj"),
    ("render", "SCENE", "-o", "x" * 5000 + ".png", "--quiet"),
    ("render", "x" * 5000 + ".json", "-o", "out.png", "--quiet"),
])
def test_a_file_name_too_long_is_one_line(tmp_path, args):
    scene = scene_file(tmp_path, SCENE)
    r = cli(*[str(scene) if a == "SCENE" else a for a in args], cwd=tmp_path)
    line = one_error_line(r)
    assert len(line) < 400 and "too long" in line and "characters)" in line, line


def test_gltf_buffer_named_beyond_the_system_limit(tmp_path):
    from crystal_studio.mesh.gltf import read_gltf

    doc = json.loads((ROOT / "tests/data/blender/texture_transform.gltf").read_text())
    doc["buffers"][0]["uri"] = "9" * 5000
    path = write(tmp_path / "long.gltf", json.dumps(doc))
    with pytest.raises(MeshError) as err:
        read_gltf(path)
    assert "buffers[0].uri" in str(err.value) and "not found" in str(err.value)
