"""OBJ / MTL reading: welding, indices, triangulation, normals, materials, errors, speed paths."""

from __future__ import annotations

import math
import os
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from crystal_studio.errors import CrystalStudioError, MeshError
from crystal_studio.mesh import Mesh, limits, load_mesh, mesh_stats, read_obj
from crystal_studio.mesh import obj as obj_module
from crystal_studio.mesh import triangulate as triangulate_module
from crystal_studio.mesh.mtl import read_mtl

HEAD = Path("/work/shared/assets/african_head/african_head.obj")


def write(tmp_path: Path, text: str | bytes, name: str = "m.obj") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def soup(mesh: Mesh):
    """Per triangle corner: position, uv, normal (implementation independent)."""
    t = mesh.triangles
    uv = None if mesh.uvs is None else mesh.uvs[t]
    return mesh.positions[t], uv, mesh.normals[t]


def tri_normals(mesh: Mesh) -> np.ndarray:
    p = mesh.positions.astype(np.float64)[mesh.triangles]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


# ----------------------------------------------------------------------------- welding

CUBE_V = """\
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
"""
CUBE_FACES = [(1, 4, 3, 2), (5, 6, 7, 8), (1, 2, 6, 5), (2, 3, 7, 6), (3, 4, 8, 7), (4, 1, 5, 8)]


def cube_obj(negative: bool = False) -> str:
    lines = [CUBE_V]
    for _face in range(6):
        for k in range(4):
            lines.append(f"vt {k % 2} {k // 2}\n")
    vt_written = 24
    for f, quad in enumerate(CUBE_FACES):
        corners = []
        for k, v in enumerate(quad):
            t = 4 * f + k + 1
            if negative:
                corners.append(f"{v - 9}/{t - vt_written - 1}")
            else:
                corners.append(f"{v}/{t}")
        lines.append("f " + " ".join(corners) + "\n")
    return "".join(lines)


def test_cube_with_per_face_uvs_welds_to_24_vertices(tmp_path):
    mesh = read_obj(write(tmp_path, cube_obj()))
    assert mesh.vertex_count == 24
    assert mesh.triangle_count == 12
    assert mesh.uvs is not None and not mesh.normals_from_file
    # Every face is outward (counter-clockwise from outside).
    n = tri_normals(mesh)
    centre = mesh.positions[mesh.triangles].mean(axis=1)
    assert (np.einsum("ij,ij->i", n, centre) > 0).all()
    # No normals and no smoothing groups: creased at AUTO_SMOOTH_DEG, so the cube's 90°
    # edges stay sharp: each of the 3 copies of a corner carries its face's normal.
    for corner in np.unique(mesh.positions, axis=0):
        same = np.all(mesh.positions == corner, axis=1)
        assert same.sum() == 3
        axes = np.abs(mesh.normals[same]).argmax(axis=1)
        assert sorted(axes) == [0, 1, 2]
        assert np.allclose(np.abs(mesh.normals[same]).max(axis=1), 1.0)
        assert np.all(mesh.normals[same][np.arange(3), axes] * corner[axes] > 0)  # outward
    # A crease angle above 90° smooths them again: the copies agree, pointing outward.
    smooth = read_obj(write(tmp_path, cube_obj()), smooth_angle_deg=120)
    for corner in np.unique(smooth.positions, axis=0):
        same = np.all(smooth.positions == corner, axis=1)
        assert same.sum() == 3 and np.ptp(smooth.normals[same], axis=0).max() == 0
        assert np.all(np.sign(smooth.normals[same][0]) == np.sign(corner))


def test_identical_triples_weld_and_different_vt_split(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nvt 0.5 0.5\n"
    text += "f 1/1 2/2 3/3\nf 2/2 4/4 3/3\n"  # shares two triples: 4 vertices
    assert read_obj(write(tmp_path, text)).vertex_count == 4
    text += "f 2/5 4/4 3/3\n"  # same position 2, different vt: a new vertex
    mesh = read_obj(write(tmp_path, text))
    assert mesh.vertex_count == 5
    assert mesh.triangle_count == 3


def test_negative_indices_equal_positive(tmp_path):
    a = read_obj(write(tmp_path, cube_obj(), "a.obj"))
    b = read_obj(write(tmp_path, cube_obj(negative=True), "b.obj"))
    assert a.content_hash == b.content_hash
    for x, y in zip(soup(a), soup(b), strict=True):
        np.testing.assert_array_equal(x, y)


def test_relative_indices_count_from_the_line(tmp_path):
    # -1 refers to the latest vertex *at that line*, not at the end of the file.
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 5 5\nv 6 5 5\nv 5 6 5\nf -3 -2 -1\n"
    mesh = read_obj(write(tmp_path, text))
    pos = soup(mesh)[0]
    np.testing.assert_array_equal(pos[0], [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(pos[1], [[5, 5, 5], [6, 5, 5], [5, 6, 5]])


# ----------------------------------------------------------------------------- polygons


def polygon_obj(points_2d, frame=None) -> tuple[str, np.ndarray]:
    """A single polygon face, placed in 3D by an orthonormal frame (u, w, offset)."""
    pts = np.asarray(points_2d, dtype=np.float64)
    if frame is None:
        u, w, o = np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.zeros(3)
    else:
        u, w, o = frame
    p3 = o + pts[:, :1] * u + pts[:, 1:] * w
    text = "".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in p3.tolist())
    text += "f " + " ".join(str(i + 1) for i in range(len(pts))) + "\n"
    return text, p3


def shoelace(pts) -> float:
    x, y = np.asarray(pts).T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def inside_polygon(p, poly) -> bool:
    """Even-odd ray casting."""
    x, y = p
    inside = False
    for (x0, y0), (x1, y1) in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


L_SHAPE = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]
STAR = [
    (math.cos(a) * r, math.sin(a) * r)
    for k in range(10)
    for a, r in [(math.pi / 2 + k * math.pi / 5, 1.0 if k % 2 == 0 else 0.38)]
]
# A comb with deep notches: fan from vertex 0 would leave the polygon.
COMB = [(0, 0), (5, 0), (5, 3), (4, 3), (4, 1), (3, 1), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3),
        (0, 3)]
L_COLLINEAR = [(0, 0), (1, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]
TILTED = (
    np.array([0.6, 0.0, 0.8]),
    np.array([0.0, 1.0, 0.0]),
    np.array([3.0, -2.0, 1.0]),
)


@pytest.mark.parametrize(
    "shape",
    [L_SHAPE, STAR, COMB, L_SHAPE[::-1], STAR[2:] + STAR[:2], L_COLLINEAR],
    ids=["L", "star", "comb", "L-clockwise", "star-rotated", "L-collinear"],
)
@pytest.mark.parametrize("frame", [None, TILTED], ids=["xy", "tilted"])
def test_concave_polygon_triangulation(tmp_path, shape, frame):
    text, p3 = polygon_obj(shape, frame)
    mesh = read_obj(write(tmp_path, text))
    n = len(shape)
    assert mesh.triangle_count == n - 2
    u, w, o = frame if frame is not None else (np.array([1.0, 0, 0]), np.array([0, 1.0, 0]),
                                                np.zeros(3))
    tri = mesh.positions.astype(np.float64)[mesh.triangles] - o
    tri2 = np.stack([tri @ u, tri @ w], axis=-1)
    signed = [shoelace(t) for t in tri2]
    poly_area = shoelace(shape)
    # Same winding as the polygon, areas add up, every triangle inside the polygon.
    assert all(np.sign(a) == np.sign(poly_area) for a in signed)
    assert sum(signed) == pytest.approx(poly_area, rel=1e-6)
    poly = np.asarray(shape, dtype=np.float64)
    for t in tri2:
        assert inside_polygon(t.mean(axis=0), poly)
    # Flat polygon: computed normals are the polygon normal, on the side its winding says.
    normal = np.cross(u, w) * np.sign(poly_area)
    np.testing.assert_allclose(mesh.normals, np.tile(normal, (mesh.vertex_count, 1)), atol=1e-5)


def test_convex_quad_is_fanned_with_winding_kept(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"
    mesh = read_obj(write(tmp_path, text))
    pos = soup(mesh)[0]
    np.testing.assert_array_equal(pos, [[[0, 0, 0], [1, 0, 0], [1, 1, 0]],
                                        [[0, 0, 0], [1, 1, 0], [0, 1, 0]]])
    assert (tri_normals(mesh)[:, 2] > 0).all()


def test_pentagon_and_triangles_keep_file_order(tmp_path):
    text = ("v 0 0 0\nv 1 0 0\nv 1.5 1 0\nv 0.5 1.8 0\nv -0.5 1 0\n"
            "f 1 2 3\nf 1 2 3 4 5\nf 3 4 5\n")
    mesh = read_obj(write(tmp_path, text))
    pos = soup(mesh)[0]
    assert mesh.triangle_count == 1 + 3 + 1
    np.testing.assert_array_equal(pos[0], np.float32([[0, 0, 0], [1, 0, 0], [1.5, 1, 0]]))
    np.testing.assert_array_equal(pos[-1], np.float32([[1.5, 1, 0], [0.5, 1.8, 0], [-0.5, 1, 0]]))


# ----------------------------------------------------------------------------- forms

MIXED = """\
# mixed corner forms in one file
o thing
g group1
v 0 0 0
v 1 0 0 0.5 0.5 0.5
v 1 1 0
v 0 1 0
vt 0 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 2
vp 0.2 0.3
s off
f 1 2 3
f 1/1 3/3 4/4
f 1//1 2//1 3//1
f 1/1/1 3/3/1 4/4/1
l 1 2
p 3
usemtl a
f 1/1/1 2 3//1
f 1/1/1 2/2/1 3/3/1 # trailing comment
"""


def test_mixed_forms_fast_equals_slow(tmp_path):
    path = write(tmp_path, MIXED)
    fast, slow = read_obj(path), read_obj(path, fast=False)
    assert fast.content_hash == slow.content_hash
    assert fast.triangle_count == 6
    assert fast.uvs is not None
    assert not fast.normals_from_file  # `f 1 2 3` has no vn: computed there
    # Triples used: (1,-,-) (2,-,-) (3,-,-) (1,1,-) (3,3,-) (4,4,-) (1,-,1) (2,-,1) (3,-,1)
    # (1,1,1) (3,3,1) (4,4,1) (2,2,1): 13 vertices
    assert fast.vertex_count == 13
    # vn 0 0 2 is normalised.
    np.testing.assert_allclose(np.linalg.norm(fast.normals, axis=1), 1.0, atol=1e-6)


@pytest.mark.parametrize(
    "text",
    [
        "v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n",
        "v 0 0 0   \nv 1 0 0\t\nv 0 1 0\nf  1   2 3  \n",
        "  v 0 0 0\n\tv 1 0 0\nv 0 1 0\n   f 1 2 3\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \\\n 3\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3",
        "\n\n# c\nv 0 0 0 # first\nv 1 0 0\nv 0 1 0\n\nf 1 2 3\n# end\n",
        "v +0 0e0 0\nv 1. 0 0\nv 0 .1e1 0\nf +1 2 3\n",
    ],
    ids=["crlf", "whitespace", "indented", "continuation", "no-final-newline", "comments",
         "number-forms"],
)
def test_tolerated_formatting(tmp_path, text):
    mesh = read_obj(write(tmp_path, text))
    np.testing.assert_array_equal(soup(mesh)[0][0], [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    assert mesh.triangle_count == 1
    np.testing.assert_allclose(mesh.normals, [[0, 0, 1]] * 3)


def test_unknown_statement_warns_but_loads(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nfrobnicate 3\nf 1 2 3\n"
    with pytest.warns(UserWarning, match="frobnicate"):
        assert read_obj(write(tmp_path, text)).triangle_count == 1


# ----------------------------------------------------------------------------- normals


def sphere_obj(segments: int, rings: int, with_normals: bool = False) -> str:
    """Lat/long sphere: one v per position, seam column duplicated in vt only."""
    s, r = segments, rings
    lines = ["v 0 -1 0\n"]
    for i in range(1, r):
        lat = -math.pi / 2 + math.pi * i / r
        for j in range(s):
            lon = 2 * math.pi * j / s
            lines.append(f"v {-math.sin(lon) * math.cos(lat)!r} {math.sin(lat)!r} "
                         f"{-math.cos(lon) * math.cos(lat)!r}\n")
    lines.append("v 0 1 0\n")
    if with_normals:
        lines += [ln.replace("v ", "vn ", 1) for ln in lines]
    for i in range(r + 1):
        for j in range(s + 1):
            lines.append(f"vt {j / s!r} {i / r!r}\n")

    def v(i, j):
        return 1 if i == 0 else (2 + (r - 1) * s if i == r else 2 + (i - 1) * s + j % s)

    def t(i, j):
        return 1 + i * (s + 1) + j

    def c(i, j):
        return f"{v(i, j)}/{t(i, j)}" + (f"/{v(i, j)}" if with_normals else "")

    for i in range(r):
        for j in range(s):
            if i == 0:
                lines.append(f"f {c(0, j)} {c(1, j + 1)} {c(1, j)}\n")
            elif i == r - 1:
                lines.append(f"f {c(i, j)} {c(i, j + 1)} {c(r, j)}\n")
            else:
                lines.append(f"f {c(i, j)} {c(i, j + 1)} {c(i + 1, j + 1)} {c(i + 1, j)}\n")
    return "".join(lines)


def test_computed_normals_of_a_sphere_are_radial(tmp_path):
    mesh = read_obj(write(tmp_path, sphere_obj(48, 24)))
    assert not mesh.normals_from_file
    radial = mesh.positions / np.linalg.norm(mesh.positions, axis=1, keepdims=True)
    cos = np.einsum("ij,ij->i", mesh.normals, radial)
    assert cos.min() > 0.995
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-6)
    # Winding as written (counter-clockwise from outside) is kept.
    centre = mesh.positions[mesh.triangles].mean(axis=1)
    assert (np.einsum("ij,ij->i", tri_normals(mesh), centre) > 0).all()


def test_uv_seam_does_not_crease_normals(tmp_path):
    mesh = read_obj(write(tmp_path, sphere_obj(16, 8)))
    u = mesh.uvs[:, 0]
    seam0 = np.flatnonzero(u == 0)
    seam1 = np.flatnonzero(u == 1)
    assert len(seam1) == 7  # the seam is split in vertices (7 inner rings) ...
    for i in seam1:
        j = seam0[np.all(mesh.positions[seam0] == mesh.positions[i], axis=1)]
        assert len(j) == 1  # ... but both sides carry the same normal
        np.testing.assert_array_equal(mesh.normals[j[0]], mesh.normals[i])


def test_file_normals_are_normalised_and_zero_ones_replaced(tmp_path):
    text = ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 5\nvn 0 0 0\n"
            "f 1//1 2//1 3//2\n")
    mesh = read_obj(write(tmp_path, text))
    np.testing.assert_allclose(mesh.normals, [[0, 0, 1]] * 3, atol=1e-7)
    assert not mesh.normals_from_file
    text = text.replace("vn 0 0 0", "vn 0 0 -3").replace("3//2", "3//1")
    assert read_obj(write(tmp_path, text)).normals_from_file


# ----------------------------------------------------------------------------- materials

MTL = """\
# two materials
newmtl skin
Kd 0.8 0.7 0.6
Ks 0.1 0.1 0.1
Ns 32
map_Kd textures/diffuse.png
map_Bump -bm 0.5 nm.png
map_Ks -o 0.1 0.2 spec file.png

newmtl metal
Kd 0.5
bump -bm 1.5 -clamp on bump.tga
norm normal.tga
"""


def test_mtl_maps_and_options(tmp_path):
    (tmp_path / "m.mtl").write_text(MTL)
    skin, metal = read_mtl(tmp_path / "m.mtl")
    assert skin.name == "skin"
    assert skin.base_color == (0.8, 0.7, 0.6) and skin.specular_color == (0.1, 0.1, 0.1)
    assert skin.shininess == 32
    assert skin.diffuse_map.path == "textures/diffuse.png"
    assert skin.diffuse_map.where == '"m.mtl" line 6 (map_Kd)'
    assert skin.normal_map.path == "nm.png" and skin.normal_scale == 0.5 and skin.bump
    assert skin.specular_map.path == "spec file.png"
    assert skin.specular_map.uv == (1.0, 0.0, 0.1, 0.0, 1.0, 0.2)  # -o 0.1 0.2
    assert skin.base_dir == str(tmp_path.resolve())
    assert metal.base_color == (0.5, 0.5, 0.5)
    # `norm` wins over `bump` (and its -bm goes with the bump map)
    assert metal.normal_map.path == "normal.tga" and not metal.bump
    assert metal.normal_scale is None
    assert metal.specular_map is None


@pytest.mark.parametrize("line,path,uv,wrap", [
    ("map_Kd -colorspace sRGB -o 0.1 diffuse.jpg", "diffuse.jpg",
     (1.0, 0.0, 0.1, 0.0, 1.0, 0.0), "repeat"),
    ("map_Kd -s 2 3 1 -o 0.5 0.25 0 -clamp on my tex.png", "my tex.png",
     (2.0, 0.0, 0.5, 0.0, 3.0, 0.25), "clamp"),
    ("map_Kd -blendu off -blendv off -mm 0 1 -texres 512 -imfchan l -cc on t.tga", "t.tga",
     (1.0, 0.0, 0.0, 0.0, 1.0, 0.0), "repeat"),
    ('map_Kd "quoted name.png"', "quoted name.png", (1.0, 0.0, 0.0, 0.0, 1.0, 0.0), "repeat"),
    ("map_Kd C:\\tex\\wood.jpg", "C:\\tex\\wood.jpg", (1.0, 0.0, 0.0, 0.0, 1.0, 0.0),
     "repeat"),
    ("map_Kd -o -0.5 1 -5.png", "-5.png", (1.0, 0.0, -0.5, 0.0, 1.0, 1.0), "repeat"),
], ids=["colorspace", "scale-offset-clamp", "every-option", "quoted", "windows", "dash-name"])
def test_mtl_map_options_stay_apart_from_the_file_name(tmp_path, line, path, uv, wrap):
    (tmp_path / "m.mtl").write_text(f"newmtl a\n{line}\n")
    (mat,) = read_mtl(tmp_path / "m.mtl")
    assert mat.diffuse_map.path == path
    assert mat.diffuse_map.uv == pytest.approx(uv)
    assert mat.diffuse_map.wrap == wrap


def test_mtl_unknown_option_warns_and_keeps_the_name(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl a\nmap_Kd -gamma 2.2 tex.png\n")
    with pytest.warns(UserWarning, match=r"m.mtl: line 2: map_Kd: unknown option '-gamma'"):
        (mat,) = read_mtl(tmp_path / "m.mtl")
    assert mat.diffuse_map.path == "tex.png"


@pytest.mark.parametrize("lines,opacity", [
    ("d 0.25", 0.25), ("Tr 0.25", 0.75), ("d 0.5\nTr 0.9", 0.5), ("Tr 0.9\nd 0.5", 0.5),
    ("d -halo 0.3", 0.3), ("Kd 1 1 1", None),
], ids=["d", "Tr", "d-then-Tr", "Tr-then-d", "halo", "none"])
def test_mtl_opacity_from_d_or_tr(tmp_path, lines, opacity):
    (tmp_path / "m.mtl").write_text(f"newmtl a\n{lines}\n")
    (mat,) = read_mtl(tmp_path / "m.mtl")
    assert mat.opacity == (None if opacity is None else pytest.approx(opacity))


def test_mtl_bom_and_latin1(tmp_path):
    (tmp_path / "bom.mtl").write_bytes(b"\xef\xbb\xbfnewmtl caf\xc3\xa9\nKd 1 0 0\n")
    (a,) = read_mtl(tmp_path / "bom.mtl")
    assert a.name == "caf\u00e9" and a.base_color == (1.0, 0.0, 0.0)
    (tmp_path / "latin.mtl").write_bytes(b"# \xe9t\xe9\nnewmtl b\xe9\nKd 0 1 0\n")
    (b,) = read_mtl(tmp_path / "latin.mtl")
    assert b.name == "b\u00e9" and b.base_color == (0.0, 1.0, 0.0)


def test_obj_materials_from_mtllib(tmp_path):
    (tmp_path / "m.mtl").write_text(MTL)
    text = ("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
            "f 1 2 3\nusemtl metal\nf 2 4 3\nusemtl skin\nf 1 3 2\nusemtl metal\nf 2 3 4\n")
    mesh = read_obj(write(tmp_path, text))
    # The face before any usemtl gets a material of its own, after the named ones.
    assert [m.name for m in mesh.materials] == ["metal", "skin", "default"]
    assert mesh.triangle_material.tolist() == [2, 0, 1, 0]
    assert mesh.materials[1].normal_map.path == "nm.png"
    assert mesh.materials[1].extra_dirs == (str(tmp_path.resolve()),)
    assert mesh_stats(mesh)["materials"] == ["metal", "skin", "default"]


def test_missing_mtl_warns_not_raises(tmp_path):
    text = "mtllib nowhere.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl x\nf 1 2 3\n"
    with pytest.warns(UserWarning, match="nowhere.mtl"):
        mesh = read_obj(write(tmp_path, text))
    assert [m.name for m in mesh.materials] == ["x"]
    assert mesh.triangle_material.tolist() == [0]


def test_bad_mtl_number_names_mtl_line(tmp_path):
    (tmp_path / "bad.mtl").write_text("newmtl a\nKd 1 x 1\n")
    with pytest.raises(MeshError, match=r"bad\.mtl: line 2"):
        read_obj(write(tmp_path, "mtllib bad.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"))


# ----------------------------------------------------------------------------- errors

GOOD3 = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
MALFORMED = [
    ("bad-number", GOOD3 + "v 1 abc 3\nf 1 2 3\n", 4, "expected a number, found 'abc'"),
    ("too-few-coords", GOOD3 + "v 1 2\nf 1 2 3\n", 4, "needs 3 numbers, found 2"),
    ("vt-no-coords", GOOD3 + "vt\nf 1 2 3\n", 4, "needs 1 numbers, found 0"),
    ("vn-too-few", GOOD3 + "vn 0 1\nf 1 2 3\n", 4, "needs 3 numbers"),
    ("index-zero", GOOD3 + "f 0 1 2\n", 4, "index 0 out of range"),
    ("index-too-big", GOOD3 + "f 1 2 4\n", 4, "index 4 out of range; expected 1..3"),
    ("index-too-negative", GOOD3 + "f -4 -1 -2\n", 4, "index -4 out of range"),
    ("forward-reference", "v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n", 3, "index 3 out of range"),
    ("two-corners", GOOD3 + "f 1 2\n", 4, "at least 3 corners, found 2"),
    ("no-corners", GOOD3 + "f\n", 4, "at least 3 corners, found 0"),
    ("bad-corner", GOOD3 + "f 1/1/1/1 2 3\n", 4, "bad face corner '1/1/1/1'"),
    ("empty-corner-field", GOOD3 + "vt 0 0\nf 1/1/ 2/1 3/1\n", 5, "bad face corner '1/1/'"),
    ("float-index", GOOD3 + "f 1 2.0 3\n", 4, "expected integer indices"),
    ("nan", GOOD3 + "v nan 0 0\nf 1 2 3\n", 4, "non-finite coordinate 'nan'"),
    ("inf", GOOD3 + "vn 0 inf 0\nf 1 2 3\n", 4, "non-finite coordinate 'inf'"),
    ("garbage-keyword", GOOD3 + "@@@ 1 2\nf 1 2 3\n", 4, "expected a statement keyword"),
    ("usemtl-without-name", GOOD3 + "usemtl\nf 1 2 3\n", 4, "usemtl: expected a material"),
    ("error-after-fast-block", GOOD3 * 200 + "f 1 2 3\n" * 300 + "f 1 2 601\n", 901,
     "index 601 out of range"),
    ("first-of-two-errors", GOOD3 + "f 1 2 9\nv 1 x 1\n", 4, "index 9"),
    ("huge-index", GOOD3 + "f 1 2 99999999999999999999\n", 4, "out of range"),
    ("float-overflow", GOOD3 + "v 1e999 0 0\nf 1 2 3\n", 4, "non-finite coordinate '1e999'"),
]


@pytest.mark.parametrize("text,line,match", [m[1:] for m in MALFORMED],
                         ids=[m[0] for m in MALFORMED])
def test_malformed_lines_name_the_line(tmp_path, text, line, match):
    path = write(tmp_path, text)
    with pytest.raises(MeshError) as info:
        read_obj(path)
    err = info.value
    assert err.location == line
    assert err.source == str(path)
    assert f"line {line}:" in str(err)
    assert match in str(err)


@pytest.mark.parametrize(
    "data,line,match",
    [
        (b"v 0 0 0\n\x00\x01\x02\x03binary", 2, "NUL"),
        (bytes(range(256)) * 4, 1, "NUL"),
    ],
    ids=["nul", "all-bytes"],
)
def test_binary_garbage_is_an_error_naming_the_line(tmp_path, data, line, match):
    with pytest.raises(MeshError, match=match) as info:
        read_obj(write(tmp_path, data))
    assert info.value.location == line


def test_utf8_comments_and_names_are_fine(tmp_path):
    text = "# café ünïcode\nusemtl matériau\n" + GOOD3 + "f 1 2 3\n"
    mesh = read_obj(write(tmp_path, text))
    assert mesh.materials[0].name == "matériau"


@pytest.mark.parametrize("text", ["", "\n\n# only comments\n", GOOD3, GOOD3 + "o thing\n"],
                         ids=["empty", "comments", "vertices-only", "object-only"])
def test_no_faces_is_an_error(tmp_path, text):
    with pytest.raises(MeshError, match="contains no faces"):
        read_obj(write(tmp_path, text))


def test_missing_file(tmp_path):
    with pytest.raises(MeshError, match="cannot open") as info:
        read_obj(tmp_path / "nope.obj")
    assert isinstance(info.value, CrystalStudioError)
    assert "nope.obj" in str(info.value)


# ----------------------------------------------------------------------------- fast vs oracle


def oracle(text: str):
    """A deliberately simple per-line OBJ reader: a triangle soup (fan triangulation)."""
    v, vt, vn, tris = [], [], [], []
    for line in text.splitlines():
        tok = line.split("#")[0].split()
        if not tok:
            continue
        if tok[0] == "v":
            v.append([float(x) for x in tok[1:4]])
        elif tok[0] == "vt":
            vt.append([float(x) for x in tok[1:3]])
        elif tok[0] == "vn":
            vn.append([float(x) for x in tok[1:4]])
        elif tok[0] == "f":
            counts = (len(v), len(vt), len(vn))
            corners = []
            for c in tok[1:]:
                ints = [int(p) if p else 0 for p in c.split("/")] + [0, 0]
                corners.append([-1 if i == 0 else (i - 1 if i > 0 else n + i)
                                for i, n in zip(ints[:3], counts, strict=True)])
            tris += [[corners[0], corners[k], corners[k + 1]] for k in range(1, len(corners) - 1)]
    t = np.array(tris)  # (M, 3, 3): corner, (v, vt, vn)
    pos = np.array(v, dtype=np.float32)[t[..., 0]]
    uv = np.array(vt + [[0, 0]], dtype=np.float32)[t[..., 1]]  # -1 picks the [0, 0] row
    nrm = np.array(vn + [[np.nan] * 3], dtype=np.float64)[t[..., 2]]
    nrm /= np.linalg.norm(nrm, axis=2, keepdims=True)
    return pos, uv, nrm


def grid_obj(n: int, rng, mixed: bool) -> str:
    """An n × n height field with v / vt / vn; `mixed` adds quads, forms, usemtl, -indices."""
    x, z = np.meshgrid(np.linspace(-1, 1, n + 1), np.linspace(-1, 1, n + 1))
    y = 0.2 * np.sin(3 * x) * np.cos(2 * z)  # smooth: every quad stays convex
    pos = np.stack([x, y, z], -1).reshape(-1, 3)
    uv = np.stack([(x + 1) / 2, (z + 1) / 2], -1).reshape(-1, 2)
    nrm = rng.standard_normal(pos.shape) * 0.1 + [0, 1, 0]
    out = ["# grid\n", "o grid\n"]
    out.append(("v %.6f %.6f %.6f\n" * len(pos)) % tuple(pos.ravel()))
    out.append(("vt %.6f %.6f\n" * len(uv)) % tuple(uv.ravel()))
    out.append(("vn %.6f %.6f %.6f\n" * len(nrm)) % tuple(nrm.ravel()))
    nv = len(pos)
    idx = np.arange(nv).reshape(n + 1, n + 1) + 1
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    quads = np.stack([a, b, c, d], -1).reshape(-1, 4)
    if not mixed:
        tri = quads[:, [0, 1, 2, 0, 2, 3]].reshape(-1, 3).repeat(3, axis=1)
        out.append(("f %d/%d/%d %d/%d/%d %d/%d/%d\n" * len(tri)) % tuple(tri.ravel()))
        return "".join(out)
    for q, (i0, i1, i2, i3) in enumerate(quads.tolist()):
        if q % 997 == 0:
            out.append(f"usemtl m{q % 3}\n")
        if q % 5 == 0:
            out.append(f"f {i0}/{i0}/{i0} {i1}/{i1}/{i1} {i2}/{i2}/{i2} {i3}/{i3}/{i3}\n")
        elif q % 7 == 0:
            r = [i - nv - 1 for i in (i0, i1, i2)]
            out.append(f"f {r[0]}/{r[0]}/{r[0]} {r[1]}/{r[1]}/{r[1]} {r[2]}/{r[2]}/{r[2]}\n")
            out.append(f"f {i0}/{i0}/{i0} {i2}/{i2}/{i2} {i3}/{i3}/{i3}\n")
        elif q % 11 == 0:
            out.append(f"f {i0}//{i0} {i1}//{i1} {i2}//{i2}\nf {i0}/{i0} {i2}/{i2} {i3}/{i3}\n")
        else:
            out.append(f"f {i0}/{i0}/{i0} {i1}/{i1}/{i1} {i2}/{i2}/{i2}\n")
            out.append(f"f {i0}/{i0}/{i0} {i2}/{i2}/{i2} {i3}/{i3}/{i3}\n")
    return "".join(out)


@pytest.mark.parametrize("mixed", [False, True], ids=["uniform", "mixed"])
def test_large_obj_matches_simple_oracle(tmp_path, monkeypatch, mixed):
    rng = np.random.default_rng(7)
    n = 224 if not mixed else 120  # 2·224² ≈ 100k triangles
    text = grid_obj(n, rng, mixed)
    path = write(tmp_path, text)

    def no_slow(*args, **kwargs):
        raise AssertionError("the fast path fell back to the per-line parser")

    with monkeypatch.context() as m:
        m.setattr(obj_module, "_parse_slow", no_slow)
        mesh = read_obj(path)
    assert mesh.triangle_count == 2 * n * n
    pos, uv, nrm = soup(mesh)
    want_pos, want_uv, want_nrm = oracle(text)
    np.testing.assert_array_equal(pos, want_pos)
    np.testing.assert_array_equal(uv, want_uv)
    has_vn = ~np.isnan(want_nrm).any(axis=2)
    np.testing.assert_allclose(nrm[has_vn], want_nrm[has_vn], atol=1e-6)
    assert mesh.normals_from_file == bool(has_vn.all())
    if mixed:  # and the per-line parser gives the very same mesh
        assert read_obj(path, fast=False).content_hash == mesh.content_hash


@pytest.mark.skipif(not HEAD.is_file(), reason="shared asset african_head.obj not present")
def test_african_head():
    mesh = read_obj(HEAD)
    assert mesh.triangle_count == 2492
    assert mesh.uvs is not None and mesh.normals_from_file
    assert mesh.positions.shape[0] == mesh.vertex_count
    assert read_obj(HEAD, fast=False).content_hash == mesh.content_hash
    stats = mesh_stats(mesh)
    assert stats["degenerate_triangles"] == 0


# ----------------------------------------------------------------------------- load_mesh


def test_load_mesh_forms_and_cache(tmp_path):
    path = write(tmp_path, GOOD3 + "f 1 2 3\n")
    a = load_mesh(str(path))
    assert load_mesh(path) is a
    assert load_mesh({"path": "m.obj"}, base_dir=tmp_path) is a
    # A changed file (mtime / size) is read again.
    time.sleep(0.01)
    path.write_text(GOOD3 + "v 1 1 0\nf 1 2 3\nf 2 4 3\n")
    os.utime(path, ns=(time.time_ns(), time.time_ns() + 10**9))
    b = load_mesh(path)
    assert b is not a and b.triangle_count == 2
    s1 = load_mesh({"primitive": "uv_sphere"})
    assert load_mesh({"primitive": "uv_sphere", "segments": 64, "rings": 32}) is s1


@pytest.mark.parametrize(
    "spec,match",
    [
        ("model.fbx", "unsupported mesh format '.fbx'; expected .obj or .ply or .stl"),
        ({"path": "m.obj", "scale": 2}, "unexpected key"),
        ({"path": 3}, "expected a string"),
        ({"primitive": "cube", "path": "m.obj"}, "not both"),
        ({"mesh": "m.obj"}, "expected a 'path' or 'primitive'"),
        (42, "expected a mesh path"),
        ({"primitive": "dodecahedron"}, "unknown primitive"),
    ],
)
def test_load_mesh_bad_specs(spec, match):
    with pytest.raises(MeshError, match=match):
        load_mesh(spec)


def test_load_mesh_missing_file_is_our_error(tmp_path):
    with pytest.raises(CrystalStudioError, match="mesh not found"):
        load_mesh("nope.obj", base_dir=tmp_path)


def test_mesh_arrays_are_read_only_and_typed(tmp_path):
    mesh = read_obj(write(tmp_path, cube_obj()))
    for arr, dtype in ((mesh.positions, np.float32), (mesh.normals, np.float32),
                       (mesh.uvs, np.float32), (mesh.triangles, np.int32),
                       (mesh.triangle_material, np.int32)):
        assert arr.dtype == dtype and arr.flags.c_contiguous and not arr.flags.writeable
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError):
            mesh.positions[0, 0] = 5.0


def _grid_variant(form: str) -> str:
    n = 20
    lines = []
    for i in range(n + 1):
        for j in range(n + 1):
            lines.append(f"v {i / n} {j / n} 0\nvt {i / n} {j / n}\nvn 0 0 1\n")
    for i in range(n):
        for j in range(n):
            a, b = i * (n + 1) + j + 1, (i + 1) * (n + 1) + j + 1
            quad = [a, b, b + 1, a + 1]
            if form == "negative":
                quad = [q - (n + 1) ** 2 - 1 for q in quad]
            corner = {"v": "{0}", "v/vt": "{0}/{0}", "v//vn": "{0}//{0}",
                      "negative": "{0}/{0}/{0}"}.get(form, "{0}/{0}/{0}")
            c = [corner.format(q) for q in quad]
            if form == "quads":
                lines.append(f"f {c[0]} {c[1]} {c[2]} {c[3]}\n")
            else:
                lines.append(f"f {c[0]} {c[1]} {c[2]}\nf {c[0]} {c[2]} {c[3]}\n")
            if form == "usemtl" and j == 0:
                lines.append(f"usemtl m{i % 2}\n")
            if form == "commented" and j == 0:
                lines.append("f 1 2 3 # a trailing comment\n")
    text = "".join(lines)
    return text.replace("\n", "\r\n") if form == "crlf" else text


@pytest.mark.parametrize("form", ["v", "v/vt", "v//vn", "v/vt/vn", "negative", "quads",
                                  "usemtl", "crlf", "commented"])
def test_fast_path_handles_common_layouts(tmp_path, monkeypatch, form):
    path = write(tmp_path, _grid_variant(form))
    slow = read_obj(path, fast=False)

    def no_slow(*args, **kwargs):
        raise AssertionError("the fast path fell back to the per-line parser")

    monkeypatch.setattr(obj_module, "_parse_slow", no_slow)
    fast = read_obj(path)
    assert fast.content_hash == slow.content_hash
    assert [m.name for m in fast.materials] == [m.name for m in slow.materials]


def test_large_concave_polygon(tmp_path):
    # 48 corners: beyond the vectorised limit, ear-clipped one polygon at a time.
    k = np.arange(48)
    r = np.where(k % 2 == 0, 1.0, 0.45)
    shape = np.stack([r * np.cos(k * np.pi / 24), r * np.sin(k * np.pi / 24)], 1).tolist()
    text, _ = polygon_obj(shape, TILTED)
    mesh = read_obj(write(tmp_path, text))
    assert mesh.triangle_count == 46
    u, w, o = TILTED
    tri = mesh.positions.astype(np.float64)[mesh.triangles] - o
    tri2 = np.stack([tri @ u, tri @ w], axis=-1)
    assert sum(shoelace(t) for t in tri2) == pytest.approx(shoelace(shape), rel=1e-6)
    assert all(shoelace(t) > 0 for t in tri2)
    assert all(inside_polygon(t.mean(axis=0), np.asarray(shape)) for t in tri2)


def test_vectorised_and_single_ear_clipping_agree():
    rng = np.random.default_rng(3)
    for c in (4, 5, 9, 16):
        ang = np.sort(rng.random((100, c)) * 2 * np.pi, axis=1)
        r = 0.3 + rng.random((100, c))
        pts = np.stack([r * np.cos(ang), r * np.sin(ang), 0.01 * rng.random((100, c))], -1)
        many = triangulate_module._ear_clip_many(pts)
        one = np.array([triangulate_module._ear_clip(p) for p in pts])
        np.testing.assert_array_equal(many, one)


def test_many_concave_quads_are_vectorised(tmp_path):
    # Dart-shaped quads (one reflex corner each), some rotated so the reflex one varies.
    n = 3000
    lines = []
    for i in range(n):
        x = 3.0 * i
        dart = [(x, 0), (x + 2, 1), (x, 2), (x + 0.5, 1)]
        lines += [f"v {a} {b} 0\n" for a, b in dart]
        f = [4 * i + 1 + (j + i) % 4 for j in range(4)]
        lines.append("f " + " ".join(map(str, f)) + "\n")
    mesh = read_obj(write(tmp_path, "".join(lines)))
    assert mesh.triangle_count == 2 * n
    areas = tri_normals(mesh)[:, 2] / 2
    np.testing.assert_allclose(areas, 0.75, rtol=1e-6)  # each dart (area 1.5) split in half


# ----------------------------------------------------------------------------- real files


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "slow"])
def test_bom_and_latin1_bytes_load(tmp_path, fast):
    body = GOOD3.encode() + b"f 1 2 3\n"
    bom = read_obj(write(tmp_path, b"\xef\xbb\xbf" + body), fast=fast)
    assert bom.triangle_count == 1
    latin = read_obj(write(tmp_path, b"# caf\xe9 \xa9 2004\nusemtl r\xf6t\n" + body), fast=fast)
    assert latin.triangle_count == 1 and latin.materials[0].name == "r\u00f6t"


@pytest.mark.parametrize("statement,filename", [
    ("mtllib my\\ lib.mtl", "my lib.mtl"),
    ('mtllib "my lib.mtl"', "my lib.mtl"),
    ("mtllib my lib.mtl", "my lib.mtl"),
    ("mtllib sub\\lib.mtl", "sub/lib.mtl"),
    ("mtllib C:\\Users\\me\\lib.mtl", "lib.mtl"),
], ids=["escaped", "quoted", "bare", "backslash-folder", "windows-absolute"])
def test_mtllib_names_as_exporters_write_them(tmp_path, statement, filename):
    (tmp_path / filename).parent.mkdir(parents=True, exist_ok=True)
    (tmp_path / filename).write_text("newmtl red\nKd 1 0 0\n")
    mesh = read_obj(write(tmp_path, f"{statement}\n{GOOD3}usemtl red\nf 1 2 3\n"))
    assert mesh.materials[0].base_color == (1.0, 0.0, 0.0)


def _fandisk_like():
    """A box edge: a front quad (+z) and a floor (+y) at 90°; a fold 20° off the front."""
    c, s = np.cos(np.radians(20)), np.sin(np.radians(20))
    return ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 -1\nv 1 0 -1\n"
            f"v {1 + c} 0 {-s}\nv {1 + c} 1 {-s}\n")


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "slow"])
def test_smoothing_groups_when_the_file_has_no_normals(tmp_path, fast):
    base = _fandisk_like()
    # The front quad and the floor quad share the edge 1-2 at 90°.
    one_group = base + "s 1\nf 1 2 3 4\nf 1 2 6 5\n"
    mesh = read_obj(write(tmp_path, one_group), fast=fast)
    assert mesh.vertex_count == 6 and not mesh.normals_from_file  # smooth: shared
    at_edge = mesh.normals[np.all(mesh.positions == (0, 0, 0), axis=1)]
    np.testing.assert_allclose(at_edge, [[0, np.sqrt(0.5), np.sqrt(0.5)]], atol=1e-6)
    two = read_obj(write(tmp_path, base + "s 1\nf 1 2 3 4\ns 2\nf 1 2 6 5\n"), fast=fast)
    assert two.vertex_count == 8  # the shared edge split in two
    off = read_obj(write(tmp_path, base + "s off\nf 1 2 3 4\nf 1 2 6 5\n"), fast=fast)
    assert off.vertex_count == 8
    assert sorted(map(tuple, np.unique(off.normals, axis=0))) == [(0, 0, 1), (0, 1, 0)]


def test_auto_smooth_angle_without_normals_or_groups(tmp_path):
    text = _fandisk_like() + "f 1 2 3 4\nf 1 2 6 5\nf 2 7 8 3\n"
    mesh = read_obj(write(tmp_path, text))
    # 90° to the floor: creased at v1 and v2; 20° to the fold: smooth across edge 2-3.
    assert mesh.vertex_count == 10
    at2 = mesh.normals[np.all(mesh.positions == (1, 0, 0), axis=1)]
    assert len(at2) == 2  # one for the floor, one shared by the front and the fold
    up = at2[np.abs(at2[:, 2]) > 0.5][0]
    assert 0 < np.degrees(np.arccos(up[2])) < 20
    # An explicit angle below 20° creases the fold too; above 90° smooths everything.
    assert read_obj(write(tmp_path, text), smooth_angle_deg=10).vertex_count == 12
    assert read_obj(write(tmp_path, text), smooth_angle_deg=100).vertex_count == 8


def test_explicit_angle_replaces_file_normals(tmp_path):
    text = GOOD3 + "v 1 1 -1\nvn 0 0 1\nf 1//1 2//1 3//1\nf 2//1 4//1 3//1\n"
    assert read_obj(write(tmp_path, text)).normals_from_file
    mesh = read_obj(write(tmp_path, text), smooth_angle_deg=1)
    assert not mesh.normals_from_file and mesh.vertex_count == 6


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "slow"])
def test_undefined_normals_and_uvs_are_dropped_with_a_warning(tmp_path, fast):
    text = GOOD3 + "vn 0 0 1\nvt 0 0\nf 1/1/1 2/1/1 3/5/7\n"
    path = write(tmp_path, text)
    with pytest.warns(UserWarning) as record:
        mesh = read_obj(path, fast=fast)
    msg = " ".join(str(w.message) for w in record)
    assert str(path) in msg
    assert "1 face corner(s) name an undefined normal (first at line 6)" in msg
    assert "undefined texture coordinate (first at line 6)" in msg
    assert mesh.triangle_count == 1 and not mesh.normals_from_file


def test_lines_and_points_are_skipped_with_a_warning(tmp_path):
    text = GOOD3 + "l 1 2\nl 2 3\np 1\nf 1 2 3\n"
    with pytest.warns(UserWarning, match=r"skipped 2 line statement\(s\) from line 4, "
                      r"1 point statement\(s\) from line 6: only faces are rendered"):
        mesh = read_obj(write(tmp_path, text))
    assert mesh.triangle_count == 1


# ----------------------------------------------------------------------------- huge polygons


def _triangulate_polygon(points_2d, frame=TILTED):
    """Triangles of one polygon placed in 3D by ``frame``, in the frame's 2D coordinates."""
    pts = np.asarray(points_2d, dtype=np.float64)
    u, w, o = frame
    p3 = o + pts[:, :1] * u + pts[:, 1:] * w
    t0 = time.monotonic()
    local = triangulate_module.triangulate(p3, np.arange(len(pts))[None])[0]
    seconds = time.monotonic() - t0
    return local, pts[local], seconds


def _signed_areas(tri2):
    a, b, c = tri2[:, 0], tri2[:, 1], tri2[:, 2]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                  - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def _edges_kept(local, n):
    """Every polygon edge i → i + 1 is an edge of some triangle."""
    e = np.concatenate([local[:, [0, 1]], local[:, [1, 2]], local[:, [2, 0]]])
    key = set((np.minimum(e[:, 0], e[:, 1]) * n + np.maximum(e[:, 0], e[:, 1])).tolist())
    i = np.arange(n)
    j = (i + 1) % n
    return all(k in key for k in (np.minimum(i, j) * n + np.maximum(i, j)).tolist())


# An O(n²) clipper takes about half an hour on these; the bound only catches that.
_HUGE_SECONDS = 60


def test_huge_convex_polygon_is_fanned_quickly():
    n = 100_000
    a = 2 * np.pi * np.arange(n) / n
    shape = np.stack([np.cos(a), np.sin(a)], 1)
    local, tri2, seconds = _triangulate_polygon(shape)
    assert seconds < _HUGE_SECONDS
    assert local.shape == (n - 2, 3)
    areas = _signed_areas(tri2)
    assert (areas > 0).all()
    assert areas.sum() == pytest.approx(shoelace(shape), rel=1e-9)


@pytest.mark.parametrize("clockwise", [False, True], ids=["ccw", "cw"])
def test_huge_concave_star_polygon_is_triangulated_quickly(clockwise):
    n = 100_000
    k = np.arange(n)
    a = 2 * np.pi * k / n
    r = np.where(k % 2 == 0, 1.0, 0.5)
    shape = np.stack([r * np.cos(a), r * np.sin(a)], 1)
    if clockwise:
        shape = shape[::-1]
    local, tri2, seconds = _triangulate_polygon(shape)
    assert seconds < _HUGE_SECONDS
    assert local.shape == (n - 2, 3)
    areas = _signed_areas(tri2)
    poly_area = shoelace(shape)
    assert (np.sign(areas) == np.sign(poly_area)).all()  # the polygon's winding
    assert areas.sum() == pytest.approx(poly_area, rel=1e-9)
    assert np.abs(areas).sum() == pytest.approx(abs(poly_area), rel=1e-9)  # no overlap
    assert _edges_kept(local, n)


def test_large_polygon_with_collinear_runs_keeps_every_edge():
    # An L whose edges are runs of corners one unit apart, some repeated: earcut drops
    # the collinear and repeated ones; they come back as zero-area triangles along
    # the edges, so every polygon edge stays a mesh edge.
    scale = 2_500
    corners = np.asarray(L_SHAPE, dtype=np.float64) * scale
    runs = []
    for p, q in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        steps = int(np.abs(q - p).sum())
        runs.append(p + np.arange(steps)[:, None] * (q - p) / steps)
    shape = np.concatenate(runs)
    shape = np.insert(shape, [10, 10, 5_000, 12_345], shape[[10, 10, 5_000, 12_345]], axis=0)
    n = len(shape)
    local, tri2, seconds = _triangulate_polygon(shape)
    assert seconds < _HUGE_SECONDS
    assert local.shape == (n - 2, 3)
    areas = _signed_areas(tri2)
    poly_area = shoelace(shape)
    assert (areas >= 0).all() and (areas == 0).any()
    assert areas.sum() == pytest.approx(poly_area, rel=1e-9)
    assert _edges_kept(local, n)
    assert all(inside_polygon(c, corners) for c in tri2[areas > 0].mean(axis=1))


def test_polygon_corner_limit_names_the_line(tmp_path, monkeypatch):
    monkeypatch.setattr(limits, "MAX_POLYGON_CORNERS", 40)
    k = np.arange(41)
    shape = np.stack([np.cos(k * 2 * np.pi / 41), np.sin(k * 2 * np.pi / 41)], 1).tolist()
    text, _ = polygon_obj(shape)
    path = write(tmp_path, "# a comment\n" + text)
    for fast in (True, False):
        with pytest.raises(MeshError) as e:
            read_obj(path, fast=fast)
        msg = str(e.value)
        assert "\n" not in msg
        assert str(path) in msg and "line 43" in msg
        assert "41 corners" in msg and "at most 40" in msg
        assert "CRYSTAL_STUDIO_MAX_POLYGON_CORNERS" in msg
    # At the limit it reads.
    monkeypatch.setattr(limits, "MAX_POLYGON_CORNERS", 41)
    assert read_obj(path).triangle_count == 39


def test_polygon_corner_limit_on_a_continued_face_names_the_face(tmp_path, monkeypatch):
    monkeypatch.setattr(limits, "MAX_POLYGON_CORNERS", 4)
    text = ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\n"
            "f 1 2 3\nf 1 2 \\\n3 4 5\n")
    with pytest.raises(MeshError, match=r"face 2: a face with 5 corners; faces with at most 4"):
        read_obj(write(tmp_path, text))


def test_indented_face_lines_are_counted_before_parsing(tmp_path, monkeypatch):
    from crystal_studio.mesh import limits

    data = (b"v 0 0 0\nv 1 0 0\nv 0 1 0\n  f 1 2 3\n\tf 1 2 3\nf 1 2 3\n \t f\t1 2 3\n"
            b"# f 1 2 3\n  # f 1 2 3\nusemtl leaf f\nf1 2 3\n")
    assert obj_module._count_face_lines(data) == 4
    assert obj_module._count_face_lines(b"  f 1 2 3\n") == 1
    # Across the scan's blocks: the indent before an f is in the block before it.
    monkeypatch.setattr(obj_module, "_SCAN_BLOCK", 5)
    assert obj_module._count_face_lines(data) == 4
    monkeypatch.undo()

    monkeypatch.setattr(limits, "MAX_TRIANGLES", 5)
    text = GOOD3 + "    f 1 2 3\n" * 3 + "\t\tf 1 2 3\n" * 3
    calls = []
    monkeypatch.setattr(obj_module, "_parse_fast", lambda *a: calls.append(a))
    with pytest.raises(MeshError, match=r"at least 6 triangles; at most 5"):
        read_obj(write(tmp_path, text))
    assert not calls  # refused before parsing


def test_a_vertex_with_thousands_of_creased_faces_stays_linear():
    from crystal_studio.mesh.normals import MAX_PAIRWISE, creased_normals

    # A cone whose apex has 4 * MAX_PAIRWISE faces 1 degree apart in turn, creased at
    # 0.5 degree: too many to compare pairwise, so each face keeps its own normal there.
    m = 4 * MAX_PAIRWISE
    a = np.linspace(0, 2 * np.pi, m, endpoint=False)
    pos = np.vstack([[0, 0, 0.2], np.c_[np.cos(a), np.sin(a), np.zeros(m)]])
    tri = np.c_[np.zeros(m, int), 1 + np.arange(m), 1 + (np.arange(m) + 1) % m]
    cn, ids = creased_normals(pos, tri, np.zeros(m, int), np.cos(np.radians(0.5)),
                              return_ids=True)
    face = np.cross(pos[tri[:, 1]] - pos[tri[:, 0]], pos[tri[:, 2]] - pos[tri[:, 0]])
    face /= np.linalg.norm(face, axis=1, keepdims=True)
    np.testing.assert_allclose(cn[:, 0], face, atol=1e-6)  # the apex corners
    assert len(np.unique(ids[0::3])) == m
