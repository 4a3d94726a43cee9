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


# ----------------------------------------------------------------------------- base ≥ 2
# With base ≥ 2 the package's lattice indices run past its 512-entry table, where its C
# code reads the next constant in memory (GRAD4 in a GCC build): renderer.noise holds
# those bytes as PERM[512:]. These points are chosen where that happens.


def _installed_layout_is_gcc() -> bool:
    """Whether the installed package's binary has PAST_TABLE right after its table."""
    from noise import _perlin

    blob = open(_perlin.__file__, "rb").read()
    at = blob.find(bytes(N.PERM[:512].astype(np.uint8)))
    return at >= 0 and blob[at + 512 : at + 768] == bytes(N.PAST_TABLE.astype(np.uint8))


past_table = pytest.mark.skipif(
    not _installed_layout_is_gcc(),
    reason="this build of noise lays its tables out otherwise: past its table it reads "
    "something other than GRAD4",
)


def _runs_past_the_table(x, y, z, octaves, repeat, base, lacunarity=2.0):
    """Per point: whether some octave of pnoise3 reads the package's PERM at 512 or more."""
    p = np.array(N._P256 * 3)
    hit = np.zeros(len(x), dtype=bool)
    freq = np.float32(1.0)
    for _ in range(octaves):
        r = np.float32(repeat) * freq
        ijk = []
        for c in (x, y, z):
            c = np.float32(c) * freq
            i = np.floor(np.fmod(c, np.float32(int(r)))).astype(np.int64)
            ii = np.fmod(i + 1, int(r)).astype(np.int64)
            ijk += [(i & 255) + base, (ii & 255) + base]
        i, ii, j, jj, k, kk = ijk
        a, b = p[i], p[ii]
        second = np.stack([a + j, a + jj, b + j, b + jj])
        third = np.concatenate([p[np.minimum(second, 767)] + k, p[np.minimum(second, 767)] + kk])
        hit |= (second >= 512).any(axis=0) | (third >= 512).any(axis=0)
        freq *= np.float32(lacunarity)
    return hit


def _past_table_points(n, lo, hi, octaves, repeat, base):
    """``n`` random points (float32-exact) at which the package reads past its table."""
    rng = np.random.default_rng(base * 1000 + octaves)
    out = []
    while sum(len(o) for o in out) < n:
        x, y, z = (rng.uniform(lo, hi, 200_000).astype(np.float32) for _ in range(3))
        keep = _runs_past_the_table(x, y, z, octaves, repeat, base)
        out.append(np.stack([x[keep], y[keep], z[keep]], axis=1))
    pts = np.concatenate(out)[:n].astype(np.float64)
    return pts[:, 0], pts[:, 1], pts[:, 2]


def test_past_table_is_the_package_gradient4_bytes():
    assert np.array_equal(N.PERM[:512], N._P256 * 2)
    assert np.array_equal(N.PERM[512:], N.PAST_TABLE) and len(N.PERM) == 768
    assert set(N.PAST_TABLE.tolist()) == {0, 63, 128, 191}


@past_table
def test_the_reported_point_matches():
    kw = dict(octaves=6, repeatx=64, repeaty=64, repeatz=64, base=2)
    p = (29.55679, -10.56798, -0.6060196)
    assert _runs_past_the_table(*(np.array([c]) for c in p), 6, 64, 2)[0]
    want = np.float32(noise.pnoise3(*p, **kw))
    assert want == pytest.approx(0.0180, abs=1e-4)
    assert N.pnoise3(*p, **kw) == want


@past_table
@pytest.mark.parametrize("base", [2, 3, 17, 128, 255])
@pytest.mark.parametrize("octaves, repeat", [(1, 1024), (6, 64), (8, 16), (5, 7)], ids=str)
def test_pnoise3_past_the_table_matches(base, octaves, repeat):
    x, y, z = _past_table_points(400, -400.0, 400.0, octaves, repeat, base)
    kw = dict(octaves=octaves, repeatx=repeat, repeaty=repeat, repeatz=repeat, base=base)
    want = _reference3(x, y, z, **kw).astype(np.float32)
    np.testing.assert_array_equal(N.pnoise3(x, y, z, **kw), want)
    # The array kernel (rows inside the period take the unwrapped path) too.
    got = N.noise3(*(c.astype(np.float32) for c in (x, y, z)), octaves, 0.5, 2.0, repeat,
                   repeat, repeat, base)  # fmt: skip
    np.testing.assert_array_equal(got, want)


@past_table
@pytest.mark.parametrize("base", [2, 40, 255])
def test_pnoise2_past_the_table_matches(base):
    x, y = _points(4000, -300.0, 300.0, 2)
    kw = dict(octaves=6, repeatx=64, repeaty=64, base=base)
    np.testing.assert_array_equal(N.pnoise2(x, y, **kw), _reference2(x, y, **kw).astype(np.float32))


@past_table
@pytest.mark.parametrize("base", [1, 2, 200])
def test_unwrapped_rows_where_a_cell_index_wraps_at_256(base):
    # Inside the period (the unwrapped path) a lattice index still wraps where i & 255 =
    # 255: y, z in [-1, 0) and [255, 256) (and x, whose first step stays in the table).
    rng = np.random.default_rng(base)
    n = 4096
    x = rng.uniform(-600, 600, n).astype(np.float32)
    y = np.where(rng.random(n) < 0.5, rng.uniform(-1, 0, n), rng.uniform(255, 256, n))
    z = rng.uniform(-700, 700, n)
    z[::3] = rng.uniform(-1, 0, len(z[::3]))
    x[::5] = rng.uniform(255, 256, len(x[::5]))
    y, z = y.astype(np.float32), z.astype(np.float32)
    for octaves in (1, 3):
        want = _reference3(x, y, z, octaves=octaves, base=base).astype(np.float32)
        got = N.noise3(x, y, z, octaves, 0.5, 2.0, 1024, 1024, 1024, base)
        np.testing.assert_array_equal(got, want)
        value, _ = N.noise3(x, y, z, octaves, 0.5, 2.0, 1024, 1024, 1024, base, gradient=True)
        np.testing.assert_array_equal(value, want)
