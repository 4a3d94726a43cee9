"""HDR output: PFM round trip, EXR when the openexr package is installed."""

from __future__ import annotations

import numpy as np
import pytest

from crystal_studio.errors import ImageError
from crystal_studio.hdr import load_pfm, save_exr, save_hdr, save_pfm


def test_pfm_round_trip_keeps_float_values(tmp_path):
    a = np.random.default_rng(1).random((5, 7, 3), dtype=np.float32) * 8.0
    save_pfm(tmp_path / "x.pfm", a)
    np.testing.assert_array_equal(load_pfm(tmp_path / "x.pfm"), a)


def test_exr_round_trip(tmp_path):
    openexr = pytest.importorskip("OpenEXR")
    a = np.random.default_rng(2).random((4, 6, 3), dtype=np.float32) * 20.0
    save_exr(tmp_path / "x.exr", a)
    with openexr.File(str(tmp_path / "x.exr")) as f:
        np.testing.assert_array_equal(f.channels()["RGB"].pixels, a)


def test_unknown_suffix_is_an_error(tmp_path):
    with pytest.raises(ImageError, match=".hdr"):
        save_hdr(tmp_path / "x.hdr", np.zeros((2, 2, 3), np.float32))
