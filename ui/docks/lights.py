"""Lights dock: the list of lights (add, remove) and the selected light's fields."""

from __future__ import annotations

from PySide6.QtWidgets import (
    QGroupBox,
    QHBoxLayout,
    QListWidget,
    QMenu,
    QToolButton,
    QVBoxLayout,
)

from crystal_studio.scene import AmbientLight, DirectionalLight, PointLight

from ..fields import Form, swatch_icon
from .base import SceneDock

LIGHT_CLASSES = {"directional": DirectionalLight, "point": PointLight, "ambient": AmbientLight}


class LightsDock(SceneDock):
    def __init__(self, doc, parent=None):
        super().__init__("Lights", "dockLights", doc, parent)
        self.current = 0
        self.list: QListWidget | None = None
        doc.changed.connect(self._relabel)
        self.rebuild()

    def structure(self):
        return (tuple(light.kind for light in self.doc.scene.lights), self.current)

    def _label(self, k: int, light) -> str:
        extra = ""
        if light.kind == "directional":
            extra = " → (" + ", ".join(f"{v:.2g}" for v in light.direction) + ")"
        elif light.kind == "point":
            extra = " @ (" + ", ".join(f"{v:.2g}" for v in light.position) + ")"
        return f"{k}: {light.kind}{extra}  ×{light.intensity:g}"

    def build(self, layout) -> None:
        lights = self.doc.scene.lights
        self.current = min(self.current, max(len(lights) - 1, 0))
        self.list = QListWidget()
        self.list.setObjectName("lightsList")
        self.list.setMaximumHeight(130)
        for k, light in enumerate(lights):
            self.list.addItem(self._label(k, light))
            self.list.item(k).setIcon(swatch_icon(light.color))
        if lights:
            self.list.setCurrentRow(self.current)
        self.list.currentRowChanged.connect(self._select)
        layout.addWidget(self.list)

        row = QHBoxLayout()
        add = QToolButton()
        add.setText("Add ▾")
        add.setObjectName("addLight")
        add.setPopupMode(QToolButton.ToolButtonPopupMode.InstantPopup)
        menu = QMenu(add)
        for kind in LIGHT_CLASSES:
            menu.addAction(kind, lambda k=kind: self.add_light(k))
        add.setMenu(menu)
        remove = QToolButton()
        remove.setText("Remove")
        remove.setObjectName("removeLight")
        remove.setEnabled(bool(lights))
        remove.clicked.connect(lambda: self.remove_light(self.current))
        row.addWidget(add)
        row.addWidget(remove)
        row.addStretch(1)
        layout.addLayout(row)

        if lights:
            light = lights[self.current]
            box = QGroupBox(f"Light {self.current}: {light.kind}")
            QVBoxLayout(box).addWidget(
                Form(self.doc, LIGHT_CLASSES[light.kind], f"lights[{self.current}]"))
            layout.addWidget(box)

    def _relabel(self, paths) -> None:
        if self.list is None:
            return
        lights = self.doc.scene.lights
        try:
            if self.list.count() != len(lights):
                return
            for k, light in enumerate(lights):
                self.list.item(k).setText(self._label(k, light))
                self.list.item(k).setIcon(swatch_icon(light.color))
        except RuntimeError:  # the list was rebuilt away
            pass

    def _select(self, row: int) -> None:
        if row >= 0 and row != self.current:
            self.current = row
            self.rebuild()

    def add_light(self, kind: str) -> None:
        lights = list(self.doc.get("lights"))
        lights.append(LIGHT_CLASSES[kind]().model_dump(mode="json"))
        self.current = len(lights) - 1
        self.doc.set("lights", lights)

    def remove_light(self, k: int) -> None:
        lights = list(self.doc.get("lights"))
        if 0 <= k < len(lights):
            del lights[k]
            self.current = max(0, min(self.current, len(lights) - 1))
            self.doc.set("lights", lights)


