"""Batch specs and plans: validation errors name the JSON path; turntable and path maths."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import crystal_studio as cs
from crystal_studio.batch import BatchError, load_spec, plan_batch, resolve_outdir
from crystal_studio.batch.motion import compose_euler, euler_xyz
from crystal_studio.batch.plan import frame_name, frame_scene
from renderer.transforms import rotation_xyz

from .conftest import turntable_spec

SHININESS = "objects[0].material.shininess"


def error_of(spec, **kw) -> str:
    with pytest.raises(BatchError) as info:
        plan_batch(spec, **kw)
    assert isinstance(info.value, cs.CrystalStudioError)
    assert "\n" not in str(info.value)
    return str(info.value)


def test_bad_sweep_value_names_the_grid_entry_and_the_scene_path():
    msg = error_of({"scene": "crystal-sphere", "sweep": {"grid": {SHININESS: [8, 64, -3]}}})
    assert msg.startswith(f'sweep.grid["{SHININESS}"][2]: {SHININESS}: expected a number ≥ 1')
    assert "found -3" in msg


def test_bad_sweep_path_names_the_path():
    msg = error_of({"scene": "crystal-sphere",
                    "sweep": {"list": [{SHININESS: 8}, {"objects[0].material.shinyness": 3}]}})
    assert 'sweep.list[1]["objects[0].material.shinyness"]' in msg
    assert "unknown key 'shinyness'" in msg
    msg = error_of({"scene": "crystal-sphere", "sweep": {"grid": {"objects[2].material": [{}]}}})
    assert "objects[2]: index out of range" in msg


def test_spec_errors_name_the_spec_file_and_key(tmp_path):
    p = tmp_path / "spec.json"
    p.write_text(json.dumps(turntable_spec(frames=0)))
    assert error_of(p) == f"{p}: turntable.frames: expected a number ≥ 1, found 0"
    p.write_text(json.dumps({"scene": "crystal-sphere", "turntable": {"frames": 2},
                             "sweep": {"grid": {SHININESS: [8]}}}))
    assert "expected exactly one of 'turntable', 'camera_path' or 'sweep'" in error_of(p)
    p.write_text(json.dumps(turntable_spec(video="out.avi")))
    assert error_of(p) == f"{p}: video[0]: expected a .mp4 or .gif file name, found 'out.avi'"
    p.write_text(json.dumps(turntable_spec(frmaes=3)))
    assert error_of(p) == f"{p}: frmaes: unknown key 'frmaes'"
    p.write_text("{")
    assert error_of(p).startswith(f"{p}: line 1: invalid JSON")
    assert "scene: cannot open scene 'no-such'" in error_of({**turntable_spec(),
                                                             "scene": "no-such"})


def test_scene_file_resolves_beside_the_spec(tmp_path):
    (tmp_path / "scenes").mkdir()
    (tmp_path / "scenes" / "ball.json").write_text(json.dumps(
        {"objects": [{"mesh": {"primitive": "icosphere"}}]}))
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"scene": "scenes/ball.json",
                                "sweep": {"grid": {SHININESS: [4, 16]}}}))
    plan = plan_batch(spec)
    assert [j.label for j in plan.jobs] == ["shininess=4", "shininess=16"]
    assert frame_scene(plan.jobs[1]).objects[0].material.shininess == 16
    assert resolve_outdir(load_spec(spec), None) == tmp_path / "spec"
    assert resolve_outdir(load_spec({**json.loads(spec.read_text()), "output": "o"},
                                    base_dir=tmp_path), None) == tmp_path / "o"


def test_grid_order_first_path_slowest_and_names():
    plan = plan_batch({"scene": "crystal-sphere", "sweep": {"grid": {
        SHININESS: [8, 64], "camera.fov_y_deg": [30, 40, 50]}}})
    assert (plan.rows, plan.columns) == (2, 3)
    assert [dict(j.overrides) for j in plan.jobs] == [
        {SHININESS: s, "camera.fov_y_deg": f} for s in (8, 64) for f in (30, 40, 50)]
    assert [j.name for j in plan.jobs] == [f"frame_000{k}.png" for k in range(1, 7)]
    assert len({j.key for j in plan.jobs}) == 6
    assert frame_name(7, 12345) == "frame_00007.png"


def test_turntable_turns_every_object_about_the_axis():
    plan = plan_batch(turntable_spec(frames=12))
    angles = [dict(j.overrides)["objects[0].transform.rotate_deg"][1] for j in plan.jobs]
    assert angles == [30.0 * k for k in range(12)]  # exact: a turn about Y adds to ry
    half = plan_batch({**turntable_spec(frames=5), "turntable": {"frames": 5, "degrees": 90}})
    assert [dict(j.overrides)["objects[0].transform.rotate_deg"][1]
            for j in half.jobs] == [0, 22.5, 45, 67.5, 90]  # not a whole turn: ends at 90


@pytest.mark.parametrize("start", [(10, 20, 30), (0, 90, 0), (-35, 80, 170), (90, 0, 0)])
@pytest.mark.parametrize("axis", [(1, 1, 0), (0.3, -0.5, 0.8), (0, 1, 0), (1, 0, 0), (0, 0, -1)])
def test_compose_euler_is_the_world_turn_after_the_rotation(start, axis):
    from crystal_studio.batch.motion import axis_rotation

    for deg in (0, 37, 200, -90):
        got = rotation_xyz(compose_euler(start, axis, deg))[:3, :3]
        want = axis_rotation(axis, deg) @ rotation_xyz(start)[:3, :3]
        np.testing.assert_allclose(got, want, atol=1e-9)


def test_euler_xyz_round_trips_including_gimbal_lock():
    for angles in [(10, 20, 30), (170, -60, -100), (25, 90, 0), (0, -90, 0)]:
        m = rotation_xyz(angles)[:3, :3]
        np.testing.assert_allclose(rotation_xyz(euler_xyz(m))[:3, :3], m, atol=1e-9)


def test_camera_turntable_orbits_at_a_fixed_distance():
    spec = {**turntable_spec(frames=4),
            "turntable": {"frames": 4, "rotate": "camera", "center": [0, 0, 0]}}
    base = cs.load_scene("crystal-sphere").camera
    r0 = math.dist(base.position, base.target)
    for job in plan_batch(spec).jobs:
        cam = frame_scene(job).camera
        assert math.dist(cam.position, cam.target) == pytest.approx(r0)
        assert cam.position[1] == pytest.approx(base.position[1])  # about Y: height kept
    cam = frame_scene(plan_batch(spec).jobs[1]).camera  # -90° about Y: from +Z to -X
    assert cam.position[0] == pytest.approx(-base.position[2])


@pytest.mark.parametrize("interpolation", ["linear", "smooth"])
def test_camera_path_passes_through_its_keys(interpolation):
    keys = [{"position": [0, 0, 4]}, {"position": [4, 1, 0], "fov_y_deg": 30},
            {"position": [0, 2, -4]}]
    plan = plan_batch({"scene": "crystal-sphere", "camera_path": {
        "frames": 9, "keys": keys, "interpolation": interpolation}})
    fov0 = cs.load_scene("crystal-sphere").camera.fov_y_deg
    cams = [dict(j.overrides) for j in plan.jobs]
    for k, key in zip((0, 4, 8), keys, strict=True):
        np.testing.assert_allclose(cams[k]["camera.position"], key["position"], atol=1e-12)
    assert cams[4]["camera.fov_y_deg"] == pytest.approx(30)
    assert cams[0]["camera.fov_y_deg"] == pytest.approx(fov0)
    assert "camera.target" not in cams[0]  # no key moves the target


def test_cli_prints_a_bad_override_on_one_line_before_starting_anything(tmp_path, capsys):
    from crystal_studio.cli import main

    spec = tmp_path / "sweep.json"
    spec.write_text(json.dumps({"scene": "crystal-sphere",
                                "sweep": {"grid": {"objects[0].material.shinyness": [8]}}}))
    assert main(["batch", str(spec), "--scheduler", "tcp://127.0.0.1:9"]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err[-1] == (f'crystal-studio: error: {spec}: sweep.grid["objects[0].material.'
                       f'shinyness"][0]: objects[0].material.shinyness: unknown key '
                       f"'shinyness'")
    assert not (tmp_path / "sweep").exists()  # nothing written either
