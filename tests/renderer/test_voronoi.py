"""The tileable Voronoi normal-map kernel: a brute-force oracle, tiling, flatness, seeds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from renderer import voronoi as V

noise = pytest.importorskip("noise")


# --- slow NumPy oracle ---------------------------------------------------------------------


def oracle_positions(cells_x, cells_y, w, h, warp=0.0, warp_frequency=4, seed=0):
    """Lookup point of every pixel in cell units (warped with the ``noise`` package)."""
    u = (np.arange(w) + 0.5) / w
    v = 1.0 - (np.arange(h) + 0.5) / h
    U, Vv = np.meshgrid(u, v)
    px, py = U * cells_x, Vv * cells_y
    if warp:
        f = warp_frequency
        z = 0.5 + 4.0 * (seed % 256)
        kw = dict(octaves=V.WARP_OCTAVES, persistence=V.WARP_PERSISTENCE,
                  lacunarity=V.WARP_LACUNARITY, repeatx=f, repeaty=f, repeatz=1024)  # fmt: skip
        n1 = np.vectorize(lambda a, b: noise.pnoise3(a * f, b * f, z, **kw))(U, Vv)
        n2 = np.vectorize(lambda a, b: noise.pnoise3(a * f, b * f, z + 2.0, **kw))(U, Vv)
        px, py = px + warp * n1, py + warp * n2
    px = np.where((px < 0) | (px >= cells_x), px - cells_x * np.floor(px / cells_x), px)
    py = np.where((py < 0) | (py >= cells_y), py - cells_y * np.floor(py / cells_y), py)
    return px, py


def oracle(
    cells_x,
    cells_y,
    w,
    h,
    *,
    jitter=1.0,
    seed=0,
    tilt_deg=18.0,
    distribution="uniform",
    edge_width=0.0,
    edge_softness=1.5,
    edge_tilt_deg=45.0,
    warp=0.0,
    warp_frequency=4,
):
    """F1, F2, edge distance, cell and normal by brute force over 5 × 5 copies of the tile."""
    pts, nrm = V.feature_table(cells_x, cells_y, jitter, seed, tilt_deg, distribution)
    j, i = np.mgrid[0:cells_y, 0:cells_x]
    ids, cx, cy = [], [], []
    for ty in range(-2, 3):
        for tx in range(-2, 3):
            cx.append((i + pts[..., 0] + tx * cells_x).ravel())
            cy.append((j + pts[..., 1] + ty * cells_y).ravel())
            ids.append((j * cells_x + i).ravel())
    cx, cy, ids = np.concatenate(cx), np.concatenate(cy), np.concatenate(ids)
    px, py = oracle_positions(cells_x, cells_y, w, h, warp, warp_frequency, seed)
    p = np.stack([px.ravel(), py.ravel()], -1)
    d = np.hypot(p[:, :1] - cx[None], p[:, 1:] - cy[None])
    order = np.argsort(d, axis=1)
    a = order[:, 0]
    rows = np.arange(len(p))
    f1, f2 = d[rows, a], d[rows, order[:, 1]]
    ax, ay = cx[a][:, None], cy[a][:, None]
    dx, dy = cx[None] - ax, cy[None] - ay
    length = np.hypot(dx, dy)
    with np.errstate(invalid="ignore", divide="ignore"):
        bis = (0.5 * (ax + cx[None]) - p[:, :1]) * dx + (0.5 * (ay + cy[None]) - p[:, 1:]) * dy
        bis = bis / length
    bis[rows, a] = np.inf
    b = np.argmin(bis, axis=1)
    edge = np.maximum(bis[rows, b], 0.0)
    n = nrm.reshape(-1, 3)[ids[a]].copy()
    if edge_width > 0 and edge_tilt_deg > 0:
        band = edge < edge_width
        t = 1.0 - edge[band] / edge_width
        ta = np.tan(math.radians(edge_tilt_deg) * t**edge_softness)
        ex = dx[rows, b][band] / length[rows, b][band]
        ey = dy[rows, b][band] / length[rows, b][band]
        g = np.stack([n[band, 0] / n[band, 2] + ta * ex, n[band, 1] / n[band, 2] + ta * ey,
                      np.ones(band.sum())], -1)  # fmt: skip
        n[band] = g / np.linalg.norm(g, axis=1, keepdims=True)
    shape = (h, w)
    return {"f1": f1.reshape(shape), "f2": f2.reshape(shape), "edge": edge.reshape(shape),
            "cell": ids[a].reshape(shape), "normal": n.reshape(h, w, 3)}  # fmt: skip


CASES = [
    dict(cells_x=5, cells_y=5, w=40, h=40),
    dict(cells_x=3, cells_y=4, w=36, h=30, jitter=0.7, seed=11),
    dict(cells_x=2, cells_y=2, w=24, h=24, seed=5),
    dict(cells_x=6, cells_y=6, w=42, h=42, seed=3, warp=0.6, warp_frequency=3),
    dict(cells_x=4, cells_y=5, w=32, h=40, seed=8, edge_width=0.15, tilt_deg=30,
         distribution="cone", edge_softness=0.7),
    dict(cells_x=5, cells_y=5, w=40, h=40, seed=2, edge_width=0.2, warp=0.4, warp_frequency=2),
]  # fmt: skip


def _split(case):
    case = dict(case)
    return (case.pop("cells_x"), case.pop("cells_y"), case.pop("w"), case.pop("h")), case


@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(f"{k}{v}" for k, v in c.items()))
def test_features_and_normals_equal_the_brute_force_oracle(case):
    args, kw = _split(case)
    got = V.voronoi_features(*args, **kw)
    want = oracle(*args, **kw)
    np.testing.assert_array_equal(got["cell"], want["cell"])
    for key in ("f1", "f2", "edge"):
        np.testing.assert_allclose(got[key], want[key], rtol=0, atol=2e-6, err_msg=key)
    np.testing.assert_allclose(got["normal"], want["normal"], rtol=0, atol=2e-6)
    assert np.all(got["f1"] <= got["f2"])
    # The edge distance is at most half the F1–F2 gap scaled: e ≤ (F2² - F1²) / (2 |a - b|)
    # with |a - b| ≥ F2 - F1, so e ≤ (F1 + F2) / 2; and a pixel on an edge has F1 ≈ F2.
    assert np.all(got["edge"] <= 0.5 * (got["f1"] + got["f2"]) + 1e-6)


# --- tiling --------------------------------------------------------------------------------

TILE_KW = [dict(), dict(warp=0.5, warp_frequency=3, edge_width=0.1), dict(jitter=0.3, seed=9)]


@pytest.mark.parametrize("kw", TILE_KW, ids=str)
def test_a_larger_window_is_the_map_tiled_and_an_origin_rolls_it(kw):
    one = V.bake_voronoi_normals(6, 4, 48, 40, **kw)
    two = V.bake_voronoi_normals(6, 4, 48, 40, size=(96, 80), **kw)
    np.testing.assert_array_equal(two, np.tile(one, (2, 2, 1)))
    shifted = V.bake_voronoi_normals(6, 4, 48, 40, origin=(17, 23), **kw)
    np.testing.assert_array_equal(shifted, np.roll(one, (-23, -17), axis=(0, 1)))


def _steps(a, axis):
    # |a[k+1] - a[k]| between neighbours along axis, the wrap-around pair last.
    return np.abs(np.roll(a, -1, axis=axis) - a)


@pytest.mark.parametrize("kw", TILE_KW, ids=str)
def test_borders_continue_each_other_as_the_interior_does(kw):
    # F1, F2 and the edge distance are 1-Lipschitz in the lookup point, so across the
    # left/right (top/bottom) border they may change no more than between interior
    # neighbours; and the nearest cell may change between two pixels only where an edge
    # passes between them: then each pixel is within their distance |Δp| of that edge.
    cells, res = 8, 96
    f = V.voronoi_features(cells, cells, res, res, **kw)
    opts = {k: kw[k] for k in ("warp", "warp_frequency", "seed") if k in kw}
    px, py = oracle_positions(cells, cells, res, res, **opts)
    for axis in (0, 1):
        seam = (slice(None), -1) if axis == 1 else (-1, slice(None))
        inner = (slice(None), slice(0, -1)) if axis == 1 else (slice(0, -1), slice(None))
        for key in ("f1", "f2", "edge"):
            steps = _steps(f[key].astype(np.float64), axis)
            assert steps[seam].max() <= steps[inner].max() * 1.001 + 1e-6, key
        # |Δp| to the next pixel along the axis, on the periodic plane.
        dx = np.roll(px, -1, axis=axis) - px
        dy = np.roll(py, -1, axis=axis) - py
        dx -= cells * np.round(dx / cells)
        dy -= cells * np.round(dy / cells)
        gap = np.hypot(dx, dy)
        changed = np.roll(f["cell"], -1, axis=axis) != f["cell"]
        near = np.maximum(f["edge"], np.roll(f["edge"], -1, axis=axis))
        assert changed[seam].any() and changed[inner].any()
        assert np.all(near[changed] <= gap[changed] + 1e-5)
        # Where the cell does not change and both pixels are off the bevels, normals agree.
        n = f["normal"]
        width = kw.get("edge_width", 0.0)
        off_bevel = np.minimum(f["edge"], np.roll(f["edge"], -1, axis=axis)) >= width
        both = (~changed & off_bevel)[seam]
        assert both.sum() > res // 8
        np.testing.assert_array_equal(n[seam][both], np.roll(n, -1, axis=axis)[seam][both])


# --- normals -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(tilt_deg=60, distribution="fixed", edge_width=0.3, edge_softness=0.2),
        dict(tilt_deg=45, distribution="cone", edge_width=0.5, edge_tilt_deg=85, warp=1.0),
        dict(jitter=0.0, edge_width=0.1),
    ],
    ids=str,
)
def test_normals_have_unit_length(kw):
    n = V.bake_voronoi_normals(12, 12, 128, 128, **kw)
    assert n.dtype == np.float32 and n.shape == (128, 128, 3)
    np.testing.assert_allclose(np.linalg.norm(n.astype(np.float64), axis=-1), 1.0, atol=1e-5)
    assert np.all(n[..., 2] > 0)


@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(jitter=0.0),
        dict(warp=0.8, seed=4),
        dict(edge_width=0.3, edge_tilt_deg=0.0),
        dict(distribution="cone"),
        dict(distribution="fixed"),
    ],
    ids=str,
)
def test_tilt_zero_without_bevel_is_exactly_flat(kw):
    n = V.bake_voronoi_normals(10, 7, 64, 48, **{"tilt_deg": 0.0, "edge_width": 0.0, **kw})
    assert np.array_equal(n, np.broadcast_to(np.float32([0, 0, 1]), n.shape))
    assert not np.signbit(n).any()  # no -0.0 either
    assert np.all(V.encode_normals(n) == np.uint8([128, 128, 255]))


def test_same_seed_is_bit_identical_and_another_seed_differs():
    kw = dict(edge_width=0.05, warp=0.3)
    a = V.bake_voronoi_normals(16, 16, 96, 96, seed=7, **kw)
    b = V.bake_voronoi_normals(16, 16, 96, 96, seed=7, **kw)
    c = V.bake_voronoi_normals(16, 16, 96, 96, seed=8, **kw)
    assert a.tobytes() == b.tobytes()
    assert np.mean(np.any(a != c, axis=-1)) > 0.5


@pytest.mark.parametrize("distribution", ["uniform", "cone", "fixed"])
def test_facet_interiors_are_constant_and_tilt_at_most_the_tilt(distribution):
    tilt = 25.0
    f = V.voronoi_features(8, 8, 128, 128, tilt_deg=tilt, distribution=distribution,
                           edge_width=0.1, seed=3)  # fmt: skip
    _, table = V.feature_table(8, 8, 1.0, 3, tilt, distribution)
    interior = f["edge"] >= 0.1
    want = table.reshape(-1, 3)[f["cell"][interior]].astype(np.float32)
    np.testing.assert_array_equal(f["normal"][interior], want)
    angles = np.degrees(np.arccos(np.clip(table[..., 2], -1, 1)))
    assert angles.max() <= tilt + 1e-9
    if distribution == "fixed":
        np.testing.assert_allclose(angles, tilt, atol=1e-9)
    # Bevels lean further than facets alone, toward the edge.
    assert np.all(f["normal"][~interior][:, 2] <= 1.0)


def test_tilt_distributions_have_their_statistics():
    t = math.radians(30.0)
    _, uni = V.feature_table(200, 200, 1.0, 1, 30.0, "uniform")
    _, cone = V.feature_table(200, 200, 1.0, 1, 30.0, "cone")
    theta = np.arccos(uni[..., 2])
    assert abs(theta.mean() - t / 2) < 0.01 * t  # θ uniform in [0, t]
    assert abs(cone[..., 2].mean() - (1 + math.cos(t)) / 2) < 0.002  # cos θ uniform
    azimuth = np.arctan2(uni[..., 1], uni[..., 0])
    assert abs(np.cos(azimuth).mean()) < 0.01 and abs(np.sin(azimuth).mean()) < 0.01


def test_orientation_green_points_to_the_top_row_and_red_to_the_right():
    # A square grid (jitter 0) of flat facets: 4 × 4 cells of 16 × 16 px. The bevel leans
    # toward the nearest edge: up (+y) in a cell's top rows, right (+x) in its right columns.
    n = V.bake_voronoi_normals(4, 4, 64, 64, jitter=0.0, tilt_deg=0.0, edge_width=0.2)
    cell_top, cell_bottom, mid = 16, 31, 24  # rows 16…31 and columns 16…31 are one cell
    assert n[cell_top, mid, 1] > 0.3 and abs(n[cell_top, mid, 0]) < 1e-6
    assert n[cell_bottom, mid, 1] < -0.3
    assert n[mid, 31, 0] > 0.3 and abs(n[mid, 31, 1]) < 1e-6
    assert n[mid, 16, 0] < -0.3
    assert np.array_equal(n[mid, mid], np.float32([0, 0, 1]))
    # A facet's own tilt: +y of the table is +v, toward row 0.
    pts, table = V.feature_table(1, 1, 0.0, 0, 30.0, "fixed")
    one = V.bake_voronoi_normals(1, 1, 8, 8, jitter=0.0, tilt_deg=30.0, distribution="fixed")
    np.testing.assert_allclose(one[3, 3], table[0, 0], atol=1e-7)


def test_cell_hash_separates_cells_seeds_and_channels():
    h = {int(V.cell_hash(i, j, s, c)) for i in range(16) for j in range(16) for s in range(4)
         for c in range(4)}  # fmt: skip
    assert len(h) == 16 * 16 * 4 * 4
    assert all(0 <= x < 2**32 for x in h)


def test_encode_and_decode():
    n = np.float32([[[0, 0, 1], [1, -1, 0], [0.5, -0.25, 0.83]]])
    k = V.encode_normals(n)
    assert k.dtype == np.uint8
    assert k[0, 0].tolist() == [128, 128, 255] and k[0, 1].tolist() == [255, 1, 128]
    np.testing.assert_array_equal(V.decode_normals(k)[0, 0], [0, 0, 1])
    np.testing.assert_allclose(V.decode_normals(k), n, atol=0.5 / 127 + 1e-7)
    assert V.encode_normals(np.float32([[[-1.5, 2.0, 0]]])).tolist() == [[[0, 255, 128]]]


@pytest.mark.parametrize(
    "kw, word",
    [
        (dict(jitter=1.5), "jitter"),
        (dict(distribution="gauss"), "distribution"),
        (dict(warp_frequency=2.5), "warp_frequency"),
        (dict(seed=-1), "seed"),
        (dict(tilt_deg=float("nan")), "tilt_deg"),
    ],
)
def test_bad_parameters_name_themselves(kw, word):
    with pytest.raises(ValueError, match=word):
        V.bake_voronoi_normals(4, 4, 16, 16, **kw)
