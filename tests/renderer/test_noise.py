"""The Numba Perlin noise against the ``noise`` package it must match, value for value."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

noise = pytest.importorskip("noise")

from renderer import noise as N  # noqa: E402

RNG = np.random.default_rng(20240505)


def _points(n, lo, hi, dims):
    return [RNG.uniform(lo, hi, n) for _ in range(dims)]


def _reference2(x, y, **kw):
    return np.array([noise.pnoise2(float(a), float(b), **kw) for a, b in zip(x, y, strict=True)])


def _reference3(x, y, z, **kw):
    return np.array(
        [noise.pnoise3(float(a), float(b), float(c), **kw) for a, b, c in zip(x, y, z, strict=True)]
    )


@pytest.mark.parametrize("lo, hi", [(-3.0, 3.0), (-300.0, 300.0), (0.0, 2000.0)])
def test_pnoise2_one_octave_matches_noise(lo, hi):
    x, y = _points(4000, lo, hi, 2)
    np.testing.assert_allclose(N.pnoise2(x, y), _reference2(x, y), rtol=0, atol=1e-6)


@pytest.mark.parametrize("lo, hi", [(-3.0, 3.0), (-300.0, 300.0), (0.0, 2000.0)])
def test_pnoise3_one_octave_matches_noise(lo, hi):
    x, y, z = _points(4000, lo, hi, 3)
    np.testing.assert_allclose(N.pnoise3(x, y, z), _reference3(x, y, z), rtol=0, atol=1e-6)


OCTAVES = [
    dict(octaves=2),
    dict(octaves=4, persistence=0.7, lacunarity=2.3),
    dict(octaves=6, persistence=0.35, lacunarity=1.7),
]


@pytest.mark.parametrize("kw", OCTAVES, ids=str)
def test_octaves_persistence_and_lacunarity_match(kw):
    x, y, z = _points(3000, -40.0, 40.0, 3)
    np.testing.assert_allclose(N.pnoise2(x, y, **kw), _reference2(x, y, **kw), atol=1e-6, rtol=0)
    np.testing.assert_allclose(
        N.pnoise3(x, y, z, **kw), _reference3(x, y, z, **kw), atol=1e-6, rtol=0
    )


@pytest.mark.parametrize(
    "kw2, kw3",
    [
        (dict(repeatx=4, repeaty=7), dict(repeatx=4, repeaty=7, repeatz=3)),
        (
            dict(repeatx=2.5, repeaty=16.0, octaves=3),
            dict(repeatx=5, repeaty=2, repeatz=9, octaves=3),
        ),
        (dict(repeatx=1, repeaty=1, base=1), dict(repeatx=1, repeaty=3, repeatz=2, base=1)),
        (dict(base=1, octaves=2), dict(base=1, octaves=2)),
    ],
    ids=str,
)
def test_repeat_and_base_match(kw2, kw3):
    x, y, z = _points(3000, -25.0, 25.0, 3)
    np.testing.assert_allclose(N.pnoise2(x, y, **kw2), _reference2(x, y, **kw2), atol=1e-6, rtol=0)
    np.testing.assert_allclose(
        N.pnoise3(x, y, z, **kw3), _reference3(x, y, z, **kw3), atol=1e-6, rtol=0
    )


def test_the_values_are_bit_identical_to_the_package():
    # Same float32 operations in the same order: not merely close.
    x, y, z = _points(2000, -100.0, 100.0, 3)
    kw = dict(octaves=3, repeatx=8, repeaty=8)
    assert np.array_equal(N.pnoise2(x, y, **kw), _reference2(x, y, **kw).astype(np.float32))
    kw3 = dict(octaves=3, repeatx=8, repeaty=8, repeatz=8)
    assert np.array_equal(N.pnoise3(x, y, z, **kw3), _reference3(x, y, z, **kw3).astype(np.float32))


def test_whole_repeat_tiles_for_positive_coordinates():
    # Multiples of 1/1024, so x + 6 is exact in float32 too.
    x, y = (RNG.integers(0, 6 * 1024, 2000) / 1024.0 for _ in range(2))
    a = N.pnoise2(x, y, octaves=3, repeatx=6, repeaty=6)
    np.testing.assert_array_equal(a, N.pnoise2(x + 6.0, y, octaves=3, repeatx=6, repeaty=6))
    np.testing.assert_array_equal(a, N.pnoise2(x, y + 12.0, octaves=3, repeatx=6, repeaty=6))
    b = N.pnoise3(x, y, 0.3, octaves=2, repeatx=3, repeaty=6)
    np.testing.assert_array_equal(
        b, N.pnoise3(x + 3.0, y + 6.0, 0.3, octaves=2, repeatx=3, repeaty=6)
    )


def test_noise_vanishes_on_the_lattice_and_stays_bounded():
    i = np.arange(-20, 20, dtype=np.float64)
    assert np.all(N.pnoise2(i, i[::-1]) == 0)
    assert np.all(N.pnoise3(i, i[::-1], 3.0) == 0)
    x, y, z = _points(20000, -50.0, 50.0, 3)
    assert np.abs(N.pnoise2(x, y)).max() <= 1.0
    assert np.abs(N.pnoise3(x, y, z)).max() <= 1.0


def test_shapes_broadcast():
    out = N.pnoise2(np.zeros((3, 1)) + 0.25, np.linspace(0, 1, 5))
    assert out.shape == (3, 5) and out.dtype == np.float32
    assert N.pnoise3(0.5, 0.25, 0.125).shape == ()


@njit(cache=True)  # test kernels are cached like the renderer's
def _user_kernel(xs, out):
    # Another kernel calling the inline scalar functions directly.
    for k in range(xs.size):
        out[k, 0] = N.perlin2(xs[k], 0.5, 1024.0, 1024.0, 0)
        out[k, 1] = N.perlin3(xs[k], 0.5, 0.25, 1024, 1024, 1024, 0)
        out[k, 2] = N.fractal2(xs[k], 0.5, 3, 0.5, 2.0, 1024.0, 1024.0, 0)
        out[k, 3] = N.fractal3(xs[k], 0.5, 0.25, 3, 0.5, 2.0, 1024, 1024, 1024, 0)


def test_scalar_functions_are_usable_from_other_kernels():
    xs = np.linspace(-5, 5, 101)
    out = np.empty((xs.size, 4), np.float32)
    _user_kernel(xs, out)
    np.testing.assert_array_equal(out[:, 0], N.pnoise2(xs, 0.5))
    np.testing.assert_array_equal(out[:, 1], N.pnoise3(xs, 0.5, 0.25))
    np.testing.assert_array_equal(out[:, 2], N.pnoise2(xs, 0.5, octaves=3))
    np.testing.assert_array_equal(out[:, 3], N.pnoise3(xs, 0.5, 0.25, octaves=3))


def test_tables_are_the_reference_permutation_and_gradients():
    assert sorted(N.PERM[:256]) == list(range(256))
    assert np.array_equal(N.PERM[:256], N.PERM[256:512])
    assert np.all(np.abs(N.GRAD3).sum(axis=1) == 2)


def test_the_select_gradients_are_the_table():
    # _grad3 (g · p by selects) stands for GRAD3[h & 15] without a table lookup; every
    # hash the lattice can produce.
    p = np.float32([0.3125, -0.71875, 0.546875])  # exact in float32: the dot is exact
    for h in range(768):
        g = N.GRAD3[h & 15]
        assert N._grad3(h, *p) == np.float32(g @ p.astype(np.float64)), h


@pytest.mark.parametrize(
    "kw, word",
    [(dict(octaves=0), "octaves"), (dict(base=256), "base"), (dict(repeatx=0), "repeatx")],
)
def test_bad_parameters_raise(kw, word):
    with pytest.raises(ValueError, match=word):
        N.pnoise2([0.5], [0.5], **kw)


@njit(cache=True)
def _point_by_point(dims, x, y, z, n, turbulent, rep, out):
    # The per-point fractal sum other kernels call (renderer.noise.octaves).
    for k in range(x.size):
        v, gx, gy, gz = N.octaves(dims, x[k], y[k], z[k], n, 0.5, 2.0, rep, rep, rep, 3,
                                  turbulent)  # fmt: skip
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = v, gx, gy, gz


@pytest.mark.parametrize("turbulent", [False, True])
@pytest.mark.parametrize("gradient", [False, True])
def test_array_noise_equals_the_per_point_sum_bit_for_bit(turbulent, gradient):
    # Arrays run octave by octave over rows, unwrapped where a row stays inside the
    # periods; they must give exactly what octaves() gives point by point. Rows of 256
    # points: most reach past the period 64 (the wrapping path), rows 1 and 2 stay
    # inside it (the unwrapped one), with lattice points, negative zeros and exact
    # integers among them.
    rng = np.random.default_rng(9)
    x, y, z = (rng.uniform(-100, 100, 5000).astype(np.float32) for _ in range(3))
    for a in (x, y, z):
        a[256:768] = rng.uniform(-62, 62, 512)
    x[256:320] = np.arange(-32, 32, dtype=np.float32)
    y[256:264] = -0.0
    dims = N.DIM3_GRAD if gradient else N.DIM3
    want = np.empty((x.size, 4), np.float32)
    _point_by_point(dims, x, y, z, 4, turbulent, 64, want)
    got = N.noise3(x, y, z, 4, 0.5, 2.0, 64, 64, 64, 3, turbulence=turbulent, gradient=gradient)
    value, grad = got if gradient else (got, None)
    np.testing.assert_array_equal(value, want[:, 0])
    if gradient:
        np.testing.assert_array_equal(grad, want[:, 1:])
