"""Crystal Studio: scene model, meshes, presets, CLI — the domain over the renderer.

>>> import crystal_studio as cs
>>> scene = cs.load_scene("crystal-sphere")
>>> frame = cs.render(scene, width=200, height=200, samples=4)
"""

from .api import CancelToken, Frame, load_mesh, load_scene, render, render_progressive
from .errors import (
    CrystalStudioError,
    ImageError,
    MeshError,
    ResourceError,
    SceneError,
    SceneWarning,
)
from .mesh import Mesh
from .scene import Scene, save_scene, scene_json_schema

__version__ = "0.1.0"

__all__ = [
    "CancelToken",
    "CrystalStudioError",
    "Frame",
    "ImageError",
    "Mesh",
    "MeshError",
    "ResourceError",
    "Scene",
    "SceneError",
    "SceneWarning",
    "load_mesh",
    "load_scene",
    "render",
    "render_progressive",
    "save_scene",
    "scene_json_schema",
]
