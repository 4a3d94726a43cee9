"""Shading dock: one group per feature with its enable switch, generated from the model.

A feature's switch is a checkable group box. Parameters that belong to a
feature (from the model's ``shading`` sub-models) sit inside its group, so a
new switch or parameter in :class:`~crystal_studio.scene.Shading` appears here
by itself.
"""

from __future__ import annotations

from PySide6.QtCore import QSignalBlocker
from PySide6.QtWidgets import QGroupBox, QLabel, QVBoxLayout

from crystal_studio.scene import Shading, field_info

from ..fields import Form, label_text
from .base import SceneDock


class FeatureGroup(QGroupBox):
    """A checkable group bound to one boolean shading flag."""

    def __init__(self, doc, path: str, info: dict, parent=None):
        super().__init__(label_text(info["name"]), parent)
        self.doc, self.path = doc, path
        self.setCheckable(True)
        self.setToolTip(f"{info['description']}<br><i>{path}</i>")
        lay = QVBoxLayout(self)
        lay.setContentsMargins(6, 2, 6, 2)
        desc = QLabel(info["description"])
        desc.setWordWrap(True)
        desc.setStyleSheet("color: palette(mid);")
        lay.addWidget(desc)
        self.refresh()
        self.toggled.connect(lambda on: self.doc.set(self.path, bool(on)))
        doc.changed.connect(lambda _p: self.refresh())

    def refresh(self) -> None:
        with QSignalBlocker(self):
            self.setChecked(bool(self.doc.get(self.path)))
        for child in self.findChildren(QLabel):
            child.setEnabled(True)  # keep the description readable when off


class ShadingDock(SceneDock):
    def __init__(self, doc, parent=None):
        super().__init__("Shading", "dockShading", doc, parent)
        self.groups: dict[str, FeatureGroup] = {}
        self.rebuild()

    def build(self, layout: QVBoxLayout) -> None:
        self.groups = {}
        for fi in field_info(Shading):
            path = f"shading.{fi['name']}"
            if fi["type"] == "bool":
                g = FeatureGroup(self.doc, path, fi)
                self.groups[fi["name"]] = g
                layout.addWidget(g)
            elif fi.get("model") is not None:
                box = QGroupBox(label_text(fi["name"]))
                box.setToolTip(fi["description"])
                QVBoxLayout(box).addWidget(Form(self.doc, fi["model"], path))
                layout.addWidget(box)
