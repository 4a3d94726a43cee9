"""Shadow maps of directional and point lights: the depth render from the light, and the lookup.

Light space. For a light travelling along unit d, an orthographic view fitted to
the bounding sphere (c, R) of all geometry: eye e = c - 2R' d looking at c, view
height 2R', near R', far 3R' with R' = R + 2 texels, so every caster and receiver
is inside; c is the mean vertex, so R and the texel size stay fixed as an object
turns. The centre is snapped to the texel grid
of the light's image plane, so the map does not shimmer as objects move. The map
holds, per texel, the eye depth z = -V[2]·[p, 1] of the nearest surface.

Lookup uses that very V and P (stored per map as M = P V and the depth row):
with g the unit geometric normal turned toward the light, t the texel size in
world units and cos θ = |g·l|,

    q  = p + o t g                             (normal offset, o texels)
    b  = t (β + σ tan θ)                        (constant + slope-scaled bias)
    (x, y) = ((M q)_x + 1) S/2, (1 - (M q)_y) S/2
    lit(q) ⇔ z(q) - b ≤ map[⌊y⌋, ⌊x⌋]           (outside the map: lit)

and percentage-closer filtering averages lit() over taps around (x, y): one
(off), a 3×3 or 5×5 block one texel apart, or a 16-point Poisson disc of radius
r texels. Compare, then average: the result is the lit fraction in [0, 1].

Point lights: a cube map of six perspective faces looking down ±X, ±Y, ±Z from the
light L, each with a field of view a little wider than 90° (tan of the half-angle
a = S / (S - 2m), m margin texels), so the filter taps of a point near a face's edge
stay on that face. A point p uses the face of the major axis of p - L; there, eye
depth z = -V[2]·[p, 1], the texel size is t = (2a / S) z, and x, y come from the
perspective divide of M q. Everything else is as above.
"""

from __future__ import annotations

import hashlib
import math
import threading
from typing import NamedTuple

import numpy as np
from numba import njit

from . import config as C
from . import layout as L
from .clip import setup_triangles
from .raster import VisibilityBuffer, bin_triangles, rasterize
from .shadow_raster import render_depth_ortho
from .threads import parallel_for
from .transforms import look_at, orthographic, perspective
from .vertex import to_clip

_0 = np.float32(0.0)
_1 = np.float32(1.0)

#: A 16-point Poisson disc in the unit disc (minimum spacing about 0.38).
POISSON = np.array(
    [
        (-0.9420, -0.3991), (0.9456, -0.7689), (-0.0942, -0.9294), (0.3450, 0.2939),
        (-0.9159, 0.4577), (-0.8154, -0.8791), (-0.3828, 0.2768), (0.9748, 0.7565),
        (0.4432, -0.9751), (0.5374, -0.4737), (-0.2650, -0.4189), (0.7920, 0.1909),
        (-0.2419, 0.9971), (-0.8141, 0.9144), (0.1998, 0.7864), (0.1438, -0.1410),
    ],
    np.float32,
) * np.float32(0.995)  # strictly inside the unit disc

#: No shadow maps: a 1×1×1 map and one row (never read).
NO_MAPS = np.full((1, 1, 1), np.inf, np.float32)
NO_ROWS = np.zeros((1, L.SMAP_STRIDE), np.float32)
#: Edge of the blocks whose depth range lets PCF skip its taps (see :func:`block_ranges`).
BLOCK = 8
NO_BLOCKS = np.zeros((1, 1, 1, 2), np.float32)


class ShadowMaps(NamedTuple):
    """The lights of one render and their shadow maps (a kernel bundle).

    ``lights`` are the light rows with each shadowed light's first map index filled
    in, ``maps`` (n, S, S) float32, their ``blocks`` (depth range per BLOCK², see
    :func:`block_ranges`) and ``rows`` (n, SMAP_STRIDE), one
    :data:`renderer.layout.SHADOW_MAP` row per map.
    """

    maps: np.ndarray
    rows: np.ndarray
    lights: np.ndarray
    blocks: np.ndarray = NO_BLOCKS

    @property
    def count(self) -> int:
        """How many maps there are."""
        return 0 if self.maps is NO_MAPS else len(self.maps)


def bounding_sphere(positions: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (the mean vertex) and radius (farthest vertex from it) of a point set.

    The mean moves rigidly with a rotating object and the radius does not change,
    so the light's frame, and its texel size, stay put as an object turns.
    """
    p = np.asarray(positions, np.float64)
    if len(p) == 0:
        return np.zeros(3), 1.0
    c = p.mean(axis=0)
    r = float(np.sqrt(((p - c) ** 2).sum(axis=1).max()))
    return c, max(r, 1e-6)


def light_frame(direction, centre, radius: float, size: int):
    """View V, projection P, far distance and texel size of a light's map.

    The centre is snapped to the texel grid of the light's image plane.
    """
    d = np.asarray(direction, np.float64)
    d = d / np.linalg.norm(d)
    r_ext = radius * (1.0 + 4.0 / size) + 1e-6  # a two-texel margin each side
    texel = 2.0 * r_ext / size
    up = (0.0, 0.0, 1.0) if abs(d[1]) > 0.99 else (0.0, 1.0, 0.0)
    v0 = look_at(centre - 2.0 * r_ext * d, centre, up)
    # Snap: move the centre within the image plane to a whole number of texels.
    cx, cy = v0[0, :3] @ centre, v0[1, :3] @ centre
    snapped = (
        centre
        + (np.round(cx / texel) * texel - cx) * v0[0, :3]
        + (np.round(cy / texel) * texel - cy) * v0[1, :3]
    )
    view = look_at(snapped - 2.0 * r_ext * d, snapped, up)
    proj = orthographic(2.0 * r_ext, 1.0, r_ext, 3.0 * r_ext)
    return view, proj, 3.0 * r_ext, texel


#: The cube faces of a point light, in map order: (forward, up).
CUBE_FACES = (
    ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    ((-1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
)


def cube_margin(settings) -> int:
    """Texels each cube face extends past 90°: the filter's reach plus one."""
    reach = {L.PCF_OFF: 0.0, L.PCF_3X3: 1.0, L.PCF_5X5: 2.0}.get(
        int(settings[L.SHADOW_PCF]), settings[L.SHADOW_POISSON_RADIUS])
    return int(math.ceil(reach + settings[L.SHADOW_NORMAL_OFFSET])) + 2


def cube_frame(light, face: int, centre, radius: float, size: int, margin: int):
    """View V, projection P, near, far and texel size per unit depth of one cube face.

    Far reaches the far side of the geometry's bounding sphere (c, R); near is a
    thousandth of it (a caster closer to the light than that casts nothing).
    """
    fwd, up = CUBE_FACES[face]
    light = np.asarray(light, np.float64)
    far = float(np.linalg.norm(np.asarray(centre) - light)) + 1.01 * radius + 1e-6
    near = far * 1e-3
    a = size / (size - 2.0 * margin)  # tan of the half field of view
    view = look_at(light, light + np.asarray(fwd), up)
    proj = perspective(math.degrees(2.0 * math.atan(a)), 1.0, near, far)
    return view, proj, near, far, 2.0 * a / size


def render_depth(positions, triangles, view, proj, size: int, far: float,
                 near: float | None = None, cancel=None) -> np.ndarray:
    """Eye depth of the nearest surface per texel (inf where none), float32 (S, S).

    The renderer's own pipeline: vertex stage, clipping, binning and rasterization
    at texel centres, with no back-face culling (any face may cast). ``near``
    defaults to the near plane of an orthographic ``proj``. A set ``cancel`` flag
    stops the rasterizer between tiles (the map is then incomplete).
    """
    clip, depth = to_clip(positions, view, proj)
    near = _near_of(proj) if near is None else near
    tris = setup_triangles(clip, depth, triangles, size, size, near, far, False)
    vbuf = VisibilityBuffer(size, size)
    rasterize(tris, bin_triangles(tris), vbuf, far, cancel=cancel)
    return np.array(vbuf.depth, np.float32)  # a copy: the buffer goes back to the pool


def _near_of(proj) -> float:
    # OpenGL orthographic: m22 = -2/(f-n), m23 = -(f+n)/(f-n) → n = (m23 + 1)/m22.
    return float((proj[2, 3] + 1.0) / proj[2, 2])


def block_ranges(maps: np.ndarray) -> np.ndarray:
    """(min, max) depth of every BLOCK × BLOCK block of each map: (n, ⌈S/B⌉, ⌈S/B⌉, 2).

    A filter whose taps all fall in blocks with max < z - bias… is decided without
    them: every tap of a receiver at depth z ≤ min is lit, and every tap with z > max
    is shadowed, so PCF can skip its taps and stay exact. Blocks at the right and
    bottom edges cover only the texels inside the map.
    """
    n, s, _ = maps.shape
    b = -(-s // BLOCK)
    out = np.empty((n, b, b, 2), np.float32)
    parallel_for(_block_ranges, n * b, np.ascontiguousarray(maps, np.float32), out)
    return out


@njit(**C.KERNEL)
def _block_ranges(start, step, maps, out):
    # One row of blocks per item: min and max over the block's texels.
    s = maps.shape[1]
    b = out.shape[1]
    for item in range(start, maps.shape[0] * b, step):
        m, by = item // b, item % b
        y1 = min(s, (by + 1) * BLOCK)
        for bx in range(b):
            x1 = min(s, (bx + 1) * BLOCK)
            lo = np.float32(np.inf)
            hi = -np.float32(np.inf)
            for y in range(by * BLOCK, y1):
                for x in range(bx * BLOCK, x1):
                    v = maps[m, y, x]
                    lo = min(lo, v)
                    hi = max(hi, v)
            out[m, by, bx, 0] = lo
            out[m, by, bx, 1] = hi


def _row(view, proj, size, texel, settings, light=None) -> np.ndarray:
    st = L.SHADOW.unpack(settings)
    return L.SHADOW_MAP.pack(
        clip=(proj @ view).reshape(16), depth_row=-view[2], size=size, pcf=int(st["pcf"]),
        texel=texel, bias=st["bias"], slope_bias=st["slope_bias"],
        normal_offset=st["normal_offset"], poisson_radius=st["poisson_radius"],
        cube=light is not None, light=(0.0, 0.0, 0.0) if light is None else light,
    )


_cache_lock = threading.Lock()
_cache: dict = {}


def _key(inputs, dirs, settings) -> bytes:
    h = hashlib.blake2b(digest_size=16)
    for a in (inputs.positions, inputs.triangles, dirs, settings):
        h.update(np.ascontiguousarray(a).view(np.uint8).reshape(-1))
    return h.digest()


def _casters(lights: np.ndarray) -> np.ndarray:
    # The directional and point lights that cast shadows.
    kinds = lights[:, L.LIGHT_KIND]
    return ((kinds == L.LIGHT_DIRECTIONAL) | (kinds == L.LIGHT_POINT)) & (
        lights[:, L.LIGHT_SHADOWS] != 0.0)


def uses_shadows(inputs) -> bool:
    """Are shadows on and cast by some light (that is, does a render make shadow maps)?"""
    return (bool(inputs.flags[L.FLAG_SHADOWS]) and len(inputs.triangles) > 0
            and bool(_casters(inputs.lights).any()))


def shadow_maps(inputs, cancel=None) -> ShadowMaps:
    """The shadow maps of every light that casts shadows, for one render.

    A directional light gets one orthographic map, a point light six cube faces
    (consecutive maps; the light row's ``LIGHT_MAP`` is the first). None are made
    when shadows are off (``FLAG_SHADOWS``) or no light casts them. The last scene's
    maps are kept: a render that changes only materials, the camera or the image
    reuses them. A set ``cancel`` flag (uint8 (1,)) stops the build between bands or
    tiles; the maps are then incomplete and are not kept.
    """
    lights = inputs.lights.copy()
    lights[:, L.LIGHT_MAP] = -1.0
    if not uses_shadows(inputs):
        return ShadowMaps(NO_MAPS, NO_ROWS, lights)
    kinds = lights[:, L.LIGHT_KIND]
    want = _casters(lights)
    settings = inputs.shadow_settings
    size = int(settings[L.SHADOW_RESOLUTION])
    idx = np.flatnonzero(want)
    vectors = lights[idx][:, [L.LIGHT_KIND, L.LIGHT_VECTOR, L.LIGHT_VECTOR + 1,
                               L.LIGHT_VECTOR + 2]].copy()  # kind and direction or position
    count = np.where(kinds[idx] == L.LIGHT_POINT, len(CUBE_FACES), 1)
    first = np.concatenate([[0], np.cumsum(count)[:-1]])
    key = _key(inputs, vectors, settings)
    with _cache_lock:
        hit = _cache.get(key)
    if hit is None:
        centre, radius = bounding_sphere(inputs.positions)
        maps = np.empty((int(count.sum()), size, size), np.float32)
        rows = np.empty((len(maps), L.SMAP_STRIDE), np.float32)
        margin = cube_margin(settings)
        for k, (kind, *v) in enumerate(vectors):
            m = first[k]
            if kind == L.LIGHT_DIRECTIONAL:
                view, proj, far, texel = light_frame(v, centre, radius, size)
                # The frame encloses every vertex: the depth-only path, no clipping.
                maps[m] = render_depth_ortho(inputs.positions, inputs.triangles, view, proj,
                                             size, cancel)
                rows[m] = _row(view, proj, size, texel, settings)
            else:
                for f in range(len(CUBE_FACES)):
                    view, proj, near, far, texel = cube_frame(v, f, centre, radius, size,
                                                              margin)
                    maps[m + f] = render_depth(inputs.positions, inputs.triangles, view, proj,
                                               size, far, near, cancel)
                    rows[m + f] = _row(view, proj, size, texel, settings, light=v)
            if cancel is not None and cancel[0]:
                return ShadowMaps(maps, rows, lights)  # incomplete: the caller stops
        hit = (maps, rows, block_ranges(maps))
        with _cache_lock:
            _cache.clear()  # one scene's maps at a time: they can be large
            _cache[key] = hit
    lights[idx, L.LIGHT_MAP] = first.astype(np.float32)
    return ShadowMaps(hit[0], hit[1], lights, hit[2])


@njit(**C.FAST_HELPER)
def _cube_face(dx, dy, dz):
    # The face of the major axis of d, in CUBE_FACES order (+X -X +Y -Y +Z -Z).
    ax, ay, az = abs(dx), abs(dy), abs(dz)
    if ax >= ay and ax >= az:
        return 0 if dx > 0.0 else 1
    if ay >= az:
        return 2 if dy > 0.0 else 3
    return 4 if dz > 0.0 else 5


@njit(**C.FAST_HELPER)
def _lit(maps, m, size, x, y, z):
    # One tap: lit when outside the map or not behind the stored depth.
    if x < 0.0 or y < 0.0 or x >= size or y >= size:
        return _1
    return _1 if z <= maps[m, int(y), int(x)] else _0


@njit(**C.INLINE)
def _decided(maps, blocks, m, size, x, y, z, reach):
    # 1 or 0 when every tap within ``reach`` texels of (x, y) is lit, or every one is
    # shadowed, by the blocks' depth ranges; -1 when the taps must be taken (or one
    # could fall outside the map).
    x0, x1 = int(x - reach), int(x + reach)
    y0, y1 = int(y - reach), int(y + reach)
    if x - reach < 0.0 or y - reach < 0.0 or x1 >= size or y1 >= size:
        return -_1
    lo = np.float32(np.inf)
    hi = -np.float32(np.inf)
    for by in range(y0 // BLOCK, y1 // BLOCK + 1):
        for bx in range(x0 // BLOCK, x1 // BLOCK + 1):
            lo = min(lo, blocks[m, by, bx, 0])
            hi = max(hi, blocks[m, by, bx, 1])
    if z <= lo:
        return _1
    if z > hi:
        return _0
    return -_1


@njit(**C.INLINE)
def visibility(maps, blocks, rows, m, px, py, pz, gx, gy, gz, lx, ly, lz):
    """Lit fraction in [0, 1] of world point p under shadow map m.

    g is the geometric normal (any length), l the unit direction toward the light.
    ``blocks`` are the maps' block depth ranges (:func:`block_ranges`), or
    ``NO_BLOCKS`` to take every tap.
    """
    gl = math.sqrt(gx * gx + gy * gy + gz * gz)
    if gl == 0.0:
        return _1
    gx, gy, gz = gx / gl, gy / gl, gz / gl
    c = gx * lx + gy * ly + gz * lz
    if c < 0.0:  # offset toward the light's side of the surface
        gx, gy, gz, c = -gx, -gy, -gz, -c
    c = max(c, np.float32(0.05))
    tan_t = min(math.sqrt(max(_1 - c * c, _0)) / c, np.float32(20.0))
    cube = rows[m, L.SMAP_CUBE] != 0.0
    t = rows[m, L.SMAP_TEXEL]
    d = L.SMAP_DEPTH_ROW
    if cube:  # the face of p - L's major axis; texels grow with eye depth
        q = L.SMAP_LIGHT
        m += _cube_face(px - rows[m, q], py - rows[m, q + 1], pz - rows[m, q + 2])
        zp = rows[m, d] * px + rows[m, d + 1] * py + rows[m, d + 2] * pz + rows[m, d + 3]
        if zp <= 0.0:
            return _1
        t *= zp
    off = rows[m, L.SMAP_NORMAL_OFFSET] * t
    qx, qy, qz = px + off * gx, py + off * gy, pz + off * gz
    k = L.SMAP_CLIP
    cx = rows[m, k] * qx + rows[m, k + 1] * qy + rows[m, k + 2] * qz + rows[m, k + 3]
    cy = rows[m, k + 4] * qx + rows[m, k + 5] * qy + rows[m, k + 6] * qz + rows[m, k + 7]
    z = rows[m, d] * qx + rows[m, d + 1] * qy + rows[m, d + 2] * qz + rows[m, d + 3]
    if cube:  # perspective divide: w = eye depth
        if z <= 0.0:
            return _1
        cx /= z
        cy /= z
    z -= t * (rows[m, L.SMAP_BIAS] + rows[m, L.SMAP_SLOPE_BIAS] * tan_t)
    size = rows[m, L.SMAP_SIZE]
    x = (cx + _1) * np.float32(0.5) * size
    y = (_1 - cy) * np.float32(0.5) * size
    kind = int(rows[m, L.SMAP_PCF])
    if kind == L.PCF_OFF:
        return _lit(maps, m, size, x, y, z)
    radius = rows[m, L.SMAP_POISSON_RADIUS]
    if blocks.shape[1] > 1:  # all taps one way: decided without them (exact)
        reach = radius if kind == L.PCF_POISSON else np.float32(1 if kind == L.PCF_3X3 else 2)
        dd = _decided(maps, blocks, m, size, x, y, z, reach)
        if dd >= 0.0:
            return dd
    if kind == L.PCF_POISSON:
        s = _0
        for k in range(POISSON.shape[0]):
            s += _lit(maps, m, size, x + radius * POISSON[k, 0], y + radius * POISSON[k, 1], z)
        return s / np.float32(POISSON.shape[0])
    h = 1 if kind == L.PCF_3X3 else 2
    s = _0
    for j in range(-h, h + 1):
        for i in range(-h, h + 1):
            s += _lit(maps, m, size, x + i, y + j, z)
    return s / np.float32((2 * h + 1) * (2 * h + 1))
