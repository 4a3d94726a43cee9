"""Tangent glyphs, mesh export and opening, the mesh inspector, the UV view, primitive
parameters and soft slider ranges."""

from __future__ import annotations

import json

import numpy as np
import pytest

from crystal_studio.mesh import load_mesh
from crystal_studio.mesh.meshjson import read_mesh_json, save_mesh_json
from crystal_studio.mesh.tangents import face_tangents, tangent_frames
from renderer.transforms import model_matrix, normal_matrix

from .conftest import wait_opened
from .test_studio import _drop, qimage_array


def _unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _object_mesh(w, i=0):
    return load_mesh(w.doc.scene.objects[i].mesh.model_dump(mode="json"), w.doc.scene.base_dir)


def _wait_glyphs(qtbot, w, mode, placement=None, count=None):
    def ready():
        got = w.preview.drawn_glyphs.get(0)
        return got is not None and got[0].mode == mode and (
            placement is None or got[0].placement == placement) and (
            count is None or len(got[1]) == count)

    qtbot.waitUntil(ready, timeout=20000)
    return w.preview.drawn_glyphs[0]


def _wait_inspector(qtbot, w, timeout=60000):
    qtbot.waitUntil(lambda: not w.inspector_dock.busy, timeout=timeout)
    return w.inspector_dock


def test_glyphs_are_the_objects_tangent_frames_transformed_like_the_mesh(qtbot, studio,
                                                                           small_scene):
    w = studio(small_scene())
    w.doc.set("objects[0].transform", {"translate": [0.5, -0.2, 0.1],
                                       "rotate_deg": [30, 45, 10], "scale": [1.0, 2.0, 0.5]})
    w.preview.max_glyphs.setValue(200)
    g, idx, (o, t, b, n) = _wait_glyphs(qtbot, w, "mikktspace", count=200)
    mesh = _object_mesh(w)
    frames = tangent_frames(mesh, "mikktspace")
    np.testing.assert_array_equal(g.tangents, frames.tangents.astype(np.float64))
    np.testing.assert_array_equal(g.bitangents, frames.bitangents.astype(np.float64))
    np.testing.assert_array_equal(g.signs, frames.signs.astype(np.float64))
    np.testing.assert_array_equal(g.origins, frames.mesh.positions.astype(np.float64))
    assert len(idx) == 200
    tr = w.doc.scene.objects[0].transform
    m = model_matrix(tr.translate, tr.rotate_deg, tr.scale_xyz)
    nm = normal_matrix(m)
    np.testing.assert_allclose(o, frames.mesh.positions[idx] @ m[:3, :3].T + m[:3, 3],
                               atol=1e-6)
    np.testing.assert_allclose(t, _unit(frames.tangents[idx] @ m[:3, :3].T), atol=1e-6)
    np.testing.assert_allclose(b, _unit(frames.bitangents[idx] @ m[:3, :3].T), atol=1e-6)
    np.testing.assert_allclose(n, _unit(frames.mesh.normals[idx] @ nm[:3, :3].T), atol=1e-6)
    assert "approximate" not in w.statusBar().currentMessage()
    assert "mikktspace" in w.preview.frames_label.text()
    assert "at vertices" in w.preview.frames_label.toolTip()

    w.doc.set("objects[0].tangents", "seed")
    g, idx, _ = _wait_glyphs(qtbot, w, "seed")
    np.testing.assert_array_equal(g.tangents, tangent_frames(mesh, "seed").tangents)

    # per_fragment: the per-face frames at the centroids (an oracle written out here) …
    w.doc.set("objects[0].tangents", "per_fragment")
    g, idx, _ = _wait_glyphs(qtbot, w, "per_fragment", "centroids")
    assert "centroids" in w.preview.frames_label.toolTip()
    assert w.preview.frames_label.text() == "per-face frames"
    p = mesh.positions.astype(np.float64)[mesh.triangles]
    np.testing.assert_allclose(g.origins, p.mean(axis=1), atol=1e-12)
    dpdu, dpdv, degenerate = face_tangents(mesh)
    nc = _unit(mesh.normals.astype(np.float64)[mesh.triangles].sum(axis=1))
    ok = ~degenerate
    tc = dpdu[ok] - nc[ok] * np.sum(nc[ok] * dpdu[ok], axis=1, keepdims=True)
    np.testing.assert_allclose(g.tangents[ok], _unit(tc), atol=1e-6)
    sign = np.where(np.sum(np.cross(nc[ok], g.tangents[ok]) * dpdv[ok], axis=1) >= 0, 1, -1)
    np.testing.assert_array_equal(g.signs[ok], sign)
    # … or the seed vertex frames, as the UI says.
    w.preview.placement.setCurrentIndex(w.preview.placement.findData("vertices"))
    g, idx, _ = _wait_glyphs(qtbot, w, "per_fragment", "vertices")
    np.testing.assert_array_equal(g.tangents, tangent_frames(mesh, "seed").tangents)
    assert "seed vertex frames" in w.preview.frames_label.text()
    assert "seed vertex frames" in w.statusBar().currentMessage()


def _exported(qtbot, job) -> None:
    """Wait for a mesh export job to end (and its queued result to be handled)."""
    qtbot.waitUntil(job.isFinished, timeout=60000)
    qtbot.wait(50)


def test_export_mesh_round_trip_and_errors(qtbot, studio, small_scene, tmp_path):
    w = studio(small_scene())
    w.doc.set("objects[0].mesh", {"primitive": "teapot", "level": 4})
    mesh = _object_mesh(w)
    out = tmp_path / "teapot.json"
    _exported(qtbot, w.export_mesh(out, "mikktspace"))
    frames = tangent_frames(mesh, "mikktspace")
    back = read_mesh_json(out)
    for got, want in ((back.positions, frames.mesh.positions), (back.normals, frames.mesh.normals),
                      (back.uvs, frames.mesh.uvs), (back.triangles, frames.mesh.triangles),
                      (back.tangents, frames.tangents), (back.bitangents, frames.bitangents),
                      (back.tangent_signs, frames.signs)):
        np.testing.assert_array_equal(got, want)
    assert any("exported" in m for _l, m in w.log.entries)

    # Exporting the opened file again "as stored" gives the same file.
    assert w.load_path(out)
    wait_opened(qtbot, w)
    again = tmp_path / "again.json"
    _exported(qtbot, w.export_mesh(again, "file"))
    assert again.read_bytes() == out.read_bytes()

    # A folder that does not exist: an error shown and logged, nothing written.
    bad = tmp_path / "missing" / "x.json"
    _exported(qtbot, w.export_mesh(bad, "seed"))
    assert w.last_error and "missing" in w.last_error
    assert not bad.exists()
    assert w.log.entries[-1][0] == "error"

    from ui.dialogs import ExportMeshDialog

    d = ExportMeshDialog("head", "seed", True, str(tmp_path))
    assert d.values() == (tmp_path / "head.json", "file")
    d.mode.setCurrentIndex(d.mode.findData("per_fragment"))
    assert "seed vertex frames" in d.note.text()
    d.deleteLater()


PLY = """ply
format ascii 1.0
element vertex 4
property float x
property float y
property float z
element face 2
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
1 1 0
0 1 0
3 0 1 2
3 0 2 3
"""

STL = """solid quad
facet normal 0 0 1
outer loop
vertex 0 0 0
vertex 1 0 0
vertex 1 1 0
endloop
endfacet
facet normal 0 0 1
outer loop
vertex 0 0 0
vertex 1 1 0
vertex 0 1 0
endloop
endfacet
endsolid quad
"""


def test_open_and_drop_ply_stl_and_mesh_json(qtbot, studio, small_scene, tmp_path):
    scene_file = small_scene()
    w = studio(scene_file)
    ply, stl = tmp_path / "quad.ply", tmp_path / "quad.stl"
    ply.write_text(PLY, encoding="ascii")
    stl.write_text(STL, encoding="ascii")
    mj = tmp_path / "sphere.json"
    save_mesh_json(mj, load_mesh({"primitive": "uv_sphere", "segments": 12, "rings": 6}))
    for path, triangles in ((ply, 2), (stl, 2), (mj, None)):
        _drop(w, path)
        assert w.doc.scene.objects[0].mesh.path.endswith(path.name), w.last_error
        # A mesh opens into the scene as an untitled document named after it (Save never
        # overwrites the scene file that was open before).
        assert w.doc.model.path is None and w.document_name() == path.name
        assert path.name in w.windowTitle()
        mesh = _object_mesh(w)
        if triangles:
            assert mesh.triangle_count == triangles
    assert _object_mesh(w).content_hash == read_mesh_json(mj).content_hash
    # A mesh JSON whose "format" key is not first is still a mesh; a scene JSON is a scene.
    data = json.loads(mj.read_text(encoding="utf-8"))
    late = tmp_path / "late.json"
    late.write_text(json.dumps({k: data[k] for k in reversed(list(data))}), encoding="utf-8")
    assert w.load_path(late)
    wait_opened(qtbot, w)
    assert w.doc.scene.objects[0].mesh.path.endswith("late.json")
    assert w.load_path(scene_file)
    wait_opened(qtbot, w)
    assert w.doc.model.path == scene_file
    assert w.doc.scene.objects[0].mesh.model_dump(mode="json")["primitive"] == "uv_sphere"


def test_inspector_shows_every_key_of_mesh_inspect_json(qtbot, studio, small_scene, tmp_path,
                                                         capsys):
    from crystal_studio.cli import main

    w = studio(small_scene())
    dock = _wait_inspector(qtbot, w)
    shown = dock.shown_keys()
    assert shown["has_normals"] == "primitive (analytic)"
    assert shown["tangent_mode"] == "mikktspace"
    mj = tmp_path / "teapot.json"
    save_mesh_json(mj, load_mesh({"primitive": "teapot", "level": 3}))
    assert main(["mesh", "inspect", str(mj), "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert w.load_path(mj)
    wait_opened(qtbot, w)
    dock = _wait_inspector(qtbot, w)
    shown = dock.shown_keys()
    assert set(cli) <= set(shown), set(cli) - set(shown)
    assert {k: v for k, v in dock.stats.items() if k != "source"} == {
        k: v for k, v in cli.items() if k != "source"}
    assert shown["has_normals"] == "file"
    for key in ("boundary_edges", "non_manifold_edges", "inconsistent_edges", "uv_seam_edges",
                "duplicate_vertices", "handedness_flips", "tangent_fallback_count",
                "tangent_split_vertices"):
        assert shown[key] == str(cli[key])
    assert shown["watertight"] == ("yes" if cli["watertight"] else "no")
    groups = [dock.tree.topLevelItem(k).text(0) for k in range(dock.tree.topLevelItemCount())]
    assert groups[:3] == ["Mesh", "Topology", "Tangents"]
    # The tangent mode changes: the figures follow.
    w.doc.set("objects[0].tangents", "seed")
    w.doc.set("objects[0].mesh", {"primitive": "torus"})
    qtbot.waitUntil(lambda: dock.shown_keys().get("tangent_mode") == "seed", timeout=30000)
    assert dock.shown_keys()["tangent_split_vertices"] == "0"


def _count(img, rgb, tol=40):
    a = qimage_array(img).astype(int)
    return int(np.count_nonzero(np.abs(a - np.array(rgb)).max(axis=2) < tol))


def test_uv_view_draws_wire_seams_and_flips(qtbot, studio, small_scene, tmp_path):
    w = studio(small_scene())
    dock = _wait_inspector(qtbot, w)
    uv = dock.uv
    assert uv.layout_data is not None and uv.layout_data.seam_count == dock.stats["uv_seam_edges"]
    img = uv.render_image(400, 400)
    bg = _count(img, (0x1e, 0x1f, 0x23), tol=3)
    assert bg < 400 * 400 * 0.8  # the layout covers a good part of the view
    seam = _count(img, (0xff, 0xd6, 0x0a))
    assert seam > 300  # the sphere's seam is a yellow line down the image
    dock.layer_boxes["seams"].setChecked(False)
    assert _count(uv.render_image(400, 400), (0xff, 0xd6, 0x0a)) < seam / 20
    # A mirrored triangle (the second quad half's UVs flipped) is tinted magenta.
    obj = tmp_path / "mirror.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 2 0 0\n"
                   "vt 0 0\nvt 1 0\nvt 1 1\nvt 0.9 0.1\n"
                   "f 1/1 2/2 3/3\nf 2/2 4/4 3/3\n", encoding="utf-8")
    assert w.load_path(obj)
    wait_opened(qtbot, w)
    qtbot.waitUntil(lambda: dock.result is not None and dock.result.get("key") == dock._key
                    and dock.stats.get("handedness_flips") == 1, timeout=30000)
    assert uv.layout_data.flip_count == 1
    assert _count(uv.render_image(300, 300), (136, 38, 118), tol=30) > 200
    # The preview computes its arrays in a worker thread: wait for the new mesh's.
    qtbot.waitUntil(lambda: len(w.preview.drawn_flips.get(0, ())) == 1, timeout=20000)


def test_uv_view_background_is_the_normal_map(qtbot, studio, small_scene, tmp_path):
    from PIL import Image

    w = studio(small_scene())
    nm = tmp_path / "red.png"
    Image.new("RGB", (16, 16), (250, 10, 10)).save(nm)
    w.doc.set("objects[0].material.normal_map", str(nm))
    dock = w.inspector_dock
    qtbot.waitUntil(lambda: dock.result is not None and dock.result.get("key") == dock._key
                    and dock.uv.background is not None, timeout=30000)
    dock.layer_boxes["wire"].setChecked(False)
    dock.layer_boxes["fill"].setChecked(False)
    assert _count(dock.uv.render_image(200, 200), (215, 12, 14), tol=30) > 20000


def test_primitive_parameters_edit_the_mesh(qtbot, studio, small_scene):
    from PySide6.QtWidgets import QCheckBox, QComboBox, QDoubleSpinBox, QSpinBox

    w = studio(small_scene())
    dock = w.object_dock
    source = dock.findChild(QComboBox, "meshSource")
    for name in ("torus", "cylinder", "teapot", "lathe", "bottle"):
        assert source.findData(name) >= 0
    w.doc.set("objects[0].mesh", {"primitive": "torus"})
    assert isinstance(dock.params["ratio"].editor, QDoubleSpinBox)
    assert isinstance(dock.params["segments"].editor, QSpinBox)
    before = _object_mesh(w)
    dock.params["ratio"].editor.setValue(0.25)
    assert w.doc.scene.objects[0].mesh.params["ratio"] == pytest.approx(0.25)
    after = _object_mesh(w)
    assert after.content_hash != before.content_hash
    r = np.linalg.norm(after.positions[:, [0, 2]], axis=1)
    assert r.min() == pytest.approx(0.6, abs=1e-3)  # outer radius 1, tube 0.25·0.8
    assert dock.params["ratio"].editor.maximum() < 1.0  # the open bound stays open
    dock.params["segments"].editor.setValue(12)
    assert _object_mesh(w).vertex_count < after.vertex_count

    w.doc.set("objects[0].mesh", {"primitive": "cylinder", "segments": 16})
    caps = dock.params["caps"].editor
    assert isinstance(caps, QCheckBox) and caps.isChecked()
    n = _object_mesh(w).triangle_count
    caps.setChecked(False)
    assert _object_mesh(w).triangle_count < n

    w.doc.set("objects[0].mesh", {"primitive": "lathe", "segments": 16})
    prof = dock.params["profile"].editor
    assert prof.findData("bottle") >= 0 and prof.currentData() == "bottle"
    crease = dock.params["crease_deg"].editor
    assert crease.suffix() == " °"
    crease.setValue(5.0)
    assert w.doc.scene.objects[0].mesh.params["crease_deg"] == 5.0
    w.doc.undo_stack.undo()
    assert crease.value() == 30.0  # the widget follows the document


def test_unbounded_slider_grows_past_the_value(qtbot, studio, small_scene):
    from ui.fields import SLIDER_STEPS, FloatEditor

    w = studio(small_scene())
    w.lights_dock.add_light("point")
    k = len(w.doc.scene.lights) - 1
    w.doc.set(f"lights[{k}].intensity", 7.0)
    ed = next(e for e in w.lights_dock.findChildren(FloatEditor)
              if e.path == f"lights[{k}].intensity")
    assert ed.slider_range[1] >= 7.0
    assert 0 < ed.slider.value() < SLIDER_STEPS
    assert ed.slider.value() == ed._to_slider(7.0)
    # Released at the end of the range, the range widens.
    hi = ed.slider_range[1]
    ed.slider.setSliderDown(True)
    ed.slider.setValue(SLIDER_STEPS)
    ed.slider.setSliderDown(False)
    assert ed.slider_range[1] > hi
    assert ed.slider.value() < SLIDER_STEPS
    # A bounded field never grows past its bound.
    spec = next(e for e in w.material_dock.form.editors if e.path.endswith(".specular"))
    spec.slider.setSliderDown(True)
    spec.slider.setValue(SLIDER_STEPS)
    spec.slider.setSliderDown(False)
    assert spec.slider_range == (0.0, 1.0)
