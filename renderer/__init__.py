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


def warm_up() -> float:
    """Compile (or load from the cache) every kernel by rendering a tiny scene.

    Returns the seconds it took.
    """
    import time

    from . import config as C
    from .inputs import background_row, default_flags, default_material, light_row

    t0 = time.perf_counter()
    m, s = default_material()
    inputs = RenderInputs(
        positions=[[-1, -1, 0], [1, -1, 0], [0, 1, 0]],
        normals=[[0, 0, 1]] * 3,
        uvs=[[0, 0], [1, 0], [0.5, 1]],
        triangles=[[0, 1, 2]],
        tri_object=[0],
        materials=m[None],
        slots=s[None],
        lights=[light_row(C.LIGHT_DIRECTIONAL, vector=(0, 0, -1)), light_row(C.LIGHT_AMBIENT)],
        background=background_row(),
        flags=default_flags(),
    )
    for _ in render_progressive(inputs, 16, 16, 2):
        pass
    return time.perf_counter() - t0
