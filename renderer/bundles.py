"""The named tuples of arrays the kernels take, one per kind of data.

A kernel takes a few of these instead of dozens of arrays, and every array has one
name everywhere: ``geo.positions``, ``tex.meta``, ``mat.rows``. Numba passes a named
tuple by value and folds its field access away, so a bundle costs nothing at run
time. Per-render bundles are made once (:func:`renderer.pipeline.prepare`):

- :class:`Geometry` (the merged world-space mesh), :class:`renderer.inputs.Textures`,
  :class:`Materials` (rows, slots, noise rows and what is derived from them once),
  :class:`renderer.shadow.ShadowMaps` (lights and their maps), :class:`Look` (the
  scene-wide rows) and :class:`View` (the camera);

and per pass and sample:

- :class:`Samples` (the visibility buffer, where its samples lie, and the pass's
  frame) and :class:`GBuffer` (what one pass leaves per sample for the next).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import layout as L


class Geometry(NamedTuple):
    """The world-space mesh of every object, merged; rows index the vertex arrays."""

    positions: np.ndarray  # (V, 3) float32
    normals: np.ndarray  # (V, 3) float32, unit
    uvs: np.ndarray  # (V, 2) float32
    tangents: np.ndarray  # (V, 4) float32: unit tangent and handedness sign
    triangles: np.ndarray  # (T, 3) int32
    tri_material: np.ndarray  # (T,) int32: the triangle's material row
    object_xf: np.ndarray  # (n_mat, 12) float32: its object's world → object map, [A | t]
    material_object: np.ndarray  # (n_mat,) int32: the object of each material row


class Materials(NamedTuple):
    """Per material row (an object has one per material its faces use): the material,
    its texture slots and noise row, and values derived once."""

    rows: np.ndarray  # (n_mat, MAT_STRIDE) float32, renderer.layout.MATERIAL
    slots: np.ndarray  # (n_mat, N_SLOTS, SLOT_STRIDE) float32, renderer.layout.SLOT
    noise: np.ndarray  # (n_mat, NOISE_STRIDE) float32, renderer.layout.NOISE
    spec_cut: np.ndarray  # (n_mat,) float32: (n·h)^shininess < SPEC_CUTOFF below it
    glint_cut: np.ndarray  # (n_mat,) float32: the same for the glint's exponent
    spec_shares: np.ndarray  # (n_mat,) int32: the specular map uses the diffuse footprint
    nm_shares: np.ndarray  # (n_mat,) int32: the normal map uses the diffuse footprint


class Look(NamedTuple):
    """The scene-wide rows: switches, background, environment and toon style."""

    flags: np.ndarray  # (N_FLAGS,) int32, renderer.layout.FLAGS
    background: np.ndarray  # (BG_STRIDE,) float32
    environment: np.ndarray  # (ENV_STRIDE,) float32
    toon: np.ndarray  # (TOON_STRIDE,) float32


class View(NamedTuple):
    """The camera: eye, unit forward, the image's right and up directions (world)."""

    eye: np.ndarray  # (3,) float32
    fwd: np.ndarray  # (3,) float32
    right: np.ndarray  # (3,) float32
    up: np.ndarray  # (3,) float32
    ortho: bool


class Samples(NamedTuple):
    """One sample per pixel of a pass: the visibility buffer, the original triangle and
    barycentrics of each screen triangle, the samples' offsets, and the pass's frame."""

    sid: np.ndarray  # (H, W) int32: screen triangle, -1 = background
    l1: np.ndarray  # (H, W) float32: barycentric λ1 of the screen triangle
    l2: np.ndarray  # (H, W) float32: λ2
    depth: np.ndarray  # (H, W) float32: eye depth, inf = background
    tri: np.ndarray  # (S,) int32: screen triangle → original triangle
    bary: np.ndarray  # (S, 9) float32: its vertices' barycentrics in the original
    jitter: np.ndarray  # (H, W, 2) float32 offsets from the pixel centres (if jittered)
    jittered: bool
    scale_x: float  # this pass's pixel in full-resolution pixels (preview passes)
    scale_y: float
    full_w: float  # the full-resolution image the background is laid out in
    full_h: float


class GBuffer(NamedTuple):
    """Per sample, what the noise and shading passes leave for the passes after them.

    ``surface``: the final shading normal and the view vector (renderer.layout.SURFACE;
    crystal and toon passes), ``albedo`` (toon passes), ``noise`` (renderer.layout.
    NOISE_SAMPLE), ``alpha`` the coverage; a 1-pixel dummy where a pass needs none.
    """

    surface: np.ndarray  # (H, W, SURF_STRIDE) float32
    albedo: np.ndarray  # (H, W, 3) float32
    noise: np.ndarray  # (H, W, NZ_STRIDE) float32
    alpha: np.ndarray  # (H, W) float32
    want_alpha: bool


#: 1-pixel stand-ins for buffers a pass does not use (never read).
NO_SURFACE = np.zeros((1, 1, L.SURF_STRIDE), np.float32)
NO_ALBEDO = np.zeros((1, 1, 3), np.float32)
NO_NOISE = np.zeros((1, 1, L.NZ_STRIDE), np.float32)
NO_ALPHA = np.zeros((1, 1), np.float32)
