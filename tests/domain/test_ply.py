"""PLY input: files written here by hand (ASCII and binary), meshio's writer, bad files."""

from __future__ import annotations

import numpy as np
import pytest

from crystal_studio.errors import MeshError
from crystal_studio.mesh import load_mesh, make_primitive, mesh_stats, read_ply

_NUMPY = {"char": "i1", "uchar": "u1", "short": "i2", "ushort": "u2", "int": "i4",
          "uint": "u4", "float": "f4", "double": "f8", "int16": "i2", "uint8": "u1",
          "int32": "i4", "float32": "f4", "float64": "f8"}
FORMATS = ["ascii", "binary_little_endian", "binary_big_endian"]


def _text(v) -> str:
    return str(int(v)) if isinstance(v, int | np.integer) else repr(float(v))


def ply_bytes(elements, fmt="ascii", *, header=("comment written by hand",)) -> bytes:
    """A PLY file: ``elements`` are (name, [(type, name)], rows) with one value per
    property in each row (a sequence for a ``list <count> <item>`` type)."""
    head = ["ply", f"format {fmt} 1.0", *header]
    for name, props, rows in elements:
        head.append(f"element {name} {len(rows)}")
        head += [f"property {t} {n}" for t, n in props]
    out = ("\n".join([*head, "end_header"]) + "\n").encode()
    if fmt == "ascii":
        lines = []
        for _, props, rows in elements:
            for row in rows:
                toks = []
                for (t, _), v in zip(props, row, strict=True):
                    toks += [str(len(v)), *map(_text, v)] if t.startswith("list") else [_text(v)]
                lines.append(" ".join(toks))
        return out + ("\n".join(lines) + "\n").encode()
    e = "<" if fmt == "binary_little_endian" else ">"
    chunks = []
    for _, props, rows in elements:
        for row in rows:
            for (t, _), v in zip(props, row, strict=True):
                words = t.split()
                if words[0] == "list":
                    chunks.append(np.array(len(v), e + _NUMPY[words[1]]).tobytes())
                    chunks.append(np.asarray(v, e + _NUMPY[words[2]]).tobytes())
                else:
                    chunks.append(np.array(v, e + _NUMPY[t]).tobytes())
    return out + b"".join(chunks)


def mesh_elements(positions, faces, *, normals=None, uvs=None, uv_names=("s", "t"),
                  index="list uchar int", index_name="vertex_indices"):
    props = [("float", "x"), ("float", "y"), ("float", "z")]
    cols = [np.asarray(positions, np.float32)]
    if normals is not None:
        props += [("float", "nx"), ("float", "ny"), ("float", "nz")]
        cols.append(np.asarray(normals, np.float32))
    if uvs is not None:
        props += [("float", uv_names[0]), ("float", uv_names[1])]
        cols.append(np.asarray(uvs, np.float32))
    return [("vertex", props, list(np.hstack(cols))),
            ("face", [(index, index_name)], [[list(f)] for f in faces])]


def write(path, elements, fmt="ascii", **kw):
    path.write_bytes(ply_bytes(elements, fmt, **kw))
    return path


QUAD_POS = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2, 1, 0)],
                    dtype=np.float32)
TRI = mesh_elements(QUAD_POS[:3], [(0, 1, 2)])


@pytest.mark.parametrize("fmt", FORMATS)
def test_ply_round_trip_with_normals_and_uvs(tmp_path, fmt):
    src = make_primitive({"primitive": "torus", "segments": 12, "sides": 6})
    path = write(tmp_path / "ring.ply", mesh_elements(src.positions, src.triangles,
                                                      normals=src.normals, uvs=src.uvs), fmt)
    mesh = read_ply(path)
    np.testing.assert_array_equal(mesh.positions, src.positions)
    np.testing.assert_allclose(mesh.normals, src.normals, atol=1e-7)
    np.testing.assert_array_equal(mesh.uvs, src.uvs)
    np.testing.assert_array_equal(mesh.triangles, src.triangles)
    assert mesh.normals_from_file and mesh.name == "ring" and mesh.source == str(path)
    assert mesh_stats(mesh)["watertight"]


@pytest.mark.parametrize("names", [("u", "v"), ("texture_u", "texture_v"), ("s", "t"),
                                   ("texture_s", "texture_t")])
def test_ply_uv_property_names_and_quads(tmp_path, names):
    pos, uvs = QUAD_POS[:4], QUAD_POS[:4, :2] * 0.5
    path = write(tmp_path / "quad.ply", mesh_elements(pos, [(0, 1, 2, 3)], uvs=uvs,
                                                      uv_names=names))
    mesh = read_ply(path)
    assert mesh.triangle_count == 2 and not mesh.normals_from_file
    np.testing.assert_array_equal(mesh.uvs, uvs)
    np.testing.assert_allclose(mesh.normals, [[0, 0, 1]] * 4)  # computed, smooth


def test_ply_without_uvs_loads_and_its_seam_twins_become_duplicates(tmp_path):
    src = make_primitive({"primitive": "icosphere", "subdivisions": 1})
    path = write(tmp_path / "ball.ply", mesh_elements(src.positions, src.triangles,
                                                      normals=src.normals), FORMATS[1])
    mesh = load_mesh(path)  # through the suffix dispatch
    assert mesh.uvs is None and mesh.triangle_count == 80
    assert mesh.vertex_count == src.vertex_count  # PLY vertices are kept as they are
    stats = mesh_stats(mesh)
    assert stats["has_uvs"] is False and stats["uv_seam_edges"] is None
    # Without uvs, the seam's split vertices agree in position and normal: duplicates.
    assert stats["duplicate_vertices"] == src.vertex_count - 42
    assert stats["watertight"]


@pytest.mark.parametrize("fmt", FORMATS)
def test_ply_mixed_polygon_sizes_keep_face_order(tmp_path, fmt):
    faces = [(0, 1, 2, 3), (1, 4, 5, 2), (1, 4, 2), (0, 1, 4, 5, 2), (0, 1, 2, 3)]
    mesh = read_ply(write(tmp_path / "mixed.ply", mesh_elements(QUAD_POS, faces), fmt))
    np.testing.assert_array_equal(mesh.triangles, [
        [0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2], [1, 4, 2],
        [0, 1, 4], [0, 4, 5], [0, 5, 2], [0, 1, 2], [0, 2, 3]])


@pytest.mark.parametrize("fmt", FORMATS)
def test_ply_property_types_are_decoded_as_declared(tmp_path, fmt):
    # 200 vertices indexed by uchar (values above 127), positions in double / short /
    # char, a ushort column and a uint8-counted list: every type meshio might misread.
    n = 200
    x = np.linspace(-1, 1, n)
    y = np.arange(n, dtype=np.int64) * 300 - 30000  # int16, many negative
    z = (np.arange(n) % 256 - 100).astype(np.int64)  # char
    w = np.arange(n, dtype=np.int64) * 300  # ushort, above 32767
    props = [("double", "x"), ("short", "y"), ("char", "z"), ("ushort", "weight")]
    rows = [[x[i], int(y[i]), int(z[i]), int(w[i])] for i in range(n)]
    faces = [[[i, i + 1, i + 2]] for i in range(0, n - 2, 3)]
    faces.append([[199, 150, 128]])
    path = write(tmp_path / "types.ply",
                 [("vertex", props, rows), ("face", [("list uint8 uchar", "vertex_indices")],
                                            faces)], fmt)
    mesh = read_ply(path)
    np.testing.assert_array_equal(mesh.positions, np.stack([x, y, z], 1).astype(np.float32))
    assert mesh.triangles[-1].tolist() == [199, 150, 128]
    assert mesh.triangle_count == len(faces)


@pytest.mark.parametrize("fmt", FORMATS)
def test_ply_header_variations(tmp_path, fmt):
    # Comments and obj_info lines, 'vertex_index', columns not starting with x y z,
    # extra (scalar) elements before, between and after, and faces before vertices.
    pos, nrm = QUAD_POS[:4], np.tile(np.float32([0, 0, 1]), (4, 1))
    vertex = ("vertex", [("float", "nx"), ("float", "ny"), ("float", "nz"), ("uchar", "red"),
                         ("float", "x"), ("float", "y"), ("float", "z"), ("float", "u"),
                         ("float", "v")],
              [[*nrm[i], 7, *pos[i], *pos[i, :2] * 0.25] for i in range(4)])
    face = ("face", [("list uchar uint", "vertex_index")], [[[0, 1, 2, 3]], [[0, 2, 3]]])
    material = ("material", [("float", "shine"), ("int", "id")], [[0.5, 1], [0.25, 2]])
    edge = ("edge", [("int", "vertex1"), ("int", "vertex2")], [[0, 1]])
    path = write(tmp_path / "odd.ply", [material, face, edge, vertex], fmt,
                 header=("comment made by hand", "obj_info nothing"))
    mesh = read_ply(path)
    np.testing.assert_array_equal(mesh.positions, pos)
    np.testing.assert_array_equal(mesh.uvs, pos[:, :2] * 0.25)
    np.testing.assert_array_equal(mesh.triangles, [[0, 1, 2], [0, 2, 3], [0, 2, 3]])
    assert mesh.normals_from_file


def test_ascii_ply_face_element_with_more_properties(tmp_path):
    # Per-face colours and a per-face texcoord list: only the index list is used.
    pos = QUAD_POS[:4]
    face = ("face", [("uchar", "red"), ("list uchar int", "vertex_indices"),
                     ("list uchar float", "texcoord"), ("uchar", "blue")],
            [[1, [0, 1, 2, 3], [0.0] * 8, 2], [3, [2, 3, 0], [], 4]])
    path = write(tmp_path / "faces.ply", [mesh_elements(pos, [(0, 1, 2)])[0], face])
    np.testing.assert_array_equal(read_ply(path).triangles, [[0, 1, 2], [0, 2, 3], [2, 3, 0]])


def test_ascii_ply_with_crlf_blank_lines_and_one_vertex(tmp_path):
    text = ply_bytes(mesh_elements(QUAD_POS[:1], [(0, 0, 0)])).decode()
    path = tmp_path / "dos.ply"
    path.write_bytes(text.replace("\n", "\r\n").replace("end_header\r\n",
                                                        "end_header\r\n\r\n").encode())
    mesh = read_ply(path)
    assert mesh.vertex_count == 1 and mesh.triangles.tolist() == [[0, 0, 0]]


@pytest.mark.parametrize("binary", [True, False], ids=["binary", "ascii"])
def test_ply_written_by_meshio_reads_back(tmp_path, binary):
    import meshio

    src = make_primitive({"primitive": "cube"})
    path = tmp_path / "cube.ply"
    meshio.write_points_cells(str(path), src.positions.astype(np.float64),
                              [("triangle", src.triangles.astype(np.int32))],
                              file_format="ply", binary=binary)
    mesh = read_ply(path)
    np.testing.assert_allclose(mesh.positions, src.positions)
    np.testing.assert_array_equal(mesh.triangles, src.triangles)


GOOD_PLY = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")


@pytest.mark.parametrize(
    "text,match,line",
    [
        ("", "malformed PLY: empty file", None),
        ("not a ply file\n", "malformed PLY: expected 'ply' on the first line", 1),
        ("ply\nformat ascii 1.0\nelement vertex 3\n", "no 'end_header' line", None),
        (GOOD_PLY.replace("format ascii 1.0\n", ""), "expected a 'format' line before "
                                                      "'element vertex 3'", 2),
        ("ply\nend_header\n", "no 'format' line", None),
        (GOOD_PLY.replace("ascii 1.0", "ascii 2.0"), "expected 'format ascii 1.0'", 2),
        (GOOD_PLY.replace("vertex 3", "vertex -3"), "expected 'element <name> <count>'", 3),
        (GOOD_PLY.replace("float y", "float x"), "property 'x' declared twice", 5),
        (GOOD_PLY.replace("float z", "real z"), "unknown property type 'real'", 6),
        (GOOD_PLY.replace("uchar int", "float int"), "expected an integer count type", 8),
        (GOOD_PLY.replace("element face 1\n", "elephant face 1\n"), "found 'elephant", 7),
        # The case meshio alone accepts: the count says 3, two indices follow.
        (GOOD_PLY.replace("3 0 1 2\n", "3 0 1\n"), "malformed PLY: element 'face' row 0: "
                                                   "the leading count says 3 values", 13),
        (GOOD_PLY.replace("3 0 1 2\n", "3 0 1 2 1\n"), "says 3 values of 'vertex_indices', "
                                                       "found 4", 13),
        (GOOD_PLY.replace("3 0 1 2\n", "x 0 1 2\n"), "expected a count of values, found 'x'",
         13),
        (GOOD_PLY.replace("0 1 0\n3", "0 1\n3"), "element 'vertex' row 2: expected 3 values "
                                                 r"\(x, y, z\), found 2", 12),
        (GOOD_PLY.replace("3 0 1 2\n", ""), "truncated: element 'face' declares 1 rows, "
                                            "found 0", None),
        (GOOD_PLY + "3 0 1 2\n", "expected the end of the data", 14),
        (GOOD_PLY.replace("1 0 0\n", "1 abc 0\n"), "vertex 1: property 'y': expected a "
                                                   "number, found 'abc'", 11),
        (GOOD_PLY.replace("3 0 1 2", "3 0 1 x"), "face 0: vertex index: expected an "
                                                 "integer, found 'x'", 13),
        (GOOD_PLY.replace("3 0 1 2", "3 0 1 1.5"), "expected an integer, found '1.5'", 13),
        (GOOD_PLY.replace("3 0 1 2", "3 0 1 7"), "face 0: vertex index 7 out of range; "
                                                 "expected 0..2", 13),
        (GOOD_PLY.replace("3 0 1 2", "3 0 -1 2"), "vertex index -1 out of range", 13),
        (GOOD_PLY.replace("3 0 1 2", "2 0 1"), "face 0: expected at least 3 vertex indices",
         13),
        (GOOD_PLY.replace("1 0 0\n", "1 nan 0\n"), "vertex 1: property 'y': expected a "
                                                   "finite", 11),
        # genfromtxt alone would read the int column's '0.5' as 0
        (GOOD_PLY.replace("float y", "int y").replace("1 0 0\n", "1 0.5 0\n"),
         "vertex 1: property 'y': expected an integer, found '0.5'", 11),
        (GOOD_PLY.replace("property float z\n", "").replace(" 0\n", "\n", 3),
         "expected properties x, y, z, missing z", None),
        (GOOD_PLY.split("element face")[0] + "end_header\n0 0 0\n1 0 0\n0 1 0\n",
         "no 'face' element", None),
        (GOOD_PLY.replace("vertex 3", "dots 3"), "no 'vertex' element", None),
        (GOOD_PLY.replace("vertex_indices", "corners"), "expected a list property "
                                                        "'vertex_indices', found corners", None),
        (GOOD_PLY.replace("list uchar int vertex_indices", "int vertex_indices"),
         "expected a list of vertex indices, found a scalar", None),
        (GOOD_PLY.replace("uchar int", "uchar float"), "expected integer indices", None),
        (GOOD_PLY.replace("property float z\n", "property float z\nproperty list uchar int "
                          "ring\n"), "list properties \\(ring\\) are not supported", None),
        (GOOD_PLY.replace("face 1", "face 0").replace("3 0 1 2\n", ""), "no faces", None),
    ],
)
def test_malformed_ascii_ply_is_our_error(tmp_path, text, match, line):
    path = tmp_path / "bad.ply"
    path.write_text(text)
    with pytest.raises(MeshError, match=match) as info:
        load_mesh(path)
    assert info.value.source == str(path)
    assert info.value.location == line
    assert "\n" not in str(info.value)


def _binary(fmt="binary_little_endian", **kw) -> bytes:
    return ply_bytes(mesh_elements(QUAD_POS, [(0, 1, 2, 3), (1, 4, 5, 2)], **kw), fmt)


def _swap_first_face_count(data: bytes, count: int) -> bytes:
    at = data.index(b"end_header\n") + 11 + 6 * 12
    return data[:at] + bytes([count]) + data[at + 1:]


@pytest.mark.parametrize(
    "make,match",
    [
        (lambda: _binary()[:-4], "face lists the header declares run past the end"),
        # A whole face missing: meshio alone returns the first one and says nothing.
        (lambda: _binary()[:-17], r"truncated binary PLY: the face lists run past the end "
                                  r"of the file \(the header declares 2 faces, 17 bytes "
                                  r"hold 1\)"),
        (lambda: _binary()[:-34], "truncated binary PLY: the header declares vertex 6, "
                                  "face 2, at least 74 bytes of data, found 72"),
        (lambda: _binary()[:-100], "truncated binary PLY"),
        (lambda: _binary() + b"\0\0\0\0", "4 bytes after the last face"),
        (lambda: _swap_first_face_count(_binary(), 3), "bytes after the last face"),
        (lambda: _swap_first_face_count(_binary(), 200), "run past the end"),
        (lambda: _binary().replace(b"face 2", b"face 4000000000"), "truncated binary PLY: "
                                                                   "the header declares"),
        (lambda: _binary(index="list uchar uint").replace(b"\x05\x00\x00\x00", b"\xff" * 4),
         "vertex index 4294967295 out of range; expected 0..5"),
        (lambda: _binary(index="list char int").replace(b"\x05\x00\x00\x00", b"\xff" * 4),
         "face 1: vertex index -1 out of range"),
        (lambda: ply_bytes(mesh_elements(QUAD_POS, [(0, 1)]), "binary_big_endian"),
         "face 0: expected at least 3 vertex indices, found 2"),
        (lambda: ply_bytes([mesh_elements(QUAD_POS, [])[0],
                            ("face", [("list uchar int", "vertex_indices"), ("uchar", "red")],
                             [[[0, 1, 2], 9]])], "binary_little_endian"),
         "binary PLY: face properties besides 'vertex_indices' \\(red\\) are not supported"),
        (lambda: ply_bytes([*TRI, ("tags", [("list uchar int", "ids")], [[[1]]])],
                           "binary_little_endian"),
         "element 'tags' has list properties"),
    ],
)
def test_malformed_binary_ply_is_our_error(tmp_path, make, match):
    path = tmp_path / "bad.ply"
    path.write_bytes(make())
    with pytest.raises(MeshError, match=match) as info:
        load_mesh(path)
    assert info.value.source == str(path)
    assert "\n" not in str(info.value)


def test_negative_char_count_is_rejected(tmp_path):
    data = ply_bytes(mesh_elements(QUAD_POS[:3], [(0, 1, 2)], index="list char int"),
                     "binary_little_endian")
    at = data.index(b"end_header\n") + 11 + 3 * 12
    path = tmp_path / "neg.ply"
    path.write_bytes(data[:at] + b"\xff" + data[at + 1:] + b"\0" * (4 * 252))
    with pytest.raises(MeshError, match="face 0: expected a non-negative count"):
        read_ply(path)


def test_missing_file_and_library_failures_are_our_error(tmp_path, monkeypatch):
    with pytest.raises(MeshError, match="cannot open") as info:
        read_ply(tmp_path / "nowhere.ply")
    assert info.value.source == str(tmp_path / "nowhere.ply")
    import meshio

    def broken(*args, **kwargs):
        raise RuntimeError("something inside\nthe library")

    monkeypatch.setattr(meshio, "read", broken)
    path = tmp_path / "ok.ply"
    path.write_text(GOOD_PLY)
    with pytest.raises(MeshError, match="malformed PLY: cannot decode the data "
                                        r"\(RuntimeError: something inside the library\)"):
        read_ply(path)


def test_a_face_over_the_polygon_corner_limit_is_refused_with_its_line(tmp_path, monkeypatch):
    from crystal_studio.mesh import limits

    monkeypatch.setattr(limits, "MAX_POLYGON_CORNERS", 5)
    a = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    rows = "\n".join(f"{np.cos(t):.4f} {np.sin(t):.4f} 0" for t in a)
    path = tmp_path / "hex.ply"
    path.write_text("ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\n"
                    "property float y\nproperty float z\nelement face 1\n"
                    "property list uchar int vertex_indices\nend_header\n"
                    f"{rows}\n6 0 1 2 3 4 5\n")
    with pytest.raises(MeshError) as info:
        read_ply(path)
    assert info.value.location == 16
    assert "a face with 6 corners; faces with at most 5 corners are read" in str(info.value)
    monkeypatch.setattr(limits, "MAX_POLYGON_CORNERS", 6)
    assert read_ply(path).triangle_count == 4
