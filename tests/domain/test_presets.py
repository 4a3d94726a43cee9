"""Every bundled preset validates and renders; the default exists."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import crystal_studio as cs
from crystal_studio.presets import DEFAULT_PRESET, list_presets, preset_description


def test_default_preset_is_bundled():
    assert DEFAULT_PRESET in list_presets()


@pytest.mark.parametrize("name", list_presets())
def test_preset_renders_without_warnings(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = cs.load_scene(name)
    assert preset_description(name)
    frame = cs.render(scene, width=96, height=96, samples=2)
    assert np.isfinite(frame.rgb).all()
    covered = frame.aovs["object_id"] >= 0
    assert 0.02 < covered.mean() < 0.98, "the object should be in view, with background around"
    # Something is lit: the brightest covered pixel is well above the darkest.
    lum = frame.rgb[covered].mean(-1)
    assert lum.max() > 4 * max(lum.min(), 1e-3)


@pytest.mark.parametrize("name", list_presets())
def test_every_preset_has_a_thumbnail(name):
    from PIL import Image

    from crystal_studio.resources import PRESETS_DIR

    path = PRESETS_DIR / "thumbnails" / f"{name}.png"
    assert path.is_file(), "run scripts/make_preset_thumbnails.py"
    with Image.open(path) as im:
        assert im.size == (160, 160)


def test_there_are_crystal_looks_with_both_kinds_of_facets():
    scenes = [cs.load_scene(n) for n in list_presets()]
    mats = [o.material for s in scenes for o in s.objects]
    assert len(scenes) >= 5
    assert sum(m.crystal.enabled for m in mats) >= 5
    assert any(m.facets.enabled for m in mats)
    assert any(m.normal_map is not None and m.normal_map.voronoi is not None for m in mats)
