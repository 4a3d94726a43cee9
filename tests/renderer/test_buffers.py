"""The buffer pool reuses only buffers nobody holds: kept frames are never overwritten."""

from __future__ import annotations

import dataclasses

import numpy as np

import renderer
from renderer import buffers
from renderer import layout as L
from renderer.inputs import background_row

from .conftest import make_inputs, uv_sphere


def test_pool_reuses_a_released_buffer_only():
    buffers.clear()
    a = buffers.empty((5, 7), np.float32)
    first = id(a)
    b = buffers.empty((5, 7), np.float32)
    assert id(b) != first  # a is still held
    del a
    c = buffers.empty((5, 7), np.float32)
    assert id(c) == first
    view = c[1:]
    del c
    assert id(buffers.empty((5, 7), np.float32)) != first  # the view keeps it alive
    del view
    assert buffers.empty((5, 7), np.int32).dtype == np.int32


def test_kept_frames_survive_later_renders():
    p, n, uv, t = uv_sphere(32, 16)
    red = make_inputs(p, n, uv, t, background=background_row(L.BG_MODE_COLOR, color=(1, 0, 0)))
    blue = dataclasses.replace(red, background=background_row(L.BG_MODE_COLOR, color=(0, 0, 1)))
    kept = renderer.render(red, 64, 48, 1)
    rgb, depth = kept.rgb.copy(), kept.aovs["depth"].copy()
    normal = kept.aovs["normal"].copy()
    for inputs in (blue, red, blue):
        for samples in (1, 3):
            renderer.render(inputs, 64, 48, samples)
    np.testing.assert_array_equal(kept.rgb, rgb)
    np.testing.assert_array_equal(kept.aovs["depth"], depth)
    np.testing.assert_array_equal(kept.aovs["normal"], normal)
    assert kept.rgb[0, 0, 0] == 1.0  # red background
