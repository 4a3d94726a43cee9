"""glTF 2.0 reader: geometry, transforms, UVs, tangents, materials and every error.

Files are written here: by hand (JSON plus struct-packed buffers, as GLB, .gltf + .bin or
data: URIs) and once with pygltflib. Expected values come from independent NumPy maths
(Rodrigues rotations, UV gradients), not from the reader's own helpers.
"""

from __future__ import annotations

import base64
import io
import json
import math
import struct
import warnings

import numpy as np
import pytest

from crystal_studio.errors import MeshError, SceneWarning
from crystal_studio.mesh.gltf import read_gltf

FLOAT, UBYTE, USHORT, UINT = 5126, 5121, 5123, 5125
_DTYPES = {FLOAT: "<f4", UBYTE: "u1", USHORT: "<u2", UINT: "<u4"}
_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}


class Doc:
    """A glTF document under construction: JSON dict plus one binary buffer."""

    def __init__(self):
        self.blob = bytearray()
        self.json = {"asset": {"version": "2.0"}, "accessors": [], "bufferViews": [],
                     "meshes": [], "nodes": []}

    def view(self, data: bytes, **extra) -> int:
        """Append ``data`` (4-byte aligned) as a new buffer view."""
        self.blob += b"\0" * (-len(self.blob) % 4)
        self.json["bufferViews"].append({"buffer": 0, "byteOffset": len(self.blob),
                                         "byteLength": len(data), **extra})
        self.blob += data
        return len(self.json["bufferViews"]) - 1

    def accessor(self, values, ctype=FLOAT, **extra) -> int:
        """A tightly packed accessor holding ``values`` ((n,) or (n, k))."""
        arr = np.asarray(values)
        arr2 = arr.reshape(len(arr), -1)
        view = self.view(arr2.astype(_DTYPES[ctype]).tobytes())
        self.json["accessors"].append({"bufferView": view, "componentType": ctype,
                                       "count": len(arr2), "type": _TYPES[arr2.shape[1]],
                                       **extra})
        return len(self.json["accessors"]) - 1

    def primitive(self, positions, indices=None, **attrs) -> dict:
        """A primitive dict; ``attrs`` are attribute arrays (NORMAL=..., TEXCOORD_0=...)."""
        prim = {"attributes": {"POSITION": self.accessor(positions)}}
        for name, values in attrs.items():
            if name in ("mode", "material"):
                prim[name] = values
            else:
                prim["attributes"][name] = self.accessor(values)
        if indices is not None:
            prim["indices"] = self.accessor(np.asarray(indices).reshape(-1), USHORT)
        return prim

    def mesh(self, *primitives) -> int:
        self.json["meshes"].append({"primitives": list(primitives)})
        return len(self.json["meshes"]) - 1

    def node(self, **fields) -> int:
        self.json["nodes"].append(fields)
        return len(self.json["nodes"]) - 1

    def scene(self, *roots) -> None:
        self.json["scenes"] = [{"nodes": list(roots)}]
        self.json["scene"] = 0

    def write(self, path, kind="glb"):
        """Write as ``glb``, ``bin`` (.gltf + external .bin) or ``data`` (data: URI)."""
        doc = json.loads(json.dumps(self.json))
        blob = bytes(self.blob)
        if kind == "glb":
            doc["buffers"] = [{"byteLength": len(blob)}]
            path.write_bytes(glb(doc, blob))
        elif kind == "bin":
            name = path.stem + ".bin"
            (path.parent / name).write_bytes(blob)
            doc["buffers"] = [{"byteLength": len(blob), "uri": name}]
            path.write_text(json.dumps(doc))
        else:
            uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
            doc["buffers"] = [{"byteLength": len(blob), "uri": uri}]
            path.write_text(json.dumps(doc))
        return path


def glb(doc: dict, blob: bytes) -> bytes:
    """A GLB container: 12-byte header, JSON chunk (space padded), BIN chunk (zero padded)."""
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    blob = blob + b"\0" * (-len(blob) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    chunks += struct.pack("<II", len(blob), 0x004E4942) + blob
    return b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks


def single(positions, indices=None, node=None, **attrs) -> Doc:
    """A document with one mesh of one primitive under one node."""
    d = Doc()
    mesh = d.mesh(d.primitive(positions, indices, **attrs))
    d.scene(d.node(mesh=mesh, **(node or {})))
    return d


def rodrigues(axis, angle) -> np.ndarray:
    """R = I + sin θ K + (1 - cos θ) K², K the cross-product matrix of the unit axis."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def quaternion(axis, angle) -> list[float]:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    return [*(a * math.sin(angle / 2)), math.cos(angle / 2)]


def geometric_normals(mesh) -> np.ndarray:
    p, t = mesh.positions.astype(float), mesh.triangles
    n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def uv_gradients(mesh) -> tuple[np.ndarray, np.ndarray]:
    """Per triangle dP/du and dP/dv from the mesh's (v-up) UVs: [e1 e2] = [dP/du dP/dv] D."""
    p, uv, t = mesh.positions.astype(float), mesh.uvs.astype(float), mesh.triangles
    e1, e2 = p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]
    d1, d2 = uv[t[:, 1]] - uv[t[:, 0]], uv[t[:, 2]] - uv[t[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    dpdu = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) / det[:, None]
    dpdv = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) / det[:, None]
    return dpdu, dpdv


def unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


TRI = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
# A quad facing +Z, glTF UVs: v = 0 at the top of the image (y = 1).
QUAD = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
QUAD_UV = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
QUAD_TRIS = [[0, 1, 2], [0, 2, 3]]


# --------------------------------------------------------------------------- geometry


def test_trs_node_matches_numpy_transform(tmp_path):
    axis, angle, t, s = (1.0, 2.0, 0.5), 0.7, (1.0, -2.0, 3.0), (2.0, 0.5, 1.5)
    d = single(TRI, [0, 1, 2], {"translation": t, "rotation": quaternion(axis, angle),
                                "scale": s}, NORMAL=np.tile([0, 0, 1], (3, 1)))
    mesh = read_gltf(d.write(tmp_path / "trs.glb"))
    lin = rodrigues(axis, angle) @ np.diag(s)  # T·R·S: scale first, then rotate, then move
    np.testing.assert_allclose(mesh.positions, TRI @ lin.T + t, atol=1e-5)
    # Normals go by the inverse transpose, so they stay perpendicular to the moved face.
    expect = unit(np.linalg.inv(lin).T @ [0, 0, 1])
    np.testing.assert_allclose(mesh.normals, np.tile(expect, (3, 1)), atol=1e-5)
    np.testing.assert_allclose(geometric_normals(mesh)[0], expect, atol=1e-5)
    assert mesh.normals_from_file


def test_parent_matrix_then_child_trs(tmp_path):
    d = Doc()
    mesh = d.mesh(d.primitive(TRI, [0, 1, 2]))
    child = d.node(mesh=mesh, translation=[0, 0, 5], scale=[3, 3, 3])
    parent = np.eye(4)
    parent[:3, :3] = rodrigues((0, 0, 1), math.pi / 2)
    parent[:3, 3] = (10, 0, 0)
    d.scene(d.node(matrix=parent.T.reshape(-1).tolist(), children=[child]))  # column-major
    got = read_gltf(d.write(tmp_path / "tree.gltf", "bin")).positions
    local = np.diag([3.0, 3, 3, 1])
    local[:3, 3] = (0, 0, 5)
    world = parent @ local  # parent first
    expect = (np.c_[TRI, np.ones(3)] @ world.T)[:, :3]
    np.testing.assert_allclose(got, expect, atol=1e-5)


def test_negative_scale_keeps_the_front_face(tmp_path):
    d = single(TRI, [0, 1, 2], {"scale": [-1, 1, 1]}, NORMAL=np.tile([0, 0, 1], (3, 1)))
    mesh = read_gltf(d.write(tmp_path / "mirror.glb"))
    np.testing.assert_allclose(mesh.positions[:, 0], -TRI[:, 0])
    np.testing.assert_allclose(mesh.normals, np.tile([0, 0, 1], (3, 1)), atol=1e-6)
    # The winding was flipped, so the face's own normal (counter-clockwise) agrees.
    np.testing.assert_allclose(geometric_normals(mesh)[0], [0, 0, 1], atol=1e-6)
    # Without NORMAL, the flat normal of the mirrored face also points +Z.
    flat = read_gltf(single(TRI, [0, 1, 2], {"scale": [-1, 1, 1]}).write(tmp_path / "f.glb"))
    np.testing.assert_allclose(flat.normals, np.tile([0, 0, 1], (3, 1)), atol=1e-6)


def test_flat_normals_without_normal(tmp_path):
    # Two faces folded along the x axis: one in z = 0 (normal +z), one in y = 0 (normal +y).
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
    mesh = read_gltf(single(pos, [[0, 1, 2], [0, 3, 1]]).write(tmp_path / "fold.glb"))
    assert not mesh.normals_from_file
    assert mesh.vertex_count == 6  # corners unshared
    np.testing.assert_allclose(mesh.normals[:3], np.tile([0, 0, 1], (3, 1)), atol=1e-6)
    np.testing.assert_allclose(mesh.normals[3:], np.tile([0, 1, 0], (3, 1)), atol=1e-6)
    np.testing.assert_allclose(mesh.positions[mesh.triangles[1]], pos[[0, 3, 1]])


def test_uv_v_is_flipped(tmp_path):
    uv = [[0.25, 0.1], [1.0, 0.0], [0.0, 0.75]]
    mesh = read_gltf(single(TRI, [0, 1, 2], TEXCOORD_0=uv).write(tmp_path / "uv.glb"))
    np.testing.assert_allclose(mesh.uvs, [[0.25, 0.9], [1.0, 1.0], [0.0, 0.25]], atol=1e-7)


def faces(positions, triangles) -> set:
    """Triangles as a set of corner positions, each rotated to start at its smallest
    corner, so the winding is kept but the starting corner does not matter."""
    out = set()
    for t in np.asarray(triangles).tolist():
        corners = [tuple(positions[i].tolist()) for i in t]
        k = corners.index(min(corners))
        out.add(tuple(corners[k:] + corners[:k]))
    return out


def test_strips_and_fans_equal_the_list(tmp_path):
    strip = np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0], [2, 0, 0], [2, 1, 0]],
                     np.float32)
    # Two unit quads as a zigzag strip top0, bottom0, top1, bottom1, ...
    strip_order = [1, 0, 3, 2, 5, 4]
    strip_list = [[1, 0, 3], [0, 2, 3], [3, 2, 5], [2, 4, 5]]  # all counter-clockwise
    ring = np.array([[0, 0, 0], [1, 0, 0], [1.5, 1, 0], [0.5, 1.5, 0], [-0.5, 1, 0]],
                    np.float32)
    fan_list = [[0, 1, 2], [0, 2, 3], [0, 3, 4]]
    for pos, order, mode, tris in ((strip, strip_order, 5, strip_list),
                                   (ring, [0, 1, 2, 3, 4], 6, fan_list)):
        normal = np.tile([0.0, 0, 1], (len(pos), 1))
        want = faces(pos, tris)
        listed = read_gltf(single(pos, tris, NORMAL=normal).write(tmp_path / "l.glb"))
        indexed = read_gltf(single(pos, order, mode=mode, NORMAL=normal)
                            .write(tmp_path / "i.glb"))
        plain = read_gltf(single(pos[order], mode=mode).write(tmp_path / "n.glb"))  # flat
        for mesh in (listed, indexed, plain):
            assert faces(mesh.positions, mesh.triangles) == want
            np.testing.assert_allclose(geometric_normals(mesh), np.tile([0, 0, 1],
                                                                        (len(tris), 1)),
                                       atol=1e-6)
        # Indexed with normals, the vertices are the file's: the same index triangles.
        index_faces = faces(np.arange(len(pos))[:, None], indexed.triangles)
        assert index_faces == faces(np.arange(len(pos))[:, None], tris)


def test_non_indexed_primitive_with_normals_is_welded(tmp_path):
    corners = QUAD[[0, 1, 2, 0, 2, 3]]
    mesh = read_gltf(single(corners, NORMAL=np.tile([0, 0, 1], (6, 1)))
                     .write(tmp_path / "soup.glb"))
    assert mesh.vertex_count == 4
    np.testing.assert_allclose(mesh.positions[mesh.triangles], QUAD[QUAD_TRIS])


def test_interleaved_view_with_stride_and_offsets(tmp_path):
    d = Doc()
    d.view(b"\x07" * 20)  # something before, so the interleaved view has a byteOffset
    normal = np.tile(np.float32([0, 0, 1]), (3, 1))
    rows = np.concatenate([normal, TRI, np.zeros((3, 2), np.float32)], axis=1)  # 32 bytes
    view = d.view(rows.astype("<f4").tobytes(), byteStride=32)
    d.json["accessors"] += [
        {"bufferView": view, "byteOffset": 12, "componentType": FLOAT, "count": 3,
         "type": "VEC3"},
        {"bufferView": view, "byteOffset": 0, "componentType": FLOAT, "count": 3,
         "type": "VEC3"},
    ]
    d.json["meshes"] = [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}}]}]
    d.scene(d.node(mesh=0))
    mesh = read_gltf(d.write(tmp_path / "interleaved.glb"))
    np.testing.assert_allclose(mesh.positions, TRI)
    np.testing.assert_allclose(mesh.normals, normal)


def test_data_uri_buffer(tmp_path):
    path = single(TRI, [0, 1, 2], TEXCOORD_0=[[0, 0], [1, 0], [0, 1]]).write(
        tmp_path / "inline.gltf", "data")
    mesh = read_gltf(path)
    np.testing.assert_allclose(mesh.positions, TRI)
    np.testing.assert_allclose(mesh.uvs, [[0, 1], [1, 1], [0, 0]])


def test_external_buffer_and_image_uris_are_percent_decoded(tmp_path):
    d = single(TRI, [0, 1, 2], material=0)
    d.json.update(materials=[{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
                  textures=[{"source": 0}], images=[{"uri": "my%20tex.png"}])
    path = d.write(tmp_path / "x.gltf", "bin")
    (tmp_path / "x.bin").rename(tmp_path / "my mesh.bin")
    doc = json.loads(path.read_text())
    doc["buffers"][0]["uri"] = "my%20mesh.bin"
    path.write_text(json.dumps(doc))
    mesh = read_gltf(path)
    np.testing.assert_allclose(mesh.positions, TRI)
    fmap = mesh.materials[0].diffuse_map
    assert (fmap.path, fmap.data) == ("my tex.png", None)
    assert mesh.materials[0].base_dir == str(tmp_path.resolve())


def test_sparse_accessor(tmp_path):
    d = single(np.zeros((3, 3), np.float32), [0, 1, 2])
    idx = d.view(np.array([1, 2], "<u2").tobytes())
    vals = d.view(np.float32([[1, 0, 0], [0, 1, 0]]).tobytes())
    d.json["accessors"][0]["sparse"] = {
        "count": 2, "indices": {"bufferView": idx, "componentType": USHORT},
        "values": {"bufferView": vals}}
    np.testing.assert_allclose(read_gltf(d.write(tmp_path / "sparse.glb")).positions, TRI)
    # A sparse accessor with no bufferView starts from zeros.
    del d.json["accessors"][0]["bufferView"]
    np.testing.assert_allclose(read_gltf(d.write(tmp_path / "sparse0.glb")).positions, TRI)


@pytest.mark.parametrize("ctype, scale", [(UBYTE, 255), (USHORT, 65535)])
def test_normalized_integer_uvs(tmp_path, ctype, scale):
    d = single(TRI, [0, 1, 2])
    raw = np.array([[0, 0], [scale, scale // 5], [scale // 2, scale]])
    d.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = d.accessor(
        raw, ctype, normalized=True)
    mesh = read_gltf(d.write(tmp_path / "nuv.glb"))
    gl = raw / scale
    np.testing.assert_allclose(mesh.uvs, np.c_[gl[:, 0], 1 - gl[:, 1]], atol=1e-6)


def test_uvs_none_or_zero_where_missing(tmp_path):
    assert read_gltf(single(TRI, [0, 1, 2]).write(tmp_path / "a.glb")).uvs is None
    d = Doc()
    d.scene(d.node(mesh=d.mesh(d.primitive(TRI, [0, 1, 2], TEXCOORD_0=[[0, 0], [1, 0], [0, 1]]),
                               d.primitive(TRI + 2, [0, 1, 2]))))
    mesh = read_gltf(d.write(tmp_path / "b.glb"))
    np.testing.assert_allclose(mesh.uvs, [[0, 1], [1, 1], [0, 0], [0, 0], [0, 0], [0, 0]])


def test_mesh_used_by_two_nodes_appears_twice(tmp_path):
    d = Doc()
    mesh = d.mesh(d.primitive(TRI, [0, 1, 2]))
    d.scene(d.node(mesh=mesh), d.node(mesh=mesh, translation=[5, 0, 0]))
    got = read_gltf(d.write(tmp_path / "twice.glb"))
    assert got.triangle_count == 2
    np.testing.assert_allclose(got.positions, np.r_[TRI, TRI + [5, 0, 0]])


def test_default_scene_and_root_nodes(tmp_path):
    d = Doc()
    a = d.node(mesh=d.mesh(d.primitive(TRI, [0, 1, 2])))
    b = d.node(mesh=d.mesh(d.primitive(TRI * 2, [0, 1, 2])))
    d.json["scenes"] = [{"nodes": [a]}, {"nodes": [b]}]
    d.json["scene"] = 1
    np.testing.assert_allclose(read_gltf(d.write(tmp_path / "s.glb")).positions, TRI * 2)
    del d.json["scene"]  # then scenes[0]
    np.testing.assert_allclose(read_gltf(d.write(tmp_path / "s.glb")).positions, TRI)
    del d.json["scenes"]  # then every root node: here both
    assert read_gltf(d.write(tmp_path / "s.glb")).triangle_count == 2


def test_points_and_lines_skipped_with_one_warning(tmp_path):
    d = Doc()
    d.scene(d.node(mesh=d.mesh(d.primitive(TRI, [0, 1, 2]),
                               d.primitive(TRI, mode=0), d.primitive(TRI, [0, 1], mode=1))))
    with pytest.warns(SceneWarning) as record:
        mesh = read_gltf(d.write(tmp_path / "mixed.glb"))
    assert mesh.triangle_count == 1
    assert len(record) == 1
    assert "skipped 2 primitive(s) of points or lines" in str(record[0].message)
    assert "mixed.glb" in str(record[0].message)


# --------------------------------------------------------------------------- tangents


def test_stored_tangents_point_along_u_and_v(tmp_path):
    tangent = np.tile([1.0, 0, 0, 1], (4, 1))  # +u is +x; w = +1 as Blender writes it
    normal = np.tile([0.0, 0, 1], (4, 1))
    d = single(QUAD, QUAD_TRIS, NORMAL=normal, TEXCOORD_0=QUAD_UV, TANGENT=tangent)
    mesh = read_gltf(d.write(tmp_path / "quad.glb"))
    np.testing.assert_allclose(mesh.tangents, np.tile([1, 0, 0], (4, 1)))
    np.testing.assert_allclose(mesh.tangent_signs, np.ones(4))
    dpdu, dpdv = uv_gradients(mesh)
    # Increasing mesh v (v up) is +y here: the bitangent points that way.
    np.testing.assert_allclose(unit(dpdv), np.tile([0, 1, 0], (2, 1)), atol=1e-6)
    np.testing.assert_allclose(mesh.bitangents, np.tile([0, 1, 0], (4, 1)), atol=1e-6)
    np.testing.assert_allclose(unit(dpdu), np.tile([1, 0, 0], (2, 1)), atol=1e-6)


def test_tangent_handedness_survives_mirrors(tmp_path):
    normal = np.tile([0.0, 0, 1], (4, 1))
    # u runs toward -x (UVs mirrored): the tangent is -x and, for the bitangent to be the
    # image's up (+y), w = -1.
    mirrored_uv = QUAD_UV.copy()
    mirrored_uv[:, 0] = 1 - mirrored_uv[:, 0]
    cases = [
        ("uvmirror", mirrored_uv, [-1.0, 0, 0, -1], None),
        ("nodemirror", QUAD_UV, [1.0, 0, 0, 1], {"scale": [-1, 1, 1]}),
    ]
    for name, uv, tan, node in cases:
        d = single(QUAD, QUAD_TRIS, node, NORMAL=normal, TEXCOORD_0=uv,
                   TANGENT=np.tile(tan, (4, 1)))
        mesh = read_gltf(d.write(tmp_path / f"{name}.glb"))
        dpdu, dpdv = uv_gradients(mesh)
        per_tri_b = mesh.bitangents[mesh.triangles].mean(axis=1)
        per_tri_t = mesh.tangents[mesh.triangles].mean(axis=1)
        np.testing.assert_allclose(unit(per_tri_b), unit(dpdv), atol=1e-6, err_msg=name)
        np.testing.assert_allclose(unit(per_tri_t), unit(dpdu), atol=1e-6, err_msg=name)
        np.testing.assert_allclose(mesh.tangent_signs, -np.ones(4), err_msg=name)
        np.testing.assert_allclose(mesh.bitangents,
                                   mesh.tangent_signs[:, None]
                                   * np.cross(mesh.normals, mesh.tangents), atol=1e-6)


def test_tangents_only_when_every_primitive_has_them(tmp_path):
    d = Doc()
    full = d.primitive(QUAD, QUAD_TRIS, NORMAL=np.tile([0.0, 0, 1], (4, 1)),
                       TEXCOORD_0=QUAD_UV, TANGENT=np.tile([1.0, 0, 0, 1], (4, 1)))
    d.scene(d.node(mesh=d.mesh(full, d.primitive(TRI, [0, 1, 2], NORMAL=np.tile([0, 0, 1],
                                                                                (3, 1))))))
    mesh = read_gltf(d.write(tmp_path / "partial.glb"))
    assert mesh.tangents is None and mesh.bitangents is None and mesh.tangent_signs is None


# --------------------------------------------------------------------------- textures


def affine(uv6, points) -> np.ndarray:
    a, b, c, d, e, f = uv6
    p = np.asarray(points, float)
    return np.c_[a * p[:, 0] + b * p[:, 1] + c, d * p[:, 0] + e * p[:, 1] + f]


def flip(points) -> np.ndarray:
    p = np.asarray(points, float)
    return np.c_[p[:, 0], 1 - p[:, 1]]


def khr_in_gltf_space(points, offset, rotation, scale) -> np.ndarray:
    """The extension on glTF (v-down) UVs, step by step: scale, rotate, offset.

    The rotation turns +u toward -v, counter-clockwise as seen with v pointing down.
    """
    p = np.asarray(points, float) * scale
    c, s = math.cos(rotation), math.sin(rotation)
    return np.c_[c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1]] + offset


def textured(tmp_path, info: dict, name="t.glb", sampler=None):
    d = single(TRI, [0, 1, 2], material=0, TEXCOORD_0=[[0, 0], [1, 0], [0, 1]])
    d.json.update(materials=[{"pbrMetallicRoughness": {"baseColorTexture": info}}],
                  textures=[{"source": 0, **({"sampler": 0} if sampler else {})}],
                  images=[{"uri": "tex.png"}])
    if sampler:
        d.json["samplers"] = [sampler]
    return read_gltf(d.write(tmp_path / name)).materials[0].diffuse_map


def test_khr_texture_transform_matches_sampling(tmp_path):
    offset, rotation, scale = (0.3, -0.2), 0.6, (2.0, 0.5)
    ext = {"offset": list(offset), "rotation": rotation, "scale": list(scale)}
    fmap = textured(tmp_path, {"index": 0, "extensions": {"KHR_texture_transform": ext}})
    pts = np.random.default_rng(3).uniform(-1, 2, (50, 2))  # mesh UVs, v up
    # Transform in glTF space then flip == flip then apply the mesh-space affine.
    expect = flip(khr_in_gltf_space(flip(pts), offset, rotation, scale))
    np.testing.assert_allclose(affine(fmap.uv, pts), expect, atol=1e-12)


def test_khr_texture_transform_extension_example(tmp_path):
    # The extension's own example: "only the lower left quadrant of the source image,
    # rotated clockwise 90°".
    ext = {"offset": [0, 1], "rotation": math.pi / 2, "scale": [0.5, 0.5]}
    fmap = textured(tmp_path, {"index": 0, "extensions": {"KHR_texture_transform": ext}})
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])  # mesh UVs, v up
    got = affine(fmap.uv, corners)
    # Lower-left quadrant of the image is u, v_mesh in [0, 0.5].
    np.testing.assert_allclose(np.sort(got, axis=0),
                               [[0, 0], [0, 0], [0.5, 0.5], [0.5, 0.5]], atol=1e-12)
    # Rotated clockwise: the surface's right-hand edge (u = 1) shows the quadrant's top.
    np.testing.assert_allclose(got[[1, 2]], [[0.5, 0.5], [0, 0.5]], atol=1e-12)


def test_texture_texcoord_override_warns_and_sampler_clamps(tmp_path):
    ext = {"KHR_texture_transform": {"texCoord": 1}}
    with pytest.warns(SceneWarning, match="TEXCOORD_1 is ignored"):
        fmap = textured(tmp_path, {"index": 0, "extensions": ext},
                        sampler={"wrapS": 33071, "wrapT": 10497})
    assert fmap.wrap == "clamp"
    assert fmap.uv == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert textured(tmp_path, {"index": 0}, sampler={"wrapS": 33648}).wrap == "repeat"


def png_bytes() -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.arange(48, dtype=np.uint8).reshape(4, 4, 3)).save(buf, format="PNG")
    return buf.getvalue()


def test_glb_embedded_texture_written_by_pygltflib(tmp_path):
    import pygltflib as g

    png = png_bytes()
    pos = TRI.astype("<f4").tobytes()
    idx = np.array([0, 1, 2, 0], "<u2").tobytes()  # padded to 4 bytes
    blob = pos + idx + png
    doc = g.GLTF2(
        scene=0, scenes=[g.Scene(nodes=[0])], nodes=[g.Node(mesh=0)],
        meshes=[g.Mesh(primitives=[g.Primitive(attributes=g.Attributes(POSITION=0),
                                               indices=1, material=0)])],
        accessors=[g.Accessor(bufferView=0, componentType=FLOAT, count=3, type="VEC3"),
                   g.Accessor(bufferView=1, componentType=USHORT, count=3, type="SCALAR")],
        bufferViews=[g.BufferView(buffer=0, byteOffset=0, byteLength=len(pos)),
                     g.BufferView(buffer=0, byteOffset=len(pos), byteLength=6),
                     g.BufferView(buffer=0, byteOffset=len(pos) + 8, byteLength=len(png))],
        buffers=[g.Buffer(byteLength=len(blob))],
        images=[g.Image(bufferView=2, mimeType="image/png")],
        samplers=[g.Sampler(wrapS=33071, wrapT=33071)],
        textures=[g.Texture(source=0, sampler=0)],
        materials=[g.Material(name="car paint", normalTexture=g.NormalMaterialTexture(
            index=0, scale=0.5), pbrMetallicRoughness=g.PbrMetallicRoughness(
            baseColorFactor=[0.2, 0.4, 0.6, 0.8], baseColorTexture=g.TextureInfo(index=0)))],
    )
    doc.set_binary_blob(blob)
    path = tmp_path / "car.glb"
    doc.save(str(path))
    mesh = read_gltf(path)
    mat = mesh.materials[0]
    assert mat.name == "car paint"
    assert mat.base_color == pytest.approx((0.2, 0.4, 0.6)) and mat.opacity == pytest.approx(0.8)
    assert mat.specular_color is None and mat.shininess is None
    assert mat.normal_scale == 0.5
    for fmap, where in ((mat.diffuse_map, "pbrMetallicRoughness.baseColorTexture"),
                        (mat.normal_map, "normalTexture")):
        assert fmap.data == png and fmap.path is None
        assert fmap.wrap == "clamp"
        assert fmap.where == f'"car.glb" materials[0].{where}'
    assert mat.where == '"car.glb" materials[0]'


def test_data_uri_image(tmp_path):
    png = png_bytes()
    d = single(TRI, [0, 1, 2], material=0)
    d.json.update(materials=[{"normalTexture": {"index": 0}}], textures=[{"source": 0}],
                  images=[{"uri": "data:image/png;base64," + base64.b64encode(png).decode()}])
    mat = read_gltf(d.write(tmp_path / "d.glb")).materials[0]
    assert mat.normal_map.data == png and mat.normal_map.path is None
    assert mat.normal_scale == 1.0
    assert mat.base_color == (1.0, 1.0, 1.0) and mat.opacity == 1.0  # glTF's defaults


def test_materials_per_primitive(tmp_path):
    d = Doc()
    d.scene(d.node(mesh=d.mesh(
        d.primitive(QUAD, QUAD_TRIS, material=2),
        d.primitive(TRI, [0, 1, 2], material=0),
        d.primitive(TRI + 1, [0, 1, 2]),
        d.primitive(TRI + 2, [0, 1, 2], material=3),
    )))
    d.json["materials"] = [
        {"name": "paint", "pbrMetallicRoughness": {"baseColorFactor": [1, 0, 0, 1]}},
        {"name": "unused"},
        {"pbrMetallicRoughness": {"baseColorFactor": [0, 1, 0, 0.5]}},
        {"name": "paint"},
    ]
    mesh = read_gltf(d.write(tmp_path / "mats.glb"))
    assert [m.name for m in mesh.materials] == ["paint", "material_2", "paint_1", "default"]
    np.testing.assert_array_equal(mesh.triangle_material, [1, 1, 0, 3, 2])
    assert mesh.materials[0].base_color == (1.0, 0.0, 0.0)
    assert mesh.materials[1].opacity == 0.5
    assert mesh.materials[3].base_color is None
    assert mesh.materials[1].where == '"mats.glb" materials[2]'


def test_load_mesh_reads_gltf_and_glb(tmp_path):
    from crystal_studio.mesh import SUPPORTED_SUFFIXES, load_mesh

    assert ".gltf" in SUPPORTED_SUFFIXES and ".glb" in SUPPORTED_SUFFIXES
    for name, kind in (("a.glb", "glb"), ("b.gltf", "bin")):
        mesh = load_mesh(str(single(TRI, [0, 1, 2]).write(tmp_path / name, kind)))
        np.testing.assert_allclose(mesh.positions, TRI)


# --------------------------------------------------------------------------- errors


def _with(edit):
    """A valid triangle document changed by ``edit(doc)``; returns (doc, kind)."""
    d = single(TRI, [0, 1, 2])
    kind = edit(d) or "glb"
    return d, kind


def _set(path_keys, value):
    def edit(d):
        target = d.json
        for k in path_keys[:-1]:
            target = target[k]
        target[path_keys[-1]] = value
    return edit


def _points_only(d):
    d.json["meshes"][0]["primitives"][0]["mode"] = 0


def _sparse_index_7(d):
    idx = d.view(np.array([7, 0], "<u2").tobytes())
    d.json["accessors"][0]["sparse"] = {
        "count": 1, "indices": {"bufferView": idx, "componentType": USHORT},
        "values": {"bufferView": 0}}


def _missing_bin(d):
    d.json["__bin"] = "missing.bin"
    return "missing-bin"


ERRORS = {
    "version": (_set(["asset", "version"], "1.0"), "asset.version", "unsupported glTF version"),
    "extension": (_set(["extensionsRequired"], ["KHR_texture_transform",
                                                "KHR_draco_mesh_compression"]),
                  "extensionsRequired[1]", "KHR_draco_mesh_compression"),
    "accessor range": (_set(["accessors", 0, "count"], 40), "accessors[0]", "out of range"),
    "view range": (_set(["bufferViews", 0, "byteLength"], 4000), "bufferViews[0]",
                   "out of range"),
    "missing position": (_set(["meshes", 0, "primitives", 0, "attributes"], {}),
                         "meshes[0].primitives[0].attributes", "missing POSITION"),
    "position type": (_set(["accessors", 0, "type"], "VEC2"),
                      "meshes[0].primitives[0].attributes.POSITION (accessors[0])",
                      "expected VEC3 of FLOAT, found VEC2 of FLOAT"),
    "position component": (_set(["accessors", 0, "componentType"], 5122),
                           "meshes[0].primitives[0].attributes.POSITION (accessors[0])",
                           "expected VEC3 of FLOAT, found VEC3 of SHORT"),
    "no triangles": (_points_only, None, "no triangles"),
    "missing buffer": (_missing_bin, "buffers[0].uri", "'missing.bin' not found"),
    "sparse index": (_sparse_index_7, "accessors[0].sparse.indices",
                     "index 7 (entry 0) is out of range; expected 0..2"),
}


@pytest.mark.parametrize("case", sorted(ERRORS))
def test_errors_name_file_and_location(tmp_path, case):
    edit, location, text = ERRORS[case]
    d, kind = _with(edit)
    if kind == "missing-bin":
        path = d.write(tmp_path / "bad.gltf", "bin")
        doc = json.loads(path.read_text())
        doc["buffers"][0]["uri"] = doc.pop("__bin")
        path.write_text(json.dumps(doc))
    else:
        path = d.write(tmp_path / "bad.glb")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        with pytest.raises(MeshError) as info:
            read_gltf(path)
    err = info.value
    assert err.source == str(path) and str(path) in str(err)
    assert err.location == location
    assert text in err.message


def test_index_out_of_range(tmp_path):
    path = single(TRI, [0, 1, 3]).write(tmp_path / "idx.glb")
    with pytest.raises(MeshError) as info:
        read_gltf(path)
    assert info.value.location == "meshes[0].primitives[0].indices (accessors[1])"
    assert "index 3 (entry 2) is out of range; expected 0..2" in str(info.value)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("name, data, location, text", [
    ("nojson.gltf", b"{ not json", 1, "invalid JSON"),
    ("deep.gltf", b"[" * 100_000, 1, "nested more than 64 levels deep"),
    ("digits.gltf", b'{"asset": {"version": "2.0"}, "n": ' + b"9" * 5000 + b"}", 1,
     "a number of more than 300 digits"),
    ("array.gltf", b"[1, 2]", None, "expected a JSON object, found list"),
    ("magic.glb", b"glTX" + struct.pack("<II", 2, 20) + b"\0" * 8, None, "bad GLB magic"),
    ("short.glb", b"glT", None, "truncated GLB header"),
    ("v1.glb", b"glTF" + struct.pack("<II", 1, 12), None, "unsupported GLB container version"),
    ("chunk.glb", b"glTF" + struct.pack("<III", 2, 24, 400) + b"JSON" + b"{}  ",
     "GLB chunk 0", "runs past the end"),
    ("binfirst.glb", b"glTF" + struct.pack("<III", 2, 24, 4) + b"BIN\0" + b"\0" * 4,
     "GLB chunk 0", "expected a JSON chunk first"),
])
def test_container_errors(tmp_path, name, data, location, text):
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(MeshError) as info:
        read_gltf(path)
    assert info.value.source == str(path) and str(path) in str(info.value)
    assert info.value.location == location
    assert text in info.value.message


def test_bad_reference_names_its_json_path(tmp_path):
    d = single(TRI, [0, 1, 2])
    d.json["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 9
    with pytest.raises(MeshError) as info:
        read_gltf(d.write(tmp_path / "ref.glb"))
    assert info.value.location == "meshes[0].primitives[0].attributes.NORMAL"
    assert "expected an index into accessors (0..1), found 9" in info.value.message
