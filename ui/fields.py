"""Controls generated from the scene model's field metadata (``field_info``).

Each editor is bound to one JSON path of a :class:`~ui.document.QtDocument`.
It follows the document (``refresh`` sets its value with signals blocked) and
changes it by assignment (``doc.set(path, value)``); a slider drag carries one
drag id so the whole drag is one undo step. :func:`build_form` lays out every
field of a model class, so a parameter added to the model appears here
without UI code.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from PySide6.QtCore import QObject, QSignalBlocker, Qt, QTimer, Signal
from PySide6.QtGui import QAction, QColor, QIcon, QImage, QPixmap
from PySide6.QtWidgets import (
    QAbstractSpinBox,
    QCheckBox,
    QColorDialog,
    QComboBox,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QMenu,
    QPushButton,
    QSizePolicy,
    QSlider,
    QSpinBox,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from crystal_studio.document import path_affects
from crystal_studio.edit_labels import field_title, format_value, same_value
from crystal_studio.errors import SceneError
from crystal_studio.scene import field_info

from .document import QtDocument, new_drag_id

SLIDER_STEPS = 1000
BIG = 1e9
IMAGE_FILTER = "Images (*.png *.jpg *.jpeg *.tga *.tif *.tiff *.bmp *.exr);;All files (*)"


def label_text(name: str) -> str:
    """``fov_y_deg`` → ``FOV y``; ``base_color`` → ``Base colour`` (the undo labels' words)."""
    return field_title(name)


def linear_to_srgb(c: float) -> float:
    c = max(0.0, min(1.0, c))
    return 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055


def srgb_to_linear(c: float) -> float:
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


class FieldEditor(QWidget):
    """Base: one JSON path, a ``refresh`` from the document, ``commit`` to it.

    Right-click (its label or any part of it) offers "Reset to default (VALUE)", the
    schema's default, as one undo step (see :mod:`ui.edit_guard`).
    """

    #: Seconds between wheel ticks that still belong to the same undo step.
    WHEEL_PAUSE_S = 0.8

    def __init__(self, doc: QtDocument, path: str, info: dict | None = None, parent=None):
        super().__init__(parent)
        self.doc, self.path, self.info = doc, path, info or {}
        self._drag_id = 0
        self._wheel: tuple[int, float] | None = None  # (drag id, time of the last tick)
        #: Set when the dock that holds this editor rebuilt it away: it follows no more.
        self.retired = False
        self.setToolTip(self._tooltip())

    def _tooltip(self) -> str:
        i = self.info
        parts = [i.get("description", "")]
        rng = []
        for key, sym in (("ge", "≥"), ("gt", ">"), ("le", "≤"), ("lt", "<")):
            if i.get(key) is not None:
                rng.append(f"{sym} {i[key]:g}")
        if rng:
            parts.append("range " + ", ".join(rng))
        if i.get("unit"):
            parts.append(f"unit: {i['unit']}")
        if self.has_default():
            parts.append(f"default: {format_value(self.default_value(), i)}")
        parts.append(f"<i>{self.path}</i>")
        return "<br>".join(p for p in parts if p)

    def value(self) -> Any:
        try:
            return self.doc.get(self.path)
        except SceneError:
            return None

    def commit(self, value: Any) -> None:
        self.doc.set(self.path, value, self._drag_id)

    # --- reset to default ----------------------------------------------------------------

    def has_default(self) -> bool:
        """Whether the schema gives this field a default (a required field has none)."""
        return bool(self.info) and not self.info.get("required") and "default" in self.info

    def default_value(self) -> Any:
        """The schema's default of this field."""
        return self.info.get("default")

    def is_default(self) -> bool:
        return same_value(self.value(), self.default_value())

    def reset_to_default(self) -> None:
        """Set the schema default (one undo step)."""
        if self.has_default():
            self._drag_id = 0
            self.commit(self.default_value())
            self.refresh()

    def reset_action(self, parent) -> QAction:
        """The "Reset to default (VALUE)" action, disabled when the value is the default."""
        shown = format_value(self.default_value(), self.info)
        act = QAction(f"Reset to default ({shown})", parent)
        act.setObjectName("resetToDefault")
        act.setEnabled(self.isEnabled() and not self.is_default())
        act.triggered.connect(self.reset_to_default)
        return act

    def field_menu(self, widget=None) -> QMenu | None:
        """The right-click menu over ``widget`` (a part of this editor or its label):
        Reset to default, then a text field's own actions (cut, copy, paste …)."""
        if not self.has_default():
            return None
        return make_field_menu(self, widget, self.reset_action)

    def wheel_step(self) -> None:
        """A wheel tick over this focused editor: ticks close together merge into one
        undo step (a drag id that ends once the wheel pauses)."""
        now = time.monotonic()
        if self._wheel is None or now - self._wheel[1] > self.WHEEL_PAUSE_S or (
                self._drag_id not in (0, self._wheel[0])):
            if self._drag_id:
                return  # a slider drag is going on: its id wins
            self._wheel = (new_drag_id(), now)
        self._wheel = (self._wheel[0], now)
        self._drag_id = self._wheel[0]
        QTimer.singleShot(0, self._end_wheel_tick)

    def _end_wheel_tick(self) -> None:
        if self._wheel is not None and self._drag_id == self._wheel[0]:
            self._drag_id = 0

    # --- following the document ----------------------------------------------------------

    def on_changed(self, paths) -> None:
        if self.retired:
            return
        if paths is None or any(path_affects(p, self.path) for p in paths):
            self.refresh()

    def refresh(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError


def make_field_menu(owner: QWidget, widget, make_reset) -> QMenu:
    """A field's right-click menu: ``make_reset(menu)``'s action first, then, over a text
    field, its own cut / copy / paste (not its text undo: Ctrl+Z undoes the document)."""
    menu = None
    edit = widget.lineEdit() if isinstance(widget, (QAbstractSpinBox, QComboBox)) else widget
    if isinstance(edit, QLineEdit):
        menu = edit.createStandardContextMenu()
        for act in menu.actions():
            if act.objectName() in ("edit-undo", "edit-redo"):
                menu.removeAction(act)
        while menu.actions() and menu.actions()[0].isSeparator():
            menu.removeAction(menu.actions()[0])
    if menu is None:
        menu = QMenu(owner)
    first = menu.actions()[0] if menu.actions() else None
    menu.insertAction(first, make_reset(menu))
    if first is not None:
        menu.insertSeparator(first)
    return menu


def retire(widget: QWidget) -> None:
    """Stop the editors, forms and groups inside ``widget`` following the document (a
    dock's content replaced by a rebuild, deleted later): anything with a ``retired``
    flag."""
    for child in widget.findChildren(QWidget):
        if hasattr(child, "retired"):
            child.retired = True


def _bounds(info: dict) -> tuple[float, float]:
    lo = info.get("ge")
    if lo is None and info.get("gt") is not None:
        lo = info["gt"] + (1e-6 if info["type"] == "float" else 1)
    hi = info.get("le")
    if hi is None and info.get("lt") is not None:
        hi = info["lt"] - 1e-6
    return (-BIG if lo is None else float(lo)), (BIG if hi is None else float(hi))


def _decimals(step: float | None) -> int:
    if not step:
        return 3
    return max(0, min(6, int(math.ceil(-math.log10(step))) + 1))


def nice_ceil(x: float) -> float:
    """The smallest of 1, 2, 5 × 10^k that is ≥ x (x > 0)."""
    k = math.floor(math.log10(x))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10.0 ** k >= x * (1 - 1e-12):
            return m * 10.0 ** k
    return 10.0 ** (k + 1)


def make_spin(info: dict, lo=None, hi=None) -> QDoubleSpinBox:
    s = QDoubleSpinBox()
    blo, bhi = _bounds(info)
    s.setRange(blo if lo is None else lo, bhi if hi is None else hi)
    step = info.get("step") or 0.1
    s.setSingleStep(step)
    s.setDecimals(_decimals(step))
    s.setKeyboardTracking(False)
    s.setAccelerated(True)
    if info.get("unit") and info["unit"] not in ("world",):
        s.setSuffix(" °" if info["unit"] == "deg" else f" {info['unit']}")
    s.setMinimumWidth(56)
    s.setFocusPolicy(Qt.FocusPolicy.StrongFocus)  # the wheel never focuses (nor edits) it
    return s


class FloatEditor(FieldEditor):
    """A spin box, with a slider beside it when the field asks for one.

    Fields with a slider but no upper (or lower) bound get a soft slider range
    (the spin box still accepts any valid value). The soft range grows to a round
    number past a value beyond it (typed, undone, loaded), and doubles when a drag
    is released at its end, so the slider never sits pinned. A range spanning three
    decades or more maps the slider logarithmically.
    """

    def __init__(self, doc, path, info, parent=None, soft_range=None):
        super().__init__(doc, path, info, parent)
        self.spin = make_spin(info)
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.slider = None
        if info.get("widget") == "slider" or soft_range is not None:
            lo, hi = _bounds(info)
            if soft_range is not None:
                lo, hi = soft_range
            if hi >= BIG:
                d = info.get("default") or 1.0
                hi = max(4.0 * abs(d), 10.0 * (info.get("step") or 0.1), lo + 1)
            if lo <= -BIG:
                lo = -hi
            hard_lo, hard_hi = _bounds(info)
            self._soft_lo = hard_lo < lo  # the slider may grow past its ends
            self._soft_hi = hard_hi > hi
            self._hard_lo, self._hard_hi = hard_lo, hard_hi
            self._lo, self._hi = lo, hi
            self._log = lo > 0 and hi / lo >= 1000
            self.slider = QSlider(Qt.Orientation.Horizontal)
            self.slider.setRange(0, SLIDER_STEPS)
            self.slider.setMinimumWidth(80)
            self.slider.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
            self.slider.sliderPressed.connect(self._press)
            self.slider.sliderReleased.connect(self._release)
            self.slider.valueChanged.connect(self._slid)
            lay.addWidget(self.slider, 1)
        lay.addWidget(self.spin)
        self.spin.valueChanged.connect(lambda v: self.commit(float(v)))
        self.refresh()

    def _to_slider(self, v: float) -> int:
        lo, hi = self._lo, self._hi
        if self._log:
            t = (math.log(max(v, lo)) - math.log(lo)) / (math.log(hi) - math.log(lo))
        else:
            t = (v - lo) / (hi - lo)
        return int(round(max(0.0, min(1.0, t)) * SLIDER_STEPS))

    def _from_slider(self, i: int) -> float:
        t = i / SLIDER_STEPS
        lo, hi = self._lo, self._hi
        v = math.exp(math.log(lo) + t * (math.log(hi) - math.log(lo))) if self._log else (
            lo + t * (hi - lo))
        step = self.info.get("step")
        if step:
            v = round(v / step) * step
        return round(v, _decimals(step) + 1)

    def _press(self) -> None:
        self._drag_id = new_drag_id()

    def _release(self) -> None:
        self._drag_id = 0
        if self.slider is not None and self.slider.value() >= SLIDER_STEPS and self._soft_hi:
            self._grow(self._hi + (self._hi - self._lo), margin=1.0)
        elif self.slider is not None and self.slider.value() <= 0 and self._soft_lo:
            self._grow(self._lo - (self._hi - self._lo), margin=1.0)
        self.refresh()

    @property
    def slider_range(self) -> tuple[float, float]:
        """The slider's current (soft) range."""
        return self._lo, self._hi

    def _grow(self, v: float, margin: float = 1.25) -> None:
        """Widen the soft range past ``v`` (to a round number, within the hard bounds)."""
        if v > self._hi and self._soft_hi:
            span = nice_ceil(max(v - min(self._lo, 0.0), 1e-9) * margin)
            self._hi = min(self._hard_hi, min(self._lo, 0.0) + span)
            self._soft_hi = self._hard_hi > self._hi
        if v < self._lo and self._soft_lo:
            span = nice_ceil(max(max(self._hi, 0.0) - v, 1e-9) * margin)
            self._lo = max(self._hard_lo, max(self._hi, 0.0) - span)
            self._soft_lo = self._hard_lo < self._lo
        self._log = self._lo > 0 and self._hi / self._lo >= 1000

    def _slid(self, i: int) -> None:
        v = self._from_slider(i)
        with QSignalBlocker(self.spin):
            self.spin.setValue(v)
        self.commit(float(self.spin.value()))

    def refresh(self) -> None:
        v = self.value()
        if not isinstance(v, (int, float)):
            return
        with QSignalBlocker(self.spin):
            self.spin.setValue(float(v))
        if self.slider is not None and not self.slider.isSliderDown():
            if not self._lo <= v <= self._hi:
                self._grow(float(v))
            with QSignalBlocker(self.slider):
                self.slider.setValue(self._to_slider(float(v)))


class IntEditor(FieldEditor):
    def __init__(self, doc, path, info, parent=None):
        super().__init__(doc, path, info, parent)
        lo, hi = _bounds(info)
        self.spin = QSpinBox()
        self.spin.setRange(int(max(lo, -2**31 + 1)), int(min(hi, 2**31 - 1)))
        self.spin.setKeyboardTracking(False)
        self.spin.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        if info.get("unit"):
            self.spin.setSuffix(f" {info['unit']}")
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.spin)
        lay.addStretch(1)
        self.spin.valueChanged.connect(lambda v: self.commit(int(v)))
        self.refresh()

    def refresh(self) -> None:
        v = self.value()
        if isinstance(v, int):
            with QSignalBlocker(self.spin):
                self.spin.setValue(v)


class BoolEditor(FieldEditor):
    def __init__(self, doc, path, info, parent=None, text: str = ""):
        super().__init__(doc, path, info, parent)
        self.box = QCheckBox(text)
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.box)
        self.box.toggled.connect(lambda b: self.commit(bool(b)))
        self.refresh()

    def refresh(self) -> None:
        with QSignalBlocker(self.box):
            self.box.setChecked(bool(self.value()))


class ChoiceEditor(FieldEditor):
    def __init__(self, doc, path, info, parent=None):
        super().__init__(doc, path, info, parent)
        self.combo = QComboBox()
        self.combo.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        for c in info.get("choices") or ():
            self.combo.addItem(str(c).replace("_", " "), c)
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.combo, 1)
        self.combo.currentIndexChanged.connect(
            lambda i: self.commit(self.combo.itemData(i)) if i >= 0 else None)
        self.refresh()

    def refresh(self) -> None:
        with QSignalBlocker(self.combo):
            self.combo.setCurrentIndex(self.combo.findData(self.value()))


class StrEditor(FieldEditor):
    """A line of text; for a field that may be null, an empty line is null."""

    def __init__(self, doc, path, info, parent=None):
        super().__init__(doc, path, info, parent)
        self.optional = "null" in info["type"]
        self.edit = QLineEdit()
        if self.optional:
            self.edit.setPlaceholderText("none")
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.edit)
        self.edit.editingFinished.connect(self._edited)
        self.refresh()

    def _edited(self) -> None:
        text = self.edit.text()
        self.commit(None if self.optional and not text.strip() else text)
        self.edit.setModified(False)  # committed: Ctrl+Z now undoes the document

    def refresh(self) -> None:
        v = self.value()
        with QSignalBlocker(self.edit):
            self.edit.setText("" if v is None else str(v))


class FileEditor(FieldEditor):
    """A file path (``widget="file"``): the file's name, Browse and, when the field may
    be null, Clear. Relative paths stay as written (they resolve against the scene)."""

    def __init__(self, doc, path, info, parent=None):
        super().__init__(doc, path, info, parent)
        self.optional = "null" in info["type"]
        self.name = QLabel()
        self.name.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        browse = QToolButton()
        browse.setText("…")
        browse.setToolTip("Choose a file")
        browse.clicked.connect(self._browse)
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.name, 1)
        lay.addWidget(browse)
        self.clear = None
        if self.optional:
            self.clear = QToolButton()
            self.clear.setText("✕")
            self.clear.setToolTip("Back to the default (null)")
            self.clear.clicked.connect(lambda: self.commit(None))
            lay.addWidget(self.clear)
        self.refresh()

    def _browse(self) -> None:
        name, _ = QFileDialog.getOpenFileName(self, "Choose a file", "", IMAGE_FILTER)
        if name:
            self.commit(name)

    def _compact_parent(self) -> str | None:
        """The parent's path when it is a file reference written as a plain string (a
        ``{path, url, sha256}`` with only its path reads back as that path)."""
        parent, _, _name = self.path.rpartition(".")
        if not parent:
            return None
        try:
            return parent if isinstance(self.doc.get(parent), str) else None
        except SceneError:
            return None

    def value(self):
        compact = self._compact_parent()
        return self.doc.get(compact) if compact else super().value()

    def commit(self, value) -> None:
        compact = self._compact_parent()
        if compact and value is not None:
            self.doc.set(compact, value, self._drag_id)
        else:
            super().commit(value)

    def refresh(self) -> None:
        v = self.value()
        if v:
            self.name.setText(Path(str(v)).name)
            self.name.setToolTip(str(v))
        else:
            self.name.setText("<i>default</i>" if self.optional else "<i>none</i>")
            self.name.setToolTip(self.info.get("description", ""))
        if self.clear is not None:
            self.clear.setEnabled(bool(v))


class VectorEditor(FieldEditor):
    """N spin boxes in a row (or, with ``sliders``, one slider row per component)."""

    AXES = "XYZW"

    def __init__(self, doc, path, info, parent=None, n=3, sliders=None):
        super().__init__(doc, path, info, parent)
        self.n = n
        self.parts: list[Any] = []
        if sliders is not None:
            lay = QVBoxLayout(self)
            lay.setContentsMargins(0, 0, 0, 0)
            lay.setSpacing(2)
            for i in range(n):
                sub = {**info, "description": f"{info.get('description', '')} ({self.AXES[i]})"}
                default = info.get("default")
                if isinstance(default, (list, tuple)) and i < len(default):
                    sub["default"] = default[i]  # a component resets to its own default
                ed = FloatEditor(doc, f"{path}[{i}]", sub, self, soft_range=sliders)
                row = QHBoxLayout()
                axis = QLabel(self.AXES[i])
                axis.setFixedWidth(12)
                row.addWidget(axis)
                row.addWidget(ed, 1)
                lay.addLayout(row)
                self.parts.append(ed)
            return
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.setSpacing(3)
        for _ in range(n):
            s = make_spin(info)
            s.setMinimumWidth(44)
            s.setButtonSymbols(QDoubleSpinBox.ButtonSymbols.NoButtons)
            s.valueChanged.connect(self._edited)
            lay.addWidget(s, 1)
            self.parts.append(s)
        self.refresh()

    def _edited(self) -> None:
        self.commit([float(s.value()) for s in self.parts])

    def refresh(self) -> None:
        if self.parts and isinstance(self.parts[0], FieldEditor):
            for ed in self.parts:
                ed.refresh()
            return
        v = self.value()
        if not isinstance(v, (list, tuple)):
            return
        for s, x in zip(self.parts, v, strict=False):
            with QSignalBlocker(s):
                s.setValue(float(x))


class ColorEditor(FieldEditor):
    """A swatch (shown in sRGB, stored linear) that opens a colour dialog, plus RGB spins."""

    def __init__(self, doc, path, info, parent=None):
        super().__init__(doc, path, info, parent)
        self.button = QPushButton()
        self.button.setFixedSize(36, 20)
        self.button.clicked.connect(self._pick)
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.setSpacing(3)
        lay.addWidget(self.button)
        self.spins = []
        for _ in range(3):
            s = QDoubleSpinBox()
            s.setRange(0.0, 1000.0)
            s.setDecimals(3)
            s.setSingleStep(0.01)
            s.setKeyboardTracking(False)
            s.setMinimumWidth(44)
            s.setButtonSymbols(QDoubleSpinBox.ButtonSymbols.NoButtons)
            s.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
            s.valueChanged.connect(self._edited)
            lay.addWidget(s, 1)
            self.spins.append(s)
        self.refresh()

    def _edited(self) -> None:
        self.commit([float(s.value()) for s in self.spins])

    def _qcolor(self, rgb) -> QColor:
        return QColor.fromRgbF(*(linear_to_srgb(float(c)) for c in rgb))

    def _pick(self) -> None:
        v = self.value() or (1.0, 1.0, 1.0)
        c = QColorDialog.getColor(self._qcolor(v), self, "Colour (shown sRGB, stored linear)")
        if c.isValid():
            self.commit([round(srgb_to_linear(x), 5) for x in (c.redF(), c.greenF(), c.blueF())])

    def refresh(self) -> None:
        v = self.value()
        if not isinstance(v, (list, tuple)):
            return
        for s, x in zip(self.spins, v, strict=False):
            with QSignalBlocker(s):
                s.setValue(float(x))
        self.button.setStyleSheet(
            f"background-color: {self._qcolor(v).name()}; border: 1px solid #666;")


class ScaleEditor(FieldEditor):
    """A uniform scale (one spin) or, with "per axis" checked, three."""

    def __init__(self, doc, path, info, parent=None):
        super().__init__(doc, path, info, parent)
        sinfo = {**info, "gt": 0, "ge": None, "type": "float"}
        self.uniform = make_spin(sinfo)
        self.axes = [make_spin(sinfo) for _ in range(3)]
        self.per_axis = QCheckBox("per axis")
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.setSpacing(3)
        lay.addWidget(self.uniform, 1)
        for s in self.axes:
            lay.addWidget(s, 1)
            s.valueChanged.connect(lambda _v: self.commit([x.value() for x in self.axes]))
        lay.addWidget(self.per_axis)
        self.uniform.valueChanged.connect(lambda v: self.commit(float(v)))
        self.per_axis.toggled.connect(self._toggle)
        self.refresh()

    def _toggle(self, on: bool) -> None:
        v = self.value()
        if on and isinstance(v, (int, float)):
            self.commit([float(v)] * 3)
        elif not on and isinstance(v, (list, tuple)):
            self.commit(float(v[0]))

    def refresh(self) -> None:
        v = self.value()
        per = isinstance(v, (list, tuple))
        with QSignalBlocker(self.per_axis):
            self.per_axis.setChecked(per)
        self.uniform.setVisible(not per)
        for i, s in enumerate(self.axes):
            s.setVisible(per)
            with QSignalBlocker(s):
                s.setValue(float(v[i]) if per else float(v or 1.0))
        with QSignalBlocker(self.uniform):
            self.uniform.setValue(float(v[0]) if per else float(v or 1.0))


def _pil_image(path) -> QImage | None:
    from PIL import Image

    try:
        with Image.open(path) as im:
            im.thumbnail((256, 256))
            rgb = np.ascontiguousarray(np.asarray(im.convert("RGB")))
    except (OSError, ValueError):
        return None
    h, w, _ = rgb.shape
    return QImage(rgb.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()


def voronoi_thumbnail(params: dict, size: int = 48) -> QImage | None:
    """A small bake of a generated Voronoi normal map, as its PNG would look (any thread)."""
    from crystal_studio.errors import CrystalStudioError
    from crystal_studio.textures import VoronoiMap, bake_voronoi_map, encode_normal_map

    try:
        small = VoronoiMap(**{**params, "resolution": max(16, size)})
        rgb = np.ascontiguousarray(encode_normal_map(bake_voronoi_map(small)))
    except (CrystalStudioError, TypeError, ValueError):
        return None
    h, w, _ = rgb.shape
    img = QImage(rgb.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()
    return img.scaled(size, size)


def thumbnail(path: str | None, base_dir=None, size: int = 48) -> QImage | None:
    """A small image of an image file, None if it cannot be read (any thread: a QImage,
    not a QPixmap, so it can be made in the thumbnail worker)."""
    if not path:
        return None
    from crystal_studio.errors import CrystalStudioError
    from crystal_studio.resources import resolve_path

    try:
        p = resolve_path(path, base_dir, what="texture")
    except CrystalStudioError:
        return None
    img = QImage(str(p))
    if img.isNull():  # formats Qt lacks a plugin for (TGA variants …): through Pillow
        img = _pil_image(p)
    if img is None or img.isNull():
        return None
    return img.scaled(size, size, Qt.AspectRatioMode.KeepAspectRatio,
                      Qt.TransformationMode.SmoothTransformation)


#: One thread makes every map slot's thumbnail (a 4k texture decodes in ~0.3 s, a Voronoi
#: bake may compile its kernel first): never the GUI thread.
_THUMBNAILS: ThreadPoolExecutor | None = None


def _thumbnail_pool() -> ThreadPoolExecutor:
    global _THUMBNAILS
    if _THUMBNAILS is None:
        _THUMBNAILS = ThreadPoolExecutor(max_workers=1, thread_name_prefix="map-thumbnails")
    return _THUMBNAILS


class _ThumbnailRelay(QObject):
    """Carries a finished thumbnail to its slot on the GUI thread (a queued signal)."""

    ready = Signal(object, object)  # (key, QImage or None)


def _make_thumbnail(relay: _ThumbnailRelay, key, make) -> None:
    try:
        image = make()
    except Exception:  # a bug: the slot shows "?" rather than nothing
        image = None
    with contextlib.suppress(RuntimeError):  # the slot went away meanwhile
        relay.ready.emit(key, image)


class TextureSlotEditor(FieldEditor):
    """A texture map slot: thumbnail, path, Browse / Clear, and the map's UV fields."""

    browsed = Signal(str)

    def __init__(self, doc, path, info, parent=None):
        super().__init__(doc, path, info, parent)
        self.thumb = QLabel()
        self._thumb_key = None  # what the thumbnail shows (or is being made of)
        self._relay = _ThumbnailRelay(self)
        self._relay.ready.connect(self._thumbnail_ready)
        self.thumb.setFixedSize(48, 48)
        self.thumb.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.thumb.setStyleSheet("border: 1px solid #555; background: #222; color: #888;")
        self.name = QLabel("none")
        self.name.setWordWrap(True)
        # a long path must not widen the dock: the file name here, the path in the tooltip
        self.name.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.name.setMinimumWidth(self.name.fontMetrics().horizontalAdvance("none") + 6)
        browse = QToolButton()
        browse.setText("…")
        browse.setToolTip("Choose an image")
        browse.clicked.connect(self._browse)
        clear = QToolButton()
        clear.setText("✕")
        clear.setToolTip("Remove the map")
        clear.clicked.connect(lambda: self.commit(None))
        top = QHBoxLayout()
        top.setContentsMargins(0, 0, 0, 0)
        top.addWidget(self.thumb)
        top.addWidget(self.name, 1)
        top.addWidget(browse)
        top.addWidget(clear)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addLayout(top)
        model = info.get("model")
        self.sub = QWidget()
        self.sub_editors: list[FieldEditor] = []
        if model is not None:
            form = QFormLayout(self.sub)
            form.setContentsMargins(54, 0, 0, 0)
            for fi in field_info(model):
                if fi["name"] == "path":
                    continue
                ed = make_editor(doc, f"{path}.{fi['name']}", fi)
                if ed is not None:
                    form.addRow(label_text(fi["name"]), ed)
                    self.sub_editors.append(ed)
        lay.addWidget(self.sub)
        self.refresh()

    def _browse(self) -> None:
        name, _ = QFileDialog.getOpenFileName(self, "Choose an image", "", IMAGE_FILTER)
        if name:
            self.set_file(name)

    def set_file(self, name: str) -> None:
        v = self.value()
        if isinstance(v, dict):
            self.commit({**v, "path": name})
        else:
            self.commit(name)

    def refresh(self) -> None:
        v = self.value()
        has = isinstance(v, dict)
        self.sub.setVisible(has)
        if has:
            for ed in self.sub_editors:
                ed.refresh()
            if v.get("path") is None:  # a generated Voronoi facet map
                self.name.setText("Voronoi (generated)")
                params = v.get("voronoi") or {}
                self.name.setToolTip(", ".join(f"{k} {x}" for k, x in params.items()))
                key = ("voronoi", json.dumps(params, sort_keys=True))
                make = functools.partial(voronoi_thumbnail, params)
            else:
                self.name.setText(Path(v["path"]).name)
                self.name.setToolTip(v["path"])
                base = self.doc.scene.base_dir
                key = ("file", v["path"], str(base))
                make = functools.partial(thumbnail, v["path"], base)
            self._request_thumbnail(key, make)
        else:
            self._thumb_key = None
            self.name.setText("<i>none</i>")
            self.thumb.clear()
            self.thumb.setText("—")

    def _request_thumbnail(self, key, make) -> None:
        """Make the thumbnail in the thumbnail thread unless this one is shown already."""
        if key == self._thumb_key:
            return
        self._thumb_key = key
        self.thumb.clear()
        self.thumb.setText("…")
        _thumbnail_pool().submit(_make_thumbnail, self._relay, key, make)

    def _thumbnail_ready(self, key, image) -> None:
        if key != self._thumb_key:
            return  # made for a map the slot no longer shows
        if image is None:
            self.thumb.setText("?")
        else:
            self.thumb.setPixmap(QPixmap.fromImage(image))

    def on_changed(self, paths) -> None:
        super().on_changed(paths)


class OptionalModelEditor(FieldEditor):
    """A sub-model that may be null: "none" with a Set button, or its form and a remove
    button. Set asks for a file when the model needs one (a background image), else
    takes the model's defaults."""

    def __init__(self, doc, path, info, parent=None):
        super().__init__(doc, path, info, parent)
        self.model = info["model"]
        self.file_field = next((fi["name"] for fi in field_info(self.model)
                                if fi.get("widget") == "file"), None)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        row = QHBoxLayout()
        self.state = QLabel()
        self.set_button = QToolButton()
        self.set_button.setText("Set…" if self.file_field else "Add")
        self.set_button.clicked.connect(self._set)
        self.remove = QToolButton()
        self.remove.setText("✕")
        self.remove.setToolTip("Remove (null)")
        self.remove.clicked.connect(lambda: self.commit(None))
        row.addWidget(self.state, 1)
        row.addWidget(self.set_button)
        row.addWidget(self.remove)
        lay.addLayout(row)
        self.form = Form(doc, self.model, path)
        lay.addWidget(self.form)
        self.refresh()

    def _set(self) -> None:
        if self.file_field:
            name, _ = QFileDialog.getOpenFileName(self, "Choose a file", "", IMAGE_FILTER)
            if name:
                self.commit({self.file_field: name})
        else:
            self.commit(self.model().model_dump(mode="json"))

    def refresh(self) -> None:
        v = self.value()
        has = v is not None
        self.state.setText("" if has else "<i>none</i>")
        self.set_button.setVisible(not has)
        self.remove.setVisible(has)
        self.form.setVisible(has)
        if has:
            for ed in self.form.all_editors():
                ed.refresh()


def make_editor(doc: QtDocument, path: str, info: dict, **kw) -> FieldEditor | None:
    """The editor for one field, chosen by its type and widget hint (None: not editable here)."""
    t, w = info["type"], info.get("widget")
    if w == "color":
        return ColorEditor(doc, path, info)
    if w == "scale":
        return ScaleEditor(doc, path, info)
    if info.get("model") is not None and "TextureMap" in t:
        return TextureSlotEditor(doc, path, info)
    if w == "file" and t in ("str", "str | null"):
        return FileEditor(doc, path, info)
    if t == "choice":
        if len(info.get("choices") or ()) <= 1:
            return None  # a fixed tag such as a light's kind
        return ChoiceEditor(doc, path, info)
    if t == "bool":
        return BoolEditor(doc, path, info)
    if t == "float":
        return FloatEditor(doc, path, info, **kw)
    if t == "int":
        return IntEditor(doc, path, info)
    if t in ("str", "str | null"):
        return StrEditor(doc, path, info)
    if t in ("vector2", "vector3"):
        return VectorEditor(doc, path, info, n=int(t[-1]), **kw)
    return None


class Form(QWidget):
    """Every field of a model class under a path prefix, as a form with nested groups."""

    def __init__(self, doc: QtDocument, model_cls, prefix: str, *, skip=(), overrides=None,
                 parent=None):
        super().__init__(parent)
        self.doc = doc
        self.editors: list[FieldEditor] = []
        self.groups: list[Form] = []
        overrides = overrides or {}
        lay = QFormLayout(self)
        lay.setContentsMargins(4, 4, 4, 4)
        lay.setFieldGrowthPolicy(QFormLayout.FieldGrowthPolicy.AllNonFixedFieldsGrow)
        # In a narrow dock a long label puts its field on the next line, not off the edge.
        lay.setRowWrapPolicy(QFormLayout.RowWrapPolicy.WrapLongRows)
        for fi in field_info(model_cls):
            name = fi["name"]
            if name in skip:
                continue
            path = f"{prefix}.{name}" if prefix else name
            if fi.get("model") is not None and "TextureMap" not in fi["type"] and not fi[
                "type"
            ].startswith("list"):
                if " | " in fi["type"]:  # an optional sub-model (e.g. background image)
                    ed = OptionalModelEditor(doc, path, fi)
                    self.editors.append(ed)
                    lbl = QLabel(label_text(name))
                    lbl.setToolTip(ed.toolTip())
                    lbl.setBuddy(ed)  # right-click the label: the field's menu
                    lay.addRow(lbl, ed)
                    continue
                box = QGroupBox(label_text(name))
                box.setToolTip(fi.get("description", ""))
                inner = QVBoxLayout(box)
                inner.setContentsMargins(2, 6, 2, 2)
                sub = Form(doc, fi["model"], path, parent=box)
                inner.addWidget(sub)
                self.groups.append(sub)
                lay.addRow(box)
                continue
            ed = make_editor(doc, path, fi, **overrides.get(name, {}))
            if ed is None:
                continue
            self.editors.append(ed)
            lbl = QLabel(label_text(name))
            lbl.setToolTip(ed.toolTip())
            lbl.setBuddy(ed)  # right-click the label: the field's menu
            lay.addRow(lbl, ed)
        self.retired = False
        doc.changed.connect(self.on_changed)

    def all_editors(self) -> list[FieldEditor]:
        out = list(self.editors)
        for g in self.groups:
            out.extend(g.all_editors())
        return out

    def on_changed(self, paths) -> None:
        if self.retired:
            return
        for ed in self.editors:
            ed.on_changed(paths)


def swatch_icon(rgb, size: int = 14) -> QIcon:
    pm = QPixmap(size, size)
    pm.fill(QColor.fromRgbF(*(linear_to_srgb(float(c)) for c in rgb)))
    return QIcon(pm)
