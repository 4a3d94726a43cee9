"""Crystal Studio's Numba software renderer.

Vertex stage (:mod:`~renderer.vertex`), primitive set-up and clipping
(:mod:`~renderer.clip`), visibility-buffer rasterization
(:mod:`~renderer.raster`), shading (:mod:`~renderer.shade`), anti-aliasing
(:mod:`~renderer.aa`) and the progressive scheduler
(:mod:`~renderer.progressive`). Imports numpy, numba and the standard library only.

Importing the package does not import Numba (half a second): the frame, camera and
input types are plain NumPy; ``render``, ``render_progressive`` and ``warm_up`` load
the kernels on first access (PEP 562).
"""

from . import config  # noqa: F401  (Numba cache dir and threading layer first)
from .frame import CancelToken, Frame
from .inputs import Camera, RenderInputs, Textures

_LAZY = {"render": "progressive", "render_progressive": "progressive", "warm_up": "warm"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "CancelToken",
    "Camera",
    "Frame",
    "RenderInputs",
    "Textures",
    "render",
    "render_progressive",
    "warm_up",
]
