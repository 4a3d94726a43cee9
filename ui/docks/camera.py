"""Camera dock: the render camera and the image size / background, from the model."""

from __future__ import annotations

from PySide6.QtWidgets import QGroupBox, QVBoxLayout

from crystal_studio.scene import Camera, Image

from ..fields import Form
from .base import SceneDock


class CameraDock(SceneDock):
    def __init__(self, doc, parent=None):
        super().__init__("Camera", "dockCamera", doc, parent)
        self.rebuild()

    def structure(self):
        return self.doc.scene.image.background.mode

    def build(self, layout: QVBoxLayout) -> None:
        cam = QGroupBox("Render camera")
        QVBoxLayout(cam).addWidget(Form(self.doc, Camera, "camera"))
        layout.addWidget(cam)
        img = QGroupBox("Image")
        QVBoxLayout(img).addWidget(Form(self.doc, Image, "image"))
        layout.addWidget(img)
