"""Apply part of a preset to the current scene: its material, its lighting, its render settings.

A preset is a whole scene; most of the time a user wants one part of it on their own scene —
the marble material on their mesh, or their mesh under a preset's lights. Each function here
takes the current :class:`~crystal_studio.scene.Scene` and a preset's, and returns a new
validated scene (neither input changes). The parts (:data:`PARTS`):

``material``
    The preset object's ``material`` (its first object's by default) onto the chosen objects
    of the current scene: the selected one, several, or all. The objects keep their name,
    mesh, transform and visibility; their per-name file-material patches (``materials``) are
    cleared, so the preset's material is what shows (a mesh file's own texture maps still
    apply where the material names none, as for any ``material``). When the material has a
    normal map, the object takes the preset object's ``tangents`` mode (``"file"`` becomes
    ``"auto"``: the current mesh may store none). A shading switch the material needs
    (crystal, solid facets, noise, texture / normal / specular mapping) that the preset has
    on and the current scene has off is turned on, so the material looks as in the preset.
    Camera, lights, environment and image stay.
``lighting``
    Lights, environment (image, intensity, rotation) and the image background (colour,
    gradient or image) from the preset. If a preset light casts shadows and the preset has
    ``shading.shadows`` on, it is turned on. Objects, camera, image size and the rest of the
    shading stay.
``render``
    The whole ``shading`` block: the feature switches (texture, normal and specular mapping,
    shadows, crystal, solid facets, noise, toon, X-Toon, back-face culling), antialiasing
    (samples, filter, seed), the shadow map (resolution, filtering, biases), the toon and
    X-Toon styles and outlines. The image size is *not* a render setting here: with the
    camera it frames the user's shot (it comes with the whole scene). The schema has no
    exposure or tone mapping to take.
``scene``
    The whole preset, as a click on a preset has always done.

Relative file references the taken part holds (texture maps, environment and background
images, an X-Toon texture) are looked up as the preset itself would find them: one found in
the preset's folder becomes an absolute path, so it still resolves from the current scene's
folder; one found in the user's data folder or the bundled resources stays as written.

>>> mine, marble = load_scene("my.json"), load_scene("marble-teapot")  # doctest: +SKIP
>>> scene = apply_part(mine, marble, "material", targets="all")          # doctest: +SKIP
"""

from __future__ import annotations

import copy
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any, Literal, NamedTuple

from .errors import CrystalStudioError, SceneError
from .files import is_regular
from .resources.resolve import local_candidates
from .scene import Scene
from .scene.io import validate_scene_data
from .scene.toon import BUNDLED_TOON_TEXTURES

__all__ = [
    "PARTS",
    "PART_LABELS",
    "MaterialEntry",
    "apply_lighting",
    "apply_material",
    "apply_part",
    "apply_render",
    "apply_scene",
    "material_entries",
    "part_label",
    "preset_material",
    "swatch_scene",
]

#: The parts of a preset that can be applied, in the order menus list them.
PARTS = ("scene", "material", "lighting", "render")

#: What a user calls each part.
PART_LABELS = {
    "scene": "whole scene",
    "material": "material",
    "lighting": "lighting + environment",
    "render": "render settings",
}

Targets = int | Iterable[int] | Literal["all"]

#: Material feature -> the shading switch that has to be on for it to show.
_MATERIAL_SWITCHES = (
    ("texture", "texture_mapping"),
    ("normal_map", "normal_mapping"),
    ("specular_map", "specular_mapping"),
    ("crystal", "crystal"),
    ("facets", "solid_facets"),
    ("noise", "noise"),
)


def _data(scene: Scene) -> dict:
    """The scene as JSON data, texture maps in their object form (a fresh copy)."""
    return scene.model_dump(mode="json", context={"expand_textures": True})


def _name(preset: Scene, name: str | None) -> str:
    return name or preset.source or "preset"


def _check_scenes(current: Any, preset: Any, name: str | None) -> None:
    for what, value in (("current scene", current), ("preset", preset)):
        if not isinstance(value, Scene):
            raise SceneError(f"the {what}: expected a Scene, found {type(value).__name__}",
                             source=name)


def _validated(data: dict, current: Scene, name: str, part: str) -> Scene:
    """``data`` validated as a scene with the current scene's origin; errors name the preset."""
    try:
        new = validate_scene_data(data, source=current.source, unknown="error")
    except CrystalStudioError as exc:
        raise SceneError(f"applying its {PART_LABELS[part]}: {exc.message}", source=name,
                         location=exc.location) from None
    return new.with_origin(current.base_dir, current.source)


# --- file references -------------------------------------------------------------------------


def _rebase_path(path: str, base_dir: Path | None) -> str:
    """``path`` as the current scene must write it to find the file the preset finds.

    Absolute and ``~`` paths are kept; a relative one that exists in the preset's folder
    (where the preset looks first) becomes absolute; any other is kept (found in the user's
    data folder or the bundled resources from any scene, or missing either way).
    """
    if base_dir is None or os.path.isabs(os.path.expanduser(path)) or path.startswith("~"):
        return path
    first = local_candidates(path, base_dir)[0]  # base_dir / path
    return str(first.resolve()) if is_regular(first) else path


def _rebase_refs(node: Any, base_dir: Path | None) -> Any:
    """Rewrite, in place, the ``path`` of every file reference object under ``node``."""
    if isinstance(node, dict):
        if isinstance(node.get("path"), str):
            node["path"] = _rebase_path(node["path"], base_dir)
        for key, value in node.items():
            if key != "path":
                _rebase_refs(value, base_dir)
    elif isinstance(node, list):
        for value in node:
            _rebase_refs(value, base_dir)
    return node


def _rebase_file_field(value: Any, base_dir: Path | None) -> Any:
    """A file field that may be a plain path string or a ``{path, url, sha256}`` object."""
    if isinstance(value, str):
        return _rebase_path(value, base_dir)
    return _rebase_refs(value, base_dir)


# --- the material ----------------------------------------------------------------------------


class MaterialEntry(NamedTuple):
    """A preset object that has a material of its own (an entry of the material library)."""

    index: int
    name: str


def material_entries(preset: Scene) -> list[MaterialEntry]:
    """The preset's objects whose ``material`` is given, in order (the material library).

    An object with no ``material`` shows its mesh file's materials, which cannot move to
    another mesh; it is left out.
    """
    return [MaterialEntry(i, o.name) for i, o in enumerate(preset.objects)
            if o.material is not None]


def preset_material(preset: Scene, index: int = 0, *, name: str | None = None) -> dict:
    """Object ``index``'s material of ``preset`` as JSON data, file paths made to resolve
    from any scene (see the module notes).

    Raises
    ------
    SceneError
        The preset has no such object, or the object has no material of its own (it shows
        its mesh file's); the message names the preset and the JSON path.
    """
    label = _name(preset, name)
    objs = preset.objects
    if not objs:
        raise SceneError("has no object to take a material from", source=label,
                         location="objects")
    if not 0 <= index < len(objs):
        raise SceneError(f"index out of range: the preset has {len(objs)} object(s)",
                         source=label, location=f"objects[{index}]")
    material = objs[index].material
    if material is None:
        raise SceneError(
            f"object {objs[index].name!r} has no material of its own (it shows its mesh "
            "file's materials, which belong to that mesh)",
            source=label, location=f"objects[{index}].material")
    data = material.model_dump(mode="json", context={"expand_textures": True})
    return _rebase_refs(data, preset.base_dir)


def _target_indices(current: Scene, targets: Targets, label: str) -> list[int]:
    n = len(current.objects)
    if n == 0:
        raise SceneError("the current scene has no object to give the material to",
                         source=label, location="objects")
    if isinstance(targets, str):
        if targets != "all":
            raise SceneError(f"targets: expected an object index, a list of them or 'all', "
                             f"found {targets!r}", source=label)
        return list(range(n))
    indices = [targets] if isinstance(targets, int) else list(targets)
    if not indices:
        raise SceneError("targets: expected at least one object", source=label)
    for i in indices:
        if isinstance(i, bool) or not isinstance(i, int):
            raise SceneError(f"targets: expected object indices, found {i!r}", source=label)
        if not 0 <= i < n:
            raise SceneError(f"index out of range: the current scene has {n} object(s)",
                             source=label, location=f"objects[{i}]")
    return sorted(set(indices))


def _material_uses(material: dict, feature: str) -> bool:
    value = material.get(feature)
    if isinstance(value, dict) and "enabled" in value:
        return bool(value["enabled"])
    return value is not None


def apply_material(current: Scene, preset: Scene, *, targets: Targets = 0,
                   source_object: int = 0, name: str | None = None,
                   enable_features: bool = True) -> Scene:
    """The current scene with the preset's material on the ``targets`` objects.

    Parameters
    ----------
    current, preset : Scene
        Neither changes.
    targets : int, iterable of int, or "all"
        Which objects of ``current`` take the material (default: the first).
    source_object : int
        Which object of ``preset`` gives it (default: its first).
    name : str, optional
        The preset's name for messages (default: ``preset.source``).
    enable_features : bool
        Turn on the shading switches the material needs that the preset has on.

    Returns
    -------
    Scene
        With the current scene's ``base_dir`` and ``source``; mesh, transform, camera,
        lights and environment as they were.

    Raises
    ------
    SceneError
        Not scenes, no such object on either side, a preset object without a material of
        its own; the message names the preset and the JSON path.
    """
    _check_scenes(current, preset, name)
    label = _name(preset, name)
    material = preset_material(preset, source_object, name=label)
    indices = _target_indices(current, targets, label)
    data = _data(current)
    normal_mapped = material.get("normal_map") is not None
    tangents = preset.objects[source_object].tangents
    for i in indices:
        obj = data["objects"][i]
        obj["material"] = copy.deepcopy(material)
        obj["materials"] = {}
        if normal_mapped:
            obj["tangents"] = "auto" if tangents == "file" else tangents
    if enable_features:
        shading, theirs = data["shading"], preset.shading
        for feature, switch in _MATERIAL_SWITCHES:
            if _material_uses(material, feature) and getattr(theirs, switch):
                shading[switch] = True
    return _validated(data, current, label, "material")


# --- lighting, render settings, the whole scene ----------------------------------------------


def apply_lighting(current: Scene, preset: Scene, *, name: str | None = None) -> Scene:
    """The current scene with the preset's lights, environment and image background.

    Objects, camera, image size and shading stay; ``shading.shadows`` is turned on when a
    preset light casts shadows and the preset has it on.

    Raises
    ------
    SceneError
        Not scenes, or the result does not validate (the message names the preset).
    """
    _check_scenes(current, preset, name)
    label = _name(preset, name)
    theirs = _data(preset)
    data = _data(current)
    data["lights"] = theirs["lights"]
    env = theirs["environment"]
    env["image"] = _rebase_file_field(env.get("image"), preset.base_dir)
    data["environment"] = env
    data["image"]["background"] = _rebase_refs(theirs["image"]["background"], preset.base_dir)
    if preset.shading.shadows and any(getattr(lt, "shadows", False) for lt in preset.lights):
        data["shading"]["shadows"] = True
    return _validated(data, current, label, "lighting")


def apply_render(current: Scene, preset: Scene, *, name: str | None = None) -> Scene:
    """The current scene with the preset's render settings: its whole ``shading`` block.

    Raises
    ------
    SceneError
        Not scenes, or the result does not validate (the message names the preset).
    """
    _check_scenes(current, preset, name)
    label = _name(preset, name)
    shading = _data(preset)["shading"]
    xtoon = shading.get("xtoon_style") or {}
    texture = xtoon.get("texture")
    if isinstance(texture, str) and texture not in BUNDLED_TOON_TEXTURES:
        xtoon["texture"] = _rebase_path(texture, preset.base_dir)
    data = _data(current)
    data["shading"] = shading
    return _validated(data, current, label, "render")


def apply_scene(current: Scene, preset: Scene, *, name: str | None = None) -> Scene:
    """The whole preset (a copy, with the preset's ``base_dir`` and ``source``)."""
    _check_scenes(current, preset, name)
    copy_ = validate_scene_data(_data(preset), source=preset.source, unknown="error")
    return copy_.with_origin(preset.base_dir, preset.source)


def apply_part(current: Scene, preset: Scene, part: str, *, targets: Targets = 0,
               source_object: int = 0, name: str | None = None) -> Scene:
    """Apply one part (:data:`PARTS`) of ``preset`` to ``current``.

    ``targets`` and ``source_object`` are for the ``material`` part
    (see :func:`apply_material`).

    Raises
    ------
    SceneError
        An unknown part, or what the part's function raises.
    """
    if part == "scene":
        return apply_scene(current, preset, name=name)
    if part == "material":
        return apply_material(current, preset, targets=targets, source_object=source_object,
                              name=name)
    if part == "lighting":
        return apply_lighting(current, preset, name=name)
    if part == "render":
        return apply_render(current, preset, name=name)
    raise SceneError(f"unknown part {part!r}; expected one of {', '.join(PARTS)}",
                     source=name or getattr(preset, "source", None))


def part_label(preset_name: str, part: str, *, to: str | None = None,
               material_of: str | None = None) -> str:
    """The undo label of applying ``part``: "Apply marble-teapot material to teapot".

    Parameters
    ----------
    preset_name : str
        As the presets list shows it.
    part : str
        One of :data:`PARTS`.
    to : str, optional
        For the material: what takes it ("teapot", "all objects").
    material_of : str, optional
        For the material: the preset object it comes from, when that is not the preset's
        only or first one ("Apply grass (boulder) material to rock").

    Raises
    ------
    SceneError
        An unknown part.
    """
    if part == "scene":
        return f"Apply preset {preset_name}"
    if part == "material":
        what = f"{preset_name} ({material_of})" if material_of else preset_name
        return f"Apply {what} material" + (f" to {to}" if to else "")
    if part in PART_LABELS:
        return f"Apply {preset_name} {PART_LABELS[part]}"
    raise SceneError(f"unknown part {part!r}; expected one of {', '.join(PARTS)}")


# --- a material swatch -----------------------------------------------------------------------

#: The neutral studio a material swatch is shown in (linear RGB).
_SWATCH_LIGHTS = [
    {"kind": "directional", "direction": [-0.6, -0.7, -0.8], "color": [1.0, 0.97, 0.92],
     "intensity": 1.0, "shadows": False},
    {"kind": "directional", "direction": [0.8, -0.1, 0.4], "color": [0.75, 0.8, 1.0],
     "intensity": 0.35},
    {"kind": "ambient", "color": [1.0, 1.0, 1.0], "intensity": 0.15},
]
_SWATCH_BACKGROUND = {"mode": "gradient",
                      "gradient": {"top": [0.22, 0.22, 0.24], "bottom": [0.03, 0.03, 0.035]}}


def swatch_scene(preset: Scene, index: int = 0, *, size: int = 96,
                 name: str | None = None) -> Scene:
    """A sphere in a neutral studio wearing object ``index``'s material: a library thumbnail.

    The preset's environment (what a crystal reflects) and the shading switches its
    material needs are kept; everything else is the same for every swatch, so swatches
    compare. ``size`` is the square image's side in pixels.

    Raises
    ------
    SceneError
        As :func:`preset_material`.
    """
    label = _name(preset, name)
    material = preset_material(preset, index, name=label)
    obj = preset.objects[index]
    env = _data(preset)["environment"]
    env["image"] = _rebase_file_field(env.get("image"), preset.base_dir)
    shading = {"antialiasing": {"samples": 2, "filter": "tent"}, "shadows": False}
    for feature, switch in _MATERIAL_SWITCHES:
        shading[switch] = bool(_material_uses(material, feature)
                               and getattr(preset.shading, switch))
    data = {
        "image": {"width": size, "height": size, "background": _SWATCH_BACKGROUND},
        "camera": {"position": [0.0, 0.45, 3.4], "target": [0.0, 0.0, 0.0],
                   "fov_y_deg": 40.0},
        "lights": copy.deepcopy(_SWATCH_LIGHTS),
        "environment": env,
        "shading": shading,
        "objects": [{
            "name": obj.name,
            "mesh": {"primitive": "uv_sphere", "segments": 48, "rings": 24},
            "material": material,
            "tangents": "auto" if obj.tangents == "file" else obj.tangents,
        }],
    }
    try:
        scene = validate_scene_data(data, source=label, unknown="error")
    except CrystalStudioError as exc:
        raise SceneError(f"material swatch: {exc.message}", source=label,
                         location=exc.location) from None
    return scene.with_origin(preset.base_dir, label)
