"""Crystal Studio's Numba software renderer.

Vertex stage (:mod:`~renderer.vertex`), primitive set-up and clipping
(:mod:`~renderer.clip`), visibility-buffer rasterization
(:mod:`~renderer.raster`), shading (:mod:`~renderer.shade`), anti-aliasing
(:mod:`~renderer.aa`) and the progressive scheduler
(:mod:`~renderer.progressive`). Imports numpy, numba and the standard library only.
"""

from . import config  # noqa: F401  (Numba cache dir and threading layer first)
from .frame import CancelToken, Frame
from .inputs import Camera, RenderInputs, Textures
from .progressive import render, render_progressive
from .warm import warm_up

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
