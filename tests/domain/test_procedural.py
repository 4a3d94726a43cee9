"""The procedural meshes added in issue 3: torus, cylinder, lathe, bottle, teapot.

Shared checks (closed, outward, unit normals, unmirrored and continuous UVs) run
over every primitive; each family then has its own analytic checks.
"""

from __future__ import annotations

import numpy as np
import pytest

from crystal_studio.errors import MeshError
from crystal_studio.mesh import make_primitive, mesh_stats
from crystal_studio.mesh.normals import face_normals
from crystal_studio.mesh.primitives import canonical_spec
from crystal_studio.mesh.primitives.teapot import control_points, evaluate_patch, patch_normals
from crystal_studio.mesh.primitives.teapot_data import PARTS, PATCHES, POINTS
from crystal_studio.mesh.primitives.torus import torus_radii
from crystal_studio.mesh.topology import topology_stats

CLOSED = [
    {"primitive": "uv_sphere", "segments": 24, "rings": 12},
    {"primitive": "icosphere", "subdivisions": 2},
    {"primitive": "cube"},
    {"primitive": "torus", "ratio": 0.3, "segments": 40, "sides": 16},
    {"primitive": "cylinder", "segments": 20, "rings": 3},
    {"primitive": "lathe", "profile": [[1, -1], [1, 1]], "segments": 16},
    {"primitive": "lathe", "profile": [[0, 1], [1, -1]], "segments": 16},  # a cone, top down
    {"primitive": "bottle", "segments": 32},
]
OPEN = [
    {"primitive": "plane", "subdivisions": 3},
    {"primitive": "cylinder", "segments": 20, "caps": False},
    {"primitive": "teapot", "level": 6},
    {"primitive": "teapot", "level": 6, "bottom": False},
]


def _volume(mesh) -> float:
    """Signed volume Σ p0 · (p1 × p2) / 6: positive when a closed mesh faces outward."""
    p = mesh.positions.astype(np.float64)[mesh.triangles]
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def _uv_twice_area(mesh) -> np.ndarray:
    q = mesh.uvs.astype(np.float64)[mesh.triangles]
    return ((q[:, 1, 0] - q[:, 0, 0]) * (q[:, 2, 1] - q[:, 0, 1])
            - (q[:, 1, 1] - q[:, 0, 1]) * (q[:, 2, 0] - q[:, 0, 0]))


@pytest.mark.parametrize("spec", CLOSED + OPEN, ids=lambda s: "-".join(map(str, s.values())))
def test_every_primitive_is_clean(spec):
    mesh = make_primitive(spec)
    stats = mesh_stats(mesh)
    assert stats["degenerate_triangles"] == 0 and stats["degenerate_uv_triangles"] == 0
    assert stats["non_manifold_edges"] == 0 and stats["inconsistent_edges"] == 0
    assert stats["duplicate_vertices"] == 0
    assert stats["watertight"] is (spec in CLOSED)
    # Unit normals that agree with the counter-clockwise winding.
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-6)
    fn = face_normals(mesh.positions, mesh.triangles)
    agree = np.einsum("ijk,ik->ij", mesh.normals[mesh.triangles], fn)
    assert (agree > 0).all()
    # UVs in range, unmirrored seen from the front, continuous inside each triangle.
    # (The icosphere lifts u of seam-crossing triangles past 1, for wrapped textures.)
    u_max = 1.5 if spec["primitive"] == "icosphere" else 1.0
    assert mesh.uvs.min() >= 0.0 and mesh.uvs[:, 0].max() <= u_max and mesh.uvs.max() <= u_max
    assert mesh.uvs[:, 1].max() <= 1.0
    assert (_uv_twice_area(mesh) > 0).all()
    # (The cube's faces are one quad each, spanning the whole texture.)
    if spec["primitive"] != "cube":
        assert (np.ptp(mesh.uvs[mesh.triangles][:, :, 0], axis=1) <= 0.5).all()


@pytest.mark.parametrize("spec", CLOSED, ids=lambda s: "-".join(map(str, s.values())))
def test_closed_primitives_face_outward(spec):
    assert _volume(make_primitive(spec)) > 0


@pytest.mark.parametrize("spec", [CLOSED[0], CLOSED[1], CLOSED[2], CLOSED[4], CLOSED[5]],
                         ids=lambda s: s["primitive"])
def test_convex_primitives_normals_point_away_from_the_centre(spec):
    mesh = make_primitive(spec)
    fn = face_normals(mesh.positions, mesh.triangles)
    centroid = mesh.positions[mesh.triangles].mean(axis=1)
    assert (np.einsum("ij,ij->i", fn, centroid) > 0).all()
    assert (np.einsum("ij,ij->i", mesh.normals, mesh.positions) > 0).all()


# ----------------------------------------------------------------------------- torus


@pytest.mark.parametrize("ratio", [0.1, 0.4, 0.9])
def test_torus_matches_the_analytic_surface(ratio):
    s, t = 48, 20
    mesh = make_primitive({"primitive": "torus", "ratio": ratio, "segments": s, "sides": t})
    big, small = torus_radii(ratio)
    assert big + small == pytest.approx(1.0) and small / big == pytest.approx(ratio)
    p = mesh.positions.astype(np.float64)
    ring = np.stack([p[:, 0], np.zeros(len(p)), p[:, 2]], axis=1)
    ring /= np.linalg.norm(ring, axis=1, keepdims=True)
    centre = big * ring  # nearest point of the core circle
    np.testing.assert_allclose(np.linalg.norm(p - centre, axis=1), small, atol=1e-6)
    # The analytic normal is the direction from the core circle.
    np.testing.assert_allclose(mesh.normals, (p - centre) / small, atol=1e-5)
    lo, hi = mesh.bounds
    np.testing.assert_allclose(hi, [1, small, 1], atol=1e-6)
    np.testing.assert_allclose(lo, [-1, -small, -1], atol=1e-6)
    assert mesh.vertex_count == (s + 1) * (t + 1) and mesh.triangle_count == 2 * s * t
    # One seam around the axis (t edges) and one around the tube (s edges).
    assert topology_stats(mesh)["uv_seam_edges"] == s + t
    assert _volume(mesh) == pytest.approx(2 * np.pi**2 * big * small**2, rel=0.05)


def test_torus_uv_convention():
    mesh = make_primitive({"primitive": "torus", "segments": 8, "sides": 8})
    front = np.flatnonzero((mesh.uvs[:, 0] == 0.5) & (mesh.uvs[:, 1] == 0.5))
    # u = 0.5 faces +Z like the spheres; v = 0.5 is the outer equator.
    np.testing.assert_allclose(mesh.positions[front], [[0, 0, 1]], atol=1e-6)
    inner = np.flatnonzero((mesh.uvs[:, 0] == 0.5) & (mesh.uvs[:, 1] == 0.0))
    big, small = torus_radii(0.4)
    np.testing.assert_allclose(mesh.positions[inner], [[0, 0, big - small]], atol=1e-6)
    # u grows towards +X at the front, v runs inner -> bottom -> outer -> top.
    quarter = np.flatnonzero((mesh.uvs[:, 0] == 0.75) & (mesh.uvs[:, 1] == 0.25))
    np.testing.assert_allclose(mesh.positions[quarter], [[big, -small, 0]], atol=1e-6)


# ----------------------------------------------------------------------------- cylinder


def test_cylinder_layout():
    s = 16
    mesh = make_primitive({"primitive": "cylinder", "segments": s, "rings": 2})
    lo, hi = mesh.bounds
    np.testing.assert_allclose(lo, [-1, -1, -1], atol=1e-7)
    np.testing.assert_allclose(hi, [1, 1, 1], atol=1e-7)
    side = np.abs(mesh.normals[:, 1]) < 0.5
    # The side fills the top half of the texture, v growing with y.
    np.testing.assert_allclose(mesh.uvs[side, 1], 0.5 + (mesh.positions[side, 1] + 1) / 4)
    # The caps are discs of radius 0.25 below it, u along +X, v along ∓Z.
    for sign, cu, zdir in ((1, 0.75, -1), (-1, 0.25, 1)):
        cap = mesh.normals[:, 1] == sign
        q = mesh.uvs[cap] - [cu, 0.25]
        np.testing.assert_allclose(q[:, 0], 0.25 * mesh.positions[cap, 0], atol=1e-7)
        np.testing.assert_allclose(q[:, 1], 0.25 * zdir * mesh.positions[cap, 2], atol=1e-7)
    stats = topology_stats(mesh)
    # The side's seam (2 rings) and both rims (side and cap disagree in uv).
    assert stats["uv_seam_edges"] == 2 + 2 * s
    uncapped = make_primitive({"primitive": "cylinder", "segments": s, "caps": False})
    assert topology_stats(uncapped)["boundary_edges"] == 2 * s
    np.testing.assert_allclose(uncapped.uvs[:, 1], (uncapped.positions[:, 1] + 1) / 2)


def _triangle_set(mesh, with_attrs: bool) -> set:
    """Triangles as corner tuples (rotated to start at the smallest), rounded."""
    attrs = [mesh.positions] + ([mesh.normals, mesh.uvs] if with_attrs else [])
    corner = np.round(np.concatenate(attrs, axis=1)[mesh.triangles], 5) + 0.0
    out = set()
    for tri in corner.tolist():
        tri = [tuple(c) for c in tri]
        k = tri.index(min(tri))
        out.add(tuple(tri[k:] + tri[:k]))
    return out


@pytest.mark.parametrize("rings", [1, 3])
def test_lathe_of_a_cylinder_profile_is_the_cylinder(rings):
    profile = [[1.0, -1.0 + 2.0 * i / rings] for i in range(rings + 1)]
    spec = {"segments": 12, "caps": False}
    a = make_primitive({"primitive": "lathe", "profile": profile, **spec})
    b = make_primitive({"primitive": "cylinder", "rings": rings, **spec})
    assert a.vertex_count == b.vertex_count and a.triangle_count == b.triangle_count
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-6)
    np.testing.assert_allclose(a.normals, b.normals, atol=1e-6)
    np.testing.assert_allclose(a.uvs, b.uvs, atol=1e-6)
    np.testing.assert_array_equal(a.triangles, b.triangles)
    # Capped, the surfaces are the same; only the caps' UV layout differs (polar vs disc).
    a = make_primitive({"primitive": "lathe", "profile": profile, "segments": 12})
    b = make_primitive({"primitive": "cylinder", "rings": rings, "segments": 12})
    assert _triangle_set(a, False) == _triangle_set(b, False)


def test_lathe_orients_any_profile_outward_and_creases_corners():
    up = make_primitive({"primitive": "lathe", "profile": [[1, -1], [1, 1]], "segments": 8})
    down = make_primitive({"primitive": "lathe", "profile": [[1, 1], [1, -1]], "segments": 8})
    assert _triangle_set(up, True) == _triangle_set(down, True)
    # The rims are 90° corners: hard edges, so the side's normals are horizontal.
    side = np.abs(up.positions[:, 1]) < 1
    rim = ~side & (np.hypot(up.positions[:, 0], up.positions[:, 2]) > 0.5)
    assert set(np.round(up.normals[rim, 1], 6)) == {-1.0, 0.0, 1.0}
    smooth = make_primitive({"primitive": "lathe", "profile": [[1, -1], [1, 1]],
                             "segments": 8, "crease_deg": 180})
    assert smooth.vertex_count < up.vertex_count
    rim = np.hypot(smooth.positions[:, 0], smooth.positions[:, 2]) > 0.5
    np.testing.assert_allclose(np.abs(smooth.normals[rim, 1]), np.sqrt(0.5), atol=1e-6)
    # v follows the arc length: cap (1) + side (2) + cap (1).
    at = {round(float(y), 6): sorted(set(np.round(up.uvs[up.positions[:, 1] == y, 1], 6)))
          for y in (-1.0, 1.0)}
    assert at[-1.0] == [0.0, 0.25] and at[1.0] == [0.75, 1.0]


def test_lathe_cone_tip_has_finite_normals_and_no_degenerate_triangles():
    mesh = make_primitive({"primitive": "lathe", "profile": [[1, -1], [0, 1]], "segments": 9})
    assert np.isfinite(mesh.normals).all()
    tip = mesh.positions[:, 1] == 1
    assert tip.sum() == 9  # one per wedge, like a sphere's pole
    assert mesh_stats(mesh)["degenerate_triangles"] == 0
    assert (mesh.normals[tip, 1] > 0).all()


def test_bottle_is_a_lathe_preset():
    a = make_primitive({"primitive": "bottle", "segments": 24})
    b = make_primitive({"primitive": "lathe", "profile": "bottle", "segments": 24})
    assert a.content_hash == b.content_hash and a.name == "bottle"
    lo, hi = a.bounds
    assert lo[1] == pytest.approx(-1) and hi[1] == pytest.approx(1)
    assert 0.3 < hi[0] <= 1 and topology_stats(a)["watertight"]


# ----------------------------------------------------------------------------- teapot


def _de_casteljau(points: list, x: float) -> list:
    """A Bézier curve of any degree at x, by repeated linear interpolation."""
    pts = [list(p) for p in points]
    while len(pts) > 1:
        pts = [[(1 - x) * a + x * b for a, b in zip(p, q, strict=True)]
               for p, q in zip(pts, pts[1:], strict=False)]
    return pts[0]


def _slow_patch(control, s: float, t: float) -> list:
    """P(s, t): each row's curve at t, then the curve of those points at s."""
    rows = [_de_casteljau(control[i], t) for i in range(4)]
    return _de_casteljau(rows, s)


def test_teapot_data_is_the_32_patch_set():
    assert len(PATCHES) == 32 and all(len(p) == 16 for p in PATCHES)
    assert sorted(i for part in PARTS.values() for i in part) == list(range(32))
    used = {i for p in PATCHES for i in p}
    assert used == set(range(len(POINTS)))
    pts = {tuple(p) for p in POINTS}
    assert all((x, -y + 0.0, z) in pts for x, y, z in POINTS)  # mirror symmetric in y


def test_teapot_patch_evaluation_matches_de_casteljau():
    rng = np.random.default_rng(3)
    h, g = 1e-6, 1e-4
    for k in range(32):
        c = control_points(k)
        nested = c.tolist()
        s, t = rng.random(5), rng.random(5)
        p, ps, pt, pst = evaluate_patch(c, s, t)
        for i in range(5):
            si, ti = float(s[i]), float(t[i])

            def at(ds, dt, si=si, ti=ti, nested=nested):
                return np.asarray(_slow_patch(nested, si + ds, ti + dt))

            np.testing.assert_allclose(p[i], at(0, 0), atol=1e-12)
            np.testing.assert_allclose(ps[i], (at(h, 0) - at(-h, 0)) / (2 * h), atol=1e-6)
            np.testing.assert_allclose(pt[i], (at(0, h) - at(0, -h)) / (2 * h), atol=1e-6)
            dst = (at(g, g) - at(g, -g) - at(-g, g) + at(-g, -g)) / (4 * g * g)
            np.testing.assert_allclose(pst[i], dst, atol=1e-5)


def test_teapot_normals_are_finite_at_the_collapsed_patch_rows():
    for part, up in (("lid_knob", 1.0), ("bottom", -1.0)):
        for k in PARTS[part]:
            c = control_points(k)
            assert (c[0] == c[0, 0]).all()  # row 0 is one point
            t = np.linspace(0, 1, 7)
            n = patch_normals(c, np.zeros(7), t)
            assert np.isfinite(n).all()
            # Data is Z up: the lid's top faces +Z, the bottom's centre -Z.
            np.testing.assert_allclose(n, np.tile([0, 0, up], (7, 1)), atol=1e-9)
            # Next to the pole the normal tends to the same limit.
            near = patch_normals(c, np.full(7, 1e-6), t)
            np.testing.assert_allclose(near, n, atol=1e-4)


@pytest.mark.parametrize("level", [2, 4, 8])
def test_teapot_is_welded_unit_sized_and_open_where_the_data_is(level):
    mesh = make_primitive({"primitive": "teapot", "level": level})
    lo, hi = mesh.bounds
    np.testing.assert_allclose(lo + hi, 0, atol=1e-6)
    assert np.max(hi) == pytest.approx(1.0)
    assert hi[0] == pytest.approx(1.0)  # widest along X: the spout points to +X
    spout_tip = mesh.positions[np.argmax(mesh.positions[:, 0])]
    assert spout_tip[1] > 0.2
    stats = topology_stats(mesh)
    # Open edges: the rim's opening and the lid's edge (4 patches each), both ends
    # of the handle and of the spout (2 patches each): 16 patch sides of `level` edges.
    assert stats["boundary_edges"] == 16 * level
    assert stats["non_manifold_edges"] == 0 and stats["inconsistent_edges"] == 0
    assert stats["duplicate_vertices"] == 0 and not stats["watertight"]
    # Every patch has (level + 1)² grid points; welding removes the shared ones.
    assert mesh.vertex_count < 32 * (level + 1) ** 2
    # One triangle per quad is dropped next to each of the 8 collapsed patch rows.
    assert mesh.triangle_count == 32 * 2 * level * level - 8 * level
    top = mesh.positions[:, 1] == mesh.positions[:, 1].max()
    np.testing.assert_allclose(mesh.normals[top], [[0, 1, 0]] * int(top.sum()), atol=1e-6)
    bottom = mesh.positions[:, 1] == mesh.positions[:, 1].min()
    np.testing.assert_allclose(mesh.normals[bottom], [[0, -1, 0]] * int(bottom.sum()),
                               atol=1e-6)


def test_teapot_without_bottom_is_newells_28_patches():
    level = 5
    full = make_primitive({"primitive": "teapot", "level": level})
    open_ = make_primitive({"primitive": "teapot", "level": level, "bottom": False})
    assert open_.triangle_count == 28 * 2 * level * level - 4 * level
    # The base opens: 4 patch sides more; nothing else moves.
    assert topology_stats(open_)["boundary_edges"] == 20 * level
    np.testing.assert_array_equal(open_.bounds[1], full.bounds[1])


def test_teapot_faces_converge_to_the_patch_normals():
    # The rim and the spout's lip curl tightly, so coarse faces lean away from the
    # patch normals there; but none opposes them, and refining closes the gap
    # (1 - cos falls about fourfold per doubling: the angle halves).
    gaps = []
    for level in (6, 12, 24):
        mesh = make_primitive({"primitive": "teapot", "level": level})
        fn = face_normals(mesh.positions, mesh.triangles)
        cos = np.einsum("ijk,ik->ij", mesh.normals[mesh.triangles], fn)
        assert cos.min() > 0.0
        gaps.append(float(np.percentile(1.0 - cos, 99)))
    assert gaps[0] > 2.5 * gaps[1] > 6 * gaps[2]
    assert gaps[2] < 0.05


# ----------------------------------------------------------------------------- parameters


@pytest.mark.parametrize(
    "spec,match",
    [
        ({"primitive": "torus", "ratio": 0}, r"parameter 'ratio': expected a number > 0 and "
                                             r"< 1, found 0.0"),
        ({"primitive": "torus", "ratio": 1.5}, "parameter 'ratio'"),
        ({"primitive": "torus", "ratio": "thin"}, "parameter 'ratio': expected a number"),
        ({"primitive": "torus", "ratio": float("nan")}, "parameter 'ratio'"),
        ({"primitive": "torus", "sides": 2}, "parameter 'sides': expected an integer 3..1024"),
        ({"primitive": "cylinder", "caps": "yes"}, "parameter 'caps': expected true or false"),
        ({"primitive": "cylinder", "caps": 1}, "parameter 'caps': expected true or false"),
        ({"primitive": "teapot", "level": 0}, "parameter 'level': expected an integer 1..64"),
        ({"primitive": "teapot", "lid": False}, "unknown parameter 'lid'; expected level, "
                                                "bottom"),
        ({"primitive": "lathe", "profile": [[1, 0]]}, "parameter 'profile': expected a list"),
        ({"primitive": "lathe", "profile": [[1, 0], [-1, 1]]}, r"point 1: expected \[r, y\]"),
        ({"primitive": "lathe", "profile": [[1, 0], [1]]}, "point 1"),
        ({"primitive": "lathe", "profile": [[1, 0], [1, "a"]]}, "point 1"),
        ({"primitive": "lathe", "profile": "vase"}, "or one of 'bottle', found 'vase'"),
        ({"primitive": "lathe", "profile": 3}, "parameter 'profile'"),
        ({"primitive": "lathe", "profile": [[1, 0], [1, 0]]}, "at least 2 distinct points"),
        ({"primitive": "lathe", "profile": [[0, 0], [0, 1]]}, "revolves to nothing"),
        ({"primitive": "lathe", "crease_deg": 200}, "parameter 'crease_deg'"),
        ({"primitive": "bottle", "profile": "bottle"}, "unknown parameter 'profile'"),
    ],
)
def test_bad_parameters_name_the_parameter(spec, match):
    with pytest.raises(MeshError, match=match) as info:
        make_primitive(spec)
    assert info.value.source == f"primitive {spec['primitive']}"


def test_canonical_specs_have_plain_typed_values():
    c = canonical_spec({"primitive": "torus", "ratio": 0.25})
    assert c == {"primitive": "torus", "ratio": 0.25, "segments": 64, "sides": 32}
    c = canonical_spec({"primitive": "lathe", "profile": np.array([[1, 0], [1, 2]]),
                        "crease_deg": 45, "caps": np.bool_(False)})
    assert c["profile"] == [[1.0, 0.0], [1.0, 2.0]] and type(c["profile"][0][0]) is float
    assert type(c["crease_deg"]) is float and c["caps"] is False
    assert canonical_spec({"primitive": "teapot", "level": 8.0})["level"] == 8
    assert canonical_spec({"primitive": "lathe"})["profile"] == "bottle"


# ----------------------------------------------------------------------------- scenes


@pytest.mark.parametrize("mesh", [{"primitive": "teapot", "level": 8},
                                  {"primitive": "torus", "ratio": 0.3},
                                  {"primitive": "cylinder", "caps": False},
                                  {"primitive": "lathe", "profile": [[0.5, -1], [1, 1]]},
                                  {"primitive": "bottle"}],
                         ids=lambda m: m["primitive"])
def test_new_primitives_compile_in_a_scene(mesh):
    from crystal_studio.compile import compile_scene
    from crystal_studio.scene import load_scene, scene_to_dict

    scene = load_scene({"objects": [{"mesh": mesh}]})
    assert scene_to_dict(scene)["objects"][0]["mesh"] == mesh  # parameters kept as given
    inputs = compile_scene(scene)
    assert len(inputs.triangles) == make_primitive(mesh).triangle_count


def test_bad_primitive_parameters_in_a_scene_name_the_json_path():
    from crystal_studio.compile import compile_scene
    from crystal_studio.errors import CrystalStudioError
    from crystal_studio.scene import load_scene

    scene = load_scene({"objects": [{"mesh": {"primitive": "teapot", "level": 0}}]})
    with pytest.raises(CrystalStudioError, match=r"objects\[0\]\.mesh.*parameter 'level'"):
        compile_scene(scene)
