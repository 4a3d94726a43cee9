"""The kernel groups a scene needs, read off the scene before it compiles, are the ones its
render calls (so a cold cache compiles the right ones in the other processes)."""

from __future__ import annotations

import pytest

from crystal_studio.api import load_scene
from crystal_studio.compile import compile_scene, kernel_groups
from crystal_studio.presets import list_presets
from crystal_studio.scene import set_by_path
from renderer import warm


@pytest.mark.parametrize("name", list_presets())
def test_every_preset_names_the_groups_its_render_needs(name):
    scene = load_scene(name)
    groups = kernel_groups(scene)
    render_groups = [g for g in groups if g != "voronoi"]  # voronoi: the compile step's
    assert render_groups == warm.needed(compile_scene(scene))
    assert kernel_groups(scene, aovs=True) == groups + ["aovs"]


def test_generated_maps_and_switched_off_features_are_read_from_the_scene():
    scene = load_scene("amethyst-teapot")
    assert kernel_groups(scene)[0] == "voronoi"  # the facet map bakes first
    off = set_by_path(scene, "shading.crystal", False)
    assert "crystal" in kernel_groups(scene) and "crystal" not in kernel_groups(off)
    marble = load_scene("marble-teapot")
    assert "noise" in kernel_groups(marble) and "shadows" in kernel_groups(marble)
    marble = set_by_path(set_by_path(marble, "shading.noise", False), "shading.shadows", False)
    assert kernel_groups(marble) == ["frame", "shade"]
