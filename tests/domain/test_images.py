"""Image loading: modes, colour spaces, and every failure as one ImageError."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from crystal_studio.errors import ImageError
from crystal_studio.images import load_image, save_image


@pytest.mark.parametrize(
    "mode, channels",
    [("RGB", 3), ("RGBA", 4), ("L", 1), ("LA", 4), ("P", 3), ("I;16", 1), ("1", 3)],
)
def test_modes_decode_to_float(tmp_path, mode, channels):
    p = tmp_path / f"img_{mode.replace(';', '')}.png"
    im = (
        Image.new("RGB", (5, 3), (255, 128, 0)).convert(mode)
        if mode != "I;16"
        else Image.fromarray(np.full((3, 5), 65535, np.uint16))
    )
    im.save(p)
    arr = load_image(p, "linear")
    assert arr.dtype == np.float32 and arr.shape[:2] == (3, 5) and arr.shape[2] == channels
    assert 0.0 <= arr.min() and arr.max() <= 1.0


def test_srgb_decoding(tmp_path):
    Image.new("RGB", (2, 2), (128, 255, 0)).save(tmp_path / "c.png")
    lin = load_image(tmp_path / "c.png", "srgb")
    np.testing.assert_allclose(lin[0, 0], [0.2158605, 1.0, 0.0], atol=1e-6)
    raw = load_image(tmp_path / "c.png", "linear")
    np.testing.assert_allclose(raw[0, 0], [128 / 255, 1.0, 0.0], atol=1e-6)


def test_rows_top_first(tmp_path):
    a = np.zeros((2, 1, 3), np.uint8)
    a[0] = 255
    Image.fromarray(a).save(tmp_path / "t.png")
    assert load_image(tmp_path / "t.png", "linear")[0, 0, 0] == 1.0


@pytest.mark.parametrize("content", [b"", b"not an image at all", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR"])
def test_garbage_and_truncated_files(tmp_path, content):
    p = tmp_path / "bad.png"
    p.write_bytes(content)
    with pytest.raises(ImageError, match="bad.png"):
        load_image(p)


def test_truncated_real_png(tmp_path):
    Image.fromarray(np.random.default_rng(0).integers(0, 255, (64, 64, 3), np.uint8)).save(
        tmp_path / "full.png"
    )
    data = (tmp_path / "full.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(ImageError, match="cut.png"):
        load_image(tmp_path / "cut.png")


def test_decompression_bomb_is_refused(tmp_path, monkeypatch):
    import crystal_studio.images as images

    Image.new("L", (300, 300)).save(tmp_path / "big.png")
    monkeypatch.setattr(images, "MAX_PIXELS", 10_000)
    with pytest.raises(ImageError, match="at most"):
        load_image(tmp_path / "big.png")


def test_missing_file(tmp_path):
    with pytest.raises(ImageError, match="cannot open"):
        load_image(tmp_path / "nope.png")


def test_save_is_atomic_and_keeps_old_file_on_failure(tmp_path, monkeypatch):
    out = tmp_path / "o.png"
    save_image(out, np.ones((4, 4, 3), np.float32))
    before = out.read_bytes()

    def boom(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Image.Image, "save", boom)
    with pytest.raises(ImageError, match="No space left"):
        save_image(out, np.zeros((4, 4, 3), np.float32))
    assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.png"]  # no temp file left


def test_normal_maps_decode_128_to_exactly_zero(tmp_path):
    img = np.array([[[128, 128, 255], [0, 255, 128], [64, 192, 200]]], np.uint8)
    Image.fromarray(img).save(tmp_path / "nm.png")
    arr = load_image(tmp_path / "nm.png", "normal")
    assert arr.shape == (1, 3, 3)
    np.testing.assert_array_equal(arr[0, 0], [0, 0, 1])
    np.testing.assert_array_equal(arr[0, 1], [-1, 1, 0])
    np.testing.assert_allclose(arr[0, 2], (img[0, 2].astype(int) - 128) / 127, rtol=1e-6)
    Image.fromarray(np.dstack([img, np.full((1, 3), 7, np.uint8)])).save(tmp_path / "a.png")
    assert load_image(tmp_path / "a.png", "normal").shape == (1, 3, 3)  # alpha dropped


def test_a_grey_normal_map_is_an_error_naming_the_file(tmp_path):
    Image.new("L", (4, 4), 128).save(tmp_path / "grey_nm.png")
    with pytest.raises(ImageError, match=r"grey_nm\.png.*expected an RGB image"):
        load_image(tmp_path / "grey_nm.png", "normal")
