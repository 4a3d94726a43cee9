"""Applying part of a preset: material, lighting + environment, render settings, whole scene."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import crystal_studio as cs
from crystal_studio.errors import CrystalStudioError
from crystal_studio.preset_parts import (
    PARTS,
    apply_lighting,
    apply_material,
    apply_part,
    apply_render,
    apply_scene,
    material_entries,
    part_label,
    preset_material,
    swatch_scene,
)
from crystal_studio.presets import list_presets
from crystal_studio.resources.resolve import resolve
from crystal_studio.scene import io as scene_io

#: The user's own scene: a torus, a placed object,
#: their own camera and a single point light.
MINE = {
    "image": {"width": 320, "height": 180, "background": {"color": [0.3, 0.1, 0.1]}},
    "camera": {"position": [5, 1, 5], "target": [0, 0.5, 0], "fov_y_deg": 30},
    "lights": [{"kind": "point", "position": [1, 3, 1], "intensity": 2.0}],
    "objects": [
        {"name": "ring", "mesh": {"primitive": "torus", "ratio": 0.3},
         "transform": {"translate": [0, 0.5, 0], "rotate_deg": [10, 20, 30], "scale": 0.7},
         "material": {"base_color": [0.9, 0.1, 0.1], "shininess": 8},
         "materials": {"red": {"shininess": 80}},
         "tangents": "seed"},
        {"name": "floor", "mesh": {"primitive": "plane"}, "transform": {"scale": 3},
         "material": {"base_color": [0.5, 0.5, 0.5]}},
    ],
    "shading": {"noise": False, "crystal": False, "shadows": False,
                "antialiasing": {"samples": 1}},
}


def mine() -> cs.Scene:
    return cs.load_scene(json.loads(json.dumps(MINE)))


def test_material_part_keeps_the_mesh_transform_lights_and_camera():
    current, preset = mine(), cs.load_scene("marble-teapot")
    new = apply_material(current, preset)
    ring, old = new.objects[0], current.objects[0]
    assert ring.mesh == old.mesh and ring.transform == old.transform and ring.name == "ring"
    assert new.camera == current.camera and new.lights == current.lights
    assert new.image == current.image and new.environment == current.environment
    assert ring.material == preset.objects[0].material  # the marble, all of it
    assert ring.material.noise.enabled and ring.material.noise.pattern == "marble"
    assert ring.materials == {}  # the file-material patches would override it
    assert ring.tangents == "seed"  # no normal map: the object's own mode stays
    assert new.objects[1] == current.objects[1]  # only the chosen object
    assert new.shading.noise  # the marble needs the noise switch the user had off
    assert not new.shading.crystal and not new.shading.shadows  # nothing else switched
    assert new.source == current.source and new.base_dir == current.base_dir
    assert current.objects[0].material.base_color == (0.9, 0.1, 0.1)  # inputs unchanged


def test_material_part_on_all_or_chosen_objects_and_from_a_second_preset_object():
    current, grass = mine(), cs.load_scene("grass")
    boulder = grass.objects[1].material
    everything = apply_material(current, grass, targets="all", source_object=1)
    assert [o.material for o in everything.objects] == [boulder, boulder]
    floor_only = apply_part(current, grass, "material", targets=[1], source_object=1)
    assert floor_only.objects[0] == current.objects[0]
    assert floor_only.objects[1].material == boulder


def test_a_normal_mapped_material_brings_its_tangent_mode_and_switch():
    data = json.loads(json.dumps(MINE))
    data["shading"]["normal_mapping"] = False
    current, amethyst = cs.load_scene(data), cs.load_scene("amethyst-teapot")
    new = apply_material(current, amethyst)
    assert new.objects[0].material.normal_map.voronoi is not None
    assert new.objects[0].tangents == "mikktspace"  # the preset object's mode
    assert new.shading.normal_mapping and new.shading.crystal
    kept = apply_material(current, amethyst, enable_features=False)
    assert not kept.shading.normal_mapping and not kept.shading.crystal


def _texture(folder: Path, name: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    rgb = np.zeros((8, 8, 3), np.uint8)
    rgb[::2, ::2] = 255
    Image.fromarray(rgb).save(folder / name)
    return folder / name


def test_a_texture_path_of_a_preset_still_resolves_from_the_current_scene(tmp_path):
    tex = _texture(tmp_path / "presets" / "maps", "checker.png")
    env = _texture(tmp_path / "presets", "sky.png")
    preset_file = tmp_path / "presets" / "checkered.json"
    preset_file.write_text(json.dumps({
        "image": {"background": {"image": {"path": "sky.png", "fit": "fill"}}},
        "environment": {"image": "sky.png", "intensity": 1.5},
        "objects": [{"name": "ball", "mesh": {"primitive": "uv_sphere"},
                     "material": {"texture": {"path": "maps/checker.png", "scale": [4, 4]},
                                  "specular_map": "maps/checker.png"}}],
    }), encoding="utf-8")
    (tmp_path / "work").mkdir()
    mine_file = tmp_path / "work" / "mine.json"
    mine_file.write_text(json.dumps(MINE), encoding="utf-8")
    current, preset = cs.load_scene(mine_file), cs.load_scene(preset_file)
    # From the current scene's folder the preset's relative path finds nothing …
    with pytest.raises(CrystalStudioError):
        resolve("maps/checker.png", current.base_dir)

    new = apply_material(current, preset)
    m = new.objects[0].material
    assert new.base_dir == current.base_dir
    assert resolve(m.texture, new.base_dir) == tex.resolve()
    assert resolve(m.specular_map, new.base_dir) == tex.resolve()
    assert m.texture.scale == (4.0, 4.0)  # the map's other fields came along
    from crystal_studio.compile import compile_scene

    compile_scene(new)  # the renderer's own lookup finds every file

    lit = apply_lighting(current, preset)
    assert resolve(lit.environment.image, lit.base_dir) == env.resolve()
    assert resolve(lit.image.background.image, lit.base_dir) == env.resolve()
    assert lit.environment.intensity == 1.5 and lit.image.background.mode == "image"


def test_a_bundled_resource_path_stays_relative(tmp_path):
    # A path the preset finds in the bundled resources (not its folder) is found from any
    # scene: it is written back as it was.
    preset = scene_io.load_scene({"objects": [{"material": {"texture": "toon/metal.png"}}]},
                           base_dir=tmp_path)
    assert preset_material(preset)["texture"]["path"] == "toon/metal.png"


def test_lighting_part_takes_lights_environment_and_background_only():
    current, lamp = mine(), cs.load_scene("amethyst-teapot")
    new = apply_lighting(current, lamp)
    assert new.lights == lamp.lights
    assert new.environment == lamp.environment
    assert new.image.background == lamp.image.background
    assert (new.image.width, new.image.height) == (320, 180)
    assert new.objects == current.objects and new.camera == current.camera
    assert new.shading == current.shading  # no light of amethyst-teapot casts shadows
    shadowed = apply_lighting(current, cs.load_scene("teapot-lamp"))
    assert shadowed.shading.shadows  # its lamp casts shadows: the switch comes on
    assert shadowed.lights[0].kind == "point" and shadowed.lights[0].shadows


def test_render_part_takes_the_shading_block_and_not_the_size():
    current, toon = mine(), cs.load_scene("toon-teapot")
    new = apply_render(current, toon)
    assert new.shading == toon.shading
    assert new.shading.toon and new.shading.toon_style == toon.shading.toon_style
    assert new.image == current.image and new.objects == current.objects
    assert new.lights == current.lights and new.camera == current.camera
    xtoon = apply_render(current, cs.load_scene("xtoon-rim"))
    assert xtoon.shading.xtoon_style.texture == "backlit-rim"  # a bundled name stays a name


def test_whole_scene_part_is_the_preset():
    current, preset = mine(), cs.load_scene("marble-teapot")
    new = apply_scene(current, preset)
    assert new == preset and new is not preset
    assert new.source == "marble-teapot" and new.base_dir == preset.base_dir


@pytest.mark.parametrize("name", list_presets())
@pytest.mark.parametrize("part", PARTS)
def test_every_part_of_every_bundled_preset_applies(name, part):
    new = apply_part(mine(), cs.load_scene(name), part, targets="all")
    assert isinstance(new, cs.Scene)


def test_material_library_entries_and_swatches():
    grass = cs.load_scene("grass")
    assert [(e.index, e.name) for e in material_entries(grass)] == [(0, "lawn"), (1, "boulder")]
    swatch = swatch_scene(grass, 1, size=48)
    assert swatch.objects[0].material == grass.objects[1].material
    assert (swatch.image.width, swatch.image.height) == (48, 48)
    assert swatch.shading.noise
    frame = cs.render(swatch, samples=1)
    covered = frame.aovs["object_id"] >= 0
    assert 0.2 < covered.mean() < 0.9  # a sphere with background around it


def test_undo_labels():
    assert part_label("marble-teapot", "material", to="teapot") == \
        "Apply marble-teapot material to teapot"
    assert part_label("grass", "material", to="all objects", material_of="boulder") == \
        "Apply grass (boulder) material to all objects"
    assert part_label("teapot-lamp", "lighting") == "Apply teapot-lamp lighting + environment"
    assert part_label("toon-teapot", "render") == "Apply toon-teapot render settings"
    assert part_label("grass", "scene") == "Apply preset grass"


# --- bad input -------------------------------------------------------------------------------


def _error(fn, *args, **kwargs) -> CrystalStudioError:
    with pytest.raises(CrystalStudioError) as info:
        fn(*args, **kwargs)
    return info.value


def test_bad_input_names_the_preset_and_the_path():
    current, marble = mine(), cs.load_scene("marble-teapot")
    e = _error(apply_part, current, marble, "camera")
    assert "marble-teapot" in str(e) and "'camera'" in str(e) and "lighting" in str(e)
    e = _error(apply_material, current, marble, targets=5)
    assert e.source == "marble-teapot" and e.location == "objects[5]"
    assert "2 object" in str(e)
    e = _error(apply_material, current, marble, source_object=3)
    assert e.source == "marble-teapot" and e.location == "objects[3]"
    e = _error(apply_material, current, marble, targets="selected")
    assert "'all'" in str(e)
    e = _error(apply_material, cs.load_scene({"objects": []}), marble)
    assert e.location == "objects" and "no object" in str(e)
    e = _error(apply_material, current, scene_io.load_scene({"objects": []}, name_hint="empty"))
    assert e.source == "empty" and e.location == "objects"
    e = _error(apply_lighting, current, {"lights": []})
    assert "expected a Scene" in str(e)


def test_a_preset_object_showing_its_file_materials_has_no_material_to_give(tmp_path):
    obj = tmp_path / "quad.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n", encoding="utf-8")
    preset = scene_io.load_scene({"objects": [{"name": "quad", "mesh": {"path": str(obj)}}]},
                           name_hint="my-obj-preset")
    assert material_entries(preset) == []
    e = _error(apply_material, mine(), preset)
    assert e.source == "my-obj-preset" and e.location == "objects[0].material"
    assert "mesh file" in str(e)
