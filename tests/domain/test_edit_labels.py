"""Undo labels read like the docks: field titles from the schema, values brief."""

from __future__ import annotations

import pytest

from crystal_studio.edit_labels import (
    edit_label,
    field_title,
    format_value,
    path_title,
    same_value,
)
from crystal_studio.presets import preset_path
from crystal_studio.scene import load_scene


@pytest.fixture(scope="module")
def one():
    """One object ("crystal"), as the default preset."""
    return load_scene(preset_path("crystal-sphere"))


@pytest.fixture(scope="module")
def two():
    """A teapot on a floor, two directional lights and an ambient one."""
    scene = load_scene(preset_path("teapot-shadows"))
    assert [o.name for o in scene.objects] == ["teapot", "floor"]
    return scene


def test_field_titles_are_the_row_labels():
    assert field_title("shininess") == "Shininess"
    assert field_title("fov_y_deg") == "FOV y"
    assert field_title("base_color") == "Base colour"
    assert field_title("ior") == "IOR"
    assert field_title("shadow_map") == "Shadow map"


@pytest.mark.parametrize(("path", "old", "new", "label"), [
    ("objects[0].material.shininess", 40.0, 35.0, "Shininess 40 → 35"),
    ("objects[0].material.base_color", [0.527, 0.0423, 0.0242], [1.0, 1.0, 1.0],
     "Base colour #c03a2b → #ffffff"),
    ("shading.shadows", True, False, "Shadows on → off"),
    ("shading.shadow_map.resolution", 2048, 2035, "Shadow map resolution 2048 → 2035"),
    ("objects[0].material.crystal.ior", 1.55, 2.2000000476837, "Crystal IOR 1.55 → 2.2"),
    ("objects[0].material.crystal.enabled", False, True, "Crystal off → on"),
    ("objects[0].material.specular", 0.35000000149, 0.5, "Specular 0.35 → 0.5"),
    ("camera.fov_y_deg", 40.0, 32.5, "Camera FOV y 40° → 32.5°"),
    ("objects[0].transform.rotate_deg[1]", 0.0, 90.0, "Rotate Y 0° → 90°"),
    ("objects[0].material.texture", None, "/some/folder/marble.png",
     "Texture none → marble.png"),
    ("objects[0].material.normal_map_convention", "opengl", "directx",
     "Normal map convention opengl → directx"),
    ("shading.antialiasing.samples", 4, 8, "Antialiasing samples 4 → 8"),
])
def test_one_field_edits(one, path, old, new, label):
    assert edit_label(one, path, old, new) == label


def test_lights_and_objects_are_named_as_the_docks_name_them(two):
    assert edit_label(two, "lights[0].direction", [0.3, -1.0, 0.5], [0.2, -1.0, 0.4]) == (
        "Light 0 direction (0.3, -1, 0.5) → (0.2, -1, 0.4)")
    assert edit_label(two, "lights[1].shadows", True, False) == "Light 1 shadows on → off"
    # with more than one object, the object's name says which
    assert edit_label(two, "objects[1].material.shininess", 8.0, 16.0) == (
        "“floor” shininess 8 → 16")
    assert path_title(two, "objects[0].material.crystal.ior") == "“teapot” crystal IOR"


def test_a_sub_model_set_whole_is_named_by_what_changed(one):
    # the first edit of an omitted material sets the whole material
    assert edit_label(one, "objects[0].material", {"shininess": 32.0, "diffuse": 0.8},
                      {"shininess": 50.0, "diffuse": 0.8}) == "Shininess 32 → 50"
    # a primitive's parameter is stored in the mesh spec
    assert edit_label(one, "objects[0].mesh", {"primitive": "uv_sphere", "segments": 32},
                      {"primitive": "uv_sphere", "segments": 48}) == "Mesh segments 32 → 48"
    # a file material's patch
    assert edit_label(one, "objects[0].materials", {}, {"Red": {"shininess": 100.0}}) == (
        "“Red” shininess set to 100")
    # a camera orbit moves several fields
    assert edit_label(one, "camera", {"position": [0, 0, 5], "target": [0, 0, 0], "fov": 1},
                      {"position": [0, 1, 5], "target": [0, 0.1, 0], "fov": 1}) == (
        "Camera: position, target")


def test_items_added_and_removed(two):
    lights = [{"kind": "directional"}, {"kind": "ambient"}]
    assert edit_label(two, "lights", lights, lights + [{"kind": "point"}]) == "Add point light"
    assert edit_label(two, "lights", lights, lights[1:]) == "Remove directional light"
    objs = [{"name": "teapot"}]
    assert edit_label(two, "objects", objs, objs + [{"name": "second"}]) == (
        "Add object “second”")


def test_values_are_brief():
    assert format_value(0.35000000149) == "0.35"
    assert format_value(40.0) == "40"
    assert format_value(2048) == "2048"
    assert format_value(123456.7) == "123457"
    assert format_value(1e-7) == "1e-07"
    assert format_value(None) == "none"
    assert format_value({"path": "maps/bumps.png", "scale": [2, 2]}) == "bumps.png"
    assert format_value({"voronoi": {"cells": 12}}) == "Voronoi"
    assert format_value([1.5, 0.2, 0.2], {"widget": "color"}) == "(1.5, 0.2, 0.2)"  # HDR


def test_a_long_or_odd_label_never_fails(one):
    label = edit_label(one, "objects[0].name", "a" * 10, "b" * 200)
    assert len(label) <= 90 and label.endswith("…")
    assert edit_label(one, "not a [path", 1, 2) == "Set not a [path"


def test_same_value():
    assert same_value((1.0, 2.0), [1, 2])
    assert same_value(0.1 + 0.2, 0.3)
    assert not same_value(True, 1)
    assert not same_value(None, 0)
    assert same_value({"a": [1, 2]}, {"a": (1.0, 2.0)})
