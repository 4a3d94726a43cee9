"""Render a mesh file directly: recognise mesh files, frame a camera on a mesh, build its scene.

:func:`mesh_scene` is what ``crystal-studio render MODEL.obj`` and the studio's Open / drop
of a mesh use: one object with the file's own materials, looked at from a 3/4 view at the
distance where its bounding sphere fits the image.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from .errors import CrystalStudioError, MeshError
from .files import open_input
from .jsonio import load_json
from .mesh import SUPPORTED_SUFFIXES, limits, load_mesh
from .mesh.meshjson import FORMAT as MESH_JSON_FORMAT
from .scene import Scene
from .scene.base import MAX_COORD
from .scene.io import validate_scene_data

__all__ = [
    "DEFAULT_DIRECTION",
    "FRAME_MARGIN",
    "MESH_FILE_SUFFIXES",
    "default_mesh_lights",
    "frame_camera",
    "is_mesh_json",
    "is_mesh_path",
    "mesh_scene",
]

#: Suffixes that are always a mesh file (a ``.json`` is a mesh only when it says so).
MESH_FILE_SUFFIXES = tuple(s for s in SUPPORTED_SUFFIXES if s != ".json")

#: From the target toward the eye: 35° to the right of the front (+Z), 25° above.
DEFAULT_DIRECTION = (
    math.sin(math.radians(35.0)) * math.cos(math.radians(25.0)),
    math.sin(math.radians(25.0)),
    math.cos(math.radians(35.0)) * math.cos(math.radians(25.0)),
)

#: Distance factor over the one where the bounding sphere just touches the image edge.
FRAME_MARGIN = 1.1

#: The radius used for a box that is a single point (nothing to fit: a unit view).
POINT_RADIUS = 1.0

#: Default background: a neutral grey gradient, linear RGB.
DEFAULT_BACKGROUND = {"mode": "gradient",
                      "gradient": {"top": [0.25, 0.25, 0.26], "bottom": [0.04, 0.04, 0.045]}}

_FORMAT_KEY = re.compile(r'"format"\s*:\s*"' + re.escape(MESH_JSON_FORMAT) + '"')


# --- what is a mesh file ---------------------------------------------------------------------


def is_mesh_json(path: str | os.PathLike) -> bool:
    """True for a mesh JSON file: a top-level ``"format": "crystal-studio-mesh"``.

    Our writer puts the key first, so the first KiB usually tells; otherwise the
    document is parsed (scene files are small). Unreadable or invalid JSON counts
    as a scene, whose loader then reports the problem.
    """
    path = Path(path)
    try:
        # Only a regular file within the mesh size cap is read, with the JSON limits: a
        # FIFO, a device or a hostile document is left to the scene loader to refuse.
        with open_input(path, "JSON file", limits.MAX_FILE_BYTES) as f:
            head = f.read(1024).decode("utf-8", "replace")
        if _FORMAT_KEY.search(head):
            return True
        data = load_json(path, source=path, max_bytes=limits.MAX_FILE_BYTES)
    except (OSError, ValueError, CrystalStudioError):
        return False
    return isinstance(data, dict) and data.get("format") == MESH_JSON_FORMAT


def is_mesh_path(path: str | os.PathLike) -> bool:
    """True for a mesh file: by suffix (:data:`MESH_FILE_SUFFIXES`), or a mesh JSON file.

    The file need not exist for a mesh suffix (loading it then reports it missing);
    a ``.json`` is a mesh only when it can be read and says so (:func:`is_mesh_json`).
    """
    suffix = Path(path).suffix.lower()
    if suffix in MESH_FILE_SUFFIXES:
        return True
    return suffix == ".json" and is_mesh_json(path)


# --- camera framing --------------------------------------------------------------------------


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _bounding_sphere(lo, hi) -> tuple[np.ndarray, float]:
    """(centre, radius) of the sphere through the box's corners (half its diagonal)."""
    lo = np.asarray(lo, dtype=np.float64).reshape(3)
    hi = np.asarray(hi, dtype=np.float64).reshape(3)
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise ValueError(f"bounds: expected finite numbers, found {lo} … {hi}")
    lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
    radius = float(np.linalg.norm(hi - lo)) / 2.0
    return (lo + hi) / 2.0, radius if radius > 0.0 else POINT_RADIUS


def _fit_distance(radius: float, fov_y_deg: float, aspect: float) -> float:
    """Eye distance at which a sphere of ``radius`` fits both fields of view.

    A sphere at distance d subtends a half-angle asin(r / d); it fits a view of
    half-angle a when r / d <= sin a, so d = margin · r / sin(min(a_v, a_h)), with
    tan a_h = aspect · tan a_v (the cone of the smaller half-angle lies inside the frustum).
    """
    half_v = math.radians(fov_y_deg) / 2.0
    half_h = math.atan(aspect * math.tan(half_v))
    return FRAME_MARGIN * radius / math.sin(min(half_v, half_h))


def _up_for(direction: np.ndarray) -> np.ndarray:
    """+Y, unless looking straight up or down the Y axis (then -Z / +Z is up in the image)."""
    up = np.array([0.0, 1.0, 0.0])
    if np.linalg.norm(np.cross(direction, up)) > 1e-6:
        return up
    return np.array([0.0, 0.0, -1.0 if direction[1] > 0 else 1.0])


def frame_camera(bounds_lo, bounds_hi, fov_y_deg: float = 40.0, aspect: float = 1.0,
                 direction=DEFAULT_DIRECTION) -> dict:
    """A perspective camera that shows a whole bounding box.

    Parameters
    ----------
    bounds_lo, bounds_hi : array-like of 3 float
        Opposite corners of the axis-aligned box (``Mesh.bounds``).
    fov_y_deg : float
        Vertical field of view, degrees in (0, 180).
    aspect : float
        Image width / height (> 0); the horizontal field of view follows from it.
    direction : array-like of 3 float
        From the box centre toward the eye (need not be unit); the default is a 3/4 view
        from the front-right (+Z, +X), a little above (+Y).

    Returns
    -------
    dict
        Scene JSON camera keys ``position``, ``target``, ``up``, ``fov_y_deg``, ``near`` and
        ``far``: the target is the box centre, the eye is where the box's bounding sphere fits
        the vertical and horizontal field of view with a margin of :data:`FRAME_MARGIN`, and
        near / far enclose the sphere. A box that is a point gets a sphere of radius
        :data:`POINT_RADIUS`; a flat box is framed by its (nonzero) diagonal.

    Raises
    ------
    ValueError
        Non-finite bounds, a field of view or aspect out of range, a zero direction.
    """
    if not 0.0 < float(fov_y_deg) < 180.0:
        raise ValueError(f"fov_y_deg: expected 0 < fov < 180, found {fov_y_deg}")
    if not (math.isfinite(aspect) and aspect > 0.0):
        raise ValueError(f"aspect: expected a number > 0, found {aspect}")
    d = np.asarray(direction, dtype=np.float64).reshape(3)
    if not (np.isfinite(d).all() and np.linalg.norm(d) > 0.0):
        raise ValueError(f"direction: expected a nonzero vector, found {d}")
    centre, radius = _bounding_sphere(bounds_lo, bounds_hi)
    distance = _fit_distance(radius, float(fov_y_deg), float(aspect))
    d = _unit(d)
    # The sphere spans depths distance ± radius; margin > 1 keeps distance - radius > 0.
    near = max(0.5 * (distance - radius), 1e-6 * distance)
    far = 2.0 * (distance + radius)
    return {
        "position": [float(x) for x in centre + distance * d],
        "target": [float(x) for x in centre],
        "up": [float(x) for x in _up_for(d)],
        "fov_y_deg": float(fov_y_deg),
        "near": float(near),
        "far": float(far),
    }


# --- the scene -------------------------------------------------------------------------------


def default_mesh_lights(camera: dict) -> list[dict]:
    """Key, fill and ambient lights placed relative to a camera (scene JSON dicts).

    The key comes from over the camera's left shoulder (behind it, up and to the left)
    and casts shadows; a weaker fill comes from the right, a little below the eye.
    A light's ``direction`` is the way its light travels: from the light to the target.
    """
    eye, target = np.asarray(camera["position"]), np.asarray(camera["target"])
    back = _unit(eye - target)                    # target → eye
    right = _unit(np.cross(-back, camera["up"]))  # the image's +x in world space
    up = np.cross(right, -back)                   # the image's +y in world space
    key_from = _unit(back + 0.8 * up - 0.6 * right)
    fill_from = _unit(back - 0.2 * up + 1.0 * right)
    return [
        {"kind": "directional", "direction": [float(x) for x in -key_from],
         "color": [1.0, 0.98, 0.95], "intensity": 0.9, "shadows": True},
        {"kind": "directional", "direction": [float(x) for x in -fill_from],
         "color": [0.9, 0.95, 1.0], "intensity": 0.3, "shadows": False},
        {"kind": "ambient", "color": [1.0, 1.0, 1.0], "intensity": 0.12},
    ]


def _image_size(base: Scene | None, width: int | None, height: int | None) -> tuple[int, int]:
    """The image size: as given, else the base scene's, else 800 × 800."""
    w0, h0 = (base.image.width, base.image.height) if base is not None else (800, 800)
    return int(width if width is not None else w0), int(height if height is not None else h0)


def _mesh_object(path: Path, mesh, base: Scene | None) -> dict:
    """The scene object showing ``mesh`` as read (identity transform, the file's materials).

    A mesh with no materials of its own keeps the material of the base's first object.
    """
    obj: dict = {"name": path.stem or "mesh", "mesh": {"path": str(path)}}
    if not mesh.materials and base is not None and base.objects:
        material = base.objects[0].material
        if material is not None:
            obj["material"] = material.model_dump(mode="json",
                                                  context={"expand_textures": True})
    return obj


def _check_frame_fits(path: Path, mesh, camera: dict) -> None:
    """Refuse a mesh whose framing camera would lie outside the scene's coordinate bounds.

    A scene's coordinates are bounded (:data:`MAX_COORD`); a mesh far from the origin or
    larger than about MAX_COORD / 3 across cannot be framed inside them. The message names
    the mesh, its size and what to do, not the camera the user never wrote.
    """
    reach = max(abs(x) for x in camera["position"] + camera["target"] + [camera["far"]])
    if reach <= MAX_COORD:
        return
    lo, hi = (np.asarray(b, dtype=np.float64) for b in mesh.bounds)
    raise MeshError(
        f"{path}: the mesh spans {_g(lo)} … {_g(hi)}; a camera that frames it would stand "
        f"{reach:.3g} from the origin, beyond the scene's coordinate bound {MAX_COORD:g}; "
        "expected a model within about ±1e5 units (rescale it in its modelling program, "
        "or reference it from a scene JSON with objects[i].transform.scale)")


def _g(v) -> str:
    return "(" + ", ".join(f"{float(x):.3g}" for x in v) + ")"


def mesh_scene(path: str | os.PathLike, *, width: int | None = None, height: int | None = None,
               base: Scene | None = None) -> Scene:
    """A scene that shows one mesh file, framed by the camera.

    Parameters
    ----------
    path : str or path-like
        A mesh file (:func:`is_mesh_path`); the scene names it by its absolute path.
    width, height : int, optional
        Image size, whose aspect the framing uses. Default: the base scene's, else 800.
    base : Scene, optional
        Keep its lights, background, environment, shading (and its size): only the object
        and the camera change (the field of view is kept). Without it: a key light with
        shadows over the camera's shoulder, a fill, an ambient, and a neutral gradient.

    Returns
    -------
    Scene
        One object with an identity transform and no ``material`` (the file's own
        materials apply per face; a mesh with none keeps base's first object's material),
        and the camera of :func:`frame_camera`. ``base_dir`` is the base's, else the mesh's
        folder; ``source`` is the mesh file (the document is named after it).

    Raises
    ------
    CrystalStudioError
        The mesh cannot be found or read (the message names the file).
    """
    path = Path(path).expanduser().resolve()
    mesh = load_mesh(path)
    w, h = _image_size(base, width, height)
    fov = base.camera.fov_y_deg if base is not None else 40.0
    camera = frame_camera(*mesh.bounds, fov_y_deg=fov, aspect=w / h)
    _check_frame_fits(path, mesh, camera)
    if base is None:
        data = {"image": {"width": w, "height": h, "background": DEFAULT_BACKGROUND},
                "lights": default_mesh_lights(camera)}
        base_dir, source = path.parent, str(path)
    else:
        data = base.model_dump(mode="json", context={"expand_textures": True})
        data["image"].update(width=w, height=h)
        base_dir, source = base.base_dir, str(path)  # the base's files resolve as before
    data.update(camera=camera, objects=[_mesh_object(path, mesh, base)])
    return validate_scene_data(data, source=source, unknown="error").with_origin(base_dir,
                                                                                  source)
