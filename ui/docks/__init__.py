"""The studio's docks; each has a unique objectName so its place is saved and restored."""

from .camera import CameraDock
from .inspector import InspectorDock
from .lights import LightsDock
from .log import LogDock
from .material import MaterialDock
from .object import ObjectDock
from .presets import PresetsDock
from .shading import ShadingDock

__all__ = [
    "CameraDock",
    "InspectorDock",
    "LightsDock",
    "LogDock",
    "MaterialDock",
    "ObjectDock",
    "PresetsDock",
    "ShadingDock",
]
