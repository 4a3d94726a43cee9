"""The Qt-free scene document: get / set by JSON path, events, dirty state."""

from __future__ import annotations

import pytest

from crystal_studio.api import load_scene
from crystal_studio.document import SceneDocument, path_affects
from crystal_studio.errors import SceneError


def test_set_validates_replaces_and_emits():
    doc = SceneDocument(load_scene("crystal-sphere"))
    seen = []
    doc.changed.connect(seen.append)
    old = doc.scene
    doc.set("camera.fov_y_deg", 30)
    assert doc.scene.camera.fov_y_deg == 30 and old.camera.fov_y_deg == 40
    assert seen == [("camera.fov_y_deg",)] and doc.dirty
    with pytest.raises(SceneError, match="fov_y_deg"):
        doc.set("camera.fov_y_deg", 500)
    assert doc.get("camera.fov_y_deg") == 30
    doc.replace(old, dirty=False)
    assert seen[-1] is None and not doc.dirty


def test_path_affects():
    assert path_affects("objects[0].material", "objects[0].material.shininess")
    assert path_affects("camera.position[1]", "camera.position")
    assert not path_affects("camera", "cameras")
    assert path_affects(None, "anything")
