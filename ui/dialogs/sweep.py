"""Render sweep…: scene values by JSON path, every combination, and a contact sheet.

Each row picks a path from the scene's numeric fields (their range shown, e.g.
``objects[0].material.shininess  1 … 10000``) or takes any path typed in, and its values
as a list (``16, 64, 256``; any JSON values, so ``[1, 0, 0], [0, 1, 0]`` for colours) or
as start / stop / count. The first row varies slowest (contact-sheet rows), the last
fastest (columns).
"""

from __future__ import annotations

import math

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QCompleter,
    QDoubleSpinBox,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QPushButton,
    QSpinBox,
    QStackedWidget,
    QVBoxLayout,
    QWidget,
)

from crystal_studio.batch import BatchError
from crystal_studio.batch.parameters import (
    Parameter,
    grid_values,
    numeric_parameters,
    parse_values,
)
from crystal_studio.errors import CrystalStudioError
from crystal_studio.scene import Scene, parse_path
from crystal_studio.scene.errors_format import format_path

from .batch_dialog import BatchDialog

__all__ = ["ParameterRow", "SweepDialog"]

MODES = ("list", "range")
#: Spin box limits for a path without bounds.
_BIG = 1e9


def _start_stop(p: Parameter | None) -> tuple[float, float]:
    """A first guess around the current value: half to double (or ±1), within the range."""
    v = p.value if p is not None and p.value is not None else 1.0
    lo, hi = (v / 2, v * 2) if v > 0 else (v - 1, v + 1)
    if p is not None and p.low is not None:
        lo = max(lo, p.low)
    if p is not None and p.high is not None:
        hi = min(hi, p.high)
    return lo, hi


class ParameterRow(QWidget):
    """One swept value: path, list or range, and the range the model allows."""

    changed = Signal()
    remove = Signal(object)

    def __init__(self, parameters: dict[str, Parameter], path: str = "", parent=None):
        super().__init__(parent)
        self.parameters = parameters
        grid = QGridLayout(self)
        grid.setContentsMargins(0, 0, 0, 0)
        self.path = QComboBox()
        self.path.setEditable(True)
        self.path.setInsertPolicy(QComboBox.InsertPolicy.NoInsert)
        self.path.setMinimumContentsLength(34)
        for k, (name, p) in enumerate(parameters.items()):
            self.path.addItem(name)
            tip = f"{p.range_text()}{f' {p.unit}' if p.unit else ''} — {p.description}"
            self.path.setItemData(k, tip, Qt.ItemDataRole.ToolTipRole)
        completer = QCompleter(list(parameters), self.path)
        completer.setFilterMode(Qt.MatchFlag.MatchContains)
        completer.setCaseSensitivity(Qt.CaseSensitivity.CaseInsensitive)
        self.path.setCompleter(completer)
        self.path.lineEdit().setPlaceholderText("a JSON path, e.g. objects[0].material.shininess")
        self.mode = QComboBox()
        self.mode.addItem("values", "list")
        self.mode.addItem("start … stop", "range")
        self.values = QLineEdit()
        self.values.setPlaceholderText("16, 64, 256")
        self.start, self.stop = QDoubleSpinBox(), QDoubleSpinBox()
        self.count = QSpinBox()
        self.count.setRange(1, 1000)
        self.count.setValue(5)
        self.count.setPrefix("× ")
        span = QWidget()
        span_row = QHBoxLayout(span)
        span_row.setContentsMargins(0, 0, 0, 0)
        for w in (self.start, QLabel("…"), self.stop, self.count):
            span_row.addWidget(w)
        self.stack = QStackedWidget()
        self.stack.addWidget(self.values)
        self.stack.addWidget(span)
        self.range_label = QLabel()
        self.range_label.setObjectName("rangeLabel")
        self.range_label.setMinimumWidth(200)
        drop = QPushButton("Remove")
        drop.clicked.connect(lambda: self.remove.emit(self))
        grid.addWidget(self.path, 0, 0, 1, 2)
        grid.addWidget(self.range_label, 0, 2)
        grid.addWidget(drop, 0, 3)
        grid.addWidget(self.mode, 1, 0)
        grid.addWidget(self.stack, 1, 1, 1, 3)
        grid.setColumnStretch(1, 1)
        self.mode.currentIndexChanged.connect(self._mode_changed)
        self.path.currentTextChanged.connect(self._path_changed)
        for sig in (self.values.textChanged, self.start.valueChanged, self.stop.valueChanged,
                    self.count.valueChanged, self.mode.currentIndexChanged):
            sig.connect(self.changed)
        self.path.setCurrentText(path)
        self._path_changed(path)
        self.mode.setCurrentIndex(self.mode.findData("range"))  # prefilled: valid at once

    def set_values(self, text: str) -> None:
        """Switch to a list of values and type ``text`` (``16, 64, 256``)."""
        self.mode.setCurrentIndex(self.mode.findData("list"))
        self.values.setText(text)

    def set_range(self, start: float, stop: float, count: int) -> None:
        """Switch to start … stop in ``count`` steps."""
        self.mode.setCurrentIndex(self.mode.findData("range"))
        self.start.setValue(start)
        self.stop.setValue(stop)
        self.count.setValue(count)

    def parameter(self) -> Parameter | None:
        return self.parameters.get(self.path.currentText().strip())

    def _mode_changed(self) -> None:
        self.stack.setCurrentIndex(MODES.index(self.mode.currentData()))

    def _path_changed(self, text: str) -> None:
        p = self.parameter()
        if p is None:
            self.range_label.setText("typed path: checked on Render" if text.strip() else "")
            for s in (self.start, self.stop):
                s.setDecimals(4)
                s.setRange(-_BIG, _BIG)
        else:
            self.range_label.setText(p.range_text() + (f" {p.unit}" if p.unit else "")
                                     + (f", now {p.value:g}" if p.value is not None else ""))
            self.range_label.setToolTip(p.description)
            for s in (self.start, self.stop):
                s.setDecimals(0 if p.integer else 4)
                s.setRange(p.low if p.low is not None else -_BIG,
                           p.high if p.high is not None else _BIG)
            lo, hi = _start_stop(p)
            self.start.setValue(lo)
            self.stop.setValue(hi)
            if p.value is not None:
                self.values.setPlaceholderText(f"e.g. {lo:g}, {p.value:g}, {hi:g}")
        self.changed.emit()

    def swept(self) -> tuple[str, list]:
        """(path, values); raises BatchError for an empty or malformed path or values."""
        path = self.path.currentText().strip()
        if not path:
            raise BatchError("expected a JSON path such as objects[0].material.shininess")
        path = format_path(parse_path(path))  # raises for a malformed path
        if self.mode.currentData() == "list":
            return path, parse_values(self.values.text(), what=f"values of {path}")
        p = self.parameter()
        integer = p.integer if p is not None else False
        return path, grid_values(self.start.value(), self.stop.value(), self.count.value(),
                                 integer=integer, what=f"values of {path}")


class SweepDialog(BatchDialog):
    """Every combination of the rows' values, rendered, with a contact sheet."""

    title = "sweep"

    def __init__(self, scene: Scene, default_dir: str = "", parent=None):
        super().__init__(scene, default_dir, parent)
        self.setObjectName("sweepDialog")
        self.parameters = {p.path: p for p in numeric_parameters(scene)}
        box = QWidget()
        self.rows_layout = QVBoxLayout(box)
        self.rows_layout.setContentsMargins(0, 0, 0, 0)
        self.rows: list[ParameterRow] = []
        self.form.addRow("Vary", box)
        self.form.labelForField(box).setToolTip(
            "Every combination renders; the first row varies slowest (contact-sheet rows), "
            "the last fastest (columns).")
        add = QPushButton("Add parameter")
        add.clicked.connect(lambda: self.add_row())
        self.frame_count = QLabel()
        self.frame_count.setObjectName("frameCount")
        line = QHBoxLayout()
        line.addWidget(add)
        line.addWidget(self.frame_count, 1)
        self.form.addRow("", line)
        self.sheet = QCheckBox("contact sheet PNG, each frame captioned with its values")
        self.sheet.setChecked(True)
        self.thumbnail = QSpinBox()
        self.thumbnail.setRange(16, 4096)
        self.thumbnail.setValue(256)
        self.thumbnail.setSuffix(" px thumbnails")
        self.sheet.toggled.connect(self.thumbnail.setEnabled)
        sheet = QHBoxLayout()
        sheet.addWidget(self.sheet)
        sheet.addWidget(self.thumbnail)
        self.form.addRow("Assemble", sheet)
        first = "objects[0].material.shininess"
        self.add_row(first if first in self.parameters else next(iter(self.parameters), ""))
        self.finish_form()
        self.width_spin.setValue(min(self.width_spin.value(), 256))
        self.height_spin.setValue(min(self.height_spin.value(), 256))

    def add_row(self, path: str = "") -> ParameterRow:
        row = ParameterRow(self.parameters, path)
        row.changed.connect(self._count)
        row.remove.connect(self.remove_row)
        self.rows.append(row)
        self.rows_layout.addWidget(row)
        self._count()
        return row

    def remove_row(self, row: ParameterRow) -> None:
        if len(self.rows) == 1:
            return  # a sweep varies something
        self.rows.remove(row)
        row.setParent(None)
        row.deleteLater()
        self._count()

    def _count(self) -> None:
        try:
            n = math.prod(len(r.swept()[1]) for r in self.rows)
        except CrystalStudioError:
            self.frame_count.setText("")
            return
        self.frame_count.setText(f"= {n} frame{'s' if n != 1 else ''}")

    def motion(self) -> dict:
        grid: dict[str, list] = {}
        for k, row in enumerate(self.rows):
            try:
                path, values = row.swept()
            except CrystalStudioError as exc:
                raise BatchError(f"parameter {k + 1}: {exc}") from None
            if path in grid:
                raise BatchError(f"parameter {k + 1}: {path} is already swept above")
            grid[path] = values
        out: dict = {"sweep": {"grid": grid}}
        out["contact_sheet"] = ({"thumbnail": self.thumbnail.value()} if self.sheet.isChecked()
                                else False)
        return out
