"""Files other programs wrote (tests/data/blender, tests/data/trimesh), rendered end to end.

The renders use an orthographic camera and only an ambient light of intensity 1, so a
pixel's colour is its face's albedo (Kd, or the texture): which material shades each
pixel is read off the image and compared with a NumPy oracle of the projected area
each material's front-facing triangles cover.
"""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import crystal_studio as cs
from crystal_studio.compile import compile_scene
from crystal_studio.mesh import load_mesh

DATA = Path(__file__).resolve().parents[1] / "data"
BLENDER = DATA / "blender"
TRIMESH = DATA / "trimesh"
SIZE = 96
EYE, HEIGHT = (3.0, -2.5, 4.0), 3.6  # from below: +x red, -y blue, +z green in view
BACKGROUND = (0.5, 0.25, 0.75)


def _scene(mesh_path, **obj):
    return cs.load_scene({
        "schema_version": 1,
        "image": {"width": SIZE, "height": SIZE, "background": {"color": list(BACKGROUND)}},
        "camera": {"position": list(EYE), "target": [0, 0, 0], "up": [0, 1, 0],
                   "projection": "orthographic", "ortho_height": HEIGHT},
        "lights": [{"kind": "ambient", "color": [1, 1, 1], "intensity": 1.0}],
        "objects": [{"name": "m", "mesh": {"path": str(mesh_path)}, **obj}],
        "shading": {"shadows": False},
    })


def _render(scene) -> np.ndarray:
    return cs.render(scene, width=SIZE, height=SIZE, samples=1).rgb


def _projected_pixels(mesh) -> np.ndarray:
    """Pixels each material's front-facing triangles cover (orthographic, no occlusion:
    the meshes here are convex)."""
    fwd = -np.asarray(EYE) / np.linalg.norm(EYE)
    right = np.cross(fwd, (0.0, 1.0, 0.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    p = mesh.positions.astype(np.float64)[mesh.triangles]  # (T, 3, 3)
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    front = n @ fwd < 0
    q = np.stack([p @ right, p @ up], axis=-1)  # image-plane coordinates
    e1, e2 = q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) * front
    return np.bincount(mesh.triangle_material, area, len(mesh.materials)) / (HEIGHT / SIZE) ** 2


def _is(rgb, colour, tol=0.02) -> np.ndarray:
    return np.abs(rgb - np.asarray(colour, np.float32)).max(axis=-1) < tol


def _srgb(c8):
    c = np.asarray(c8, np.float64) / 255
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def test_blender_multimaterial_obj_shades_each_face_with_its_material():
    mesh = load_mesh(BLENDER / "multimat.obj")
    expected = json.loads((BLENDER / "expected.json").read_text())["multimat"]
    names = [m.name for m in mesh.materials]
    assert names == [m["name"] for m in expected["materials"]]
    assert np.bincount(mesh.triangle_material).tolist() == [
        m["triangles"] for m in expected["materials"]]
    rgb = _render(_scene(BLENDER / "multimat.obj"))
    want = _projected_pixels(mesh)
    red = _is(rgb, (0.8, 0.0, 0.0))
    blue = _is(rgb, (0.0, 0.0, 0.8))
    background = _is(rgb, BACKGROUND)
    checker = ~(red | blue | background)  # the texture, filtered: any of its blends
    got = [red.sum(), checker.sum(), blue.sum()]
    # Edge pixels are shared: each class within 6 % of its projected area (+ a border).
    for name, g, w in zip(names, got, want, strict=True):
        assert abs(g - w) <= 0.06 * w + 2 * np.sqrt(w), (name, g, w)
    assert min(got) > 300  # all three are in view
    green = _srgb((40, 200, 60))
    assert (_is(rgb, green) | _is(rgb, (1, 1, 1)))[checker].mean() > 0.6  # mostly texels


def test_scene_material_overrides_every_face_but_keeps_the_file_maps():
    scene = _scene(BLENDER / "multimat.obj", material={"base_color": [0, 1, 0], "diffuse": 1})
    rgb = _render(scene)
    assert not _is(rgb, (0.8, 0.0, 0.0)).any() and not _is(rgb, (0.0, 0.0, 0.8)).any()
    plain = _is(rgb, (0.0, 1.0, 0.0))
    textured = _is(rgb, _srgb((40, 200, 60)) * (0, 1, 0))  # the checker, tinted green
    want = _projected_pixels(load_mesh(BLENDER / "multimat.obj"))
    # Green where red and blue were, and on the checker's white texels (white x green).
    assert plain.sum() > 0.92 * (want[0] + want[2])
    assert textured.sum() > 0.2 * want[1]


def test_a_per_name_patch_edits_one_material():
    scene = _scene(BLENDER / "multimat.obj", materials={"Red": {"base_color": [1, 1, 0]}})
    rgb = _render(scene)
    assert not _is(rgb, (0.8, 0.0, 0.0)).any()
    want = _projected_pixels(load_mesh(BLENDER / "multimat.obj"))
    assert abs(_is(rgb, (1.0, 1.0, 0.0)).sum() - want[0]) < 0.08 * want[0]
    assert abs(_is(rgb, (0.0, 0.0, 0.8)).sum() - want[2]) < 0.08 * want[2]
    # The patch is saved as written: only the field it sets.
    saved = scene.model_dump(mode="json")["objects"][0]
    assert saved["material"] is None and saved["materials"] == {"Red": {"base_color":
                                                                       [1.0, 1.0, 0.0]}}


def test_a_missing_mtl_texture_warns_once_and_renders_without_it(tmp_path):
    for name in ("multimat.obj", "multimat.mtl", "bumps_normal.png"):
        shutil.copy(BLENDER / name, tmp_path / name)  # checker.png left behind
    scene = _scene(tmp_path / "multimat.obj")
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        inputs = compile_scene(scene)
    messages = [str(w.message) for w in record if "checker.png" in str(w.message)]
    assert len(messages) == 1
    (msg,) = messages
    assert msg.startswith('"multimat.mtl" line 23 (map_Kd): texture \'checker.png\' not found')
    assert str(tmp_path / "checker.png") in msg  # what was tried
    assert "material 'GreenChecker' renders without it" in msg
    # GreenChecker has no Kd (Blender writes none under a map_Kd): white without it.
    rgb = cs.render(scene, width=SIZE, height=SIZE, samples=1).rgb
    want = _projected_pixels(load_mesh(tmp_path / "multimat.obj"))
    assert abs(_is(rgb, (1.0, 1.0, 1.0)).sum() - want[1]) < 0.08 * want[1]
    assert inputs.slots[1, 0, 0] == -1  # GreenChecker's diffuse slot: empty


def test_a_missing_scene_texture_is_still_an_error(tmp_path):
    scene = _scene(BLENDER / "multimat.obj", material={"texture": str(tmp_path / "no.png")})
    with pytest.raises(cs.CrystalStudioError, match=r"objects\[0\]\.material\.texture"):
        compile_scene(scene)
    patched = _scene(BLENDER / "multimat.obj", materials={"Red": {"texture": "no.png"}})
    with pytest.raises(cs.CrystalStudioError, match=r'objects\[0\]\.materials\["Red"\]\.texture'):
        compile_scene(patched)


def test_mtl_values_become_material_rows():
    from renderer import layout as L

    inputs = compile_scene(_scene(BLENDER / "multimat.obj"))
    rows = inputs.materials
    red, green, blue = rows  # in the mesh's material order
    assert red[L.MAT_BASE_COLOR : L.MAT_BASE_COLOR + 3].tolist() == pytest.approx([0.8, 0, 0])
    assert red[L.MAT_SHININESS] == pytest.approx(640) and red[L.MAT_SPECULAR] == pytest.approx(0.9)
    assert green[L.MAT_SHININESS] == pytest.approx(250)
    assert blue[L.MAT_NORMAL_STRENGTH] == pytest.approx(1.0)  # -bm 1.0
    assert inputs.slots[2, L.SLOT_NORMAL, 0] >= 0  # the coloured map_Bump is a normal map
    assert inputs.material_object.tolist() == [0, 0, 0]


def test_trimesh_two_material_obj():
    mesh = load_mesh(TRIMESH / "two_materials.obj")
    expected = json.loads((TRIMESH / "expected.json").read_text())["two_materials"]
    kd = {b["material"]["name"]: b["material"]["kd"][:3] for b in expected["built"]}
    for m in mesh.materials:
        assert m.base_color == pytest.approx(kd[m.name], abs=1e-6)
    counts = dict(zip([m.name for m in mesh.materials], np.bincount(mesh.triangle_material),
                      strict=True))
    assert counts == {b["material"]["name"]: b["triangles"] for b in expected["built"]}
    rgb = _render(_scene(TRIMESH / "two_materials.obj"))
    for name, colour in kd.items():
        assert _is(rgb, colour).sum() > 20, name


def test_grey_bump_map_becomes_a_normal_map(tmp_path):
    from PIL import Image

    from renderer import layout as L

    x = np.arange(64)
    ramp = np.tile(((np.sin(x / 64 * 2 * np.pi) + 1) * 127.5).astype(np.uint8), (64, 1))
    Image.fromarray(ramp, "L").save(tmp_path / "height.png")
    (tmp_path / "m.mtl").write_text("newmtl h\nKd 1 1 1\nmap_Bump -bm 0.5 height.png\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n"
                                    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl h\n"
                                    "f 1/1 2/2 3/3 4/4\n")
    inputs = compile_scene(_scene(tmp_path / "m.obj"))
    assert inputs.materials[0, L.MAT_NORMAL_STRENGTH] == pytest.approx(0.5)
    tex = inputs.textures
    index = int(inputs.slots[0, L.SLOT_NORMAL, 0])
    assert index >= 0
    meta = tex.meta[index]
    assert meta is not None
    from crystal_studio.images import height_to_normal

    n = height_to_normal(ramp / 255.0)
    # h = (sin(2 pi x / 64) + 1) / 2: the central difference at x = 0 is sin(2 pi / 64) / 2
    # per texel, s = strength * 64 / 64 = 1, so n_x = -0.049 / |n| there, +0.049 at x = 32.
    slope = np.sin(2 * np.pi / 64) / 2
    assert n[:, 0, 0] == pytest.approx(-slope / np.hypot(1, slope), abs=3e-3)
    assert n[:, 32, 0] == pytest.approx(slope / np.hypot(1, slope), abs=3e-3)
    assert np.allclose(n[:, :, 1], 0, atol=1e-6)  # no slope along y


# ------------------------------------------------------------------------- glTF from Blender


def _normals(path, *, normal_mapping=True, **obj):
    scene = cs.load_scene({
        "schema_version": 1, "image": {"width": 160, "height": 160},
        "camera": {"position": [2.2, 1.6, 3.0], "target": [0, 0, 0], "up": [0, 1, 0]},
        "lights": [{"kind": "directional", "direction": [-1, -1, -1], "shadows": False}],
        "objects": [{"name": "m", "mesh": {"path": str(path)}, **obj}],
        "shading": {"normal_mapping": normal_mapping},
    })
    frame = cs.render(scene, width=160, height=160, samples=1)
    return frame.aovs["normal"], frame.aovs["object_id"] >= 0


def _angles(a, b, mask):
    return np.degrees(np.arccos(np.clip((a * b).sum(-1), -1, 1)))[mask]


def test_blender_baked_lowpoly_renders_like_its_highpoly():
    high, on_high = _normals(BLENDER / "baked_highpoly.glb")
    low, on_low = _normals(BLENDER / "baked_lowpoly.glb")
    bare, _ = _normals(BLENDER / "baked_lowpoly.glb", normal_mapping=False)
    both = on_high & on_low
    mapped, unmapped = _angles(low, high, both), _angles(bare, high, both)
    # Measured: with the map median 0.75 deg, 90th percentile 5.0; without 3.7 and 22.
    assert np.median(mapped) < 1.5 and np.percentile(mapped, 90) < 8
    assert np.percentile(unmapped, 90) > 15
    assert np.percentile(mapped, 90) < 0.4 * np.percentile(unmapped, 90)


def test_gltf_file_tangents_are_used_and_agree_with_mikktspace():
    mesh = load_mesh(BLENDER / "baked_lowpoly.glb")
    assert mesh.has_tangents  # TANGENT from Blender's exporter
    inputs = compile_scene(cs.load_scene({"objects": [{"mesh": {
        "path": str(BLENDER / "baked_lowpoly.glb")}}]}))
    assert inputs.slots[0, 2, 0] >= 0  # the embedded normalTexture
    file_nm, on = _normals(BLENDER / "baked_lowpoly.glb", tangents="file")
    mikk_nm, _ = _normals(BLENDER / "baked_lowpoly.glb", tangents="mikktspace")
    # Blender's exported tangents are MikkTSpace's: the two renders agree closely.
    assert np.percentile(_angles(file_nm, mikk_nm, on), 99) < 1.0


def test_gltf_separate_and_glb_render_the_same():
    a, on_a = _normals(BLENDER / "baked_lowpoly.glb")
    b, on_b = _normals(BLENDER / "baked_lowpoly.gltf")  # external .bin and .png
    assert (on_a == on_b).all()
    assert np.abs(a - b).max() < 1e-6


def test_blender_khr_texture_transform_lands_on_blenders_uvs():
    mesh = load_mesh(BLENDER / "texture_transform.gltf")
    expected = json.loads((BLENDER / "expected.json").read_text())["texture_transform"]
    fmap = mesh.materials[0].diffuse_map
    a, b, c, d, e, f = fmap.uv
    for p, want in zip(expected["loop_vertices"], expected["loop_uvs_mapped"], strict=True):
        gltf_p = (p[0], p[2], -p[1])  # Blender's Z-up (x, y, z) is glTF's (x, z, -y)
        (k,) = np.flatnonzero(np.all(np.isclose(mesh.positions, gltf_p), axis=1))
        u, v = mesh.uvs[k]
        assert (a * u + b * v + c, d * u + e * v + f) == pytest.approx(want, abs=1e-5)
    inputs = compile_scene(cs.load_scene({"objects": [{"mesh": {
        "path": str(BLENDER / "texture_transform.gltf")}}]}))
    assert inputs.slots[0, 0, 1:7].tolist() == pytest.approx(fmap.uv, abs=1e-6)


def _stl_cube(path):
    from crystal_studio.mesh import make_primitive

    cube = make_primitive({"primitive": "cube"})
    lines = ["solid cube"]
    for tri in cube.positions[cube.triangles]:
        lines += ["facet normal 0 0 0", "outer loop", *(f"vertex {x} {y} {z}" for x, y, z in tri),
                  "endloop", "endfacet"]
    path.write_text("\n".join([*lines, "endsolid cube", ""]))
    return path


def test_smooth_angle_in_the_mesh_spec(tmp_path):
    path = _stl_cube(tmp_path / "cube.stl")
    auto = load_mesh({"path": str(path)})  # STL has no normals: creased at 60 degrees
    assert auto.vertex_count == 24
    smooth = load_mesh({"path": str(path), "smooth_angle_deg": 180})
    assert smooth.vertex_count == 8
    creased = load_mesh({"path": str(path), "smooth_angle_deg": 30})
    assert creased.vertex_count == 24  # each corner split three ways
    assert np.allclose(np.abs(creased.normals).max(axis=1), 1.0)  # face normals
    scene = cs.load_scene({"objects": [{"mesh": {"path": str(path), "smooth_angle_deg": 30}}]})
    assert len(compile_scene(scene).positions) == 24
    with pytest.raises(cs.CrystalStudioError, match="smooth_angle_deg"):
        cs.load_scene({"objects": [{"mesh": {"path": str(path), "smooth_angle_deg": 200}}]})
