"""Render limits, declared once: memory, shadow maps, objects and batch frames.

Every render (the CLI, :func:`crystal_studio.render` and ``render_progressive``, batch
frames, the studio) is checked here before the renderer allocates anything, and a render
that would not fit is refused with one line naming the estimate and the limit:

- **memory**: the render's buffers, estimated from width × height × what each pixel
  holds (:func:`bytes_per_pixel`: the visibility buffer, colour and coverage, the AOVs,
  the anti-aliasing accumulator and second visibility buffer, the surface, toon and
  noise G-buffers, the per-light shadow visibility the AA samples reuse, the encoded
  output) plus the shadow maps, against :func:`memory_budget`: half of this machine's
  memory (or of the container's limit), or ``CRYSTAL_STUDIO_MEMORY_BUDGET`` (bytes, or
  a number with K, M, G or T: ``8G``);
- **shadow maps**: a directional light's map or a point light's six cube faces, each
  resolution² float32 depths (:func:`shadow_map_bytes`), against the same budget; the
  message names the lights;
- **objects**: at most :data:`MAX_OBJECTS` (1000, ``CRYSTAL_STUDIO_MAX_OBJECTS``) in a
  scene (each is loaded, transformed and rasterized on its own; coincident objects
  multiply the raster work);
- **batch frames**: at most :data:`MAX_FRAMES` (100 000, ``CRYSTAL_STUDIO_MAX_FRAMES``)
  frames a batch (turntable, camera path, sweep combinations), checked before anything
  is planned.

The variables are read at every check, so tests and embedders can change them.
"""

from __future__ import annotations

import os
import re
import warnings

from .errors import CrystalStudioError, SceneError
from .files import env_limit

__all__ = [
    "DEFAULT_MAX_FRAMES",
    "DEFAULT_MAX_OBJECTS",
    "FRAMES_ENV",
    "LimitError",
    "MAX_FRAMES",
    "MAX_OBJECTS",
    "MEMORY_ENV",
    "OBJECTS_ENV",
    "bytes_per_pixel",
    "check_frames",
    "check_render",
    "check_scene",
    "estimate_render_bytes",
    "format_bytes",
    "max_frames",
    "max_objects",
    "memory_budget",
    "shadow_map_bytes",
]

#: Environment variables that set the limits.
MEMORY_ENV = "CRYSTAL_STUDIO_MEMORY_BUDGET"
OBJECTS_ENV = "CRYSTAL_STUDIO_MAX_OBJECTS"
FRAMES_ENV = "CRYSTAL_STUDIO_MAX_FRAMES"
#: Defaults of the count limits.
DEFAULT_MAX_OBJECTS = 1000
DEFAULT_MAX_FRAMES = 100_000
#: The limits as the defaults (the functions read the environment at each call).
MAX_OBJECTS = DEFAULT_MAX_OBJECTS
MAX_FRAMES = DEFAULT_MAX_FRAMES
#: The share of the machine's memory a render may take by default.
MEMORY_FRACTION = 0.5
#: The budget when the machine's memory cannot be read.
FALLBACK_BUDGET = 4 << 30

# Bytes a full-resolution pixel holds (see bytes_per_pixel; measured peak RSS of the
# bundled presets at 1024² and 2048² is 110–160 bytes a pixel, these sum a little above).
_BASE = 96  # visibility buffer 16, colour 12, coverage 4, AOVs 20, encoded output ~44
_AA = 40  # accumulator 20, second visibility buffer and colour (pooled), resolve
_SURFACE = 24  # crystal / toon surface G-buffer (SURF_STRIDE float32)
_ALBEDO = 12  # toon albedo
_NOISE = 28  # noise samples (NZ_STRIDE float32)
_SHADOW_VIS = 8  # per shadowed light, AA only: recorded and flat visibility
_CUBE_FACES = 6


class LimitError(SceneError):
    """A render, scene or batch above one of the limits of :mod:`crystal_studio.budget`."""


def format_bytes(n: float) -> str:
    """``1.5 GiB``, ``640 MiB``, ``12 KiB``, ``100 bytes``."""
    for unit, shift in (("TiB", 40), ("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if n >= 1 << shift:
            value = n / (1 << shift)
            return f"{value:.1f} {unit}" if value < 100 else f"{value:.0f} {unit}"
    return f"{int(n)} bytes"


_SIZE = re.compile(r"\s*(\d+(?:\.\d+)?)\s*([kmgt]?)(?:i?b)?\s*", re.IGNORECASE)


def _parse_size(text: str) -> int | None:
    m = _SIZE.fullmatch(text.replace("_", ""))
    if not m:
        return None
    value = float(m.group(1)) * (1 << (10 * " kmgt".index(m.group(2).lower() or " ")))
    return int(value) if value >= 1 else None


def _physical_memory() -> int | None:
    total = None
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):
        pass
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path) as fh:
                text = fh.read().strip()
        except OSError:
            continue
        if text.isdigit() and 0 < int(text) < (total or 1 << 62):
            total = int(text)  # a container's limit below the machine's memory
    return total if total and total > 0 else None


def memory_budget() -> tuple[int, str]:
    """The bytes a render may use, and where that figure comes from (for messages)."""
    text = os.environ.get(MEMORY_ENV)
    if text is not None and text.strip():
        value = _parse_size(text)
        if value is not None:
            return value, MEMORY_ENV
        warnings.warn(f"{MEMORY_ENV}={text!r}: expected bytes or a size such as 8G; using "
                      "the default", RuntimeWarning, stacklevel=2)
    total = _physical_memory()
    if total is None:
        return FALLBACK_BUDGET, f"the default; set {MEMORY_ENV} to change it"
    return (int(total * MEMORY_FRACTION),
            f"half of this machine's memory; set {MEMORY_ENV} to change it")


def max_objects() -> int:
    """The most objects a scene may have (``CRYSTAL_STUDIO_MAX_OBJECTS``, default 1000)."""
    return env_limit(OBJECTS_ENV, DEFAULT_MAX_OBJECTS)


def max_frames() -> int:
    """The most frames a batch may have (``CRYSTAL_STUDIO_MAX_FRAMES``, default 100 000)."""
    return env_limit(FRAMES_ENV, DEFAULT_MAX_FRAMES)


def _renders_geometry(scene) -> bool:
    return any(obj.visible for obj in scene.objects)


def _shadow_lights(scene) -> list[tuple[int, str]]:
    """(index, kind) of every light that renders a shadow map in ``scene``."""
    if not scene.shading.shadows or not _renders_geometry(scene):
        return []
    return [(i, light.kind) for i, light in enumerate(scene.lights)
            if light.kind in ("directional", "point") and light.shadows]


def shadow_map_bytes(scene) -> int:
    """Bytes of the shadow maps a render of ``scene`` makes (float32 resolution² each:
    one a directional light, six a point light)."""
    size = int(scene.shading.shadow_map.resolution)
    maps = sum(_CUBE_FACES if kind == "point" else 1 for _, kind in _shadow_lights(scene))
    return maps * size * size * 4


def _uses(scene, feature: str) -> bool:
    # Does a visible object's material (or a patch of a file material) enable ``feature``?
    for obj in scene.objects:
        if not obj.visible:
            continue
        materials = [obj.material, *obj.materials.values()]
        if any(m is not None and getattr(m, feature).enabled for m in materials):
            return True
    return False


def bytes_per_pixel(scene, samples: int) -> int:
    """What one full-resolution pixel of a render of ``scene`` holds, in bytes (about)."""
    shading = scene.shading
    crystal = bool(shading.crystal) and _uses(scene, "crystal")
    toon = bool(shading.toon or shading.xtoon)
    n = _BASE
    if samples > 1:
        n += _AA + _SHADOW_VIS * len(_shadow_lights(scene))
    if crystal or toon:
        n += _SURFACE
    if toon:
        n += _ALBEDO
    if shading.noise and _uses(scene, "noise"):
        n += _NOISE
    return n


def estimate_render_bytes(scene, width: int, height: int, samples: int) -> int:
    """The memory a render of ``scene`` at ``width`` × ``height`` and ``samples`` needs."""
    return int(width) * int(height) * bytes_per_pixel(scene, samples) + shadow_map_bytes(scene)


def _lights_text(lights: list[tuple[int, str]]) -> str:
    shown = ", ".join(f"lights[{i}]" for i, _ in lights[:3])
    more = f" and {len(lights) - 3} more" if len(lights) > 3 else ""
    return f"{shown}{more}"


def check_scene(scene) -> None:
    """Refuse a scene with too many objects or shadow maps above the memory budget.

    Raises
    ------
    LimitError
        One line naming the scene, the JSON path, the figure and the limit.
    """
    limit = max_objects()
    if len(scene.objects) > limit:
        raise LimitError(
            f"{len(scene.objects)} objects; expected at most {limit} (set {OBJECTS_ENV} to "
            "allow more)", source=scene.source, location="objects")
    maps = shadow_map_bytes(scene)
    if maps:
        budget, why = memory_budget()
        if maps > budget:
            lights = _shadow_lights(scene)
            count = sum(_CUBE_FACES if kind == "point" else 1 for _, kind in lights)
            size = int(scene.shading.shadow_map.resolution)
            raise LimitError(
                f"{len(lights)} shadowed light{'s' if len(lights) != 1 else ''} "
                f"({_lights_text(lights)}) need {count} shadow map"
                f"{'s' if count != 1 else ''} of {size}×{size}: {format_bytes(maps)}; the "
                f"memory budget is {format_bytes(budget)} ({why}); expected fewer shadowed "
                "lights or a smaller shading.shadow_map.resolution",
                source=scene.source, location="lights")


def check_render(scene, width: int, height: int, samples: int) -> int:
    """Refuse a render of ``scene`` that would not fit in the memory budget.

    Checks :func:`check_scene` first. Returns the estimate in bytes.

    Raises
    ------
    LimitError
        "16384×16384 pixels at 4 samples: the render needs about 42 GiB (168 bytes a
        pixel); the memory budget is 11.6 GiB (…)".
    """
    check_scene(scene)
    estimate = estimate_render_bytes(scene, width, height, samples)
    budget, why = memory_budget()
    if estimate > budget:
        per = bytes_per_pixel(scene, samples)
        maps = shadow_map_bytes(scene)
        extra = f" and {format_bytes(maps)} of shadow maps" if maps else ""
        raise LimitError(
            f"{width}×{height} pixels at {samples} sample{'s' if samples != 1 else ''}: the "
            f"render needs about {format_bytes(estimate)} ({per} bytes a pixel{extra}); the "
            f"memory budget is {format_bytes(budget)} ({why}); expected a smaller image or "
            "fewer samples", source=scene.source, location="image")
    return estimate


def check_frames(count: int, *, what: str, source=None, location=None,
                 error: type[CrystalStudioError] = LimitError) -> None:
    """Refuse a batch of more than :func:`max_frames` frames (``what`` says what they are:
    "frames", "combinations (3 × 1000 × 1000)")."""
    limit = max_frames()
    if count > limit:
        raise error(f"{count} {what}; expected at most {limit} frames a batch (set "
                    f"{FRAMES_ENV} to allow more)", source=source, location=location)
