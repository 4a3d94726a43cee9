"""STL input: round trips through numpy-stl's writer, and bad files."""

from __future__ import annotations

import numpy as np
import pytest
from stl import mesh as stl_mesh
from stl.stl import Mode

from crystal_studio.errors import MeshError
from crystal_studio.mesh import load_mesh, make_primitive, mesh_stats, read_stl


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
