"""The solid Voronoi search (renderer.facets.worley) against a brute-force NumPy oracle."""

from __future__ import annotations

import numpy as np

from renderer.facets import _point, worley_many, worley_rows

SEED = 11
LO, HI = -3, 3  # the test points' box, in cell units


def _all_points():
    # Every feature point of the cells around the box (two cells of margin), via the
    # kernel's own per-cell point: the oracle checks the search, not the hash.
    r = range(LO - 2, HI + 2)
    cells = np.array([(i, j, k) for i in r for j in r for k in r], np.int64)
    pts = np.array([_point(int(i), int(j), int(k), SEED) for i, j, k in cells], np.float64)
    return cells, pts


def _oracle(q):
    # Nearest and second-nearest feature points over all cells, and the distance from q
    # to their bisector plane: e = ((a + b)/2 - q) · (b - a) / |b - a|.
    cells, pts = _all_points()
    d2 = ((q[:, None, :] - pts[None, :, :]) ** 2).sum(-1)
    order = np.argsort(d2, axis=1)
    rows = np.arange(len(q))
    ia, ib = order[:, 0], order[:, 1]
    a, b = pts[ia], pts[ib]
    u = b - a
    e = ((0.5 * (a + b) - q) * u).sum(-1) / np.linalg.norm(u, axis=-1)
    third = np.sqrt(d2[rows, order[:, 2]])
    gaps = np.minimum(np.sqrt(d2[rows, ib]) - np.sqrt(d2[rows, ia]), third - np.sqrt(d2[rows, ib]))
    return cells[ia], cells[ib], e, gaps


def test_worley_matches_brute_force():
    q = np.random.default_rng(5).uniform(LO, HI, (5000, 3)).astype(np.float32)
    a, b, e = worley_many(q, SEED)
    oa, ob, oe, gaps = _oracle(q.astype(np.float64))
    clear = gaps > 1e-4  # not a float32 near-tie among the three nearest
    same = np.all(a == oa, axis=1) & np.all(b == ob, axis=1)
    assert same[clear].mean() >= 0.999  # the 3×3×3 block almost always holds F1 and F2
    ok = clear & same
    assert np.allclose(e[ok], oe[ok], atol=2e-4)
    assert np.all(e[ok] >= -1e-4)  # q is on a's side of the bisector


def test_worley_edge_distance_is_zero_on_the_bisector():
    # Midway between two neighbouring cells' points the edge distance is 0 (when they
    # are the two nearest there, as with this seed).
    pa = np.array(_point(0, 0, 0, SEED))
    pb = np.array(_point(1, 0, 0, SEED))
    q = 0.5 * (pa + pb)
    a, b, e = worley_many(q[None].astype(np.float32), SEED)
    assert abs(e[0]) < 1e-5
    assert {tuple(a[0]), tuple(b[0])} == {(0, 0, 0), (1, 0, 0)}


def test_worley_near_along_rows_matches_the_full_search():
    # Rows of closely spaced points, as a shading pass meets them (about a pixel apart,
    # a cell being ~90 pixels), plus coarser steps: carrying the previous search along a
    # row must give the same cells and edge distance as searching afresh every time,
    # while most points skip the search.
    rng = np.random.default_rng(3)
    for step, most in ((1 / 90, 0.88), (1 / 20, 0.65)):
        start = rng.uniform(-2.5, 2.5, (40, 1, 3))
        d = rng.normal(size=(40, 1, 3))
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        q = (start + d * step * np.arange(120)[None, :, None]).astype(np.float32)
        a, b, e, searches = worley_rows(q, SEED)
        fa, fb, fe = worley_many(q.reshape(-1, 3), SEED)
        assert np.array_equal(a.reshape(-1, 3), fa) and np.array_equal(b.reshape(-1, 3), fb)
        assert np.array_equal(e.ravel(), fe)  # the same points, the same formula: same bits
        assert searches <= (1 - most) * q.shape[0] * q.shape[1]
