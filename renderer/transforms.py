"""Camera and transform matrices (float64 NumPy, column vectors: p' = M @ p).

Conventions: right-handed world, OpenGL view space (camera looks down -Z),
clip space with w = -z_view for perspective, NDC in [-1, 1]^3, and screen
space with x to the right, y *down*, row 0 at the top, pixel centres at +0.5.
"""

from __future__ import annotations

import math

import numpy as np


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n == 0.0:
        raise ValueError(f"{what} must be a non-zero finite vector, got {v.tolist()}")
    return v / n


def look_at(eye, target, up) -> np.ndarray:
    """World-to-view matrix of a camera at ``eye`` looking at ``target``.

    Parameters
    ----------
    eye, target, up : array_like, shape (3,)
        Camera position, the point it looks at, and the approximate up direction.

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        Rows are the camera's right, up and backward axes (f = forward):
        r = f × up, u = r × f, and the view looks down -Z.
    """
    eye = np.asarray(eye, dtype=np.float64)
    f = _unit(np.asarray(target, dtype=np.float64) - eye, "target - position")
    r = np.cross(f, _unit(np.asarray(up, dtype=np.float64), "up"))
    if np.linalg.norm(r) < 1e-9:  # up parallel to the view: pick any perpendicular
        alt = np.array([0.0, 0.0, 1.0]) if abs(f[1]) > 0.9 else np.array([0.0, 1.0, 0.0])
        r = np.cross(f, alt)
    r = _unit(r, "right axis")
    u = np.cross(r, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = r, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective projection; ``fov_y_deg`` is the vertical field of view.

    x_ndc = x_v / (-z_v tan(fov/2) aspect), y_ndc = y_v / (-z_v tan(fov/2)),
    w_clip = -z_v (the eye-space depth).
    """
    t = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = t / aspect
    m[1, 1] = t
    m[2, 2] = -(far + near) / (far - near)
    m[2, 3] = -2.0 * far * near / (far - near)
    m[3, 2] = -1.0
    return m


def orthographic(height: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL orthographic projection of a view ``height`` world units tall."""
    m = np.eye(4)
    m[0, 0] = 2.0 / (height * aspect)
    m[1, 1] = 2.0 / height
    m[2, 2] = -2.0 / (far - near)
    m[2, 3] = -(far + near) / (far - near)
    return m


def viewport(width: int, height: int) -> np.ndarray:
    """NDC (x, y) to pixel coordinates: x_s = (x+1) W/2, y_s = (1-y) H/2 (row 0 on top)."""
    m = np.eye(3)
    m[0, 0], m[0, 2] = width / 2.0, width / 2.0
    m[1, 1], m[1, 2] = -height / 2.0, height / 2.0
    return m


def rotation_xyz(rotate_deg) -> np.ndarray:
    """Rotation applying X, then Y, then Z (degrees): R = Rz · Ry · Rx, as 4×4."""
    rx, ry, rz = (math.radians(a) for a in rotate_deg)
    cx, sx, cy, sy, cz, sz = (
        math.cos(rx),
        math.sin(rx),
        math.cos(ry),
        math.sin(ry),
        math.cos(rz),
        math.sin(rz),
    )
    mx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    my = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    mz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = mz @ my @ mx
    return m


def model_matrix(translate=(0, 0, 0), rotate_deg=(0, 0, 0), scale=1.0) -> np.ndarray:
    """Object-to-world matrix T · R · S (scale a number or three numbers)."""
    s = np.broadcast_to(np.asarray(scale, dtype=np.float64), (3,))
    m = rotation_xyz(rotate_deg)
    m[:3, :3] = m[:3, :3] * s  # R · S: scale the columns
    m[:3, 3] = np.asarray(translate, dtype=np.float64)
    return m


def normal_matrix(model: np.ndarray) -> np.ndarray:
    """Inverse-transpose of the upper 3×3: transforms normals under non-uniform scale."""
    return np.linalg.inv(np.asarray(model, dtype=np.float64)[:3, :3]).T


def uv_affine(scale=(1.0, 1.0), offset=(0.0, 0.0), rotation_deg=0.0) -> np.ndarray:
    """UV transform as 6 numbers: scale, then offset, then rotate about (0.5, 0.5).

    p = diag(scale) · (u, v) + offset;  (u', v') = R(θ) · (p - c) + c with c = (0.5, 0.5),
    θ counter-clockwise. Returns ``[a, b, c, d, e, f]`` with u' = a u + b v + c and
    v' = d u + e v + f.
    """
    cs, sn = math.cos(math.radians(rotation_deg)), math.sin(math.radians(rotation_deg))
    su, sv = scale
    r = np.array([[cs, -sn], [sn, cs]])
    lin = r @ np.diag([su, sv])
    t = r @ (np.asarray(offset, np.float64) - 0.5) + 0.5
    return np.array([lin[0, 0], lin[0, 1], t[0], lin[1, 0], lin[1, 1], t[1]], np.float32)
