"""Mesh JSON: bit-exact round trips, load_mesh dispatch, atomic saves, clear errors."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from crystal_studio.errors import MeshError
from crystal_studio.mesh import Mesh, clear_mesh_cache, load_mesh, make_primitive
from crystal_studio.mesh.meshjson import (
    mesh_json_text,
    parse_mesh_json,
    read_mesh_json,
    save_mesh_json,
)
from crystal_studio.mesh.tangents import tangent_frames

FIELDS = ("positions", "normals", "uvs", "triangles", "tangents", "bitangents",
          "tangent_signs")


def assert_bit_identical(a: Mesh, b: Mesh):
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        if x is None:
            assert y is None, f
            continue
        assert x.dtype == y.dtype and x.shape == y.shape, f
        assert x.tobytes() == y.tobytes(), f


def good_doc(**changes) -> dict:
    doc = {"format": "crystal-studio-mesh", "version": 1,
           "positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
           "normals": [[0, 0, 1]] * 3, "uvs": [[0, 0], [1, 0], [0, 1]],
           "tan": [[1, 0, 0]] * 3, "binorm": [[0, 1, 0]] * 3, "tangent_sign": [1, 1, -1],
           "triangles": [[0, 1, 2]]}
    doc.update(changes)
    return {k: v for k, v in doc.items() if v is not None}


def test_round_trip_with_mikktspace_frames_is_bit_exact(tmp_path):
    mesh = make_primitive({"primitive": "uv_sphere", "segments": 24, "rings": 12})
    frames = tangent_frames(mesh, "mikktspace")
    path = tmp_path / "ball.json"
    save_mesh_json(path, mesh, frames)
    back = read_mesh_json(path)
    assert_bit_identical(frames.to_mesh(), back)
    assert back.name == "ball" and back.normals_from_file and back.source == str(path)
    doc = json.loads(path.read_text())
    assert list(doc) == ["format", "version", "positions", "normals", "uvs", "tan", "binorm",
                         "tangent_sign", "triangles"]
    assert set(doc["tangent_sign"]) <= {1, -1} and all(type(s) is int for s in doc["tangent_sign"])
    again = tangent_frames(back, "seed")
    assert again.mode == "file" and again.tangents.tobytes() == frames.tangents.tobytes()


def test_round_trip_without_frames_or_uvs(tmp_path):
    mesh = make_primitive({"primitive": "cube"})
    bare = Mesh(mesh.positions, mesh.normals, None, mesh.triangles, mesh.triangle_material)
    path = tmp_path / "cube.json"
    save_mesh_json(path, bare)
    back = read_mesh_json(path)
    assert_bit_identical(bare, back)
    assert "tan" not in json.loads(path.read_text())


finite32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None)
@given(arrays(np.float32, (5, 3), elements=finite32),
       arrays(np.float32, (5, 2), elements=finite32),
       arrays(np.float32, (5, 3), elements=finite32),
       arrays(np.float32, (5,), elements=st.sampled_from([1.0, -1.0])))
def test_any_float32_survives_the_text(pos, uv, tan, sign):
    tri = np.array([[0, 1, 2], [2, 3, 4]])
    mesh = Mesh(pos, tan, uv, tri, np.zeros(2, np.int32), tangents=tan, bitangents=pos,
                tangent_signs=sign)
    back = parse_mesh_json(mesh_json_text(mesh), "x.json")
    assert_bit_identical(mesh, back)


def test_missing_normals_are_computed():
    doc = good_doc(normals=None, tan=None, binorm=None, tangent_sign=None)
    mesh = parse_mesh_json(json.dumps(doc), "tri.json")
    assert not mesh.normals_from_file and not mesh.has_tangents
    np.testing.assert_allclose(mesh.normals, [[0, 0, 1]] * 3)


def test_load_mesh_reads_json_paths_and_specs(tmp_path):
    path = tmp_path / "tri.json"
    path.write_text(json.dumps(good_doc()))
    clear_mesh_cache()
    a = load_mesh(path)
    b = load_mesh({"path": str(path)})
    assert a is b and a.has_tangents and a.triangle_count == 1
    c = load_mesh({"path": "tri.json"}, base_dir=tmp_path)
    assert c is a


def test_failed_save_leaves_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "m.json"
    path.write_text("old")
    mesh = make_primitive({"primitive": "cube"})

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(MeshError, match="cannot save: disk full"):
        save_mesh_json(path, mesh)
    assert path.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]


@pytest.mark.parametrize("doc, message", [
    (good_doc(tan=[[1, 0, 0], [1, 0], [1, 0, 0]]), "tan[1]: expected 3 numbers, found 2"),
    (good_doc(positions=[[0, 0, 0], [1, 0, "x"], [0, 1, 0]]),
     'positions[1][2]: expected a number, found "x"'),
    (good_doc(uvs=[[0, 0], 7, [0, 1]]), "uvs[1]: expected 2 numbers, found int"),
    (good_doc(normals={"a": 1}), "normals: expected a list of [3 numbers] rows, found dict"),
    (good_doc(format="obj"), 'format: expected "crystal-studio-mesh", found "obj"'),
    (good_doc(version=2), "version: unsupported version 2; expected 1"),
    (good_doc(version=True), "version: unsupported version true; expected 1"),
    (good_doc(uvs=[[0, 0], [1, 0]]), "uvs: expected 3 entries like positions, found 2"),
    (good_doc(triangles=[[0, 1, 3]]),
     "triangles[0][2]: vertex index 3 out of range; expected 0..2"),
    (good_doc(triangles=[[0, 1.5, 2]]), "triangles[0][1]: expected an integer, found 1.5"),
    (good_doc(tangent_sign=[1, 0, 1]), "tangent_sign[1]: expected 1 or -1, found 0"),
    (good_doc(binorm=None), "missing binorm"),
    (good_doc(positions=None), "missing required key 'positions'"),
    (good_doc(positions=[[0, 0, 0], [1e39, 0, 0], [0, 1, 0]]),
     "positions[1]: expected finite float32 numbers"),
    ([1, 2], "expected a JSON object, found list"),
])
def test_malformed_documents_name_the_file_and_json_path(tmp_path, doc, message):
    path = tmp_path / "head.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(MeshError) as e:
        read_mesh_json(path)
    assert str(e.value).startswith(f"{path}: ")
    assert message in str(e.value)


def test_invalid_json_and_unreadable_files(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"format": "crystal-studio-mesh",\n "version": 1,,}')
    with pytest.raises(MeshError, match=r"bad.json: line 2: invalid JSON: .*column"):
        read_mesh_json(path)
    with pytest.raises(MeshError, match="cannot read"):
        read_mesh_json(tmp_path / "missing.json")
    (tmp_path / "bin.json").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(MeshError, match="expected UTF-8"):
        read_mesh_json(tmp_path / "bin.json")
