"""The Python API: load a scene or mesh, render it (see DESIGN.md, "Python API")."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import renderer
from renderer import CancelToken, Frame

from . import budget
from .errors import SceneError
from .mesh import Mesh, load_mesh
from .presets import list_presets, preset_path
from .scene import Scene
from .scene import load_scene as _load_scene_file


def load_scene(source) -> Scene:
    """Load a scene from a JSON path, a bundled preset name, a dict or a Scene.

    Raises
    ------
    SceneError
        Unknown preset, unreadable file or invalid content (the message names
        the file and the JSON path).
    """
    if (
        isinstance(source, str)
        and not os.path.isfile(source)
        and not source.endswith(".json")
        and os.sep not in source
    ):
        if source in list_presets():
            path = preset_path(source)
            return _load_scene_file(path).with_origin(path.parent, source)
        raise SceneError(
            f"no such file or preset; presets are {', '.join(list_presets())}", source=source
        )
    if isinstance(source, (str, os.PathLike)):
        source = Path(source)
    return _load_scene_file(source)


def check_render(scene: Scene, width=None, height=None, samples=None) -> tuple[int, int, int]:
    """The image size and samples a render of ``scene`` would use, checked against the
    render limits (:mod:`crystal_studio.budget`) before anything is allocated.

    Every render goes through here (:func:`render`, :func:`render_progressive`, the CLI,
    batch frames, the studio).

    Returns
    -------
    (width, height, samples)

    Raises
    ------
    SceneError
        A size or sample count out of range; a :class:`~crystal_studio.budget.LimitError`
        (a SceneError) for a render above the memory budget, shadow maps above it, or
        too many objects, naming the estimate and the limit.
    """
    w = int(width if width is not None else scene.image.width)
    h = int(height if height is not None else scene.image.height)
    n = int(samples if samples is not None else scene.shading.antialiasing.samples)
    if w < 1 or h < 1 or w > 16384 or h > 16384:
        raise SceneError(f"image size: expected 1…16384 pixels a side, found {w}×{h}")
    if n < 1 or n > 4096:
        raise SceneError(f"samples: expected 1…4096, found {n}")
    budget.check_render(scene, w, h, n)
    return w, h, n


def _resolve(scene, width, height, samples, compile=True):
    scene = load_scene(scene) if not isinstance(scene, Scene) else scene
    w, h, n = check_render(scene, width, height, samples)
    from .compile import compile_scene  # imports the Numba kernels: on first render

    return compile_scene(scene) if compile else None, w, h, n


def render_progressive(
    scene,
    width: int | None = None,
    height: int | None = None,
    samples: int | None = None,
    *,
    cancel: CancelToken | None = None,
    preview: bool = True,
    inputs=None,
) -> Iterator[Frame]:
    """Yield Frames coarse → fine (preview, full resolution, AA waves).

    Parameters
    ----------
    scene : Scene, dict, path or preset name
    width, height, samples : int, optional
        Override the scene's image size and AA samples.
    cancel : CancelToken, optional
        Stops the render; no frame follows a cancel.
    preview : bool
        Start with a quarter-resolution preview.
    inputs : renderer.RenderInputs, optional
        ``scene`` compiled already (``crystal_studio.compile.compile_scene``).
    """
    compiled, w, h, n = _resolve(scene, width, height, samples, compile=inputs is None)
    inputs = compiled if inputs is None else inputs
    yield from renderer.render_progressive(inputs, w, h, n, cancel=cancel, preview=preview)


def render(
    scene,
    width: int | None = None,
    height: int | None = None,
    samples: int | None = None,
    *,
    cancel: CancelToken | None = None,
) -> Frame | None:
    """Render to completion and return the final Frame (None if cancelled).

    ``frame.rgb`` is float32 H×W×3 linear; ``frame.aovs`` holds ``depth``,
    ``normal``, ``shadow`` and ``object_id`` as described in DESIGN.md.
    """
    inputs, w, h, n = _resolve(scene, width, height, samples)
    return renderer.render(inputs, w, h, n, cancel=cancel)


__all__ = [
    "CancelToken",
    "check_render",
    "Frame",
    "Mesh",
    "load_mesh",
    "load_scene",
    "render",
    "render_progressive",
]
