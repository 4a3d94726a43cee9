"""The VoronoiMap parameter model, the cached bake and the PNG export."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from crystal_studio.errors import CrystalStudioError, ImageError, SceneError
from crystal_studio.images import load_image
from crystal_studio.scene import field_info
from crystal_studio.textures import (
    VoronoiMap,
    bake_voronoi_map,
    bake_voronoi_normals_exact,
    encode_normal_map,
    save_normal_map,
    save_voronoi_map,
)

SPEC = {  # name: (default, lower bound, upper bound)
    "cells": (24, 1, 512),
    "jitter": (1.0, 0, 1),
    "seed": (0, 0, 2**32 - 1),
    "tilt_deg": (18.0, 0, 60),
    "edge_width": (0.04, 0, 0.5),
    "edge_softness": (1.5, 0.1, 8),
    "warp": (0.0, 0, 1),
    "warp_frequency": (4, 1, 64),
    "resolution": (1024, 16, 4096),
}


def test_fields_have_defaults_ranges_and_descriptions():
    info = {f["name"]: f for f in field_info(VoronoiMap)}
    for name, (default, lo, hi) in SPEC.items():
        assert (info[name]["default"], info[name]["ge"], info[name]["le"]) == (default, lo, hi)
    assert info["tilt_distribution"]["choices"] == ("uniform", "cone", "fixed")
    assert info["tilt_distribution"]["default"] == "uniform"
    assert all(f["description"] for f in info.values())
    assert info["tilt_deg"]["unit"] == "deg" and info["edge_width"]["unit"] == "cells"


@pytest.mark.parametrize(
    "kw, word",
    [
        ({"cells": 0}, "cells"),
        ({"cells": 2.5}, "cells"),
        ({"jitter": 1.01}, "jitter"),
        ({"tilt_deg": 61}, "tilt_deg"),
        ({"tilt_distribution": "gauss"}, "tilt_distribution"),
        ({"resolution": 8192}, "resolution"),
        ({"seed": -1}, "seed"),
        ({"warp": "a"}, "warp"),
        ({"cell": 3}, "cell"),
    ],
    ids=str,
)
def test_bad_values_raise_naming_the_field(kw, word):
    with pytest.raises(SceneError, match=word):
        VoronoiMap(**kw)


def test_parameters_are_validated_and_the_model_is_immutable():
    with pytest.raises(CrystalStudioError, match="edge_softness"):
        VoronoiMap(edge_softness=0.0)
    m = VoronoiMap(cells=12)
    with pytest.raises(CrystalStudioError, match="immutable"):
        m.cells = 13
    assert m.cells == 12 and m.edge_softness == 1.5


def test_bake_is_decoded_read_only_and_cached():
    p = VoronoiMap(cells=8, resolution=64, edge_width=0.1, warp=0.2)
    a = bake_voronoi_map(p)
    assert a.shape == (64, 64, 3) and a.dtype == np.float32 and not a.flags.writeable
    assert bake_voronoi_map(VoronoiMap(**p.model_dump())) is a  # equal parameters: cache hit
    b = bake_voronoi_map(VoronoiMap(**{**p.model_dump(), "seed": 1}))
    assert b is not a and not np.array_equal(a, b)
    exact = bake_voronoi_normals_exact(p)
    np.testing.assert_allclose(a, exact, atol=0.5 / 127 + 1e-6)  # one 8-bit step at most
    np.testing.assert_allclose(np.linalg.norm(exact, axis=-1), 1, atol=1e-5)


def test_flat_map_bakes_and_saves_exactly_flat(tmp_path):
    p = VoronoiMap(tilt_deg=0, edge_width=0, resolution=32, warp=0.5)
    assert np.array_equal(bake_voronoi_map(p), np.broadcast_to(np.float32([0, 0, 1]), (32, 32, 3)))
    out = save_voronoi_map(tmp_path / "flat.png", p)
    px = np.asarray(Image.open(out))
    assert px.shape == (32, 32, 3) and np.all(px == np.uint8([128, 128, 255]))


def test_png_round_trip_equals_the_bake(tmp_path):
    p = VoronoiMap(cells=6, resolution=48, tilt_deg=40, edge_width=0.2, seed=3)
    out = save_voronoi_map(tmp_path / "nm.png", p)
    with Image.open(out) as im:
        assert im.mode == "RGB" and im.size == (48, 48)
    np.testing.assert_array_equal(load_image(out, colorspace="normal"), bake_voronoi_map(p))
    np.testing.assert_array_equal(
        np.asarray(Image.open(out)), encode_normal_map(bake_voronoi_normals_exact(p))
    )


def test_seed_determinism():
    a = bake_voronoi_normals_exact(VoronoiMap(resolution=64, seed=5))
    assert a.tobytes() == bake_voronoi_normals_exact(VoronoiMap(resolution=64, seed=5)).tobytes()
    assert not np.array_equal(a, bake_voronoi_normals_exact(VoronoiMap(resolution=64, seed=6)))


def test_bad_export_paths_raise_image_error_and_keep_the_old_file(tmp_path):
    p = VoronoiMap(resolution=16)
    with pytest.raises(ImageError, match=r"\.jpg"):
        save_voronoi_map(tmp_path / "nm.jpg", p)
    with pytest.raises(ImageError, match="cannot write"):
        save_voronoi_map(tmp_path / "missing" / "nm.png", p)
    old = tmp_path / "keep.png"
    old.write_bytes(b"old")
    with pytest.raises(ValueError):
        save_normal_map(old, np.zeros((4, 4), np.float32))
    assert old.read_bytes() == b"old"
