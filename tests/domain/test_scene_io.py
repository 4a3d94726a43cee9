"""Scene JSON IO: loading, error messages, unknown keys, saving, migration, schema."""

from __future__ import annotations

import copy
import json
import os
import warnings
from pathlib import Path

import pytest

from crystal_studio.errors import SceneError, SceneWarning
from crystal_studio.scene import (
    CURRENT_SCHEMA_VERSION,
    MIGRATIONS,
    Scene,
    load_scene,
    migrate,
    save_scene,
    scene_json_schema,
    scene_to_dict,
)

from .scenes import DESIGN_SCENE


def design_scene(mesh=None) -> dict:
    data = copy.deepcopy(DESIGN_SCENE)
    if mesh is not None:
        data["objects"][0]["mesh"] = mesh
    return data


def write(tmp_path: Path, data, name="scene.json") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data), encoding="utf-8")
    return path


# --- loading --------------------------------------------------------------------------------


def test_load_from_file_keeps_its_folder(tmp_path):
    path = write(tmp_path, DESIGN_SCENE)
    scene = load_scene(path)
    assert scene.base_dir == tmp_path.resolve()
    assert scene.source == str(path)
    assert load_scene(str(path)) == scene


def test_load_from_dict_does_not_touch_the_dict():
    data = design_scene()
    data["objects"][0]["colour"] = "red"
    before = json.dumps(data)
    with pytest.warns(SceneWarning):
        scene = load_scene(data, name_hint="my-preset")
    assert json.dumps(data) == before
    assert scene.source == "my-preset" and scene.base_dir is None


def test_round_trip_load_save_load(tmp_path):
    data = design_scene({"primitive": "icosphere", "subdivisions": 3})
    data["objects"].append(
        {
            "mesh": {"path": "head.obj"},
            "transform": {"scale": [1, 2, 3]},
            "material": {"texture": {"path": "t.png", "rotation_deg": 45}},
        }
    )
    data["lights"].append({"kind": "point", "position": [1, 2, 3], "falloff": "none"})
    data["image"]["background"] = {"gradient": {"top": [1, 1, 1], "bottom": [0, 0, 0]}}
    first = load_scene(data)
    out = save_scene(first, tmp_path / "out.json")
    text = out.read_text(encoding="utf-8")
    assert text.startswith('{\n  "schema_version": 1,')
    second = load_scene(out)
    assert second == first
    assert second.content_hash() == first.content_hash()
    save_scene(second, tmp_path / "again.json")
    assert (tmp_path / "again.json").read_text(encoding="utf-8") == text


def test_failed_save_leaves_the_old_file_intact(tmp_path, monkeypatch):
    path = write(tmp_path, '{"old": true}')

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(SceneError, match="cannot save: No space left on device"):
        save_scene(Scene(), path)
    assert path.read_text(encoding="utf-8") == '{"old": true}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.json"]  # no temp file left


# --- bad input ------------------------------------------------------------------------------


def _with(path: str, value):
    """The design scene with the value at a dotted path replaced."""
    data = design_scene()
    node = data
    parts = [int(p) if p.isdigit() else p for p in path.split(".")]
    for part in parts[:-1]:
        node = node[part]
    node[parts[-1]] = value
    return data


BAD = [
    # (data, location, text in the message)
    (_with("camera.fov_y_deg", "wide"), "camera.fov_y_deg", "expected a number, found 'wide'"),
    (_with("camera.fov_y_deg", 200), "camera.fov_y_deg", "expected a number ≤ 179, found 200"),
    (_with("lights.1.intensity", -1), "lights[1].intensity", "expected a number ≥ 0, found -1"),
    (
        _with("objects.0.transform.rotate_deg", [0, 90]),
        "objects[0].transform.rotate_deg",
        "expected a list of 3 numbers, found [0, 90]",
    ),
    (
        _with("lights.0.kind", "spot"),
        "lights[0]",
        "expected kind one of 'directional', 'point', 'ambient', found 'spot'",
    ),
    (
        _with("shading.antialiasing.filter", "lanczos"),
        "shading.antialiasing.filter",
        "expected one of 'box', 'tent', 'gaussian', found 'lanczos'",
    ),
    (
        _with("objects.0.mesh", {}),
        "objects[0].mesh",
        "expected exactly one of 'primitive' or 'path'",
    ),
    (
        _with("objects.0.mesh", {"primitive": "cube", "path": "a.obj"}),
        "objects[0].mesh",
        "not both",
    ),
    (
        _with("objects.0.mesh", {"primitive": "dodecahedron"}),
        "objects[0].mesh.primitive",
        "expected one of 'uv_sphere', 'icosphere', 'plane', 'cube', 'torus', 'cylinder', "
        "'lathe', 'bottle', 'teapot', found 'dodecahedron'",
    ),
    (_with("camera.far", 0.05), "camera.far", "expected far > near (0.1), found 0.05"),
    (
        _with("camera.position", [0, float("nan"), 4]),
        "camera.position[1]",
        "expected a finite number, found nan",
    ),
    (
        _with("lights.0.direction", [0, 0, 0]),
        "lights[0].direction",
        "expected a non-zero direction",
    ),
    (_with("objects.0.transform.scale", 0), "objects[0].transform.scale", "expected a number > 0"),
    (_with("objects.0.material.shininess", True), "objects[0].material.shininess", "found True"),
    (_with("image.width", 800.5), "image.width", "expected an integer, found 800.5"),
    (_with("objects.0.visible", "yes"), "objects[0].visible", "expected true or false"),
    (_with("objects.0.material.texture", 3), "objects[0].material.texture", "a path string"),
    (_with("objects", {}), "objects", "expected a list, found {}"),
    (_with("camera", [0, 0, 4]), "camera", "expected an object"),
    (_with("objects.0.mesh", {"path": ""}), "objects[0].mesh.path", "expected a non-empty string"),
    (
        {"lights": [{"kind": "point", "position": [0, 0, 1], "intensity": None}]},
        "lights[0].intensity",
        "expected a number, found None",
    ),
    (
        {"image": {"background": {"mode": "image"}}},
        "image.background.image",
        "when mode is 'image'",
    ),
    ({"schema_version": 7}, "schema_version", "schema_version 7 is newer than this Crystal Studio"),
    ({"schema_version": "1"}, "schema_version", "expected an integer, found '1'"),
]


@pytest.mark.parametrize(("data", "location", "text"), BAD, ids=[b[1] for b in BAD])
def test_bad_input_gives_one_error_with_path_expected_and_found(tmp_path, data, location, text):
    path = write(tmp_path, json.dumps(data))  # NaN is written as NaN, as json does
    with pytest.raises(SceneError) as info:
        load_scene(path)
    err = info.value
    assert err.location == location
    assert text in err.message
    assert str(err).startswith(f"{path}: {location}: ")
    assert "\n" not in str(err)


def test_several_errors_report_the_first_and_count_the_rest():
    data = _with("camera.fov_y_deg", 500)
    data["camera"]["near"] = -1
    data["image"]["height"] = 0
    with pytest.raises(SceneError) as info:
        load_scene(data)
    assert info.value.location == "image.height"
    assert info.value.message.endswith("(and 2 more)")


def test_found_is_truncated():
    with pytest.raises(SceneError) as info:
        load_scene({"objects": [{"mesh": {"path": "x" * 500, "primitive": "cube"}}]})
    found = info.value.message.split("found ", 1)[1]
    assert len(found) <= 60 and found.endswith("...")


def test_invalid_json_names_the_line(tmp_path):
    path = write(tmp_path, '{\n  "camera": {\n    "fov_y_deg": 40,,\n  }\n}\n')
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert info.value.location == 3
    assert info.value.message.startswith("invalid JSON: ")
    assert str(info.value).startswith(f"{path}: line 3: invalid JSON")


def test_missing_file(tmp_path):
    with pytest.raises(SceneError, match="cannot open"):
        load_scene(tmp_path / "nope.json")


def test_top_level_must_be_an_object(tmp_path):
    with pytest.raises(SceneError, match="expected a JSON object at the top level, found a list"):
        load_scene(write(tmp_path, "[1, 2, 3]"))


# --- unknown keys ---------------------------------------------------------------------------


def test_unknown_keys_warn_with_their_path_and_are_dropped(tmp_path):
    data = design_scene()
    data["colour_space"] = "srgb"
    data["lights"][0]["radius"] = 2
    data["objects"][0]["material"]["gloss"] = 1
    data["objects"][0]["material"]["texture"] = {"path": "t.png", "filter": "nearest"}
    path = write(tmp_path, data)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = load_scene(path)
    messages = sorted(str(w.message) for w in caught if issubclass(w.category, SceneWarning))
    assert messages == sorted(
        [
            f"{path}: colour_space: unknown key 'colour_space' ignored",
            f"{path}: lights[0].radius: unknown key 'radius' ignored",
            f"{path}: objects[0].material.gloss: unknown key 'gloss' ignored",
            f"{path}: objects[0].material.texture.filter: unknown key 'filter' ignored",
        ]
    )
    expected = design_scene()
    expected["objects"][0]["material"]["texture"] = "t.png"
    assert scene == load_scene(expected)
    assert "colour_space" not in scene_to_dict(scene)


def test_unknown_keys_beside_a_real_error_still_report_the_error():
    data = _with("camera.fov_y_deg", 500)
    data["camera"]["zoom"] = 2
    with pytest.warns(SceneWarning, match=r"camera\.zoom"), pytest.raises(SceneError) as info:
        load_scene(data)
    assert info.value.location == "camera.fov_y_deg"
    assert "more" not in info.value.message


# --- migration ------------------------------------------------------------------------------


def test_missing_schema_version_is_version_1_without_warning():
    data = design_scene()
    del data["schema_version"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = load_scene(data)
    assert scene.schema_version == CURRENT_SCHEMA_VERSION == 1


def test_migration_hook_upgrades_old_scenes(monkeypatch):
    def from_v0(data):
        data["camera"] = {"fov_y_deg": data.pop("fov")}
        return data

    monkeypatch.setitem(MIGRATIONS, 0, from_v0)
    source = {"schema_version": 0, "fov": 55}
    assert migrate(source) == {"schema_version": 1, "camera": {"fov_y_deg": 55}}
    assert source == {"schema_version": 0, "fov": 55}
    assert load_scene({"schema_version": 0, "fov": 55}).camera.fov_y_deg == 55


def test_old_version_without_migration_is_an_error():
    with pytest.raises(SceneError, match="schema_version 0 is not supported") as info:
        load_scene({"schema_version": 0})
    assert info.value.location == "schema_version"


@pytest.mark.parametrize("version", [1.0, True, None, [1]])
def test_non_integer_schema_version_is_an_error(version):
    with pytest.raises(SceneError, match="expected an integer") as info:
        migrate({"schema_version": version})
    assert info.value.location == "schema_version"


# --- schema ---------------------------------------------------------------------------------


def test_schema_is_json_and_has_the_contract_keys():
    schema = json.loads(json.dumps(scene_json_schema()))
    assert schema["$schema"].startswith("https://json-schema.org/")
    assert schema["title"] == "Crystal Studio scene"
    assert set(DESIGN_SCENE) <= set(schema["properties"])
    defs = schema["$defs"]
    for model, keys in [
        ("Camera", DESIGN_SCENE["camera"]),
        ("Image", DESIGN_SCENE["image"]),
        ("Material", DESIGN_SCENE["objects"][0]["material"]),
        ("SceneObject", DESIGN_SCENE["objects"][0]),
        ("Shading", DESIGN_SCENE["shading"]),
        ("DirectionalLight", DESIGN_SCENE["lights"][0]),
        ("AmbientLight", DESIGN_SCENE["lights"][1]),
    ]:
        assert set(keys) <= set(defs[model]["properties"]), model
    assert defs["Camera"]["properties"]["fov_y_deg"]["maximum"] == 179

    def refs(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if key == "$ref":
                    yield value
                else:
                    yield from refs(value)
        elif isinstance(node, list):
            for value in node:
                yield from refs(value)

    for ref in refs(schema):
        assert ref.startswith("#/$defs/") and ref.split("/")[-1] in defs
