"""A map slot's thumbnail is made off the GUI thread and shows the map."""

from __future__ import annotations

import numpy as np
from PIL import Image

from ui.fields import TextureSlotEditor

from .conftest import wait_opened


def _slot(window, name: str) -> TextureSlotEditor:
    form = window.material_dock.form
    return next(e for e in form.editors
                if isinstance(e, TextureSlotEditor) and e.path.endswith(name))


def _centre(label) -> tuple[int, int, int]:
    img = label.pixmap().toImage()
    c = img.pixelColor(img.width() // 2, img.height() // 2)
    return c.red(), c.green(), c.blue()


def test_texture_and_generated_map_thumbnails_arrive_from_the_worker(qtbot, studio,
                                                                     small_scene, tmp_path):
    w = studio(small_scene())
    red = tmp_path / "red.png"
    Image.fromarray(np.full((1024, 1024, 3), (220, 30, 20), np.uint8)).save(red)
    w.doc.set("objects[0].material.texture", str(red))
    slot = _slot(w, "texture")
    assert slot.thumb.text() == "…"  # asked for, not decoded in the edit's handler
    qtbot.waitUntil(lambda: not slot.thumb.pixmap().isNull(), timeout=20000)
    r, g, b = _centre(slot.thumb)
    assert r > 180 and g < 70 and b < 70
    # A generated Voronoi facet map (amethyst-teapot) gets a bake as its thumbnail.
    w.apply_preset("bundled:amethyst-teapot", _preset("amethyst-teapot"))
    wait_opened(qtbot, w)
    qtbot.waitUntil(lambda: not _slot(w, "normal_map").thumb.pixmap().isNull(), timeout=60000)
    r, g, b = _centre(_slot(w, "normal_map").thumb)
    assert b > 150  # a tangent-space normal map: blue-ish
    # A file that cannot be decoded shows "?".
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    w.doc.set("objects[0].material.texture", str(bad))
    slot = _slot(w, "texture")
    qtbot.waitUntil(lambda: slot.thumb.text() == "?", timeout=20000)


def _preset(name):
    from crystal_studio.presets import preset_path

    return preset_path(name)
