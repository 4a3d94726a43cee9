"""PLY and STL input: round trips through the libraries' writers, and bad files."""

from __future__ import annotations

import numpy as np
import pytest
from plyfile import PlyData, PlyElement
from stl import mesh as stl_mesh
from stl.stl import Mode

from crystal_studio.errors import MeshError
from crystal_studio.mesh import load_mesh, make_primitive, mesh_stats, read_ply, read_stl


def _write_ply(path, positions, faces, *, normals=None, uvs=None, uv_names=("s", "t"),
               text=True):
    fields = [("x", "f4"), ("y", "f4"), ("z", "f4")]
    cols = [positions[:, 0], positions[:, 1], positions[:, 2]]
    if normals is not None:
        fields += [("nx", "f4"), ("ny", "f4"), ("nz", "f4")]
        cols += [normals[:, 0], normals[:, 1], normals[:, 2]]
    if uvs is not None:
        fields += [(uv_names[0], "f4"), (uv_names[1], "f4")]
        cols += [uvs[:, 0], uvs[:, 1]]
    vertex = np.empty(len(positions), dtype=fields)
    for (name, _), col in zip(fields, cols, strict=True):
        vertex[name] = col
    face = np.empty(len(faces), dtype=[("vertex_indices", "i4", (len(faces[0]),))])
    face["vertex_indices"] = faces
    PlyData([PlyElement.describe(vertex, "vertex"), PlyElement.describe(face, "face")],
            text=text).write(str(path))


@pytest.mark.parametrize("text", [True, False], ids=["ascii", "binary"])
def test_ply_round_trip_with_normals_and_uvs(tmp_path, text):
    src = make_primitive({"primitive": "torus", "segments": 12, "sides": 6})
    path = tmp_path / "ring.ply"
    _write_ply(path, src.positions, src.triangles, normals=src.normals, uvs=src.uvs, text=text)
    mesh = read_ply(path)
    np.testing.assert_array_equal(mesh.positions, src.positions)
    np.testing.assert_allclose(mesh.normals, src.normals, atol=1e-7)
    np.testing.assert_array_equal(mesh.uvs, src.uvs)
    np.testing.assert_array_equal(mesh.triangles, src.triangles)
    assert mesh.normals_from_file and mesh.name == "ring" and mesh.source == str(path)
    assert mesh_stats(mesh)["watertight"]


@pytest.mark.parametrize("names", [("u", "v"), ("texture_u", "texture_v"), ("s", "t")])
def test_ply_uv_property_names_and_quads(tmp_path, names):
    pos = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], dtype=np.float32)
    uvs = pos[:, :2] * 0.5
    path = tmp_path / "quad.ply"
    _write_ply(path, pos, [(0, 1, 2, 3)], uvs=uvs, uv_names=names)
    mesh = read_ply(path)
    assert mesh.triangle_count == 2 and not mesh.normals_from_file
    np.testing.assert_array_equal(mesh.uvs, uvs)
    np.testing.assert_allclose(mesh.normals, [[0, 0, 1]] * 4)  # computed, smooth


def test_ply_without_uvs_loads_and_its_seam_twins_become_duplicates(tmp_path):
    src = make_primitive({"primitive": "icosphere", "subdivisions": 1})
    path = tmp_path / "ball.ply"
    _write_ply(path, src.positions, src.triangles, normals=src.normals)
    mesh = load_mesh(path)  # through the suffix dispatch
    assert mesh.uvs is None and mesh.triangle_count == 80
    assert mesh.vertex_count == src.vertex_count  # PLY vertices are kept as they are
    stats = mesh_stats(mesh)
    assert stats["has_uvs"] is False and stats["uv_seam_edges"] is None
    # Without uvs, the seam's split vertices agree in position and normal: duplicates.
    assert stats["duplicate_vertices"] == src.vertex_count - 42
    assert stats["watertight"]


def test_binary_ply_quads_take_the_general_path(tmp_path):
    # Binary triangle lists are read as one block; anything else is re-read row by row.
    pos = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2, 1, 0)],
                   dtype=np.float32)
    path = tmp_path / "quads.ply"
    _write_ply(path, pos, [(0, 1, 2, 3), (1, 4, 5, 2)], text=False)
    mesh = read_ply(path)
    np.testing.assert_array_equal(mesh.triangles, [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])


def test_ply_mixed_polygon_sizes_keep_face_order(tmp_path):
    path = tmp_path / "mixed.ply"
    path.write_text(
        "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
        "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
        "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n4 0 1 2 3\n3 1 4 2\n")
    mesh = read_ply(path)
    np.testing.assert_array_equal(mesh.triangles, [[0, 1, 2], [0, 2, 3], [1, 4, 2]])


def _cube_stl(path, mode):
    cube = make_primitive({"primitive": "cube"})
    data = np.zeros(cube.triangle_count, dtype=stl_mesh.Mesh.dtype)
    data["vectors"] = cube.positions[cube.triangles]
    stl_mesh.Mesh(data).save(str(path), mode=mode)
    return cube


@pytest.mark.parametrize("mode", [Mode.BINARY, Mode.ASCII], ids=["binary", "ascii"])
def test_stl_round_trip_welds_corners(tmp_path, mode):
    path = tmp_path / "box.stl"
    cube = _cube_stl(path, mode)
    mesh = read_stl(path)
    assert mesh.vertex_count == 8 and mesh.triangle_count == 12
    assert mesh.uvs is None and not mesh.normals_from_file
    # Same triangles, corner for corner.
    np.testing.assert_array_equal(mesh.positions[mesh.triangles], cube.positions[cube.triangles])
    # Smooth angle-weighted normals: a welded cube's corners point out between its faces
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1, atol=1e-6)
    assert (np.sign(mesh.normals) == np.sign(mesh.positions)).all()
    stats = mesh_stats(load_mesh(path))
    assert stats["watertight"] and stats["inconsistent_edges"] == 0
    assert stats["duplicate_vertices"] == 0


def test_stl_binary_whose_header_starts_with_solid(tmp_path):
    path = tmp_path / "tricky.stl"
    _cube_stl(path, Mode.BINARY)
    data = bytearray(path.read_bytes())
    data[:12] = b"solid tricky"
    path.write_bytes(bytes(data))
    assert read_stl(path).triangle_count == 12


GOOD_PLY = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")


@pytest.mark.parametrize(
    "text,match",
    [
        ("", "malformed PLY"),
        ("not a ply file\n", "malformed PLY"),
        (GOOD_PLY.replace("3 0 1 2\n", "3 0 1\n"), "malformed PLY: element 'face'"),
        (GOOD_PLY.replace("0 1 0\n3", "0 1\n3"), "malformed PLY"),
        (GOOD_PLY.replace("3 0 1 2", "3 0 1 7"), "face 0: vertex index 7 out of range; "
                                                  "expected 0..2"),
        (GOOD_PLY.replace("3 0 1 2", "2 0 1"), "face 0: expected at least 3 vertex indices"),
        (GOOD_PLY.replace("1 0 0\n", "1 nan 0\n"), "vertex 1: property 'y': expected a finite"),
        (GOOD_PLY.replace("property float z\n", "").replace(" 0\n", "\n", 3),
         "expected properties x, y, z, missing z"),
        (GOOD_PLY.split("element face")[0] + "end_header\n0 0 0\n1 0 0\n0 1 0\n",
         "no 'face' element"),
        (GOOD_PLY.replace("vertex_indices", "corners"), "expected a list property "
                                                        "'vertex_indices', found corners"),
    ],
)
def test_malformed_ply_is_our_error(tmp_path, text, match):
    path = tmp_path / "bad.ply"
    path.write_text(text)
    with pytest.raises(MeshError, match=match) as info:
        load_mesh(path)
    assert info.value.source == str(path)
    assert "\n" not in str(info.value)


def _stl_bytes(tmp_path, mode) -> bytes:
    path = tmp_path / "src.stl"
    _cube_stl(path, mode)
    return path.read_bytes()


@pytest.mark.parametrize(
    "make,match",
    [
        (lambda tp: b"", "empty file"),
        (lambda tp: _stl_bytes(tp, Mode.BINARY)[:500], "truncated binary STL: the header "
                                                       "promises 12 triangles"),
        (lambda tp: b"\0" * 40, "truncated binary STL: expected an 84-byte header"),
        (lambda tp: _stl_bytes(tp, Mode.ASCII)[:300], "cannot read ASCII STL"),
        (lambda tp: _stl_bytes(tp, Mode.ASCII).replace(b"vertex 1", b"vertex x", 1),
         "cannot read ASCII STL"),
        (lambda tp: _stl_bytes(tp, Mode.ASCII).replace(b"vertex 1 ", b"vertex nan ", 1),
         r"triangle \d+: expected finite coordinates"),
        (lambda tp: b"solid empty\nendsolid empty\n", "no triangles|cannot read ASCII STL"),
    ],
)
def test_malformed_stl_is_our_error(tmp_path, make, match):
    path = tmp_path / "bad.stl"
    path.write_bytes(make(tmp_path))
    with pytest.raises(MeshError, match=match) as info:
        load_mesh(path)
    assert info.value.source == str(path)
