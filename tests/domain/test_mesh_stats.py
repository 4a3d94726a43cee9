"""mesh_stats, vertex / face normals and the Mesh model itself."""

from __future__ import annotations

import json

import numpy as np
import pytest

from crystal_studio.errors import MeshError
from crystal_studio.mesh import (
    FileMap,
    FileMaterial,
    Mesh,
    make_primitive,
    mesh_stats,
    read_obj,
)
from crystal_studio.mesh.maps import find_map, map_candidates
from crystal_studio.mesh.normals import face_normals, vertex_normals


def flat_mesh(positions, triangles, uvs=None, **kw) -> Mesh:
    positions = np.asarray(positions, dtype=np.float64)
    return Mesh(
        positions=positions,
        normals=np.tile([0.0, 0.0, 1.0], (len(positions), 1)),
        uvs=uvs,
        triangles=np.asarray(triangles),
        triangle_material=np.zeros(len(triangles), dtype=np.int32),
        **kw,
    )


def test_stats_of_a_cube_are_plain_json():
    stats = mesh_stats(make_primitive({"primitive": "cube"}))
    assert json.loads(json.dumps(stats)) == stats
    assert stats["vertex_count"] == 24 and stats["triangle_count"] == 12
    assert stats["bounds"] == {"min": [-1.0, -1.0, -1.0], "max": [1.0, 1.0, 1.0]}
    assert stats["has_uvs"] is True and stats["has_normals"] is False
    assert stats["degenerate_triangles"] == 0 and stats["degenerate_uv_triangles"] == 0
    assert stats["surface_area"] == pytest.approx(24.0)
    assert stats["name"] == "cube" and stats["source"] is None and stats["materials"] == []
    assert all(type(v) in (int, float, bool, str, list, dict, type(None))
               for v in stats.values())


def test_degenerate_triangles_are_counted():
    pos = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (2, 0, 0), (1e3, 1e3, 0)]
    uvs = np.array([(0, 0), (1, 0), (0, 1), (2, 0), (1, 0)])
    # 0: fine; 1: collinear (0, 1, 3); 2: repeated vertex; 3: fine in 3D, collinear in UV.
    tris = [(0, 1, 2), (0, 1, 3), (2, 2, 1), (0, 3, 4)]
    stats = mesh_stats(flat_mesh(pos, tris, uvs=uvs))
    assert stats["degenerate_triangles"] == 2
    assert stats["degenerate_uv_triangles"] == 3
    assert mesh_stats(flat_mesh(pos, tris))["degenerate_uv_triangles"] is None


def test_degenerate_tolerance_is_relative_to_the_bounds():
    # A tiny but proper triangle in a tiny mesh is not degenerate.
    pos = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0)]) * 1e-6
    assert mesh_stats(flat_mesh(pos, [(0, 1, 2)]))["degenerate_triangles"] == 0
    # A sliver far thinner than the mesh is.
    pos = [(0, 0, 0), (100, 0, 0), (50, 1e-12, 0), (0, 100, 0)]
    stats = mesh_stats(flat_mesh(pos, [(0, 1, 2), (0, 1, 3)]))
    assert stats["degenerate_triangles"] == 1


def test_stats_of_an_obj(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl red\nKd 1 0 0\n")
    path = tmp_path / "thing.obj"
    path.write_text("mtllib m.mtl\nv 0 0 0\nv 2 0 0\nv 0 3 0\nvn 0 0 1\nusemtl red\n"
                    "f 1//1 2//1 3//1\n")
    stats = mesh_stats(read_obj(path))
    assert stats["has_normals"] is True and stats["has_uvs"] is False
    assert stats["degenerate_uv_triangles"] is None
    assert stats["materials"] == ["red"]
    assert stats["name"] == "thing" and stats["source"] == str(path)
    assert stats["bounds"] == {"min": [0.0, 0.0, 0.0], "max": [2.0, 3.0, 0.0]}
    assert stats["surface_area"] == pytest.approx(3.0)


# ----------------------------------------------------------------------------- normals


def test_vertex_normals_are_angle_weighted():
    # Two triangles share vertex 0: a big one in z = 0 (normal +Z, 90° corner at vertex 0)
    # and a small one in x = 0 (normal +X, 45° corner). Areas (8 and 0.5) do not matter.
    pos = [(0, 0, 0), (4, 0, 0), (0, 4, 0), (0, 0, -1), (0, 1, -1)]
    n = vertex_normals(pos, [(0, 1, 2), (0, 3, 4)])
    want = np.array([np.pi / 4, 0, np.pi / 2]) / np.hypot(np.pi / 4, np.pi / 2)
    np.testing.assert_allclose(n[0], want, atol=1e-6)
    np.testing.assert_allclose(n[1], [0, 0, 1], atol=1e-7)


def test_degenerate_triangles_contribute_nothing_and_lonely_vertices_point_up():
    pos = [(0, 0, 0), (1, 0, 0), (0, 0, 1), (2, 0, 0), (5, 5, 5)]
    # (0, 1, 2) faces -Y; (0, 1, 3) is collinear; vertex 4 is unused.
    n = vertex_normals(pos, [(0, 1, 2), (0, 1, 3)])
    np.testing.assert_allclose(n[:3], [[0, -1, 0]] * 3, atol=1e-7)
    np.testing.assert_allclose(n[3], [0, 0, 1])
    np.testing.assert_allclose(n[4], [0, 0, 1])
    assert n.dtype == np.float32 and n.shape == (5, 3)


def test_face_normals():
    pos = [(0, 0, 0), (2, 0, 0), (0, 2, 0), (1, 0, 0)]
    fn = face_normals(pos, [(0, 1, 2), (0, 2, 1), (0, 1, 3)])
    np.testing.assert_allclose(fn, [[0, 0, 1], [0, 0, -1], [0, 0, 0]])
    raw = face_normals(pos, [(0, 1, 2)], normalize=False)
    np.testing.assert_allclose(raw, [[0, 0, 4]])  # length = 2 · area


# ----------------------------------------------------------------------------- model


def test_mesh_validates_and_casts():
    m = flat_mesh([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 2)])
    assert m.positions.dtype == np.float32 and m.triangles.dtype == np.int32
    assert m.positions.flags.c_contiguous and not m.positions.flags.writeable
    with pytest.raises(MeshError, match="triangles: expected vertex indices"):
        flat_mesh([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 3)])
    with pytest.raises(MeshError, match=r"positions: expected shape \(n, 3\)"):
        flat_mesh([(0, 0), (1, 0), (0, 1)], [(0, 1, 2)])
    with pytest.raises(MeshError, match="finite"):
        flat_mesh([(0, 0, np.nan), (1, 0, 0), (0, 1, 0)], [(0, 1, 2)])
    with pytest.raises(MeshError, match="triangle_material"):
        Mesh(positions=np.zeros((3, 3)), normals=np.zeros((3, 3)), uvs=None,
             triangles=[(0, 1, 2)], triangle_material=[1])


def test_mesh_does_not_freeze_the_callers_arrays():
    pos = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0)], dtype=np.float32)
    m = flat_mesh(pos, [(0, 1, 2)])
    pos[0, 0] = 7.0  # still writeable, and the mesh kept its own copy
    assert m.positions[0, 0] == 0.0


def test_content_hash_is_cached_and_content_sensitive():
    a = flat_mesh([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 2)])
    b = flat_mesh([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 2)], name="other")
    c = flat_mesh([(0, 0, 0), (1, 0, 0), (0, 2, 0)], [(0, 1, 2)])
    d = flat_mesh([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 2, 1)])
    assert a.content_hash == b.content_hash  # same arrays
    assert len({a.content_hash, c.content_hash, d.content_hash}) == 3
    assert a.content_hash is a.content_hash  # computed once
    assert len(a.content_hash) == 40


@pytest.mark.parametrize("written,found", [
    ("tex/d.png", "mtl/tex/d.png"),  # relative to the MTL
    ("tex\\d.png", "mtl/tex/d.png"),  # Windows separators
    ("C:\\art\\tex\\d.png", "mtl/d.png"),  # a Windows absolute path: the name alone
    ("elsewhere/other.png", "obj/other.png"),  # beside the OBJ, by name
], ids=["relative", "backslashes", "windows-absolute", "basename-beside-obj"])
def test_file_map_resolution(tmp_path, written, found):
    for rel in ("mtl/tex/d.png", "mtl/d.png", "obj/other.png"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_bytes(b"x")
    fm = FileMaterial(name="x", base_dir=str(tmp_path / "mtl"),
                      extra_dirs=(str(tmp_path / "obj"),))
    path, tried = find_map(FileMap(path=written), fm)
    assert path == tmp_path / found
    assert tried[: tried.index(path) + 1] == map_candidates(FileMap(path=written), fm)[
        : tried.index(path) + 1]


def test_file_map_not_found_lists_every_folder(tmp_path):
    fm = FileMaterial(name="x", base_dir=str(tmp_path / "a"), extra_dirs=(str(tmp_path / "b"),))
    path, tried = find_map(FileMap(path="t/wood.jpg"), fm)
    assert path is None
    assert tried == [tmp_path / "a/t/wood.jpg", tmp_path / "b/t/wood.jpg",
                     tmp_path / "a/wood.jpg", tmp_path / "b/wood.jpg"]
