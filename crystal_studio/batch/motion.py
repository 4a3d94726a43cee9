"""Turntables and camera paths as per-frame scene overrides (JSON path -> value).

Rotations use the scene's convention: ``rotate_deg = [rx, ry, rz]`` applies X, then
Y, then Z, so R = Rz · Ry · Rx (see :func:`renderer.transforms.rotation_xyz`).
"""

from __future__ import annotations

import json
import math

import numpy as np

from renderer.transforms import rotation_xyz

from ..scene import Scene
from .errors import BatchError
from .spec import CameraPath, Turntable

__all__ = [
    "axis_rotation",
    "camera_path_overrides",
    "compose_euler",
    "euler_xyz",
    "still_objects",
    "turntable_angles",
    "turntable_overrides",
]

#: Below this |cos(ry)| the XYZ angles are in gimbal lock and rz is set to 0.
_GIMBAL = 1e-9


def axis_rotation(axis, degrees: float) -> np.ndarray:
    """3×3 rotation by ``degrees`` about ``axis`` (right-handed, Rodrigues' formula)."""
    n = np.asarray(axis, dtype=np.float64)
    n = n / np.linalg.norm(n)
    t = math.radians(degrees)
    c, s = math.cos(t), math.sin(t)
    x, y, z = n
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return c * np.eye(3) + s * k + (1.0 - c) * np.outer(n, n)


def euler_xyz(m: np.ndarray) -> tuple[float, float, float]:
    """``[rx, ry, rz]`` in degrees with Rz · Ry · Rx = ``m`` (ry in [-90, 90])."""
    cy = math.hypot(m[0, 0], m[1, 0])
    ry = math.atan2(-m[2, 0], cy)
    if cy > _GIMBAL:
        rx = math.atan2(m[2, 1], m[2, 2])
        rz = math.atan2(m[1, 0], m[0, 0])
    else:  # cos(ry) = 0: only rx - rz (or rx + rz) is defined; take rz = 0
        rx = math.atan2(-m[1, 2], m[1, 1])
        rz = 0.0
    return math.degrees(rx), math.degrees(ry), math.degrees(rz)


def _along(axis, k: int) -> float:
    """+1 or -1 when ``axis`` is exactly the k-th coordinate axis or its opposite, else 0."""
    others = [abs(float(a)) for i, a in enumerate(axis) if i != k]
    if any(others) or axis[k] == 0:
        return 0.0
    return 1.0 if axis[k] > 0 else -1.0


def compose_euler(rotate_deg, axis, degrees: float) -> tuple[float, float, float]:
    """XYZ angles of "turn by ``degrees`` about the world ``axis`` after ``rotate_deg``".

    The common cases stay exact and readable (a turn about Z adds to rz; about Y,
    when rz is 0, adds to ry; about X, when ry and rz are 0, adds to rx); any other
    is the XYZ decomposition of R_axis · R.
    """
    rx, ry, rz = (float(a) for a in rotate_deg)
    if sz := _along(axis, 2):
        return rx, ry, rz + sz * degrees
    if (sy := _along(axis, 1)) and rz == 0:
        return rx, ry + sy * degrees, rz
    if (sx := _along(axis, 0)) and ry == 0 and rz == 0:
        return rx + sx * degrees, ry, rz
    return euler_xyz(axis_rotation(axis, degrees) @ rotation_xyz((rx, ry, rz))[:3, :3])


def turntable_angles(t: Turntable) -> list[float]:
    """The angle of each frame in degrees: equal steps from 0."""
    n = t.frames
    if n == 1:
        return [0.0]
    steps = n - 1 if t.includes_end() else n
    return [float(t.degrees) * k / steps for k in range(n)]


def _vec(v) -> list[float]:
    return [float(x) for x in v]


def _rotate_point(m: np.ndarray, p, center) -> list[float]:
    c = np.asarray(center, dtype=np.float64)
    return _vec(c + m @ (np.asarray(p, dtype=np.float64) - c))


def still_objects(scene: Scene, t: Turntable, *, source=None) -> set[int]:
    """The indices of the objects ``t.still`` names (every object of a given name).

    Raises
    ------
    BatchError
        An index past the last object or a name no object has, naming
        ``turntable.still[k]`` and the scene's objects.
    """
    names = [o.name for o in scene.objects]
    out: set[int] = set()
    for k, ref in enumerate(t.still):
        if isinstance(ref, int):
            found = {ref} if ref < len(names) else set()
        else:
            found = {i for i, n in enumerate(names) if n == ref}
        if not found:
            listed = ", ".join(f"{i}: {n!r}" for i, n in enumerate(names)) or "none"
            raise BatchError(f"no object {json.dumps(ref)} in the scene; its objects are "
                             f"{listed}", source=source, location=f"turntable.still[{k}]")
        out |= found
    return out


def turntable_overrides(scene: Scene, t: Turntable, *, source=None) -> list[dict]:
    """One ``{JSON path: value}`` dict per frame of the turntable.

    Objects named in ``t.still`` get no override: they stay as the scene has them.
    ``source`` (the spec file) is for messages.
    """
    still = still_objects(scene, t, source=source)
    frames = []
    for angle in turntable_angles(t):
        if t.rotate == "camera":  # orbit the other way: the view turns like the objects would
            m = axis_rotation(t.axis, -angle)
            cam = scene.camera
            frames.append({
                "camera.position": _rotate_point(m, cam.position, t.center),
                "camera.target": _rotate_point(m, cam.target, t.center),
                "camera.up": _vec(m @ np.asarray(cam.up, dtype=np.float64)),
            })
            continue
        m = axis_rotation(t.axis, angle)
        out = {}
        for i, obj in enumerate(scene.objects):
            if i in still:
                continue
            tr = obj.transform
            out[f"objects[{i}].transform.rotate_deg"] = list(
                compose_euler(tr.rotate_deg, t.axis, angle)
            )
            if tuple(tr.translate) != tuple(t.center):
                out[f"objects[{i}].transform.translate"] = _rotate_point(m, tr.translate, t.center)
        frames.append(out)
    return frames


def _catmull_rom(p0, p1, p2, p3, t: float) -> np.ndarray:
    # Uniform Catmull-Rom: passes through p1 at t = 0 and p2 at t = 1.
    t2, t3 = t * t, t * t * t
    return 0.5 * (
        2.0 * p1
        + (p2 - p0) * t
        + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2
        + (3.0 * p1 - p0 - 3.0 * p2 + p3) * t3
    )


CAMERA_FIELDS = ("position", "target", "up", "fov_y_deg")


def camera_path_overrides(scene: Scene, path: CameraPath) -> list[dict]:
    """One ``{JSON path: value}`` dict per frame; keys are spaced evenly in time.

    A field no key sets keeps the scene camera's value (and is not overridden).
    """
    fields = [f for f in CAMERA_FIELDS if any(getattr(k, f) is not None for k in path.keys)]
    base = scene.camera
    keys = {
        f: [np.atleast_1d(np.asarray(
            getattr(k, f) if getattr(k, f) is not None else getattr(base, f), dtype=np.float64
        )) for k in path.keys]
        for f in fields
    }
    m = len(path.keys)
    frames = []
    for k in range(path.frames):
        u = k * (m - 1) / (path.frames - 1)
        i = min(int(math.floor(u)), m - 2)
        t = u - i
        out = {}
        for f in fields:
            pts = keys[f]
            if path.interpolation == "linear":
                v = pts[i] + (pts[i + 1] - pts[i]) * t
            else:
                v = _catmull_rom(pts[max(i - 1, 0)], pts[i], pts[i + 1], pts[min(i + 2, m - 1)], t)
            out[f"camera.{f}"] = float(v[0]) if f == "fov_y_deg" else _vec(v)
        frames.append(out)
    return frames
