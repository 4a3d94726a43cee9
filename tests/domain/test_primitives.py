"""Procedural primitives: counts, size, normals, winding, UVs, seams, parameters."""

from __future__ import annotations

import json

import numpy as np
import pytest

from crystal_studio.errors import MeshError
from crystal_studio.mesh import Mesh, list_primitives, make_primitive

ALL = [
    {"primitive": "uv_sphere", "segments": 12, "rings": 6},
    {"primitive": "uv_sphere", "segments": 3, "rings": 2},
    {"primitive": "uv_sphere"},
    {"primitive": "icosphere", "subdivisions": 0},
    {"primitive": "icosphere", "subdivisions": 3},
    {"primitive": "plane"},
    {"primitive": "plane", "subdivisions": 5},
    {"primitive": "cube"},
]
IDS = ["-".join(str(v) for v in s.values()) for s in ALL]


def face_normals(mesh: Mesh) -> np.ndarray:
    p = mesh.positions.astype(np.float64)[mesh.triangles]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def uv_signed_areas(mesh: Mesh) -> np.ndarray:
    q = mesh.uvs.astype(np.float64)[mesh.triangles]
    a, b, c = q[:, 0], q[:, 1], q[:, 2]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


@pytest.mark.parametrize("spec", ALL, ids=IDS)
def test_every_primitive_is_well_formed(spec):
    mesh = make_primitive(spec)
    assert mesh.name == spec["primitive"]
    assert mesh.positions.dtype == np.float32 and mesh.triangles.dtype == np.int32
    assert mesh.uvs is not None and mesh.uvs.shape == (mesh.vertex_count, 2)
    # Unit normals.
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-6)
    # Counter-clockwise from outside: the geometric normal agrees with the vertex normals.
    fn = face_normals(mesh)
    vn = mesh.normals.astype(np.float64)[mesh.triangles].sum(axis=1)
    assert (np.einsum("ij,ij->i", fn, vn) > 0).all()
    # No degenerate triangles, every vertex used.
    assert (np.linalg.norm(fn, axis=1) > 1e-9).all()
    assert np.array_equal(np.unique(mesh.triangles), np.arange(mesh.vertex_count))
    # Texture not mirrored: triangles are counter-clockwise in UV space too.
    assert (uv_signed_areas(mesh) > 0).all()
    assert mesh.uvs[:, 1].min() >= 0.0 and mesh.uvs[:, 1].max() <= 1.0
    # u is in 0..1, except where icosphere triangles cross the seam (they wrap past 1).
    u_max = 1.5 if spec["primitive"] == "icosphere" else 1.0
    assert mesh.uvs[:, 0].min() >= 0.0 and mesh.uvs[:, 0].max() <= u_max


@pytest.mark.parametrize("segments,rings", [(3, 2), (12, 6), (64, 32), (7, 9)])
def test_uv_sphere_counts_radius_and_normals(segments, rings):
    mesh = make_primitive({"primitive": "uv_sphere", "segments": segments, "rings": rings})
    assert mesh.vertex_count == 2 * segments + (rings - 1) * (segments + 1)
    assert mesh.triangle_count == 2 * segments * (rings - 1)
    np.testing.assert_allclose(np.linalg.norm(mesh.positions, axis=1), 1.0, atol=1e-6)
    np.testing.assert_array_equal(mesh.normals, mesh.positions)  # exact radial normals
    lo, hi = mesh.bounds
    np.testing.assert_allclose(hi[1], 1.0) and np.testing.assert_allclose(lo[1], -1.0)


def test_uv_sphere_seam_is_duplicated():
    s, r = 16, 8
    mesh = make_primitive({"primitive": "uv_sphere", "segments": s, "rings": r})
    u, v = mesh.uvs[:, 0], mesh.uvs[:, 1]
    inner = (v > 0) & (v < 1)
    left = np.flatnonzero(inner & (u == 0))
    right = np.flatnonzero(inner & (u == 1))
    assert len(left) == len(right) == r - 1
    for i, j in zip(left[np.argsort(v[left])], right[np.argsort(v[right])], strict=True):
        assert v[i] == v[j]
        np.testing.assert_array_equal(mesh.positions[i], mesh.positions[j])
        np.testing.assert_array_equal(mesh.normals[i], mesh.normals[j])
    # The seam sits at -Z; u = 0.5 faces +Z (the default camera) and grows towards +X.
    np.testing.assert_allclose(mesh.positions[left[0]][[0, 2]], [0, -np.sin(np.pi / r)],
                               atol=1e-6)
    front = np.flatnonzero(inner & (u == 0.5) & (v == 0.5))
    np.testing.assert_allclose(mesh.positions[front[0]], [0, 0, 1], atol=1e-6)
    east = np.flatnonzero(inner & (u == 0.75) & (v == 0.5))
    np.testing.assert_allclose(mesh.positions[east[0]], [1, 0, 0], atol=1e-6)


def test_uv_sphere_poles_have_one_vertex_per_segment():
    s, r = 10, 5
    mesh = make_primitive({"primitive": "uv_sphere", "segments": s, "rings": r})
    for y, v in ((-1.0, 0.0), (1.0, 1.0)):
        at_pole = np.flatnonzero(mesh.positions[:, 1] == y)
        assert len(at_pole) == s
        np.testing.assert_array_equal(mesh.uvs[at_pole, 1], v)
        np.testing.assert_allclose(np.sort(mesh.uvs[at_pole, 0]), (np.arange(s) + 0.5) / s)
        # Each pole vertex belongs to exactly one triangle, whose other corners bracket its u.
        for k in at_pole:
            tris = np.flatnonzero((mesh.triangles == k).any(axis=1))
            assert len(tris) == 1
            others = [i for i in mesh.triangles[tris[0]] if i != k]
            us = sorted(mesh.uvs[others, 0])
            assert us[0] < mesh.uvs[k, 0] < us[1]


@pytest.mark.parametrize("k", range(0, 5))
def test_icosphere_counts_radius_and_seam(k):
    mesh = make_primitive({"primitive": "icosphere", "subdivisions": k})
    assert mesh.triangle_count == 20 * 4**k
    assert len(np.unique(mesh.positions, axis=0)) == 10 * 4**k + 2
    np.testing.assert_allclose(np.linalg.norm(mesh.positions, axis=1), 1.0, atol=1e-6)
    np.testing.assert_array_equal(mesh.normals, mesh.positions)
    # Seam-crossing triangles were given duplicated vertices: no triangle spans > half in u.
    u = mesh.uvs[:, 0][mesh.triangles]
    assert (np.ptp(u, axis=1) <= 0.5 + 1e-6).all()
    # Spherical mapping: v is the latitude.
    lat = np.arcsin(np.clip(mesh.positions[:, 1], -1, 1)) / np.pi + 0.5
    np.testing.assert_allclose(mesh.uvs[:, 1], lat, atol=1e-6)


def test_icosphere_has_a_duplicated_seam():
    mesh = make_primitive({"primitive": "icosphere", "subdivisions": 2})
    assert mesh.vertex_count > 10 * 4**2 + 2
    u = mesh.uvs[:, 0]
    not_pole = np.abs(mesh.positions[:, 1]) < 1
    on_seam = np.flatnonzero((u == 0) & not_pole)
    lifted = np.flatnonzero((u == 1) & not_pole)
    assert len(lifted) > 0
    for i in lifted:
        twins = on_seam[np.all(mesh.positions[on_seam] == mesh.positions[i], axis=1)]
        assert len(twins) == 1


@pytest.mark.parametrize("n", [1, 2, 7])
def test_plane_faces_up_with_upright_uvs(n):
    mesh = make_primitive({"primitive": "plane", "subdivisions": n})
    assert mesh.vertex_count == (n + 1) ** 2
    assert mesh.triangle_count == 2 * n * n
    assert (mesh.positions[:, 1] == 0).all()
    lo, hi = mesh.bounds
    np.testing.assert_array_equal(lo, [-1, 0, -1])
    np.testing.assert_array_equal(hi, [1, 0, 1])
    np.testing.assert_array_equal(mesh.normals, np.tile([0, 1, 0], (mesh.vertex_count, 1)))
    fn = face_normals(mesh)
    assert (fn[:, 1] > 0).all() and np.allclose(fn[:, [0, 2]], 0)
    # u along +X, v along -Z: u = (x + 1) / 2, v = (1 - z) / 2.
    np.testing.assert_allclose(mesh.uvs[:, 0], (mesh.positions[:, 0] + 1) / 2, atol=1e-7)
    np.testing.assert_allclose(mesh.uvs[:, 1], (1 - mesh.positions[:, 2]) / 2, atol=1e-7)
    assert np.isclose(np.abs(fn).sum() / 2, 4.0)  # total area 2 × 2


def test_cube():
    mesh = make_primitive({"primitive": "cube"})
    assert mesh.vertex_count == 24 and mesh.triangle_count == 12
    lo, hi = mesh.bounds
    np.testing.assert_array_equal(lo, [-1, -1, -1])
    np.testing.assert_array_equal(hi, [1, 1, 1])
    assert (np.abs(mesh.positions) == 1).all()
    # Flat normals: each is an axis, and the face's vertices lie on that side.
    assert (np.abs(mesh.normals).sum(axis=1) == 1).all()
    assert (np.einsum("ij,ij->i", mesh.normals, mesh.positions) == 1).all()
    fn = face_normals(mesh)
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    np.testing.assert_allclose(fn, mesh.normals[mesh.triangles[:, 0]], atol=1e-7)
    assert sorted(map(tuple, mesh.uvs[:4].tolist())) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert len(np.unique(mesh.positions, axis=0)) == 8


@pytest.mark.parametrize(
    "spec,match",
    [
        ({"primitive": "uv_sphere", "segments": 2}, "parameter 'segments': expected an integer 3"),
        ({"primitive": "uv_sphere", "rings": 1}, "parameter 'rings'"),
        ({"primitive": "uv_sphere", "segments": "64"}, "parameter 'segments'"),
        ({"primitive": "uv_sphere", "segments": 6.5}, "parameter 'segments'"),
        ({"primitive": "uv_sphere", "segments": True}, "parameter 'segments'"),
        ({"primitive": "uv_sphere", "radius": 2}, "unknown parameter 'radius'; expected segm"),
        ({"primitive": "icosphere", "subdivisions": 8}, "parameter 'subdivisions'"),
        ({"primitive": "icosphere", "subdivisions": -1}, "parameter 'subdivisions'"),
        ({"primitive": "plane", "subdivisions": 0}, "parameter 'subdivisions'"),
        ({"primitive": "cube", "size": 2}, "unknown parameter 'size'; expected no parameters"),
        ({"primitive": "dodecahedron"}, "unknown primitive 'dodecahedron'"),
        ({"primitive": 3}, "unknown primitive"),
        ({"segments": 3}, "expected a primitive spec"),
    ],
)
def test_bad_parameters_raise_naming_them(spec, match):
    with pytest.raises(MeshError, match=match) as info:
        make_primitive(spec)
    name = spec.get("primitive")
    if isinstance(name, str) and name != "dodecahedron":
        assert info.value.source == f"primitive {name}"


def test_integral_float_parameters_are_accepted():
    a = make_primitive({"primitive": "uv_sphere", "segments": 8.0, "rings": 4})
    b = make_primitive({"primitive": "uv_sphere", "segments": 8, "rings": 4})
    assert a.content_hash == b.content_hash


def test_list_primitives_describes_controls():
    info = list_primitives()
    json.dumps(info)  # plain values only
    assert set(info) == {"uv_sphere", "icosphere", "plane", "cube", "torus", "cylinder",
                         "lathe", "bottle", "teapot"}
    seg = info["uv_sphere"]["parameters"]["segments"]
    assert seg["type"] == "int" and seg["default"] == 64 and seg["min"] == 3
    assert info["uv_sphere"]["parameters"]["rings"]["default"] == 32
    assert info["icosphere"]["parameters"]["subdivisions"]["max"] == 7
    assert info["cube"]["parameters"] == {}
    for name, desc in info.items():
        assert desc["description"]
        for p in desc["parameters"].values():
            assert p["description"] and "unit" in p
            if p["type"] in ("int", "float"):
                assert p["min"] <= p["default"] <= p["max"]
        # The lower extremes build (the upper ones only where they are cheap).
        lows = {k: v["min"] for k, v in desc["parameters"].items() if v["type"] == "int"}
        make_primitive({"primitive": name, **lows})
    make_primitive({"primitive": "icosphere", "subdivisions": 7})


def test_a_lathe_profile_of_absurd_numbers_is_one_error_without_overflow():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no NumPy overflow warning before the error
        with pytest.raises(MeshError, match=r"point 0: expected \[r, y\] with numbers in "
                           r"-1e\+06\.\.1e\+06"):
            make_primitive({"primitive": "lathe", "profile": [[1e308, 0], [1, 1]]})
