"""The pixel readout on progressive frames, the preview's partial redraws, start-up order."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PySide6.QtCore import QEvent, QPointF, Qt
from PySide6.QtGui import QMouseEvent
from PySide6.QtWidgets import QApplication

import crystal_studio as cs
from crystal_studio.api import render_progressive

from .conftest import wait_final


def _hover_centre(view) -> tuple[int, int]:
    """A mouse move to the render view's centre (as Qt delivers it with mouse tracking
    on); returns the image pixel under it."""
    pos = QPointF(view.rect().center())
    x, y = view.image_pixel(pos)
    assert x >= 0
    event = QMouseEvent(QEvent.Type.MouseMove, pos, view.mapToGlobal(pos),
                        Qt.MouseButton.NoButton, Qt.MouseButton.NoButton,
                        Qt.KeyboardModifier.NoModifier)
    QApplication.sendEvent(view, event)
    return x, y


def test_pixel_readout_works_before_the_final_frame(qtbot, studio, small_scene):
    from ui.worker import RenderedFrame, rgb_to_qimage

    path = small_scene(samples=256, width=400, height=300)  # AA waves go on for long
    w = studio(path)
    panel = w.panel
    qtbot.waitUntil(lambda: panel.frame is not None and panel.frame.pass_name in ("full", "aa"),
                    timeout=60000)
    gen = panel.frame.generation
    x, y = _hover_centre(panel.view)  # over the sphere
    qtbot.waitUntil(lambda: panel.aovs is not None and panel.aovs[0] == gen, timeout=30000)
    assert not panel.frame.final, "the readout should not need the final frame"
    assert panel.aov_worker.isRunning()  # computed in its own thread, not the GUI's

    ref = cs.render(cs.load_scene(path), samples=1)  # AOVs are taken at pixel centres
    v = panel.readout_values(x, y)
    assert v["stale"] is False
    assert v["depth"] == pytest.approx(float(ref.aovs["depth"][y, x]), rel=1e-6)
    np.testing.assert_allclose(v["normal"], ref.aovs["normal"][y, x], atol=1e-6)
    assert v["shadow"] == pytest.approx(float(ref.aovs["shadow"][y, x]), abs=1e-6)
    assert v["object_id"] == 0 and v["object"] == w.doc.scene.objects[0].name
    np.testing.assert_array_equal(v["rgb"], panel.frame.rgb[y, x])
    text = panel.readout.text()
    assert f"depth {v['depth']:.3f}" in text and f"object {v['object']}" in text
    assert "(prev)" not in text
    corner = panel.readout_values(0, 0)
    assert math.isinf(corner["depth"]) and corner["object_id"] == -1

    # A coarse preview frame of a newer render has no AOVs: it shows the last ones, marked.
    pf = next(iter(render_progressive(cs.load_scene(path), 400, 300, 1)))
    assert pf.pass_name == "preview" and not pf.aovs
    panel.begin(gen + 1000)
    panel.show_frame(RenderedFrame(rgb_to_qimage(pf.rgb), np.array(pf.rgb), "preview", 0, 1,
                                   0.0, False, gen + 1000))
    v = panel.readout_values(x, y)
    assert v["stale"] is True and v["object_id"] == 0
    np.testing.assert_array_equal(v["rgb"], pf.rgb[y, x])
    assert "(prev)" in panel.readout.text()  # refreshed for the cursor that did not move


def test_preview_redraws_only_what_an_edit_changes(qtbot, studio, small_scene):
    w = studio(small_scene())
    pv = w.preview
    qtbot.waitUntil(lambda: "mesh0" in pv.plotter.actors and "light0" in pv.plotter.actors,
                    timeout=20000)
    qtbot.wait(100)
    mesh0, light0 = pv.plotter.actors["mesh0"], pv.plotter.actors["light0"]
    renders, rebuilds = pv.vtk_renders, pv.rebuild_count

    # Material edits the preview does not show (crystal, facets, noise; it shows colour,
    # colour texture, diffuse and specular) do not touch it at all.
    for k in range(5):
        w.doc.set("objects[0].material.crystal.sparkle", 0.5 + 0.1 * k)
    w.doc.set("objects[0].material.crystal.ior", 1.9)
    qtbot.wait(200)
    assert pv.rebuild_count == rebuilds and pv.vtk_renders == renders
    assert pv.plotter.actors["mesh0"] is mesh0

    # A colour edit recolours the same actor: one VTK render.
    w.doc.set("objects[0].material.base_color", [0.9, 0.1, 0.1])
    qtbot.waitUntil(lambda: pv.vtk_renders > renders, timeout=5000)
    qtbot.wait(100)
    assert pv.vtk_renders == renders + 1
    assert pv.plotter.actors["mesh0"] is mesh0
    want = pv._colour(w.doc.scene.objects[0])
    assert want[0] > 2 * want[1]  # red now
    np.testing.assert_allclose(tuple(mesh0.prop.color)[:3], want, atol=1 / 255)

    # A light edit redraws the lights, not the mesh; a burst of edits is one render.
    renders = pv.vtk_renders
    for k in range(6):
        w.doc.set("lights[0].direction", [-1.0, -0.5 - 0.1 * k, -1.0])
    qtbot.waitUntil(lambda: pv.plotter.actors.get("light0") is not light0, timeout=5000)
    qtbot.wait(100)
    assert pv.plotter.actors["mesh0"] is mesh0
    assert pv.vtk_renders == renders + 1

    # A transform edit redraws the object where it now is.
    lo = pv.plotter.actors["mesh0"].bounds[0]
    w.doc.set("objects[0].transform.translate", [0.5, 0.0, 0.0])
    qtbot.waitUntil(lambda: pv.plotter.actors.get("mesh0") is not mesh0, timeout=5000)
    assert pv.plotter.actors["mesh0"].bounds[0] == pytest.approx(lo + 0.5, abs=1e-4)
    assert 0 in pv.drawn_glyphs  # the glyphs were drawn again with it


def test_the_window_paints_before_the_preview_is_made(qtbot, studio, small_scene):
    w = studio(small_scene())
    wait_final(qtbot, w)
    t = w.startup
    assert {"painted", "preview", "first_frame", "final_frame"} <= set(t)
    assert t["painted"] < t["preview"]
    assert any("3D preview ready" in m for _lvl, m in w.log.entries)
