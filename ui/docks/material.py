"""Material dock: colours, coefficients and the texture / normal / specular map slots."""

from __future__ import annotations

from PySide6.QtWidgets import QGroupBox, QLabel, QVBoxLayout

from crystal_studio.scene import Material

from ..fields import Form
from .base import SceneDock
from .object import ObjectSelection


class MaterialDock(SceneDock):
    def __init__(self, doc, selection: ObjectSelection, parent=None):
        super().__init__("Material", "dockMaterial", doc, parent)
        self.selection = selection
        selection.changed.connect(lambda _i: self.rebuild())
        self.form: Form | None = None
        self.rebuild()

    def structure(self):
        objs = self.doc.scene.objects
        return (len(objs), self.selection.index)

    def build(self, layout) -> None:
        objs = self.doc.scene.objects
        i = self.selection.index
        if i >= len(objs):
            layout.addWidget(QLabel("No object selected."))
            self.form = None
            return
        box = QGroupBox(f"Material of “{objs[i].name}”")
        self.form = Form(self.doc, Material, f"objects[{i}].material")
        QVBoxLayout(box).addWidget(self.form)
        layout.addWidget(box)
