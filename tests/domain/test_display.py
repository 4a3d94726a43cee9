"""How the studio shows a linear render: exposure, false colour, histogram (no Qt)."""

from __future__ import annotations

import numpy as np
import pytest

from crystal_studio import display as d
from renderer.color import srgb8_to_linear, to_srgb8


def image(*values, channels=3) -> np.ndarray:
    """A 1×N grey (or given RGB) image of linear values."""
    px = [v if np.ndim(v) else (v,) * channels for v in values]
    return np.array([px], np.float32)


def test_exposure_doubles_per_stop_and_leaves_the_input():
    rgb = image(0.1, (0.2, 0.05, 0.4))
    before = rgb.copy()
    np.testing.assert_allclose(d.expose(rgb, 1.0), 2.0 * rgb)
    np.testing.assert_allclose(d.expose(rgb, -2.0), rgb / 4.0)
    np.testing.assert_array_equal(rgb, before)


def test_display_encoding_matches_the_renderers_srgb_to_one_level():
    rgb = np.random.default_rng(1).random((64, 64, 3), dtype=np.float32) * 1.3
    got = d.display_rgb8(rgb).astype(int)
    assert got.shape == (64, 64, 3) and d.display_rgb8(rgb).flags.c_contiguous
    assert np.abs(got - to_srgb8(rgb).astype(int)).max() <= 1
    # +1 stop on screen is twice the linear value (below the clip), decoded back
    half = rgb / 1.3 * 0.45
    lin = srgb8_to_linear(d.display_rgb8(half, 1.0))
    np.testing.assert_allclose(lin, 2.0 * half, atol=0.006)
    assert (d.display_rgb8(image(2.0, 1.0)) == 255).all()  # above 1 clips to white


def test_nan_and_negative_values_show_black_instead_of_failing():
    out = d.display_rgb8(image(np.nan, -1.0))
    assert (out == 0).all()


def test_false_colour_of_known_luminances():
    y = [0.0, 2.0 ** -12, 2.0 ** -8, 0.18, 1.0, 1.5]
    out = d.false_colour_rgb8(image(*y))[0]
    legend = dict(d.FALSE_COLOUR_LEGEND)
    assert tuple(out[0]) == d.BLACK_COLOUR == legend["0 black"]
    assert tuple(out[1]) == tuple(out[2]) == legend["≤ 1/256"]  # at or below the ramp
    assert tuple(out[3]) == legend["0.18 mid grey"]
    assert tuple(out[4]) == legend["1 white"]
    assert tuple(out[5]) == d.CLIPPED_COLOUR == legend["> 1 clipped"]
    # luminance, not a channel: pure blue of luminance 0.18 is mid grey's colour too
    blue = image((0.0, 0.0, 0.18 / 0.0722))
    assert tuple(d.false_colour_rgb8(blue)[0, 0]) == legend["0.18 mid grey"]
    # exposure first: +1 stop takes 0.6 (yellow-orange) past 1 (clipped)
    assert tuple(d.display_rgb8(image(0.6), 1.0, false_colour=True)[0, 0]) == d.CLIPPED_COLOUR


def test_false_colour_ramp_is_monotonic_in_stops_and_distinct_from_clipping():
    ys = 2.0 ** np.linspace(-8, 0, 200)
    out = d.false_colour_rgb8(image(*ys))[0].astype(int)
    steps = np.abs(np.diff(out, axis=0)).sum(axis=1)
    assert steps.max() < 40  # a smooth ramp: no jumps
    assert not (out == d.CLIPPED_COLOUR).all(axis=1).any()


def test_luminance_histogram_counts_values_and_clipped_pixels():
    # 4 black, 3 at 0.5 linear (sRGB 0.735), 2 at 1.0, 1 above 1
    rgb = image(*([0.0] * 4 + [0.5] * 3 + [1.0] * 2 + [3.0]))
    h = d.histogram(rgb, bins=10)
    assert h.channels == ("Y",) and h.bins == 10
    expected = np.zeros(10, np.int64)
    expected[0], expected[7], expected[9] = 4, 3, 2
    np.testing.assert_array_equal(h.counts[0], expected)
    assert h.over.tolist() == [1]
    assert h.counts.sum() + h.over.sum() == rgb.shape[1]


def test_rgb_histogram_has_one_row_a_channel():
    rgb = image((1.0, 0.0, 0.0), (0.0, 0.0, 2.0))
    h = d.histogram(rgb, bins=4, mode="rgb")
    assert h.channels == ("R", "G", "B")
    np.testing.assert_array_equal(h.counts, [[1, 0, 0, 1], [2, 0, 0, 0], [1, 0, 0, 0]])
    assert h.over.tolist() == [0, 0, 1]
    with pytest.raises(ValueError, match="mode"):
        d.histogram(rgb, mode="hsv")


def test_log_heights_show_a_single_pixel_beside_many():
    hts = d.log_heights(np.array([0, 1, 1000, 1_000_000]))
    assert hts[0] == 0.0 and hts[-1] == 1.0
    assert 0.04 < hts[1] < 0.1 and 0.45 < hts[2] < 0.55  # linear would show 1e-6 and 1e-3
    assert (d.log_heights(np.zeros(5)) == 0).all()


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match="H×W×3"):
        d.display_rgb8(np.zeros((4, 4), np.float32))
