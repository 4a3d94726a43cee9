"""Nothing the user made is lost: a save that fails half-way leaves the old file intact.

Every saver (scenes and presets, 8-bit and HDR images, AOV arrays, mesh JSON, generated
normal maps) is run over an existing file while a failure is injected: the rename
fails, the fsync fails (where a full disk shows with delayed allocation), the write
is interrupted (KeyboardInterrupt), the disk really fills up (a file-size limit in a
child process makes the write fail with EFBIG mid-way), or the process dies before
the rename. The old file must keep its bytes; no temporary file may be left behind
(except after the process was killed, when nothing could clean up).
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from crystal_studio.errors import CrystalStudioError
from crystal_studio.scene import set_by_path

ROOT = Path(__file__).resolve().parents[2]
OLD = b"the old file, which must survive\n"


def _savers():
    from crystal_studio.hdr import save_hdr
    from crystal_studio.images import save_array, save_image
    from crystal_studio.mesh import make_primitive
    from crystal_studio.mesh.meshjson import save_mesh_json
    from crystal_studio.scene import load_scene, save_scene
    from crystal_studio.textures import VoronoiMap, save_voronoi_map

    rgb = np.random.default_rng(0).random((64, 64, 3)).astype(np.float32)
    scene = load_scene({"description": "x" * 400, "objects": [{"name": f"o{i}"}
                                                              for i in range(40)]})
    mesh = make_primitive({"primitive": "icosphere", "subdivisions": 2})
    return {
        "scene.json": lambda p: save_scene(scene, p),
        "preset.json": lambda p: save_scene(set_by_path(scene, "description", "my look"), p),
        "image.png": lambda p: save_image(p, rgb),
        "image.tif": lambda p: save_image(p, rgb),
        "image.jpg": lambda p: save_image(p, rgb),
        "image.exr": lambda p: save_hdr(p, rgb),
        "image.pfm": lambda p: save_hdr(p, rgb),
        "depth.npy": lambda p: save_array(p, rgb[..., 0]),
        "mesh.json": lambda p: save_mesh_json(p, mesh),
        "normals.png": lambda p: save_voronoi_map(p, VoronoiMap(cells=4, resolution=64)),
    }


SAVERS = _savers()


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def _interrupt(*args, **kwargs):
    raise KeyboardInterrupt


def _setup(tmp_path, name) -> Path:
    folder = tmp_path / "out"
    folder.mkdir()
    target = folder / name
    target.write_bytes(OLD)
    return target


@pytest.mark.parametrize("name", sorted(SAVERS))
def test_saves_replace_the_old_file_when_nothing_fails(tmp_path, name):
    target = _setup(tmp_path, name)
    SAVERS[name](target)
    assert target.read_bytes() != OLD and target.stat().st_size > 0
    assert [p.name for p in target.parent.iterdir()] == [name]


@pytest.mark.parametrize("inject", ["replace", "fsync"])
@pytest.mark.parametrize("name", sorted(SAVERS))
def test_disk_full_leaves_the_old_file(tmp_path, monkeypatch, name, inject):
    target = _setup(tmp_path, name)
    monkeypatch.setattr(os, inject, _enospc)
    with pytest.raises(CrystalStudioError) as e:
        SAVERS[name](target)
    monkeypatch.undo()
    assert "No space left on device" in str(e.value) and name in str(e.value)
    assert target.read_bytes() == OLD
    assert [p.name for p in target.parent.iterdir()] == [name]  # no temp file left


@pytest.mark.parametrize("name", sorted(SAVERS))
def test_interrupted_save_leaves_the_old_file(tmp_path, monkeypatch, name):
    target = _setup(tmp_path, name)
    monkeypatch.setattr(os, "fsync", _interrupt)
    with pytest.raises(KeyboardInterrupt):
        SAVERS[name](target)
    monkeypatch.undo()
    assert target.read_bytes() == OLD
    assert [p.name for p in target.parent.iterdir()] == [name]


def test_missing_folder_is_our_error(tmp_path):
    for name, save in SAVERS.items():
        with pytest.raises(CrystalStudioError) as e:
            save(tmp_path / "no" / "such" / name)
        assert "\n" not in str(e.value), name


_CHILD = r"""
import json, os, resource, signal, sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from tests.robustness.test_atomic_saves import OLD, SAVERS
from crystal_studio.errors import CrystalStudioError
folder, mode = Path(sys.argv[2]), sys.argv[3]
for name in SAVERS:
    (folder / name).write_bytes(OLD)
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG
if mode == "full":
    resource.setrlimit(resource.RLIMIT_FSIZE, (600, 600))  # every new file stops at 600 B
    out = {}
    for name, save in SAVERS.items():
        try:
            save(folder / name)
            out[name] = "saved"
        except CrystalStudioError as e:
            out[name] = "error: " + str(e)
        except BaseException as e:
            out[name] = f"OTHER {type(e).__name__}: {e}"
    print(json.dumps(out))
else:  # killed between writing the temp file and renaming it
    name = mode
    os.replace = lambda *a, **k: os._exit(9)
    SAVERS[name](folder / name)
"""


def _child(tmp_path, mode: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", _CHILD, str(ROOT), str(tmp_path), mode],
                          capture_output=True, text=True, env=env, timeout=300)


def test_a_really_full_disk_mid_write_leaves_every_old_file(tmp_path):
    """RLIMIT_FSIZE makes the kernel refuse writes past 600 bytes: a disk full mid-write."""
    proc = _child(tmp_path, "full")
    assert proc.returncode == 0, proc.stderr
    results = json.loads(proc.stdout.strip().splitlines()[-1])
    for name, outcome in results.items():
        assert outcome.startswith("error: ") and name in outcome, (name, outcome)
        assert (tmp_path / name).read_bytes() == OLD, name
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(SAVERS)  # no temp files


@pytest.mark.parametrize("name", ["scene.json", "image.png", "image.exr"])
def test_killed_before_the_rename_leaves_the_old_file(tmp_path, name):
    proc = _child(tmp_path, name)
    assert proc.returncode == 9, proc.stderr
    assert (tmp_path / name).read_bytes() == OLD
    # The finished temp file is left beside it (hidden, named after the target).
    strays = [p.name for p in tmp_path.iterdir() if p.name.startswith(f".{name}.")]
    assert len(strays) == 1 and strays[0].endswith(".tmp")
