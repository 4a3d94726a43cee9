"""Render turntable…: frames, axis, degrees, what turns, what stays still (the floor), and an
optional MP4 / GIF."""

from __future__ import annotations

import re

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QAbstractItemView,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QHBoxLayout,
    QListWidget,
    QListWidgetItem,
    QSpinBox,
)

from crystal_studio.batch import BatchError
from crystal_studio.batch.spec import MAX_FRAMES
from crystal_studio.scene import Scene

from .batch_dialog import BatchDialog

__all__ = ["AXES", "TurntableDialog", "is_floor"]

#: Axis choices → direction (world space).
AXES = {"Y (up)": (0.0, 1.0, 0.0), "X": (1.0, 0.0, 0.0), "Z": (0.0, 0.0, 1.0)}
#: Object names that are checked "still" when the dialog opens.
_FLOOR_NAME = re.compile(r"\b(floor|ground|lawn|table|stage|backdrop)\b", re.IGNORECASE)


def is_floor(obj) -> bool:
    """An object the turntable keeps still unless told otherwise: a ground-like name,
    or a flat ``plane`` primitive."""
    return bool(_FLOOR_NAME.search(obj.name)) or getattr(obj.mesh, "primitive", None) == "plane"


class TurntableDialog(BatchDialog):
    """The objects turn (or the camera orbits) in equal steps; frames, video, where."""

    title = "turntable"

    def __init__(self, scene: Scene, default_dir: str = "", parent=None):
        super().__init__(scene, default_dir, parent)
        self.setObjectName("turntableDialog")
        self.frames = QSpinBox()
        self.frames.setRange(1, MAX_FRAMES)
        self.frames.setValue(36)
        self.form.addRow("Frames", self.frames)
        self.axis_choice = QComboBox()
        self.axis_choice.addItems([*AXES, "Custom"])
        self.axis = [QDoubleSpinBox() for _ in range(3)]
        row = QHBoxLayout()
        row.addWidget(self.axis_choice)
        for s, v in zip(self.axis, AXES["Y (up)"], strict=True):
            s.setRange(-1.0, 1.0)
            s.setDecimals(3)
            s.setSingleStep(0.1)
            s.setValue(v)
            s.valueChanged.connect(self._axis_edited)
            row.addWidget(s)
        self.axis_choice.activated.connect(self._axis_chosen)
        self.form.addRow("Axis", row)
        self.degrees = QDoubleSpinBox()
        self.degrees.setRange(-36000.0, 36000.0)
        self.degrees.setDecimals(1)
        self.degrees.setValue(360.0)
        self.degrees.setSuffix("°")
        self.form.addRow("Degrees", self.degrees)
        self.rotate = QComboBox()
        self.rotate.addItem("the objects (lights and camera stay)", "objects")
        self.rotate.addItem("the camera (orbits the other way)", "camera")
        self.form.addRow("Turn", self.rotate)
        # Checked objects do not turn (a floor under a spinning object).
        self.still = QListWidget()
        self.still.setObjectName("stillObjects")
        self.still.setSelectionMode(QAbstractItemView.SelectionMode.NoSelection)
        self.still.setToolTip("Checked objects stay still while the others turn "
                              "(only when the objects turn)")
        for i, obj in enumerate(scene.objects):
            item = QListWidgetItem(f"{i}: {obj.name}")
            item.setData(Qt.ItemDataRole.UserRole, i)
            item.setFlags(Qt.ItemFlag.ItemIsUserCheckable | Qt.ItemFlag.ItemIsEnabled)
            item.setCheckState(Qt.CheckState.Checked if is_floor(obj)
                               else Qt.CheckState.Unchecked)
            self.still.addItem(item)
        rows = max(1, min(len(scene.objects), 5))
        self.still.setFixedHeight(self.still.sizeHintForRow(0) * rows
                                  + 2 * self.still.frameWidth() + 2)
        self.rotate.currentIndexChanged.connect(self._rotate_changed)
        self.form.addRow("Keep still", self.still)
        self.mp4 = QCheckBox("MP4")
        self.gif = QCheckBox("GIF")
        self.mp4.setChecked(True)
        self.fps = QSpinBox()
        self.fps.setRange(1, 240)
        self.fps.setValue(24)
        self.fps.setSuffix(" fps")
        video = QHBoxLayout()
        video.addWidget(self.mp4)
        video.addWidget(self.gif)
        video.addWidget(self.fps)
        video.addStretch(1)
        self.form.addRow("Assemble", video)
        self.sheet = QCheckBox("contact sheet PNG of every frame")
        self.form.addRow("", self.sheet)
        self.finish_form()

    def _rotate_changed(self) -> None:
        self.still.setEnabled(self.rotate.currentData() == "objects")

    def still_indices(self) -> list[int]:
        """The checked objects' indices (what the spec's ``turntable.still`` gets)."""
        out = []
        for k in range(self.still.count()):
            item = self.still.item(k)
            if item.checkState() == Qt.CheckState.Checked:
                out.append(int(item.data(Qt.ItemDataRole.UserRole)))
        return out

    def set_still(self, indices) -> None:
        """Check exactly the objects at ``indices``."""
        wanted = set(indices)
        for k in range(self.still.count()):
            item = self.still.item(k)
            on = int(item.data(Qt.ItemDataRole.UserRole)) in wanted
            item.setCheckState(Qt.CheckState.Checked if on else Qt.CheckState.Unchecked)

    def _axis_chosen(self, index: int) -> None:
        label = self.axis_choice.itemText(index)
        if label in AXES:
            for s, v in zip(self.axis, AXES[label], strict=True):
                s.blockSignals(True)
                s.setValue(v)
                s.blockSignals(False)

    def _axis_edited(self) -> None:
        values = tuple(s.value() for s in self.axis)
        label = next((k for k, v in AXES.items() if v == values), "Custom")
        self.axis_choice.setCurrentText(label)

    def motion(self) -> dict:
        axis = [s.value() for s in self.axis]
        if not any(axis):
            raise BatchError("axis: expected a direction, found (0, 0, 0)")
        out: dict = {"turntable": {"frames": self.frames.value(), "axis": axis,
                                   "degrees": self.degrees.value(),
                                   "rotate": self.rotate.currentData()}}
        still = self.still_indices()
        if still and self.rotate.currentData() == "objects":
            out["turntable"]["still"] = still
        video = [{"path": f"turntable{suffix}", "fps": self.fps.value()}
                 for box, suffix in ((self.mp4, ".mp4"), (self.gif, ".gif")) if box.isChecked()]
        if video:
            out["video"] = video
        if self.sheet.isChecked():
            out["contact_sheet"] = True
        return out
