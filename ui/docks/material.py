"""Material dock: colours, coefficients and the texture / normal / specular map slots.

A material's feature sub-models (crystal, solid facets: fields whose metadata
names a shading feature and that are forms of their own) are edited in that
feature's group of the Shading dock, beside its switch; a link here leads there.
"""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import QGroupBox, QLabel, QVBoxLayout

from crystal_studio.scene import Material, field_info

from ..fields import Form, label_text
from .base import SceneDock
from .object import ObjectSelection


def feature_groups(model_cls) -> list[dict]:
    """The fields of ``model_cls`` that the Shading dock shows as forms of their own."""
    return [fi for fi in field_info(model_cls) if fi.get("feature") and fi.get("model")
            is not None and "TextureMap" not in fi["type"]]


class MaterialDock(SceneDock):
    """Signals: ``showFeature(str)`` when a link to a shading feature's group is clicked."""

    showFeature = Signal(str)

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
        moved = feature_groups(Material)
        self.form = Form(self.doc, Material, f"objects[{i}].material",
                         skip=tuple(fi["name"] for fi in moved))
        lay = QVBoxLayout(box)
        lay.addWidget(self.form)
        if moved:
            colour = "#5b9bff"  # readable on the dark and the light theme
            links = ", ".join(f'<a style="color: {colour}" href="{fi["feature"]}">'
                              f'{label_text(fi["name"])}</a>' for fi in moved)
            note = QLabel(f"{links}: with their switches in the Shading dock")
            note.setObjectName("featureLinks")
            note.setWordWrap(True)
            note.linkActivated.connect(self.showFeature.emit)
            lay.addWidget(note)
        layout.addWidget(box)
