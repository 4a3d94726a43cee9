"""The scene model's defaults, compiled, are the renderer's declared row defaults.

Every row the domain packs (renderer.layout) is compiled here from default-made model
objects; a default changed on one side only fails one of these tests.
"""

from __future__ import annotations

import numpy as np
import pytest

from crystal_studio import compile as cc
from crystal_studio.scene import (
    AmbientLight,
    DirectionalLight,
    Material,
    PointLight,
    Scene,
    SceneObject,
    Shading,
    ShadowMap,
    TextureMap,
)
from renderer import layout as L


def _same(layout, row, want):
    got, exp = layout.unpack(row), layout.unpack(want)
    for name in exp:
        np.testing.assert_allclose(got[name], exp[name], rtol=1e-6, atol=1e-7, err_msg=name)


def test_material_defaults_agree():
    _same(L.MATERIAL, cc.material_row(Material(), SceneObject.model_fields["tangents"].default),
          L.MATERIAL.defaults())


def test_texture_slot_defaults_agree():
    _same(L.SLOT, cc.slot_row(), L.SLOT.defaults())
    _same(L.SLOT, cc.slot_row(-1, TextureMap(path="x.png")), L.SLOT.defaults())


def test_noise_defaults_agree():
    obj = SceneObject(name="o", mesh={"primitive": "cube"})
    nz = Material().noise
    _same(L.NOISE, cc.noise_row(nz, cc._pattern_xf(obj, nz)), L.NOISE.defaults())


def test_light_defaults_agree():
    # The row's defaults are a directional light's; the other kinds differ in the
    # fields that are theirs alone.
    _same(L.LIGHT, cc.light_row(DirectionalLight()), L.LIGHT.defaults())
    p = PointLight()
    _same(L.LIGHT, cc.light_row(p), L.LIGHT.defaults(kind="point", vector=p.position,
                                                     falloff=True))
    a = AmbientLight()
    _same(L.LIGHT, cc.light_row(a), L.LIGHT.defaults(kind="ambient", vector=(0, 0, 0),
                                                     rgb=np.full(3, a.intensity)))


@pytest.mark.parametrize("layout, row", [
    pytest.param(L.SHADOW, lambda: cc.shadow_settings_row(ShadowMap()), id="shadow map"),
    pytest.param(L.BACKGROUND, lambda: cc.background_row(Scene().image.background),
                 id="background"),
    pytest.param(L.ENVIRONMENT, lambda: cc.environment_row(Scene().environment),
                 id="environment"),
    pytest.param(L.TOON, lambda: cc.toon_row(Shading()), id="toon"),
    pytest.param(L.FLAGS, lambda: cc.flags_row(Shading()), id="flags"),
])  # fmt: skip
def test_scene_wide_defaults_agree(layout, row):
    _same(layout, row(), layout.defaults())


def test_every_row_the_compile_step_packs_is_tested_here():
    # A new layout packed from the scene needs its defaults test above.
    tested = (L.MATERIAL, L.SLOT, L.NOISE, L.LIGHT, L.SHADOW, L.BACKGROUND, L.ENVIRONMENT,
              L.TOON, L.FLAGS)
    # Not from the scene: texture placement, shadow maps and the per-sample buffers are
    # the renderer's own.
    own = (L.TEXTURE, L.SHADOW_MAP, L.SURFACE, L.NOISE_SAMPLE)
    assert {id(x) for x in L.LAYOUTS} == {id(x) for x in tested + own}
