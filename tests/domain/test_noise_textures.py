"""Solid noise against the ``noise`` package; tileable 2D bakes: equal to the package, tiling,
seeds and the disk cache."""

from __future__ import annotations

import numpy as np
import pytest

noise = pytest.importorskip("noise")

from crystal_studio.errors import SceneError  # noqa: E402
from crystal_studio.textures import (  # noqa: E402
    NoiseTexture,
    bake_noise_texture,
    fbm3,
    noise_image,
    noise_texture_values,
    pnoise3,
    save_noise_texture,
    turbulence3,
)
from crystal_studio.textures import noise as T  # noqa: E402

RNG = np.random.default_rng(7)
_pnoise3 = np.vectorize(noise.pnoise3, otypes=[np.float64])
_pnoise2 = np.vectorize(noise.pnoise2, otypes=[np.float64])


@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(octaves=4),
        dict(octaves=6, persistence=0.35, lacunarity=1.7),
        dict(octaves=3, repeatx=4, repeaty=7, repeatz=3),
        dict(octaves=2, base=1, repeatx=16, repeaty=16, repeatz=16),
        dict(octaves=5, persistence=0.7, lacunarity=2.3, base=1),
    ],
    ids=str,
)
def test_pnoise3_matches_the_package_on_100k_points(kw):
    x, y, z = (RNG.uniform(-60.0, 60.0, 100_000) for _ in range(3))
    want = _pnoise3(x, y, z, **kw)
    got = pnoise3(x, y, z, **kw)
    assert got.dtype == np.float32 and got.shape == x.shape
    assert np.abs(got - want).max() <= 1e-5


def test_fbm_is_pnoise3_and_turbulence_sums_absolute_octaves():
    x, y, z = (RNG.uniform(-10.0, 10.0, 5000) for _ in range(3))
    np.testing.assert_array_equal(fbm3(x, y, z, octaves=5), pnoise3(x, y, z, octaves=5))
    # Σ_k p^k |n(l^k q)| / Σ_k p^k from the package's single octaves.
    want = sum(0.5**k * np.abs(_pnoise3(x * 2**k, y * 2**k, z * 2**k, repeatx=1024 * 2**k,
                                        repeaty=1024 * 2**k, repeatz=1024 * 2**k))
               for k in range(4)) / sum(0.5**k for k in range(4))
    np.testing.assert_allclose(turbulence3(x, y, z, octaves=4), want, atol=1e-5, rtol=0)
    assert turbulence3(x, y, z, octaves=4).min() >= 0


def test_the_analytic_gradient_matches_finite_differences():
    q = RNG.uniform(-5.0, 5.0, (3, 3000))
    for fn in (fbm3, turbulence3):
        v, g = fn(*q, octaves=3, gradient=True)
        np.testing.assert_array_equal(v, fn(*q, octaves=3))
        h = 1e-3
        for axis in range(3):
            d = np.zeros((3, 1))
            d[axis] = h
            fd = (fn(*(q + d), octaves=3).astype(np.float64)
                  - fn(*(q - d), octaves=3).astype(np.float64)) / (2 * h)
            # Turbulence has kinks where an octave crosses 0: compare away from them.
            ok = np.ones(q.shape[1], bool)
            if fn is turbulence3:
                for k in range(3):
                    ok &= np.abs(pnoise3(*(q * 2**k), repeatx=1024 * 2**k, repeaty=1024 * 2**k,
                                         repeatz=1024 * 2**k)) > 0.02
            err = np.abs(g[..., axis] - fd)[ok]
            assert err.max() < 2e-2, (fn.__name__, axis, err.max())


def test_a_bake_equals_the_package_pixel_for_pixel():
    p = NoiseTexture(frequency=5, octaves=6, persistence=0.6, seed=1, resolution=64)
    c = np.arange(64, dtype=np.float32) / np.float32(64)
    x, y = np.meshgrid(c * np.float32(5), c * np.float32(5))
    want = _pnoise2(x.astype(np.float64), y.astype(np.float64), octaves=6, persistence=0.6,
                    repeatx=5, repeaty=5, base=1)
    assert np.array_equal(bake_noise_texture(p), want.astype(np.float32))


@pytest.mark.parametrize("kind", ["fbm", "turbulence"])
@pytest.mark.parametrize("frequency, octaves, lacunarity", [(4, 6, 2), (7, 3, 3), (1, 5, 2)])
def test_baked_textures_tile_exactly(kind, frequency, octaves, lacunarity):
    p = NoiseTexture(frequency=frequency, octaves=octaves, lacunarity=lacunarity, kind=kind,
                     resolution=128)
    img = bake_noise_texture(p)
    t = np.arange(128, dtype=np.float32) / np.float32(128)
    # One past the last column (x = 1) and one past the last row equal the first.
    np.testing.assert_array_equal(noise_texture_values(p, 1.0, t), img[:, 0])
    np.testing.assert_array_equal(noise_texture_values(p, t, 1.0), img[0, :])
    assert img.std() > 0.02  # not a trivially constant image


def test_seeds_are_deterministic_and_distinct(tmp_path, monkeypatch):
    monkeypatch.setenv("CRYSTAL_STUDIO_TEXTURE_CACHE", str(tmp_path))
    a = NoiseTexture(seed=3, resolution=64)
    T._cache.clear()
    first = bake_noise_texture(a).copy()
    T._cache.clear()
    assert np.array_equal(T._bake(a), first)
    assert not np.array_equal(T._bake(NoiseTexture(seed=4, resolution=64)), first)


def test_bakes_are_cached_on_disk_by_their_parameters(tmp_path, monkeypatch):
    monkeypatch.setenv("CRYSTAL_STUDIO_TEXTURE_CACHE", str(tmp_path))
    p = NoiseTexture(frequency=6, resolution=32)
    T._cache.clear()
    arr = bake_noise_texture(p)
    files = list((tmp_path / "noise").glob("*.npy"))
    assert [f.name for f in files] == [f"{p.digest()}.npy"]
    # A fresh process (empty memory cache) reads the file instead of baking again.
    T._cache.clear()

    def no_bake(_):
        raise AssertionError("baked again")

    monkeypatch.setattr(T, "_bake", no_bake)
    np.testing.assert_array_equal(bake_noise_texture(p), arr)
    # Colours do not change the noise: the same file serves.
    assert NoiseTexture(frequency=6, resolution=32, high=(1, 0, 0)).digest() == p.digest()
    assert NoiseTexture(frequency=7, resolution=32).digest() != p.digest()


def test_a_corrupt_cache_file_is_baked_again(tmp_path, monkeypatch):
    monkeypatch.setenv("CRYSTAL_STUDIO_TEXTURE_CACHE", str(tmp_path))
    p = NoiseTexture(resolution=32)
    (tmp_path / "noise").mkdir()
    (tmp_path / "noise" / f"{p.digest()}.npy").write_bytes(b"not an array")
    T._cache.clear()
    np.testing.assert_array_equal(bake_noise_texture(p), T._bake(p))


def test_image_and_png(tmp_path):
    p = NoiseTexture(resolution=32, low=(0.1, 0.2, 0.3), high=(0.9, 0.8, 0.7), contrast=16)
    img = noise_image(p)
    assert img.shape == (32, 32, 3)
    # A high contrast saturates to the two colours.
    assert np.allclose(img.min(axis=(0, 1)), [0.1, 0.2, 0.3])
    assert np.allclose(img.max(axis=(0, 1)), [0.9, 0.8, 0.7])
    from PIL import Image

    out = save_noise_texture(tmp_path / "n.png", p)
    with Image.open(out) as im:
        assert im.size == (32, 32) and im.mode == "RGB"
        assert np.array_equal(np.asarray(im), np.round(img * 255).astype(np.uint8))


def test_bad_parameters_name_the_field():
    with pytest.raises(SceneError, match="lacunarity"):
        NoiseTexture(lacunarity=2.5)
    with pytest.raises(SceneError, match="frequency"):
        NoiseTexture(frequency=0)
