"""Slow NumPy references the renderer is checked against."""

from __future__ import annotations

import math

import numpy as np


def camera_rays(width, height, position, target, up, fov_y_deg):
    """Unit ray directions through pixel centres (row 0 on top) and the forward axis."""
    eye = np.asarray(position, float)
    f = np.asarray(target, float) - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    t = math.tan(math.radians(fov_y_deg) / 2)
    aspect = width / height
    xs = ((np.arange(width) + 0.5) / width * 2 - 1) * t * aspect
    ys = (1 - (np.arange(height) + 0.5) / height * 2) * t
    X, Y = np.meshgrid(xs, ys)
    d = f + X[..., None] * r + Y[..., None] * u
    return d / np.linalg.norm(d, axis=-1, keepdims=True), f


def ray_sphere(origin, dirs, centre, radius):
    """Nearest positive hit distance along each ray (inf on a miss)."""
    oc = np.asarray(origin, float) - np.asarray(centre, float)
    b = dirs @ oc
    c = oc @ oc - radius * radius
    disc = b * b - c
    t = -b - np.sqrt(np.maximum(disc, 0))
    return np.where((disc >= 0) & (t > 0), t, np.inf)


def bilinear(img, u, v, wrap="repeat"):
    """Bilinear texture lookup, v = 0 at the bottom row, texel centres at half-integers."""
    h, w = img.shape[:2]
    if wrap == "repeat":
        u, v = u - np.floor(u), v - np.floor(v)
    else:
        u, v = np.clip(u, 0, 1), np.clip(v, 0, 1)
    x = u * w - 0.5
    y = (1 - v) * h - 0.5
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]

    def idx(i, n):
        return np.mod(i, n) if wrap == "repeat" else np.clip(i, 0, n - 1)

    xa, xb, ya, yb = idx(x0, w), idx(x0 + 1, w), idx(y0, h), idx(y0 + 1, h)
    img = img.reshape(h, w, -1)
    top = img[ya, xa] * (1 - fx) + img[ya, xb] * fx
    bot = img[yb, xa] * (1 - fx) + img[yb, xb] * fx
    return top * (1 - fy) + bot * fy
