"""The Shading dock: one group per feature with its switch and every parameter, from the
model's field metadata; the Material dock links there; optional sub-models and files."""

from __future__ import annotations

import pytest
from pydantic import Field

from crystal_studio.scene import (
    AmbientLight,
    Antialiasing,
    Background,
    BackgroundImage,
    Camera,
    DirectionalLight,
    Gradient,
    Image,
    Material,
    PointLight,
    Scene,
    SceneObject,
    Shading,
    ShadowMap,
    TextureMap,
    Transform,
    field_info,
)
from crystal_studio.scene.base import Integer, SceneModel, fld
from crystal_studio.scene.material import Crystal, SolidFacets
from crystal_studio.scene.model import Environment
from crystal_studio.scene.noise import NoiseMaterial
from crystal_studio.textures import VoronoiMap

MODELS = (Scene, Image, Background, Gradient, BackgroundImage, Camera, Environment, Shading,
          Antialiasing, ShadowMap, SceneObject, Transform, Material, TextureMap, VoronoiMap,
          Crystal, SolidFacets, NoiseMaterial, DirectionalLight, PointLight, AmbientLight)


def test_every_feature_tag_names_a_shading_switch():
    from ui.docks.shading import feature_names

    switches = set(feature_names())
    assert {"crystal", "solid_facets", "shadows", "normal_mapping", "toon", "noise"} <= switches
    tags = {(m.__name__, fi["name"]): fi["feature"] for m in MODELS for fi in field_info(m)
            if fi.get("feature")}
    assert tags, "no field is tagged with a feature"
    assert set(tags.values()) <= switches, tags


def test_a_new_tagged_field_is_found_without_ui_code():
    from ui.docks.shading import feature_params

    class Bands(SceneModel):
        count: Integer = fld(3, "Number of toon bands.", ge=1, feature="toon")
        other: Integer = fld(1, "Not a parameter of any feature.")

    class Holder(SceneModel):
        bands: Bands = Field(default_factory=Bands)
        objects: list[SceneObject] = Field(default_factory=lambda: [SceneObject(),
                                                                    SceneObject(name="b")])

    got = feature_params(Holder(), 1)
    assert [(p.path, p.owner) for p in got["toon"]] == [("bands.count", "")]
    assert [p.path for p in got["crystal"]] == ["objects[1].material.crystal"]
    assert got["crystal"][0].owner == "Object “b”" and got["crystal"][0].is_group


def _paths(group) -> set[str]:
    return {e.path for e in group.editors}


def test_each_feature_group_has_its_switch_and_every_parameter(qtbot, studio, small_scene):
    w = studio(small_scene())
    dock = w.shading_dock
    scene = w.doc.scene
    assert set(dock.groups) == {fi["name"] for fi in field_info(Shading)
                                if fi["type"] == "bool"}
    m = "objects[0].material"
    crystal = _paths(dock.groups["crystal"])
    assert {f"{m}.crystal.{n}" for n in Crystal.model_fields} <= crystal
    # the environment crystals reflect is the Lights & Environment dock's: named here
    assert not any(p.startswith("environment") for p in crystal)
    assert [p.path for p in dock.groups["crystal"].of_lights] == ["environment"]
    assert dock.groups["crystal"].lights_summary.text() == (
        "Environment — set in the Lights & Environment dock")
    assert {f"{m}.facets.{n}" for n in SolidFacets.model_fields} == _paths(
        dock.groups["solid_facets"])
    assert {f"{m}.noise.{n}" for n in NoiseMaterial.model_fields} == _paths(dock.groups["noise"])
    # The material's own map fields are the Material dock's: named here, with a link.
    assert _paths(dock.groups["normal_mapping"]) == {"objects[0].tangents"}
    assert [p.path for p in dock.groups["normal_mapping"].elsewhere] == [
        f"{m}.normal_map", f"{m}.normal_strength", f"{m}.normal_map_convention"]
    assert _paths(dock.groups["texture_mapping"]) == set()
    assert [p.path for p in dock.groups["texture_mapping"].elsewhere] == [f"{m}.texture"]
    assert [p.path for p in dock.groups["specular_mapping"].elsewhere] == [f"{m}.specular_map"]
    material = {e.path for e in w.material_dock.form.all_editors()}
    assert {f"{m}.texture", f"{m}.normal_map", f"{m}.specular_map",
            f"{m}.normal_strength", f"{m}.normal_map_convention"} <= material
    casters = {f"lights[{k}].shadows" for k, light in enumerate(scene.lights)
               if light.kind != "ambient"}
    shadow_map = {f"shading.shadow_map.{n}" for n in ShadowMap.model_fields}
    # each light's switch is the Lights dock's: the group says which lights cast shadows
    assert _paths(dock.groups["shadows"]) == shadow_map
    assert casters and {p.path for p in dock.groups["shadows"].of_lights} == casters
    assert dock.groups["shadows"].lights_summary.text().endswith(
        "— set in the Lights & Environment dock")
    aa = {e.path for e in dock.other_groups["antialiasing"].all_editors()}
    assert aa == {f"shading.antialiasing.{n}" for n in Antialiasing.model_fields}

    # A parameter edited in its group changes the model (one undo step); the widget follows.
    ior = next(e for e in dock.groups["crystal"].editors if e.path == f"{m}.crystal.ior")
    before = scene.objects[0].material.crystal.ior
    gen = w.worker.generation
    ior.spin.setValue(2.2)
    assert w.doc.scene.objects[0].material.crystal.ior == 2.2
    qtbot.waitUntil(lambda: w.worker.generation > gen, timeout=5000)  # re-rendered
    w.undo_action.trigger()
    assert w.doc.scene.objects[0].material.crystal.ior == before
    assert ior.spin.value() == pytest.approx(before)

    # Switched off, a feature's parameters are greyed out but stay; the text stays readable.
    g = dock.groups["crystal"]
    g.setChecked(False)
    assert w.doc.scene.shading.crystal is False
    assert not ior.isEnabled() and ior.isVisible() and g.description.isEnabled()
    w.doc.undo_stack.undo()
    assert g.isChecked() and ior.isEnabled()


def test_per_material_parameters_follow_the_selected_object(qtbot, studio, small_scene):
    w = studio(small_scene())
    objs = w.doc.get("objects")
    second = {**objs[0], "name": "second",
              "material": {**objs[0]["material"], "crystal": {"enabled": True, "ior": 2.4}}}
    w.doc.set("objects", [objs[0], second])
    w.selection.set(1)
    dock = w.shading_dock
    crystal = dock.groups["crystal"]
    assert "objects[1].material.crystal.ior" in _paths(crystal)
    assert not any(p.startswith("objects[0]") for p in _paths(crystal))
    ior = next(e for e in crystal.editors if e.path.endswith("crystal.ior"))
    assert ior.spin.value() == pytest.approx(2.4)
    ior.spin.setValue(1.3)
    assert w.doc.scene.objects[1].material.crystal.ior == 1.3
    assert w.doc.scene.objects[0].material.crystal.ior != 1.3
    # a light added shows up in the shadows group's summary
    w.lights_dock.add_light("point")
    k = len(w.doc.scene.lights) - 1
    shadows = w.shading_dock.groups["shadows"]
    assert f"lights[{k}].shadows" in {p.path for p in shadows.of_lights}
    assert f"Light {k} (point)" not in shadows.lights_summary.text()  # off by default
    w.doc.set(f"lights[{k}].shadows", True)
    assert f"Light {k} (point)" in w.shading_dock.groups["shadows"].lights_summary.text()
    w.doc.set(f"lights[{k}].shadows", False)
    assert f"Light {k} (point)" not in w.shading_dock.groups["shadows"].lights_summary.text()


def test_material_dock_leaves_feature_forms_to_the_shading_dock(qtbot, studio, small_scene):
    w = studio(small_scene())
    paths = {e.path for e in w.material_dock.form.all_editors()}
    assert not any(".crystal." in p or ".facets." in p for p in paths)
    assert {"objects[0].material.base_color", "objects[0].material.normal_map"} <= paths
    from PySide6.QtWidgets import QLabel

    link = w.material_dock.findChild(QLabel, "featureLinks")
    assert link is not None and 'href="crystal"' in link.text()
    link.linkActivated.emit("solid_facets")
    group = w.shading_dock.groups["solid_facets"]
    qtbot.waitUntil(lambda: group.visibleRegion().isEmpty() is False, timeout=3000)


def test_background_image_and_its_file_are_editable(qtbot, studio, small_scene, tmp_path):
    from PIL import Image as PILImage

    from ui.fields import FileEditor, OptionalModelEditor

    w = studio(small_scene())
    png = tmp_path / "bg.png"
    PILImage.new("RGB", (8, 8), (200, 50, 50)).save(png)
    bg = next(e for e in w.camera_dock.findChildren(OptionalModelEditor)
              if e.path == "image.background.image")
    assert bg.form.isHidden() and bg.set_button.isVisibleTo(bg)
    bg.commit({"path": str(png)})
    w.doc.set("image.background.mode", "image")  # the dock rebuilds: its new editor
    bg = next(e for e in w.camera_dock.findChildren(OptionalModelEditor)
              if e.path == "image.background.image" and not e.retired)
    assert w.doc.scene.image.background.image.path == str(png)
    assert not bg.form.isHidden()
    fit = next(e for e in bg.form.editors if e.path.endswith(".fit"))
    fit.combo.setCurrentIndex(fit.combo.findData("tile"))
    assert w.doc.scene.image.background.image.fit == "tile"
    # a file reference (path, backup URL, checksum): the file's name, Browse
    name = next(e for e in bg.form.findChildren(FileEditor)
                if e.path == "image.background.image.path")
    assert name.name.text() == "bg.png"
    other = tmp_path / "studio.png"
    PILImage.new("RGB", (8, 4), (20, 20, 90)).save(other)
    name.commit(str(other))  # what Browse does
    assert w.doc.scene.image.background.image.path == str(other)
    assert name.name.text() == "studio.png"
    w.doc.set("image.background.mode", "gradient")
    bg.remove.click()
    assert w.doc.scene.image.background.image is None
