"""The materials an object renders with: its mesh file's, the scene's, and per-name changes.

An object's faces each name a material of the mesh file (``usemtl``, a glTF primitive's
material). For each of those the object renders with

- the scene object's ``material`` when it is given (it replaces them all), else the
  file's material turned into a scene :class:`~crystal_studio.scene.Material`
  (:func:`file_material`);
- then ``materials[name]``, a partial material, applied over it field by field.

Texture maps follow the same order; a map neither names comes from the file
(:class:`~crystal_studio.mesh.FileMaterial`), resolved when the scene is compiled.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .mesh import FileMap, FileMaterial, Mesh
from .scene import Material

__all__ = ["ObjectMaterial", "file_material", "object_materials", "scene_materials"]

#: The specular coefficient of a file material that gives no specular colour (glTF's
#: metallic-roughness has none; an MTL without ``Ks``): a faint highlight.
DEFAULT_FILE_SPECULAR = 0.2

#: Scene material field, renderer slot name and FileMaterial field of each texture map.
MAP_FIELDS = (("texture", "diffuse_map"), ("specular_map", "specular_map"),
              ("normal_map", "normal_map"))


def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(float(x), lo), hi)


def file_material(fm: FileMaterial | None) -> Material:
    """A mesh file's material as a scene material (without its maps).

    ``Kd`` is the albedo (white under a ``map_Kd`` without ``Kd``), so the diffuse
    coefficient is 1; ``Ks`` gives the specular
    coefficient (its mean: highlights are white here), ``Ns`` the exponent, ``-bm`` or
    glTF's normal ``scale`` the normal strength. Values are clipped to the scene
    model's ranges. None (no file material) gives the default material.
    """
    if fm is None:
        return Material()
    fields: dict[str, Any] = {"diffuse": 1.0, "specular": DEFAULT_FILE_SPECULAR}
    if fm.base_color is not None:
        fields["base_color"] = tuple(_clip(c, 0.0, 1.0) for c in fm.base_color)
    elif fm.diffuse_map is not None:
        fields["base_color"] = (1.0, 1.0, 1.0)  # Blender writes map_Kd without Kd: the image
    if fm.specular_color is not None:
        fields["specular"] = _clip(sum(fm.specular_color) / 3.0, 0.0, 1.0)
    if fm.shininess is not None:
        fields["shininess"] = _clip(fm.shininess, 1.0, 10000.0)
    if fm.normal_scale is not None:
        fields["normal_strength"] = _clip(fm.normal_scale, -2.0, 2.0)
    return Material(**fields)


def _merge(base: dict, patch: dict) -> dict:
    """``base`` with ``patch`` applied: sub-objects merged key by key, the rest replaced."""
    out = dict(base)
    for key, value in patch.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict) and key not in (
                "texture", "normal_map", "specular_map"):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


@dataclass(frozen=True)
class ObjectMaterial:
    """One material an object renders with.

    Attributes
    ----------
    name : str
        The file material's name ("" when the mesh has none).
    material : Material
        The scene material in effect (file, scene ``material``, then the patch).
    file : FileMaterial or None
        The file's material, whose maps apply where ``material`` names none.
    """

    name: str
    material: Material
    file: FileMaterial | None

    def file_map(self, field: str) -> FileMap | None:
        """The file's map for a scene map field (``"texture"``...) when the scene names none."""
        if getattr(self.material, field) is not None or self.file is None:
            return None
        return getattr(self.file, dict(MAP_FIELDS)[field])


def object_materials(obj, mesh: Mesh | None) -> list[ObjectMaterial]:
    """The materials of a scene object, in the order its mesh's ``triangle_material``
    indexes them (one for a mesh without materials).

    Parameters
    ----------
    obj : SceneObject
        The object: its ``material`` and ``materials`` patches.
    mesh : Mesh or None
        Its loaded mesh (None: as for a mesh without materials).
    """
    files: tuple = tuple(mesh.materials) if mesh is not None and mesh.materials else (None,)
    out = []
    for fm in files:
        name = fm.name if fm is not None else ""
        base = obj.material if obj.material is not None else file_material(fm)
        patch = obj.material_patch(name) if name else {}
        if patch:
            data = base.model_dump(mode="json", context={"expand_textures": True})
            base = Material.model_validate(_merge(data, patch))
        out.append(ObjectMaterial(name, base, fm))
    return out


def scene_materials(obj) -> list[Material]:
    """Every material the object may render with that the scene itself states (its
    ``material`` or the default, and the patches over the default): enough to know which
    features (crystal, noise, facets, Voronoi maps) a render needs without loading the
    mesh. A file material never turns a feature on."""
    base = obj.material if obj.material is not None else Material()
    out = [base]
    data = base.model_dump(mode="json", context={"expand_textures": True})
    for name in obj.materials:
        out.append(Material.model_validate(_merge(data, obj.material_patch(name))))
    return out
