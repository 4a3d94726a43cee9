"""``turntable.still``: chosen objects (the floor) stay as they are while the others turn.

Checked on rendered pixels: with shadows off (a turning teapot's shadow would move on
the floor) and one sample at pixel centres, every pixel that is floor in all frames is
the same in all frames, while the teapot's pixels change.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

import crystal_studio as cs
from crystal_studio.batch import BatchError, plan_batch, run_batch
from crystal_studio.batch.manifest import MANIFEST
from crystal_studio.batch.plan import frame_scene
from crystal_studio.cli import main
from crystal_studio.presets import preset_path

W, H = 64, 48


def teapot_on_floor() -> dict:
    """teapot-shadows (objects 0: teapot, 1: floor) without shadows."""
    data = json.loads(preset_path("teapot-shadows").read_text(encoding="utf-8"))
    data["shading"]["shadows"] = False
    return data


def spec(**turntable) -> dict:
    return {"scene": teapot_on_floor(), "width": W, "height": H, "samples": 1,
            "turntable": {"frames": 3, "axis": [0, 1, 0], "degrees": 360, **turntable}}


def frames(folder, n=3) -> list[np.ndarray]:
    out = []
    for k in range(1, n + 1):
        with Image.open(folder / f"frame_{k:04d}.png") as im:
            out.append(np.asarray(im).astype(int))
    return out


def object_ids(s: dict) -> list[np.ndarray]:
    """Each frame's object id at pixel centres (the renderer's AOV)."""
    plan = plan_batch(s)
    return [np.asarray(cs.render(frame_scene(j), width=W, height=H, samples=1)
                       .aovs["object_id"]) for j in plan.jobs]


def test_the_floor_stays_still_while_the_teapot_turns(tmp_path):
    s = spec(still=["floor"])
    result = run_batch(s, tmp_path / "still", workers=1)
    assert result.ok, result.failures
    imgs = frames(tmp_path / "still")
    ids = object_ids(s)
    floor = np.logical_and.reduce([i == 1 for i in ids])
    teapot = np.logical_or.reduce([i == 0 for i in ids])
    assert floor.sum() > 0.2 * W * H and teapot.sum() > 0.05 * W * H
    for k in (1, 2):
        np.testing.assert_array_equal(imgs[k][floor], imgs[0][floor],
                                      err_msg=f"floor pixels of frame {k + 1}")
        assert np.abs(imgs[k][teapot] - imgs[0][teapot]).sum() > 0, f"frame {k + 1}"
    # the same spec without "still": the floor turns too, and its pixels change
    moving = run_batch(spec(), tmp_path / "moving", workers=1)
    assert moving.ok
    turned = frames(tmp_path / "moving")
    assert np.abs(turned[1][floor] - turned[0][floor]).sum() > 0


def test_still_by_index_is_the_same_and_no_override_touches_the_floor():
    by_name = plan_batch(spec(still=["floor"]))
    by_index = plan_batch(spec(still=[1]))
    assert [j.overrides for j in by_name.jobs] == [j.overrides for j in by_index.jobs]
    for job in by_name.jobs:
        paths = [p for p, _ in job.overrides]
        assert paths and all(p.startswith("objects[0].") for p in paths), paths
    everything = plan_batch(spec())
    assert any(p.startswith("objects[1].") for p, _ in everything.jobs[1].overrides)


def test_the_cli_honours_still(tmp_path, capsys):
    path = tmp_path / "turn.json"
    path.write_text(json.dumps({**spec(still=["floor"]), "turntable": {
        "frames": 2, "degrees": 90, "still": ["floor"]}}), encoding="utf-8")
    assert main(["batch", str(path), "-o", str(tmp_path / "out"), "--workers", "1",
                 "--quiet"]) == 0
    manifest = json.loads((tmp_path / "out" / MANIFEST).read_text(encoding="utf-8"))
    overrides = [f["overrides"] for f in manifest["frames"]]
    assert len(overrides) == 2
    assert all(not any(k.startswith("objects[1]") for k in o) for o in overrides), overrides
    assert any(k.startswith("objects[0]") for k in overrides[1])


@pytest.mark.parametrize("still, extra, message", [
    (["flor"], {}, "turntable.still[0]: no object \"flor\" in the scene; its objects are "
                   "0: 'teapot', 1: 'floor'"),
    ([2], {}, "turntable.still[0]: no object 2 in the scene"),
    ("floor", {}, "turntable.still: expected a list of object names or indices"),
    ([True], {}, "expected object names or indices 0, 1, …; found true at [0]"),
    ([-1], {}, "found -1 at [0]"),
    (["floor"], {"rotate": "camera"}, "still: expected rotate 'objects'"),
])
def test_a_bad_still_is_one_clear_message(still, extra, message):
    with pytest.raises(BatchError) as info:
        plan_batch(spec(still=still, **extra))
    assert message in str(info.value)
