"""What the sweep dialog offers and how it reads values (no Qt)."""

from __future__ import annotations

import pytest

import crystal_studio as cs
from crystal_studio.batch import BatchError, plan_batch
from crystal_studio.batch.parameters import grid_values, numeric_parameters, parse_values
from crystal_studio.scene import Material


def test_numeric_parameters_of_the_default_preset_carry_the_models_ranges():
    scene = cs.load_scene("crystal-sphere")
    params = {p.path: p for p in numeric_parameters(scene)}
    shininess = params["objects[0].material.shininess"]
    field = Material.model_fields["shininess"]
    lo = next(m.ge for m in field.metadata if hasattr(m, "ge"))
    hi = next(m.le for m in field.metadata if hasattr(m, "le"))
    assert (shininess.low, shininess.high) == (lo, hi) and not shininess.integer
    assert shininess.value == scene.objects[0].material.shininess
    assert shininess.range_text() == f"{lo:g} … {hi:g}"
    assert params["objects[0].material.facets.seed"].integer
    assert params["camera.near"].range_text() == "> 0" and params["camera.near"].low_open
    assert params["environment.rotation_deg"].range_text() == "any"
    # One entry per light; booleans, vectors and the spec's own size / AA are not offered.
    assert {f"lights[{k}].intensity" for k in range(len(scene.lights))} <= set(params)
    for path in ("image.width", "shading.antialiasing.samples", "shading.shadows",
                 "camera.position", "objects[0].material.crystal.enabled"):
        assert path not in params
    # Every offered path is one a sweep accepts, with its current value.
    spec = {"scene": "crystal-sphere", "width": 8, "height": 8,
            "sweep": {"list": [{p.path: p.value} for p in params.values()
                               if p.value is not None]}}
    assert len(plan_batch(spec).jobs) == sum(p.value is not None for p in params.values())


def test_parse_values():
    assert parse_values("16, 64, 256") == [16, 64, 256]
    assert parse_values("0.5") == [0.5]
    assert parse_values("[1, 0, 0], [0, 1, 0]") == [[1, 0, 0], [0, 1, 0]]
    assert parse_values('"a", null, true') == ["a", None, True]
    with pytest.raises(BatchError, match=r"^values: expected at least one value, found none$"):
        parse_values("  ")
    with pytest.raises(BatchError, match=r"^shininess: expected numbers or JSON values "
                                         r"separated by commas, found '16, ,64'"):
        parse_values("16, ,64", what="shininess")


def test_grid_values():
    assert grid_values(0, 1, 5) == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert grid_values(2, 2, 1) == [2.0]
    assert grid_values(1, 3, 5, integer=True) == [1, 2, 3]  # rounded, repeats dropped
    assert grid_values(0.1, 0.7, 7)[-1] == 0.7  # the stop exactly
    with pytest.raises(BatchError, match="expected a count of at least 1, found 0"):
        grid_values(0, 1, 0)
    with pytest.raises(BatchError, match="expected finite start and stop"):
        grid_values(0, float("inf"), 3)
