"""The preview's Qt-free maths: tangent glyphs, seams and flips (crystal_studio.glyphs),
and what the 3D viewport draws and how its camera moves (crystal_studio.viewport)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from crystal_studio import glyphs as G
from crystal_studio import viewport as V
from crystal_studio.mesh import Mesh, load_mesh
from crystal_studio.mesh.tangents import face_tangents, tangent_frames
from crystal_studio.mesh.tangents.stats import tangent_stats
from crystal_studio.mesh.topology import topology_stats
from crystal_studio.scene import SceneObject
from renderer.transforms import model_matrix, normal_matrix


def _unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def sphere():
    return load_mesh({"primitive": "uv_sphere", "segments": 24, "rings": 12})


def _mirrored_quad() -> Mesh:
    """Two triangles; the second one's UVs are mirrored (tangent sign -1)."""
    return Mesh(positions=np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 0, 0]], np.float32),
                normals=np.tile(np.array([[0, 0, 1]], np.float32), (4, 1)),
                uvs=np.array([[0, 0], [1, 0], [1, 1], [0.9, 0.1]], np.float32),
                triangles=np.array([[0, 1, 2], [1, 3, 2]], np.int32),
                triangle_material=np.zeros(2, np.int32))


# --- glyphs, seams, flips ------------------------------------------------------------------


def test_vertex_glyphs_are_the_renderers_frames(sphere):
    for mode in ("mikktspace", "seed"):
        g = G.glyphs(sphere, mode)
        frames = tangent_frames(sphere, mode)
        assert g.mode == mode and g.placement == "vertices" and len(g) == frames.mesh.vertex_count
        np.testing.assert_array_equal(g.tangents, frames.tangents.astype(np.float64))
        np.testing.assert_array_equal(g.bitangents, frames.bitangents.astype(np.float64))
        np.testing.assert_array_equal(g.signs, frames.signs.astype(np.float64))
        np.testing.assert_array_equal(g.origins, frames.mesh.positions.astype(np.float64))
        assert g.describe() == f"{mode} frames at vertices" and g.short() == f"{mode} frames"


def test_per_fragment_glyphs_sit_at_centroids_with_the_face_frames(sphere):
    g = G.glyphs(sphere, "per_fragment", "centroids")
    assert g.placement == "centroids" and len(g) == sphere.triangle_count
    p = sphere.positions.astype(np.float64)[sphere.triangles]
    np.testing.assert_allclose(g.origins, p.mean(axis=1), atol=1e-12)
    dpdu, dpdv, degenerate = face_tangents(sphere)
    n = _unit(sphere.normals.astype(np.float64)[sphere.triangles].sum(axis=1))
    ok = ~degenerate
    t = dpdu[ok] - n[ok] * np.sum(n[ok] * dpdu[ok], axis=1, keepdims=True)
    np.testing.assert_allclose(g.tangents[ok], _unit(t), atol=1e-6)
    sign = np.where(np.sum(np.cross(n[ok], g.tangents[ok]) * dpdv[ok], axis=1) >= 0, 1, -1)
    np.testing.assert_array_equal(g.signs[ok], sign)
    np.testing.assert_allclose(g.bitangents, g.signs[:, None] * np.cross(g.normals, g.tangents),
                               atol=1e-12)
    assert g.short() == "per-face frames" and "centroids" in g.describe()
    seeds = G.glyphs(sphere, "per_fragment", "vertices")
    assert seeds.placement == "vertices" and seeds.short() == "seed vertex frames"
    np.testing.assert_array_equal(seeds.tangents, tangent_frames(sphere, "seed").tangents)


def test_to_world_moves_points_like_the_mesh_and_directions_like_normals(sphere):
    g = G.glyphs(sphere, "mikktspace")
    m = model_matrix((0.5, -0.2, 0.1), (30, 45, 10), (1.0, 2.0, 0.5))
    nm = normal_matrix(m)
    o, t, b, n = G.to_world(g, m, nm)
    np.testing.assert_allclose(o, g.origins @ m[:3, :3].T + m[:3, 3], atol=1e-12)
    np.testing.assert_allclose(t, _unit(g.tangents @ m[:3, :3].T), atol=1e-12)
    np.testing.assert_allclose(b, _unit(g.bitangents @ m[:3, :3].T), atol=1e-12)
    np.testing.assert_allclose(n, _unit(g.normals @ np.asarray(nm)[:3, :3].T), atol=1e-12)


def test_sample_is_even_capped_and_repeatable():
    np.testing.assert_array_equal(G.sample(5, 10), np.arange(5))
    a, b = G.sample(1000, 100), G.sample(1000, 100)
    np.testing.assert_array_equal(a, b)
    assert len(a) == 100 and len(set(a.tolist())) == 100 and np.all(np.diff(a) > 0)


def test_subset_and_segments_pack_vtk_lines(sphere):
    g = G.glyphs(sphere, "seed")
    sub = G.subset(g, np.array([3, 1]))
    np.testing.assert_array_equal(sub.origins, g.origins[[3, 1]])
    assert sub.mode == g.mode and sub.placement == g.placement
    pts, pairs = G.segments(np.zeros((2, 3)), np.ones((2, 3)))
    assert pts.dtype == np.float32 and pts.shape == (4, 3)
    np.testing.assert_array_equal(pts[1], [1, 1, 1])
    np.testing.assert_array_equal(pairs, [[0, 1], [2, 3]])
    assert pairs.dtype == np.int64


def test_seams_match_the_topology_count_and_flips_the_tangent_stats(sphere):
    edges = G.uv_seam_edges(sphere)
    assert len(edges) == topology_stats(sphere)["uv_seam_edges"] > 0
    half = G.seam_half_edges(sphere)
    assert half.shape == (sphere.triangle_count, 3) and half.sum() == 2 * len(edges)
    quad = _mirrored_quad()
    frames = G.frames_of(quad, "mikktspace")
    flips = G.flipped_triangles(frames)
    np.testing.assert_array_equal(flips, [1])
    assert len(flips) == tangent_stats(quad, frames)["handedness_flips"]
    assert len(G.uv_seam_edges(quad)) == topology_stats(quad)["uv_seam_edges"]


def test_the_maths_imports_without_qt_or_vtk():
    code = ("import sys, crystal_studio.glyphs, crystal_studio.viewport; "
            "bad = [m for m in ('PySide6', 'pyvista', 'vtk', 'pyvistaqt', 'ui') "
            "if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


# --- light directions ---------------------------------------------------------------------


@pytest.mark.parametrize("az, el", [(0, 45), (90, 10), (-135, 60), (180, -30), (30, 0)])
def test_light_angles_round_trip(az, el):
    d = V.direction_from_angles(az, el, 2.0)
    assert np.linalg.norm(d) == pytest.approx(2.0)
    a, e = V.angles_from_direction(d)
    assert e == pytest.approx(el, abs=1e-9)
    assert math.cos(math.radians(a - az)) == pytest.approx(1.0, abs=1e-9)


def test_light_angles_name_where_the_light_comes_from():
    assert V.angles_from_direction((0, -1, 0))[1] == pytest.approx(90)  # from straight above
    assert V.angles_from_direction((0, 0, -1)) == pytest.approx((0, 0))  # from the front (+Z)
    assert V.angles_from_direction((-1, 0, 0)) == pytest.approx((90, 0))  # from the right
    assert V.angles_from_direction((0, 0, 0)) == (0.0, 0.0)
    assert V.environment_azimuth((0, 0, -1)) == pytest.approx(0)  # the image centre
    assert V.environment_azimuth((1, 0, 0)) == pytest.approx(90)


# --- camera maths --------------------------------------------------------------------------


def test_turntable_turns_about_up_keeps_the_distance_and_stops_short_of_the_pole():
    f = np.array([1.0, 0.5, 0.0])
    p = f + [0.0, 0.0, 4.0]
    q = V.turntable(p, f, 90, 0)
    np.testing.assert_allclose(q, f + [4.0, 0.0, 0.0], atol=1e-12)  # +Z → +X
    q = V.turntable(p, f, 0, 30)
    assert np.linalg.norm(q - f) == pytest.approx(4.0)
    assert math.degrees(math.asin((q - f)[1] / 4.0)) == pytest.approx(30)
    top = V.turntable(p, f, 10, 500)
    el = math.degrees(math.asin((top - f)[1] / 4.0))
    assert el == pytest.approx(V.ELEVATION_LIMIT_DEG)
    # the view direction is never parallel to +Y: the up (0, 1, 0) stays usable
    assert np.linalg.norm(np.cross(top - f, V.WORLD_UP)) > 1e-3


def test_zoom_towards_keeps_the_point_on_its_ray():
    p, f, w = np.array([0.0, 0.0, 5.0]), np.zeros(3), np.array([1.0, 0.5, 0.0])
    p2, f2 = V.zoom_towards(p, f, w, 2.0)
    # the point stays on the line of sight it had: same direction from the camera
    np.testing.assert_allclose(_unit([w - p2])[0], _unit([w - p])[0], atol=1e-12)
    assert np.linalg.norm(p2 - f2) == pytest.approx(2.5)
    np.testing.assert_allclose(f2 - p2, (f - p) / 2, atol=1e-12)  # same view direction


@pytest.mark.parametrize("aspect", [0.4, 1.0, 2.5])
def test_fit_distance_shows_the_whole_sphere(aspect):
    r, fov = 1.3, 30.0
    d = V.fit_distance(r, fov, aspect, margin=1.0)
    half_v = math.radians(fov) / 2
    half_h = math.atan(math.tan(half_v) * aspect)
    # the sphere's silhouette half-angle from that distance fits both fields of view
    seen = math.asin(r / d)
    assert seen <= min(half_v, half_h) + 1e-12
    assert seen == pytest.approx(min(half_v, half_h))
    assert V.fit_parallel_scale(1.0, 0.5, margin=1.0) == pytest.approx(2.0)


def test_bounds_helpers_and_the_light_arrow():
    c, r = V.bounding_sphere((-1, -1, -1), (1, 1, 1))
    np.testing.assert_allclose(c, 0)
    assert r == pytest.approx(math.sqrt(3))
    lo, hi = V.union_bounds([((0, 0, 0), (1, 1, 1)), ((-1, 2, 0), (0, 3, 0.5))])
    np.testing.assert_allclose(lo, (-1, 0, 0))
    np.testing.assert_allclose(hi, (1, 3, 1))
    assert V.union_bounds([]) is None
    start, d, length = V.light_arrow((0, -2, 0), 1.0, (1, 0, 0))
    np.testing.assert_allclose(d, (0, -1, 0))
    np.testing.assert_allclose(start, (1, 1.45, 0))  # above the centre, pointing down
    assert 1.45 - length >= 1.0  # the head stops at the objects' sphere
    c, r = V.enclosing_sphere((0, 0, 0), 1.0, [(0, 3, 0), (0.5, 0, 0)])
    np.testing.assert_allclose(c, 0)
    assert r == pytest.approx(3.0)
    assert V.enclosing_sphere((1, 1, 1), 2.0)[1] == 2.0


# --- what the preview draws ------------------------------------------------------------------


def _textured_obj(tmp_path, materials=("red",)):
    """A unit quad (two triangles per material, side by side), each material with a
    Kd colour; "tex" also has a map_Kd (top half red, bottom half blue)."""
    img = np.zeros((8, 8, 3), np.uint8)
    img[:4] = (255, 0, 0)
    img[4:] = (0, 0, 255)
    Image.fromarray(img).save(tmp_path / "tex.png")
    mtl = []
    colours = {"red": "0.8 0.1 0.1", "green": "0.1 0.8 0.1", "tex": "1 1 1"}
    for m in materials:
        mtl.append(f"newmtl {m}\nKd {colours[m]}\n" + ("map_Kd tex.png\n" if m == "tex" else ""))
    (tmp_path / "quad.mtl").write_text("\n".join(mtl), encoding="utf-8")
    lines = ["mtllib quad.mtl"]
    for k in range(len(materials)):
        x = 2 * k
        lines += [f"v {x} 0 0", f"v {x + 1} 0 0", f"v {x + 1} 1 0", f"v {x} 1 0"]
    lines += ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1", "vn 0 0 1"]
    for k, m in enumerate(materials):
        a = 4 * k + 1
        lines += [f"usemtl {m}", f"f {a}/1/1 {a + 1}/2/1 {a + 2}/3/1",
                  f"f {a}/1/1 {a + 2}/3/1 {a + 3}/4/1"]
    (tmp_path / "quad.obj").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return tmp_path / "quad.obj"


def test_a_textured_file_material_gives_its_texture_and_uvs(tmp_path):
    path = _textured_obj(tmp_path, ("tex",))
    obj = SceneObject(name="q", mesh={"path": str(path)})
    arr = V.object_arrays(0, obj, tmp_path, V.PreviewOptions())
    assert arr.error is None and len(arr.parts) == 1
    look = arr.parts[0].look
    assert look.texture is not None and look.texture.shape == (8, 8, 3)
    np.testing.assert_array_equal(look.texture[0, 0], (255, 0, 0))  # row 0 = top
    # VTK's layout (for the GUI thread to wrap, not copy): the bottom row first
    assert look.texture_rows.shape == (64, 3) and look.texture_rows.flags.c_contiguous
    np.testing.assert_array_equal(look.texture_rows[0], look.texture[-1, 0])
    np.testing.assert_array_equal(look.texture_rows[-1], look.texture[0, -1])
    assert look.colour == pytest.approx((1.0, 1.0, 1.0))  # Kd 1 1 1: the texture as it is
    mesh = load_mesh({"path": str(path)}, tmp_path)
    np.testing.assert_allclose(arr.parts[0].tcoords, mesh.uvs, atol=1e-6)
    np.testing.assert_allclose(arr.lo, (0, 0, 0))
    np.testing.assert_allclose(arr.hi, (1, 1, 0))
    np.testing.assert_array_equal(arr.triangles, mesh.triangles)
    assert arr.triangles.dtype == np.int64 and arr.triangles.flags.c_contiguous


def test_a_scene_texture_with_a_uv_transform(tmp_path):
    path = _textured_obj(tmp_path, ("red",))
    obj = SceneObject(name="q", mesh={"path": str(path)}, material={
        "base_color": [0.5, 0.5, 0.5], "specular": 0.25, "shininess": 64,
        "texture": {"path": "tex.png", "scale": [2, 3], "offset": [0.5, 0], "wrap": "clamp"}})
    arr = V.object_arrays(0, obj, tmp_path, V.PreviewOptions())
    look = arr.parts[0].look
    assert look.texture is not None and not look.repeat
    assert look.colour == pytest.approx((V.srgb(0.5),) * 3)  # the tint multiplies the texture
    assert look.specular == 0.25 and look.specular_power == 16.0
    mesh = load_mesh({"path": str(path)}, tmp_path)
    want = np.stack([2 * mesh.uvs[:, 0] + 0.5, 3 * mesh.uvs[:, 1]], axis=1)
    np.testing.assert_allclose(arr.parts[0].tcoords, want, atol=1e-6)


def test_each_file_material_is_a_part_with_its_colour(tmp_path):
    path = _textured_obj(tmp_path, ("red", "green"))
    obj = SceneObject(name="q", mesh={"path": str(path)})
    arr = V.object_arrays(0, obj, tmp_path, V.PreviewOptions())
    assert [p.look.name for p in arr.parts] == ["red", "green"]
    assert [len(p.triangles) for p in arr.parts] == [2, 2]
    red, green = (p.look.colour for p in arr.parts)
    assert red == pytest.approx(V.display_colour((0.8, 0.1, 0.1)))
    assert green[1] > green[0] and red[0] > red[1]
    assert all(p.look.texture is None and p.tcoords is None for p in arr.parts)


def test_a_material_edit_reuses_the_geometry(tmp_path):
    cache = V.PreviewCache()
    spec = {"name": "s", "mesh": {"primitive": "uv_sphere", "segments": 16, "rings": 8},
            "material": {"base_color": [0.2, 0.2, 0.8]}}
    obj = SceneObject.model_validate(spec)
    a = V.object_arrays(0, obj, None, V.PreviewOptions(), cache)
    assert V.object_arrays(0, obj, None, V.PreviewOptions(), cache) is a  # unchanged: cached
    recoloured = SceneObject.model_validate({**spec, "material": {"base_color": [0.9, 0.1, 0.1]}})
    b = V.object_arrays(0, recoloured, None, V.PreviewOptions(), cache)
    assert b is not a and b.points is a.points and b.glyphs is a.glyphs
    assert b.parts[0].look.colour == pytest.approx(V.display_colour((0.9, 0.1, 0.1)))
    assert b.parts[0].look.surface_key() == a.parts[0].look.surface_key()
    moved = SceneObject.model_validate({**spec, "transform": {"translate": [1, 0, 0]}})
    c = V.object_arrays(0, moved, None, V.PreviewOptions(), cache)
    assert c.points is not a.points
    np.testing.assert_allclose(c.points, a.points + np.float32([1, 0, 0]), atol=1e-6)
    np.testing.assert_allclose(c.glyphs[2][0], a.glyphs[2][0] + [1, 0, 0], atol=1e-6)


def test_glyph_lines_seams_and_flips_follow_the_options(tmp_path):
    obj = SceneObject(name="s", mesh={"primitive": "uv_sphere", "segments": 16, "rings": 8})
    arr = V.object_arrays(0, obj, None, V.PreviewOptions(max_glyphs=50, length=0.5))
    g, idx, (o, t, b, n) = arr.glyphs
    assert len(idx) == 50 and set(arr.glyph_lines) == {"t", "b", "n"}
    pts, _lines = arr.glyph_lines["n"]
    np.testing.assert_allclose(pts[1::2], o + 0.5 * n, atol=1e-5)
    assert arr.seams is not None and arr.flips is not None
    none = V.object_arrays(0, obj, None, V.PreviewOptions(
        tangents=False, bitangents=False, normals=False, seams=False, flips=False))
    assert none.glyphs is None and none.glyph_lines == {} and none.seams is None
    assert none.flips is None


def test_an_unreadable_mesh_is_an_error_not_an_exception(tmp_path):
    obj = SceneObject(name="gone", mesh={"path": str(tmp_path / "missing.obj")})
    arr = V.object_arrays(0, obj, tmp_path, V.PreviewOptions())
    assert arr.error and "missing.obj" in arr.error and arr.points is None


def test_environment_thumbnail_of_the_studio_and_of_an_image(tmp_path):
    studio = V.environment_thumbnail(None, width=64)
    assert studio.shape == (32, 64, 3) and studio.dtype == np.uint8 and studio.max() > 100
    img = np.zeros((10, 20, 3), np.uint8)
    img[:, :10] = (200, 10, 10)
    Image.fromarray(img).save(tmp_path / "env.png")
    small = V.environment_thumbnail("env.png", tmp_path, width=40)
    assert small.shape == (20, 40, 3)
    np.testing.assert_array_equal(small[5, 5], (200, 10, 10))  # LDR bytes as they are
    from crystal_studio.errors import CrystalStudioError

    with pytest.raises(CrystalStudioError):
        V.environment_thumbnail("nope.png", tmp_path)
