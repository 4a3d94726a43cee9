"""The scene model (schema_version 1), its JSON IO and helpers.

>>> from crystal_studio.scene import load_scene
>>> scene = load_scene({"objects": [{"mesh": {"primitive": "icosphere"}}]})
>>> scene.camera.fov_y_deg = 30        # validated; a bad value raises SceneError
"""

from .fields import field_info
from .io import load_scene, save_scene, scene_json_schema, scene_to_dict, validate_scene_data
from .lights import LIGHT_KINDS, AmbientLight, DirectionalLight, Light, PointLight
from .material import Material, TextureMap
from .migrate import MIGRATIONS, migrate
from .model import (
    CURRENT_SCHEMA_VERSION,
    Background,
    BackgroundImage,
    Camera,
    Gradient,
    Image,
    Scene,
)
from .noise import NOISE_PATTERNS, NoiseMaterial
from .objects import PRIMITIVES, FileMesh, MeshSpec, PrimitiveMesh, SceneObject, Transform
from .paths import parse_path, set_by_path
from .shading import Antialiasing, Shading, ShadowMap
from .toon import Outlines, ToonStyle, XToonStyle

__all__ = [
    "NOISE_PATTERNS",
    "NoiseMaterial",
    "CURRENT_SCHEMA_VERSION",
    "LIGHT_KINDS",
    "MIGRATIONS",
    "PRIMITIVES",
    "AmbientLight",
    "Antialiasing",
    "ShadowMap",
    "ToonStyle",
    "XToonStyle",
    "Outlines",
    "Background",
    "BackgroundImage",
    "Camera",
    "DirectionalLight",
    "FileMesh",
    "Gradient",
    "Image",
    "Light",
    "Material",
    "MeshSpec",
    "PointLight",
    "PrimitiveMesh",
    "Scene",
    "SceneObject",
    "Shading",
    "TextureMap",
    "Transform",
    "field_info",
    "load_scene",
    "migrate",
    "parse_path",
    "save_scene",
    "scene_json_schema",
    "scene_to_dict",
    "set_by_path",
    "validate_scene_data",
]
