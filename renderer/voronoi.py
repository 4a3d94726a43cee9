"""Tileable 2D Voronoi ("cellular") normal maps: facets with tilted normals and bevels.

Geometry, in *cell units* on a periodic grid of ``cells_x × cells_y`` cells:

- cell (i, j) holds one feature point c_ij = (i, j) + ½ + jitter · (h - ½), with
  h ∈ [0, 1)² from an integer hash of (i, j, seed): with jitter ≤ 1 it stays inside
  its cell, and the grid repeats, c_{i + cells_x, j} = c_ij + (cells_x, 0);
- pixel (x, y) of a W × H map sits at uv = ((x + ½) / W, 1 - (y + ½) / H) (row 0 is
  the top, v = 0 the bottom) and looks up the point p = (u · cells_x, v · cells_y),
  optionally warped by Perlin noise, p += warp · (N₁(uv), N₂(uv)), with noise of
  integer period so the warp tiles too;
- F1 ≤ F2 are the distances from p to the nearest and second-nearest feature point
  a, b of the periodic point set, and the distance to the nearest Voronoi edge is
  e = min_{b ≠ a} ((a + b)/2 - p) · (b - a) / |b - a|, the distance from p to the
  bisector of a and b (the cell of a is the intersection of those half-planes).

The search visits rings of cells around p's cell (Chebyshev radius r = 0, 1, …).
A point beyond ring r is at least L_r = r + m away, m = p's distance to its own
cell's border; so F1, F2 are final once F2 ≤ L_r, and, as the bisector of a and a
point at distance D is at least (D - F1)/2 from p, e is final once e ≤ (L_r - F1)/2.
Every lookup uses the pixel's position inside one tile (cell indices wrap modulo the
grid), so the left and right, top and bottom borders continue each other exactly.

Normals (tangent space, OpenGL convention: +x toward +u = right, +y toward +v = the
*top* row of the image, +z out of the surface). Each cell's facet normal leans by
an angle θ at a random azimuth φ:

- ``"uniform"``: θ uniform in [0, tilt];
- ``"cone"``: uniform over the spherical cap of half-angle tilt (cos θ uniform in
  [cos tilt, 1]);
- ``"fixed"``: θ = tilt.

Within the bevel band e < w (edge width) the surface rounds down toward the edge:
with t = 1 - e/w and lean α = edge_tilt · t^softness toward the outward direction
d = (b - a)/|b - a|, the slopes add (height fields compose),
n ∝ (n_x/n_z + tan α d_x, n_y/n_z + tan α d_y, 1). Softness 1 ramps the lean linearly;
above 1 the bevel starts more gently (no crease where it meets the facet).

With tilt 0 and no bevel every pixel is exactly (0, 0, 1), which
:func:`encode_normals` writes as (128, 128, 255).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import config as C
from .noise import fractal3
from .threads import claim, parallel_items
from .warm import ensure

__all__ = [
    "DISTRIBUTIONS",
    "cell_hash",
    "feature_table",
    "padded_points",
    "cellular",
    "bake_voronoi_normals",
    "voronoi_features",
    "encode_normals",
    "decode_normals",
]

#: Tilt distributions by name (the kernel takes the integer).
DIST_UNIFORM = 0
DIST_CONE = 1
DIST_FIXED = 2
DISTRIBUTIONS = {"uniform": DIST_UNIFORM, "cone": DIST_CONE, "fixed": DIST_FIXED}

#: Ring radius the neighbour search never exceeds (the bounds above stop it by 3 or 4
#: for any jitter ≤ 1; this only guards the loop).
MAX_RING = 8
#: Octaves, persistence and lacunarity of the warp noise.
WARP_OCTAVES = 2
WARP_PERSISTENCE = 0.5
WARP_LACUNARITY = 2.0

# Hash channels: the four random numbers of a cell.
_CH_X, _CH_Y, _CH_TILT, _CH_AZIMUTH, _CH_WARP = 0, 1, 2, 3, 4

_M32 = np.uint64(0xFFFFFFFF)
_INV32 = 1.0 / 4294967296.0


@njit(**C.INLINE)
def _mix32(h):
    # MurmurHash3's 32-bit finaliser: a bijection of 32-bit words with full avalanche.
    h = h & _M32
    h ^= h >> np.uint64(16)
    h = (h * np.uint64(0x85EBCA6B)) & _M32
    h ^= h >> np.uint64(13)
    h = (h * np.uint64(0xC2B2AE35)) & _M32
    h ^= h >> np.uint64(16)
    return h


@njit(**C.INLINE)
def cell_hash(i, j, seed, channel):
    """A 32-bit hash of the integers (i, j, seed, channel), as uint64 in [0, 2³²).

    Each argument enters through a bijective mix, so cells, seeds and channels
    give unrelated values. Only the low 32 bits of each argument count.
    """
    h = _mix32(np.uint64(channel) + np.uint64(0x9E3779B9))
    h = _mix32(h ^ (np.uint64(seed) & _M32))
    h = _mix32(h ^ (np.uint64(i) & _M32))
    return _mix32(h ^ (np.uint64(j) & _M32))


@njit(**C.INLINE)
def _unit(i, j, seed, channel):
    # A hash as a float in [0, 1).
    return float(cell_hash(i, j, seed, channel)) * _INV32


@njit(**C.JIT)
def _features(cells_x, cells_y, jitter, seed, tilt, dist, points, normals):
    for j in range(cells_y):
        for i in range(cells_x):
            points[j, i, 0] = 0.5 + jitter * (_unit(i, j, seed, _CH_X) - 0.5)
            points[j, i, 1] = 0.5 + jitter * (_unit(i, j, seed, _CH_Y) - 0.5)
            h = _unit(i, j, seed, _CH_TILT)
            if dist == DIST_CONE:
                # Uniform over the cap: cos θ uniform in [cos tilt, 1].
                ct = 1.0 - h * (1.0 - math.cos(tilt))
                st = math.sqrt(max(0.0, 1.0 - ct * ct))
            else:
                theta = tilt * h if dist == DIST_UNIFORM else tilt
                ct = math.cos(theta)
                st = math.sin(theta)
            phi = 2.0 * math.pi * _unit(i, j, seed, _CH_AZIMUTH)
            # + 0.0 turns a -0.0 (st = 0, cos φ < 0) into 0.0.
            normals[j, i, 0] = st * math.cos(phi) + 0.0
            normals[j, i, 1] = st * math.sin(phi) + 0.0
            normals[j, i, 2] = ct


def feature_table(
    cells_x: int,
    cells_y: int,
    jitter: float,
    seed: int,
    tilt_deg: float,
    distribution: str = "uniform",
) -> tuple[np.ndarray, np.ndarray]:
    """Each cell's feature point and facet normal.

    Returns
    -------
    points : float64 (cells_y, cells_x, 2)
        The point's offset inside its cell, in [0, 1)², (x along u, y along v).
    normals : float64 (cells_y, cells_x, 3)
        Unit facet normals, tilted per ``distribution`` by at most ``tilt_deg``.
    """
    points = np.empty((cells_y, cells_x, 2), np.float64)
    normals = np.empty((cells_y, cells_x, 3), np.float64)
    _features(
        int(cells_x), int(cells_y), float(jitter), int(seed), math.radians(tilt_deg),
        DISTRIBUTIONS[distribution], points, normals,
    )  # fmt: skip
    return points, normals


@njit(**C.INLINE)
def _ring_cell(r, k):
    # The k-th cell (0 ≤ k < 8r, or k = 0 for r = 0) of the ring of Chebyshev radius r,
    # as an offset (di, dj): the top and bottom rows, then the two side columns.
    if r == 0:
        return 0, 0
    side = 2 * r + 1
    if k < side:
        return k - r, -r
    k -= side
    if k < side:
        return k - r, r
    k -= side
    if k < side - 2:
        return -r, k - r + 1
    return r, k - (side - 2) - r + 1


def padded_points(points: np.ndarray, pad: int = MAX_RING) -> np.ndarray:
    """The point table with ``pad`` wrapped cells on every side (no modulo per lookup).

    Entry [j + pad, i + pad] is the offset of cell (i mod cells_x, j mod cells_y).
    """
    cells_y, cells_x = points.shape[:2]
    rows = np.arange(-pad, cells_y + pad) % cells_y
    cols = np.arange(-pad, cells_x + pad) % cells_x
    return np.ascontiguousarray(points[rows[:, None], cols[None, :]])


@njit(**C.INLINE)
def _dist2(ext, gi, gj, px, py):
    # |c_g - p|² for the feature point of cell (gi, gj).
    dx = gi + ext[gj + MAX_RING, gi + MAX_RING, 0] - px
    dy = gj + ext[gj + MAX_RING, gi + MAX_RING, 1] - py
    return dx * dx + dy * dy


@njit(**C.INLINE)
def _bisector(ext, gi, gj, ax, ay, px, py, edge, e2, ex, ey):
    # Keep the nearer of the current edge and the bisector of a and cell (gi, gj)'s point b.
    bx = gi + ext[gj + MAX_RING, gi + MAX_RING, 0]
    by = gj + ext[gj + MAX_RING, gi + MAX_RING, 1]
    dx = bx - ax
    dy = by - ay
    len2 = dx * dx + dy * dy
    n = (0.5 * (ax + bx) - px) * dx + (0.5 * (ay + by) - py) * dy
    if n <= 0.0 or n * n < e2 * len2:
        length = math.sqrt(len2)
        d = n / length
        if d < edge:
            return d, (d * d if d > 0.0 else 0.0), dx / length, dy / length
    return edge, e2, ex, ey


@njit(**C.HELPER)
def cellular(ext, px, py):
    """F1, F2, edge distance and the nearest point's cell at p = (px, py), in cell units.

    ``ext`` is :func:`padded_points` of the point table (pad ``MAX_RING``) and p
    lies in the tile, 0 ≤ px < cells_x, 0 ≤ py < cells_y. Returns
    ``(f1, f2, edge, ai, aj, dx, dy)``: the distances, the nearest point's cell
    (ai, aj) (unwrapped: -MAX_RING … cells + MAX_RING - 1), and the unit direction
    (dx, dy) from that point toward the neighbour whose bisector is the nearest edge.
    """
    ci = int(math.floor(px))
    cj = int(math.floor(py))
    fx = px - ci
    fy = py - cj
    m = min(min(fx, 1.0 - fx), min(fy, 1.0 - fy))
    # Pass 1: F1 and F2 (squared while searching), the 3 × 3 block first (rings 0 and 1).
    f1 = np.inf
    f2 = np.inf
    ai = ci
    aj = cj
    for gj in range(cj - 1, cj + 2):
        for gi in range(ci - 1, ci + 2):
            d2 = _dist2(ext, gi, gj, px, py)
            if d2 < f1:
                f2 = f1
                f1 = d2
                ai = gi
                aj = gj
            elif d2 < f2:
                f2 = d2
    r = 1
    while f2 > (r + m) * (r + m) and r < MAX_RING:
        r += 1
        for k in range(8 * r):
            di, dj = _ring_cell(r, k)
            d2 = _dist2(ext, ci + di, cj + dj, px, py)
            if d2 < f1:
                f2 = f1
                f1 = d2
                ai = ci + di
                aj = cj + dj
            elif d2 < f2:
                f2 = d2
    f1 = math.sqrt(f1)
    f2 = math.sqrt(f2)
    ax = ai + ext[aj + MAX_RING, ai + MAX_RING, 0]
    ay = aj + ext[aj + MAX_RING, ai + MAX_RING, 1]
    # Pass 2: the nearest bisector of a with any other point b. With n = ((a + b)/2 - p)
    # · (b - a) the distance is n / |b - a|; compare n² with edge² |b - a|² (no sqrt).
    edge = np.inf
    e2 = np.inf
    ex = 0.0
    ey = 0.0
    for gj in range(cj - 1, cj + 2):
        for gi in range(ci - 1, ci + 2):
            if gi != ai or gj != aj:
                edge, e2, ex, ey = _bisector(ext, gi, gj, ax, ay, px, py, edge, e2, ex, ey)
    r = 1
    while edge > 0.5 * (r + m - f1) and r < MAX_RING:
        r += 1
        for k in range(8 * r):
            di, dj = _ring_cell(r, k)
            gi = ci + di
            gj = cj + dj
            if gi != ai or gj != aj:
                edge, e2, ex, ey = _bisector(ext, gi, gj, ax, ay, px, py, edge, e2, ex, ey)
    return f1, f2, max(edge, 0.0), ai, aj, ex, ey


@njit(**C.INLINE)
def _into_tile(x, n):
    # x moved by whole periods into [0, n) (a warp may push it out).
    if x < 0.0 or x >= n:
        x -= n * math.floor(x / n)
        if x >= n:  # -tiny + n rounds to n
            x = 0.0
    return x


@njit(**C.KERNEL)
def _bake_rows(
    counter, ext, normals, res_x, res_y, x0, y0,
    warp, warp_freq, warp_z, edge_w, softness, edge_tilt,
    out, feat, ids, want_feat,
):  # fmt: skip
    height, width = out.shape[0], out.shape[1]
    cells_y, cells_x = normals.shape[0], normals.shape[1]
    use_bevel = edge_w > 0.0 and edge_tilt > 0.0
    while True:
        r = claim(counter)
        if r >= height:
            return
        yl = (y0 + r) % res_y  # the row inside the tile: the map repeats exactly
        v = 1.0 - (yl + 0.5) / res_y
        for c in range(width):
            xl = (x0 + c) % res_x
            u = (xl + 0.5) / res_x
            px = u * cells_x
            py = v * cells_y
            if warp > 0.0:
                # Two independent noise slices (z a whole number of cells apart), period
                # warp_freq in u and v, so the warp tiles with the map.
                wu = u * warp_freq
                wv = v * warp_freq
                px += warp * fractal3(
                    wu, wv, warp_z, WARP_OCTAVES, WARP_PERSISTENCE, WARP_LACUNARITY,
                    warp_freq, warp_freq, 1024, 0,
                )  # fmt: skip
                py += warp * fractal3(
                    wu, wv, warp_z + 2.0, WARP_OCTAVES, WARP_PERSISTENCE, WARP_LACUNARITY,
                    warp_freq, warp_freq, 1024, 0,
                )  # fmt: skip
            px = _into_tile(px, cells_x)
            py = _into_tile(py, cells_y)
            f1, f2, e, ai, aj, dx, dy = cellular(ext, px, py)
            wi = ai % cells_x
            wj = aj % cells_y
            nx = normals[wj, wi, 0]
            ny = normals[wj, wi, 1]
            nz = normals[wj, wi, 2]
            if use_bevel and e < edge_w:
                # Bevel: add the slope tan α toward the edge to the facet's slope.
                t = 1.0 - e / edge_w
                ta = math.tan(edge_tilt * t**softness)
                gx = nx / nz + ta * dx
                gy = ny / nz + ta * dy
                k = 1.0 / math.sqrt(gx * gx + gy * gy + 1.0)
                nx = gx * k
                ny = gy * k
                nz = k
            out[r, c, 0] = nx
            out[r, c, 1] = ny
            out[r, c, 2] = nz
            if want_feat:
                feat[r, c, 0] = f1
                feat[r, c, 1] = f2
                feat[r, c, 2] = e
                ids[r, c] = wj * cells_x + wi


def _check(name, value, lo, hi, integer=False):
    if integer and int(value) != value:
        raise ValueError(f"{name}: expected an integer {lo}…{hi}, found {value!r}")
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ValueError(f"{name}: expected {lo}…{hi}, found {value!r}")


def _bake(
    cells_x, cells_y, width, height, jitter, seed, tilt_deg, distribution, edge_width,
    edge_softness, edge_tilt_deg, warp, warp_frequency, size, origin, want_feat,
):  # fmt: skip
    ensure("voronoi")  # on a cold cache maybe compiling in a second process (renderer.warm)
    _check("cells_x", cells_x, 1, 1 << 20, True)
    _check("cells_y", cells_y, 1, 1 << 20, True)
    _check("width", width, 1, 1 << 16, True)
    _check("height", height, 1, 1 << 16, True)
    _check("jitter", jitter, 0.0, 1.0)
    _check("seed", seed, 0, 2**32 - 1, True)
    _check("tilt_deg", tilt_deg, 0.0, 89.0)
    _check("edge_width", edge_width, 0.0, 1.0)
    _check("edge_softness", edge_softness, 1e-3, 100.0)
    _check("edge_tilt_deg", edge_tilt_deg, 0.0, 89.0)
    _check("warp", warp, 0.0, 4.0)
    _check("warp_frequency", warp_frequency, 1, 256, True)
    if distribution not in DISTRIBUTIONS:
        raise ValueError(
            f"distribution: expected one of {', '.join(DISTRIBUTIONS)}, found {distribution!r}"
        )
    out_w, out_h = (int(width), int(height)) if size is None else (int(size[0]), int(size[1]))
    if out_w < 1 or out_h < 1:
        raise ValueError(f"size: expected at least 1×1 pixels, found {out_w}×{out_h}")
    points, normals = feature_table(cells_x, cells_y, jitter, seed, tilt_deg, distribution)
    out = np.empty((out_h, out_w, 3), np.float32)
    feat = np.empty((out_h, out_w, 3) if want_feat else (1, 1, 3), np.float32)
    ids = np.empty((out_h, out_w) if want_feat else (1, 1), np.int32)
    # The warp's noise slice depends on the seed: 256 disjoint pairs of lattice layers.
    warp_z = 0.5 + 4.0 * (int(seed) % 256)
    parallel_items(
        _bake_rows, out_h, padded_points(points), normals, int(width), int(height),
        int(origin[0]) % int(width), int(origin[1]) % int(height),
        float(warp), int(warp_frequency), warp_z, float(edge_width), float(edge_softness),
        math.radians(edge_tilt_deg), out, feat, ids, bool(want_feat),
    )  # fmt: skip
    return out, feat, ids


def bake_voronoi_normals(
    cells_x: int,
    cells_y: int,
    width: int,
    height: int,
    *,
    jitter: float = 1.0,
    seed: int = 0,
    tilt_deg: float = 18.0,
    distribution: str = "uniform",
    edge_width: float = 0.0,
    edge_softness: float = 1.5,
    edge_tilt_deg: float = 45.0,
    warp: float = 0.0,
    warp_frequency: int = 4,
    size: tuple[int, int] | None = None,
    origin: tuple[int, int] = (0, 0),
) -> np.ndarray:
    """Bake a tileable Voronoi tangent-space normal map.

    Parameters
    ----------
    cells_x, cells_y : int
        Feature points across and down the tile (one per grid cell).
    width, height : int
        The tile's size in pixels (its period).
    jitter : float
        0 (points on the cell centres: a square grid) … 1 (anywhere in their cell).
    seed : int
        0 … 2³² - 1; the same seed gives the same map, bit for bit.
    tilt_deg : float
        Largest lean of a facet normal from +z, degrees (0 … 89).
    distribution : {"uniform", "cone", "fixed"}
        How each facet's lean θ is drawn (see the module notes).
    edge_width : float
        Bevel width in cell units (0 = no bevel).
    edge_softness : float
        Exponent of the bevel's lean profile t^softness, t = 1 - edge distance / width.
    edge_tilt_deg : float
        The bevel's lean at the edge itself, degrees.
    warp : float
        Amplitude of the Perlin warp of the lookup position, cell units (0 = off).
    warp_frequency : int
        Warp noise lattice cells across the tile (whole, so it tiles).
    size : (int, int), optional
        Output (width, height) in pixels; defaults to one tile. A larger size
        continues the periodic map (``size=(2 w, 2 h)`` is the map tiled 2 × 2).
    origin : (int, int)
        Pixel of the periodic map at the output's top-left corner.

    Returns
    -------
    numpy.ndarray
        float32 (H, W, 3) unit normals, row 0 at the top, OpenGL convention
        (+y points toward the top row).

    Raises
    ------
    ValueError
        A parameter out of range (the message names it and the range).
    """
    out, _, _ = _bake(
        cells_x, cells_y, width, height, jitter, seed, tilt_deg, distribution, edge_width,
        edge_softness, edge_tilt_deg, warp, warp_frequency, size, origin, False,
    )  # fmt: skip
    return out


def voronoi_features(
    cells_x: int,
    cells_y: int,
    width: int,
    height: int,
    **kwargs,
) -> dict[str, np.ndarray]:
    """The per-pixel Voronoi quantities behind :func:`bake_voronoi_normals`.

    Takes the same parameters. Returns a dict of ``"f1"``, ``"f2"``, ``"edge"``
    (float32 (H, W), cell units: nearest and second-nearest point distances and
    the distance to the nearest Voronoi edge), ``"cell"`` (int32 (H, W), the
    nearest point's cell j · cells_x + i, j counted from v = 0) and ``"normal"``.
    """
    opts = dict(
        jitter=1.0, seed=0, tilt_deg=18.0, distribution="uniform", edge_width=0.0,
        edge_softness=1.5, edge_tilt_deg=45.0, warp=0.0, warp_frequency=4,
        size=None, origin=(0, 0),
    )  # fmt: skip
    unknown = set(kwargs) - set(opts)
    if unknown:
        raise TypeError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
    opts.update(kwargs)
    out, feat, ids = _bake(cells_x, cells_y, width, height, *opts.values(), True)
    return {"f1": feat[..., 0], "f2": feat[..., 1], "edge": feat[..., 2], "cell": ids,
            "normal": out}  # fmt: skip


#: Normal-map bytes to components, x = (k - 128)/127 clamped to [-1, 1] (byte 128 is 0).
_DECODE8 = np.clip((np.arange(256) - 128) / 127.0, -1.0, 1.0).astype(np.float32)
_DECODE8.setflags(write=False)


def encode_normals(normals: np.ndarray) -> np.ndarray:
    """Tangent-space normals in [-1, 1] to 8-bit RGB: k = round(127 x + 128), clamped.

    (0, 0, 1) becomes exactly (128, 128, 255); :func:`decode_normals` inverts it
    to within half a step (1/254).
    """
    n = np.asarray(normals, dtype=np.float32)
    return np.clip(np.rint(n * np.float32(127.0) + np.float32(128.0)), 0, 255).astype(np.uint8)


def decode_normals(rgb8: np.ndarray) -> np.ndarray:
    """8-bit normal-map RGB to the float32 components the renderer uses, (k - 128)/127."""
    return _DECODE8[np.asarray(rgb8, dtype=np.uint8)]
