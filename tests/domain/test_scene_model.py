"""The scene model: contract, defaults, forms, assignment, paths, hashing, field info."""

from __future__ import annotations

import copy
import warnings

import pytest

from crystal_studio.errors import SceneError
from crystal_studio.scene import (
    AmbientLight,
    Antialiasing,
    Background,
    BackgroundImage,
    Camera,
    DirectionalLight,
    FileMesh,
    Gradient,
    Image,
    Material,
    PointLight,
    PrimitiveMesh,
    Scene,
    SceneObject,
    Shading,
    TextureMap,
    Transform,
    field_info,
    load_scene,
    scene_to_dict,
    set_by_path,
)

from .scenes import DESIGN_SCENE

ALL_MODELS = [
    Scene,
    Image,
    Background,
    Gradient,
    BackgroundImage,
    Camera,
    DirectionalLight,
    PointLight,
    AmbientLight,
    SceneObject,
    PrimitiveMesh,
    FileMesh,
    Transform,
    Material,
    TextureMap,
    Shading,
    Antialiasing,
]


def design_scene(mesh=None) -> dict:
    data = copy.deepcopy(DESIGN_SCENE)
    if mesh is not None:
        data["objects"][0]["mesh"] = mesh
    return data


# --- the contract ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("mesh", "cls"),
    [({"primitive": "uv_sphere"}, PrimitiveMesh), ({"path": "head.obj"}, FileMesh)],
)
def test_design_scene_validates_with_either_mesh_form(mesh, cls):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no key of the contract is unknown
        scene = load_scene(design_scene(mesh))
    obj = scene.objects[0]
    assert isinstance(obj.mesh, cls)
    assert obj.name == "ball"
    assert scene.camera.fov_y_deg == 40
    assert scene.lights[0].shadows is True
    assert isinstance(scene.lights[1], AmbientLight)
    assert obj.material.base_color == (0.8, 0.8, 0.9)
    assert obj.material.texture.path == "diffuse.tga"
    assert obj.material.normal_map.path == "nm.tga"
    assert scene.shading.antialiasing.samples == 1


def test_scene_to_dict_keeps_every_contract_key():
    out = scene_to_dict(load_scene(design_scene()))

    def keys_present(expected, got, where=""):
        for key, value in expected.items():
            assert key in got, f"{where}{key} missing"
            if isinstance(value, dict):
                keys_present(value, got[key], f"{where}{key}.")
            elif isinstance(value, list) and value and isinstance(value[0], dict):
                for i, item in enumerate(value):
                    keys_present(item, got[key][i], f"{where}{key}[{i}].")

    keys_present(DESIGN_SCENE, out)
    assert out["objects"][0]["material"]["texture"] == "diffuse.tga"


def test_primitive_parameters_sit_beside_the_name():
    scene = load_scene({"objects": [{"mesh": {"primitive": "uv_sphere", "segments": 64}}]})
    mesh = scene.objects[0].mesh
    assert mesh.primitive == "uv_sphere"
    assert mesh.params == {"segments": 64}
    assert scene_to_dict(scene)["objects"][0]["mesh"] == {"primitive": "uv_sphere", "segments": 64}


# --- defaults -------------------------------------------------------------------------------


def test_defaults():
    scene = Scene()
    assert scene.schema_version == 1
    assert (scene.image.width, scene.image.height) == (800, 800)
    bg = scene.image.background
    assert bg.mode == "color" and bg.color == (0.02, 0.02, 0.03) and bg.image is None
    cam = scene.camera
    assert cam.position == (0, 0, 4) and cam.target == (0, 0, 0) and cam.up == (0, 1, 0)
    assert (cam.fov_y_deg, cam.near, cam.far) == (40, 0.1, 100)
    assert cam.projection == "perspective" and cam.ortho_height == 2.0
    assert [type(light) for light in scene.lights] == [DirectionalLight, AmbientLight]
    assert scene.lights[0].direction == (-1, -1, -1) and scene.lights[0].shadows is False
    assert scene.lights[1].intensity == 0.1
    assert scene.objects == []
    sh = scene.shading
    assert (sh.texture_mapping, sh.normal_mapping, sh.specular_mapping, sh.shadows) == (
        True,
        True,
        True,
        True,
    )
    assert (sh.toon, sh.xtoon, sh.backface_culling) == (False, False, False)
    assert (sh.antialiasing.samples, sh.antialiasing.filter, sh.antialiasing.seed) == (1, "tent", 0)


def test_object_and_material_defaults():
    obj = load_scene({"objects": [{"mesh": {"path": "a.obj"}}]}).objects[0]
    assert obj.name == "object" and obj.visible is True and obj.tangents == "auto"
    assert obj.transform.translate == (0, 0, 0) and obj.transform.scale == 1
    # No material: the file's own; a primitive (or a file without any) the default one.
    assert obj.material is None and obj.materials == {}
    m = Material()
    assert m.base_color == (0.8, 0.8, 0.8)
    assert (m.ambient, m.diffuse, m.specular, m.shininess) == (1.0, 0.8, 0.5, 32)
    assert m.texture is m.normal_map is m.specular_map is None
    assert m.normal_strength == 1 and m.normal_map_convention == "opengl"
    point = PointLight()
    assert point.falloff == "inverse_square" and point.shadows is False


@pytest.mark.parametrize(
    ("background", "mode"),
    [
        ({}, "color"),
        ({"color": [1, 0, 0]}, "color"),
        ({"gradient": {"top": [1, 1, 1], "bottom": [0, 0, 0]}}, "gradient"),
        ({"image": {"path": "sky.png"}, "gradient": {}}, "image"),
        ({"mode": "color", "image": {"path": "sky.png"}}, "color"),
    ],
)
def test_background_mode_is_inferred_when_absent(background, mode):
    scene = load_scene({"image": {"background": background}})
    assert scene.image.background.mode == mode


def test_background_image_fit_default():
    bg = load_scene({"image": {"background": {"image": {"path": "sky.png"}}}}).image.background
    assert bg.image.fit == "fill"


# --- forms ----------------------------------------------------------------------------------


def test_texture_string_is_held_as_a_map_and_written_back_as_string():
    scene = load_scene({"objects": [{"material": {"texture": "wood.png"}}]})
    tex = scene.objects[0].material.texture
    assert isinstance(tex, TextureMap)
    assert (tex.scale, tex.offset, tex.rotation_deg, tex.wrap) == ((1, 1), (0, 0), 0, "repeat")
    assert scene_to_dict(scene)["objects"][0]["material"]["texture"] == "wood.png"


def test_texture_object_with_settings_is_written_as_object():
    given = {"path": "wood.png", "scale": [4, 2], "wrap": "clamp"}
    scene = load_scene({"objects": [{"material": {"normal_map": given}}]})
    out = scene_to_dict(scene)["objects"][0]["material"]["normal_map"]
    assert out["path"] == "wood.png" and out["scale"] == [4, 2] and out["wrap"] == "clamp"
    # An object form with only default settings becomes the plain string.
    plain = load_scene(
        {"objects": [{"material": {"normal_map": {"path": "a.png", "wrap": "repeat"}}}]}
    )
    assert scene_to_dict(plain)["objects"][0]["material"]["normal_map"] == "a.png"


@pytest.mark.parametrize(("scale", "xyz"), [(2, (2, 2, 2)), ([1, 2, 3], (1, 2, 3))])
def test_scale_is_a_number_or_three(scale, xyz):
    obj = load_scene({"objects": [{"transform": {"scale": scale}}]}).objects[0]
    assert obj.transform.scale_xyz == xyz
    assert (
        scene_to_dict(load_scene({"objects": [{"transform": {"scale": scale}}]}))["objects"][0][
            "transform"
        ]["scale"]
        == scale
    )


# --- immutability ---------------------------------------------------------------------------


@pytest.mark.parametrize("edit", [
    lambda s: setattr(s.camera, "fov_y_deg", 30),
    lambda s: setattr(s, "objects", []),
    lambda s: setattr(s.lights[0], "direction", [0, -1, 0]),
    lambda s: setattr(s.lights[0], "colour", (1, 0, 0)),
])
def test_scene_models_are_immutable_and_say_how_to_change_them(edit):
    scene = Scene()
    before = scene.model_dump()
    with pytest.raises(SceneError, match="immutable; expected set_by_path"):
        edit(scene)
    assert scene.model_dump() == before


def test_a_change_is_a_new_validated_scene_and_the_old_one_stays():
    scene = Scene()
    new = set_by_path(scene, "camera.fov_y_deg", 30)
    assert new.camera.fov_y_deg == 30 and scene.camera.fov_y_deg == 40
    with pytest.raises(SceneError, match=r"fov_y_deg: expected a number ≤ 179, found 500"):
        set_by_path(scene, "camera.fov_y_deg", 500)
    with pytest.raises(SceneError, match=r"far: expected far > near"):
        set_by_path(scene, "camera.near", 500)
    new = set_by_path(scene, "objects", [{"mesh": {"path": "head.obj"},
                                          "material": {"texture": "a.png"}}])
    assert isinstance(new.objects[0].mesh, FileMesh)
    new = set_by_path(new, "objects[0].material.normal_map", "nm.png")
    assert new.objects[0].material.normal_map.path == "nm.png"
    with pytest.raises(SceneError, match="expected a list of 3 numbers"):
        set_by_path(scene, "camera.position", (1, 2))


# --- set_by_path ----------------------------------------------------------------------------


def test_set_by_path_returns_a_new_validated_scene():
    scene = load_scene(design_scene(), base_dir="/tmp/scenes")
    new = set_by_path(scene, "objects[0].material.shininess", 64)
    assert new.objects[0].material.shininess == 64
    assert scene.objects[0].material.shininess == 32
    assert new.base_dir == scene.base_dir
    assert set_by_path(scene, "camera.position[2]", 7).camera.position == (0, 0, 7)
    assert set_by_path(scene, "lights[1].intensity", 0.5).lights[1].intensity == 0.5
    tex = set_by_path(scene, "objects[0].material.texture.scale", [3, 3]).objects[0].material
    assert tex.texture.scale == (3, 3) and tex.texture.path == "diffuse.tga"
    light = set_by_path(scene, "lights[0]", PointLight(position=(1, 2, 3))).lights[0]
    assert isinstance(light, PointLight) and light.position == (1, 2, 3)


@pytest.mark.parametrize(
    ("path", "value", "location", "text"),
    [
        ("objects[0].material.shininess", 0, "objects[0].material.shininess", "≥ 1"),
        ("objects[0].material.shinyness", 1, "objects[0].material.shinyness", "unknown key"),
        ("objects[3].name", "x", "objects[3]", "index out of range"),
        ("camera.fov.deg", 1, "camera.fov", "unknown key 'fov'"),
        ("camera.near[0]", 1, "camera.near", "cannot index a number"),
        ("camera..near", 1, "camera..near", "invalid path"),
        ("", 1, None, "invalid path"),
    ],
)
def test_set_by_path_errors(path, value, location, text):
    scene = load_scene(design_scene())
    with pytest.raises(SceneError) as info:
        set_by_path(scene, path, value)
    assert info.value.location == location
    assert text in info.value.message


# --- equality and hashing -------------------------------------------------------------------


def test_equality_and_hash_follow_content_not_origin():
    a = load_scene(design_scene(), base_dir="/a")
    b = load_scene(design_scene(), base_dir="/b")
    assert a == b and a.content_hash() == b.content_hash()
    assert len(a.content_hash()) == 40
    c = set_by_path(a, "objects[0].material.shininess", 33)
    assert c != a and c.content_hash() != a.content_hash()


# --- field info -----------------------------------------------------------------------------


def _info(model, name):
    return next(f for f in field_info(model) if f["name"] == name)


def test_field_info_lists_ranges_units_and_choices():
    fov = _info(Camera, "fov_y_deg")
    assert (fov["ge"], fov["le"], fov["unit"], fov["default"]) == (1, 179, "deg", 40.0)
    assert fov["type"] == "float" and fov["description"]
    assert _info(Camera, "near")["gt"] == 0
    samples = _info(Antialiasing, "samples")
    assert (samples["ge"], samples["le"], samples["type"]) == (1, 256, "int")
    assert _info(Antialiasing, "filter")["choices"] == ("box", "tent", "gaussian")
    assert _info(Material, "base_color")["widget"] == "color"
    assert _info(Material, "normal_strength")["ge"] == -2
    assert _info(Scene, "camera")["model"] is Camera
    assert _info(Image, "width")["le"] == 16384


@pytest.mark.parametrize("model", ALL_MODELS, ids=lambda m: m.__name__)
def test_every_field_has_a_description(model):
    for info in field_info(model):
        assert info["description"], f"{model.__name__}.{info['name']} has no description"
