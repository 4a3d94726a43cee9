"""Lights & Environment dock: the lights (add, remove, place) and the scene's environment.

A directional light is placed, not typed: :class:`LightDirectionEditor` shows where its
light comes from on a hemisphere seen from above (drag the handle) and as azimuth /
elevation sliders; each drag is one undo step, and the light's ``direction`` keeps its
length. The Environment section picks the equirectangular image crystals reflect
(or the bundled studio), with its rotation and intensity, over a thumbnail that
turns with the rotation and marks where the directional lights come from.
"""

from __future__ import annotations

import math
import threading
from pathlib import Path

import numpy as np
from PySide6.QtCore import QObject, QPointF, QRectF, QSignalBlocker, QSize, Qt, Signal
from PySide6.QtGui import QColor, QImage, QPainter, QPen, QPixmap
from PySide6.QtWidgets import (
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QMenu,
    QSizePolicy,
    QSlider,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from crystal_studio import viewport as V
from crystal_studio.errors import CrystalStudioError
from crystal_studio.scene import AmbientLight, DirectionalLight, PointLight
from crystal_studio.scene.model import Environment

from ..document import new_drag_id
from ..fields import Form, linear_to_srgb, swatch_icon
from .base import SceneDock

LIGHT_CLASSES = {"directional": DirectionalLight, "point": PointLight, "ambient": AmbientLight}
ENVIRONMENT_FILTER = ("Environment images (*.pfm *.png *.jpg *.jpeg *.tga *.tif *.tiff *.bmp);;"
                      "HDR (*.pfm);;All files (*)")


def _srgb_qcolor(rgb) -> QColor:
    return QColor.fromRgbF(*(linear_to_srgb(float(c)) for c in rgb))


class HemisphereDial(QWidget):
    """Where a light comes from, seen from above: the centre is straight up, the rim the
    horizon, the bottom the front (+Z, the default camera's side), the right +X. Drag
    the handle (or click) to move it; below the horizon the handle is hollow.

    Signals
    -------
    dragStarted()  dragged(float, float)  (azimuth°, elevation°)  dragFinished()
    """

    dragStarted = Signal()
    dragged = Signal(float, float)
    dragFinished = Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setObjectName("hemisphereDial")
        self.azimuth, self.elevation = 0.0, 45.0
        self.colour = QColor("#ffffff")
        self._dragging = False
        self.setMinimumSize(120, 120)
        self.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Fixed)
        self.setToolTip("Drag to place the light: the centre is straight above, the rim "
                        "the horizon, the bottom the front (+Z)")
        self.setCursor(Qt.CursorShape.PointingHandCursor)

    def sizeHint(self) -> QSize:  # noqa: N802
        return QSize(150, 150)

    def set_angles(self, azimuth: float, elevation: float) -> None:
        self.azimuth, self.elevation = float(azimuth), float(elevation)
        self.update()

    def _geometry(self) -> tuple[QPointF, float]:
        side = min(self.width(), self.height())
        return QPointF(self.width() / 2, self.height() / 2), side / 2 - 14

    def point_of(self, azimuth: float, elevation: float) -> QPointF:
        """Where the handle of (azimuth°, elevation°) sits in the widget."""
        c, r = self._geometry()
        rho = r * math.cos(math.radians(elevation))
        a = math.radians(azimuth)
        return QPointF(c.x() + rho * math.sin(a), c.y() + rho * math.cos(a))

    def angles_at(self, pos: QPointF) -> tuple[float, float]:
        """(azimuth°, elevation° ≥ 0) of a widget point (outside the rim: the horizon)."""
        c, r = self._geometry()
        dx, dy = (pos.x() - c.x()) / r, (pos.y() - c.y()) / r
        rho = min(1.0, math.hypot(dx, dy))
        az = math.degrees(math.atan2(dx, dy)) if rho > 1e-9 else self.azimuth
        return az, math.degrees(math.acos(rho))

    def paintEvent(self, _ev) -> None:  # noqa: N802
        p = QPainter(self)
        p.setRenderHint(QPainter.RenderHint.Antialiasing)
        c, r = self._geometry()
        p.setPen(QPen(QColor("#6b7080"), 1))
        p.setBrush(QColor("#24262b"))
        p.drawEllipse(c, r, r)
        p.setBrush(Qt.BrushStyle.NoBrush)
        p.setPen(QPen(QColor("#3c4049"), 1, Qt.PenStyle.DashLine))
        for el in (30, 60):
            rr = r * math.cos(math.radians(el))
            p.drawEllipse(c, rr, rr)
        p.drawLine(QPointF(c.x() - r, c.y()), QPointF(c.x() + r, c.y()))
        p.drawLine(QPointF(c.x(), c.y() - r), QPointF(c.x(), c.y() + r))
        p.setPen(QColor("#9aa0ad"))
        f = p.font()
        f.setPointSizeF(max(6.5, f.pointSizeF() * 0.8))
        p.setFont(f)
        for text, x, y in (("front", c.x(), c.y() + r + 9), ("back", c.x(), c.y() - r - 7),
                           ("+X", c.x() + r + 7, c.y()), ("−X", c.x() - r - 8, c.y())):
            p.drawText(QRectF(x - 20, y - 8, 40, 16), Qt.AlignmentFlag.AlignCenter, text)
        h = self.point_of(self.azimuth, self.elevation)
        p.setPen(QPen(QColor("#ffd60a"), 1.5))
        p.drawLine(c, h)
        p.setPen(QPen(QColor("#101114"), 1.5))
        p.setBrush(self.colour if self.elevation >= 0 else Qt.BrushStyle.NoBrush)
        if self.elevation < 0:
            p.setPen(QPen(self.colour, 2))
        p.drawEllipse(h, 7, 7)
        p.end()

    def mousePressEvent(self, ev) -> None:  # noqa: N802
        if ev.button() == Qt.MouseButton.LeftButton:
            self._dragging = True
            self.dragStarted.emit()
            self._drag_to(ev.position())

    def mouseMoveEvent(self, ev) -> None:  # noqa: N802
        if self._dragging:
            self._drag_to(ev.position())

    def mouseReleaseEvent(self, ev) -> None:  # noqa: N802
        if self._dragging and ev.button() == Qt.MouseButton.LeftButton:
            self._drag_to(ev.position())
            self._dragging = False
            self.dragFinished.emit()

    def _drag_to(self, pos: QPointF) -> None:
        az, el = self.angles_at(pos)
        self.set_angles(az, el)
        self.dragged.emit(az, el)


class AngleRow(QWidget):
    """A slider and a spin box for one angle; ``changed(value, dragging)``."""

    changed = Signal(float, bool)
    pressed = Signal()
    released = Signal()

    def __init__(self, lo: float, hi: float, tip: str, parent=None):
        super().__init__(parent)
        self.slider = QSlider(Qt.Orientation.Horizontal)
        self.slider.setRange(int(lo * 10), int(hi * 10))
        self.slider.setToolTip(tip)
        self.spin = QDoubleSpinBox()
        self.spin.setRange(lo, hi)
        self.spin.setDecimals(1)
        self.spin.setSingleStep(1.0)
        self.spin.setSuffix(" °")
        self.spin.setToolTip(tip)
        self.spin.setKeyboardTracking(False)
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.slider, 1)
        lay.addWidget(self.spin)
        self.slider.valueChanged.connect(self._slid)
        self.slider.sliderPressed.connect(self.pressed)
        self.slider.sliderReleased.connect(self.released)
        self.spin.valueChanged.connect(self._typed)

    def _slid(self, i: int) -> None:
        with QSignalBlocker(self.spin):
            self.spin.setValue(i / 10.0)
        self.changed.emit(i / 10.0, self.slider.isSliderDown())

    def _typed(self, v: float) -> None:
        with QSignalBlocker(self.slider):
            self.slider.setValue(round(v * 10))
        self.changed.emit(float(v), False)

    def value(self) -> float:
        return float(self.spin.value())

    def set_value(self, v: float) -> None:
        with QSignalBlocker(self.slider), QSignalBlocker(self.spin):
            self.slider.setValue(round(v * 10))
            self.spin.setValue(v)


class LightDirectionEditor(QWidget):
    """Place a directional light: the hemisphere dial plus azimuth / elevation rows,
    writing ``lights[k].direction`` (its length kept) through the document; one drag of
    the dial or a slider is one undo step."""

    def __init__(self, doc, index: int, parent=None):
        super().__init__(parent)
        self.setObjectName("lightDirection")
        self.doc, self.index = doc, index
        self.path = f"lights[{index}].direction"
        self._drag_id = 0
        self.dial = HemisphereDial()
        self.azimuth = AngleRow(-180.0, 180.0, "Where the light comes from, around the up "
                                "axis: 0° the front (+Z), 90° the right (+X)")
        self.elevation = AngleRow(-90.0, 90.0, "How high the light comes from: 90° straight "
                                  "above, 0° the horizon, below 0 from underneath")
        self.azimuth.setObjectName("lightAzimuth")
        self.elevation.setObjectName("lightElevation")
        form = QFormLayout()
        form.setContentsMargins(0, 0, 0, 0)
        form.addRow("Azimuth", self.azimuth)
        form.addRow("Elevation", self.elevation)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.dial, 0, Qt.AlignmentFlag.AlignHCenter)
        lay.addLayout(form)
        self.dial.dragStarted.connect(self._begin_drag)
        self.dial.dragged.connect(self._set_angles)
        self.dial.dragFinished.connect(self._end_drag)
        for row in (self.azimuth, self.elevation):
            row.pressed.connect(self._begin_drag)
            row.released.connect(self._end_drag)
            row.changed.connect(self._row_changed)
        doc.changed.connect(self._on_changed)
        self.refresh()

    def _light(self):
        lights = self.doc.scene.lights
        return lights[self.index] if 0 <= self.index < len(lights) else None

    def angles(self) -> tuple[float, float]:
        light = self._light()
        return V.angles_from_direction(light.direction) if light is not None else (0.0, 0.0)

    def refresh(self) -> None:
        light = self._light()
        if light is None or light.kind != "directional":
            return
        az, el = V.angles_from_direction(light.direction)
        if abs(el) > 89.95:  # straight above or below: keep the azimuth shown
            az = self.azimuth.value()
        self.dial.colour = _srgb_qcolor(light.color)
        self.dial.set_angles(az, el)
        self.azimuth.set_value(az)
        self.elevation.set_value(el)

    def _on_changed(self, paths) -> None:
        if paths is None or any(p.startswith(f"lights[{self.index}]") or p == "lights"
                                for p in paths):
            try:
                self.refresh()
            except RuntimeError:  # deleted with a rebuilt dock
                pass

    def _begin_drag(self) -> None:
        self._drag_id = new_drag_id()

    def _end_drag(self) -> None:
        self._drag_id = 0

    def _row_changed(self, _v: float, dragging: bool) -> None:
        self._set_angles(self.azimuth.value(), self.elevation.value(), drag=dragging)

    def _set_angles(self, azimuth: float, elevation: float, drag: bool = True) -> None:
        light = self._light()
        if light is None:
            return
        length = float(np.linalg.norm(light.direction)) or 1.0
        d = V.direction_from_angles(azimuth, elevation, length)
        value = [round(float(c), 6) + 0.0 for c in d]
        self.doc.set(self.path, value, self._drag_id if drag else 0)


#: Environment thumbnails by (image, folder, file stamp): a rebuilt dock shows its at once.
_THUMBNAILS: dict = {}


def _thumbnail_key(image_text: str, base_dir) -> tuple:
    from crystal_studio.resources import local_candidates

    stamp = None
    if image_text:
        for c in local_candidates(image_text, base_dir):
            try:
                st = c.stat()
            except OSError:
                continue
            stamp = (str(c), st.st_mtime_ns, st.st_size)
            break
    return (image_text, str(base_dir), stamp)


class _ThumbnailSignal(QObject):
    ready = Signal(int, object, str)  # (request, image or None, error)


class EnvironmentEditor(QGroupBox):
    """The scene's environment: image (or the bundled studio), rotation, intensity, and a
    thumbnail that turns with the rotation (its centre is what lies behind the object
    seen from the front, -Z) with the directional lights marked where they come from."""

    THUMB_W = 256

    def __init__(self, doc, parent=None):
        super().__init__("Environment", parent)
        self.setObjectName("environmentSection")
        self.setToolTip("What crystal materials reflect: an equirectangular (latitude-"
                        "longitude) image; none = the bundled studio. Rotation turns it "
                        "about +Y.")
        self.doc = doc
        self._thumb: np.ndarray | None = None
        self._thumb_key = None
        self._request = 0
        self._signal = _ThumbnailSignal(self)
        self._signal.ready.connect(self._thumbnail_ready)
        self._pending_key = None

        self.name = QLabel()
        self.name.setObjectName("environmentName")
        self.name.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.browse = QToolButton()
        self.browse.setObjectName("environmentBrowse")
        self.browse.setText("…")
        self.browse.setToolTip("Choose an environment image (PFM for HDR, or PNG, JPEG, …)")
        self.browse.clicked.connect(self._browse)
        self.clear = QToolButton()
        self.clear.setObjectName("environmentClear")
        self.clear.setText("✕")
        self.clear.setToolTip("Back to the bundled studio environment")
        self.clear.clicked.connect(lambda: self.set_image(None))
        row = QHBoxLayout()
        row.addWidget(QLabel("Image"))
        row.addWidget(self.name, 1)
        row.addWidget(self.browse)
        row.addWidget(self.clear)
        self.thumbnail = QLabel()
        self.thumbnail.setObjectName("environmentThumbnail")
        self.thumbnail.setMinimumHeight(60)
        self.thumbnail.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.thumbnail.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Fixed)
        self.form = Form(doc, Environment, "environment", skip=("image",))
        lay = QVBoxLayout(self)
        lay.setContentsMargins(6, 4, 6, 4)
        lay.addLayout(row)
        lay.addWidget(self.thumbnail)
        lay.addWidget(self.form)
        doc.changed.connect(self._on_changed)
        self.refresh()

    # --- the image -----------------------------------------------------------------------

    def _browse(self) -> None:
        start = str(self.doc.scene.base_dir or "")
        name, _ = QFileDialog.getOpenFileName(self, "Environment image", start,
                                              ENVIRONMENT_FILTER)
        if name:
            self.set_image(name)

    def set_image(self, path: str | None) -> bool:
        """Use ``path`` (None: the bundled studio) as the environment image (undoable)."""
        return self.doc.set("environment.image", None if path is None else str(path))

    def image_text(self) -> str:
        img = self.doc.scene.environment.image
        return "" if img is None else str(img.path or img.url or "")

    def refresh(self) -> None:
        text = self.image_text()
        if text:
            self.name.setText(Path(text).name)
            self.name.setToolTip(text)
        else:
            self.name.setText("<i>studio (bundled)</i>")
            self.name.setToolTip("The bundled studio environment")
        self.clear.setEnabled(bool(text))
        key = (text, str(self.doc.scene.base_dir))
        if key != self._thumb_key:
            self._thumb_key = key
            self._load_thumbnail()
        self._show_thumbnail()

    def _on_changed(self, paths) -> None:
        if paths is None or any(p.startswith(("environment", "lights")) for p in paths):
            try:
                self.refresh()
            except RuntimeError:  # deleted with a rebuilt dock
                pass

    # --- the thumbnail (decoded in a daemon thread: images can be large) -------------------

    def _load_thumbnail(self) -> None:
        self._request += 1
        key = _thumbnail_key(self.image_text(), self.doc.scene.base_dir)
        if key in _THUMBNAILS:
            self._shown, self._thumb = self._request, _THUMBNAILS[key]
            return
        self._pending_key = key
        request, image = self._request, self.doc.scene.environment.image
        base, signal = self.doc.scene.base_dir, self._signal

        def work():
            try:
                arr, err = V.environment_thumbnail(image, base, self.THUMB_W), ""
            except CrystalStudioError as exc:
                arr, err = None, str(exc)
            except Exception as exc:  # a bug: say so instead of a silent blank
                arr, err = None, f"internal error: {type(exc).__name__}: {exc}"
            try:
                signal.ready.emit(request, arr, err)
            except RuntimeError:  # the dock went away meanwhile
                pass

        threading.Thread(target=work, name="environment-thumbnail", daemon=True).start()

    @property
    def thumbnail_busy(self) -> bool:
        return self._thumb_key is not None and self._request != getattr(self, "_shown", -1)

    def _thumbnail_ready(self, request: int, arr, error: str) -> None:
        if request != self._request:
            return
        self._shown = request
        self._thumb = arr
        if arr is not None and self._pending_key is not None:
            if len(_THUMBNAILS) > 8:
                _THUMBNAILS.clear()
            _THUMBNAILS[self._pending_key] = arr
        if arr is None:
            self.thumbnail.setPixmap(QPixmap())
            self.thumbnail.setText(f"<span style='color:#ff6b6b'>{error}</span>")
            self.thumbnail.setWordWrap(True)
            return
        self._show_thumbnail()

    def _show_thumbnail(self) -> None:
        arr = self._thumb
        if arr is None:
            return
        env = self.doc.scene.environment
        h, w = arr.shape[:2]
        # Column j shows world azimuth 360° (j / w - 1/2) from -Z toward +X.
        shown = np.ascontiguousarray(np.roll(arr, round(w * env.rotation_deg / 360.0), axis=1))
        img = QImage(shown.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()
        pm = QPixmap.fromImage(img)
        p = QPainter(pm)
        p.setRenderHint(QPainter.RenderHint.Antialiasing)
        p.setPen(QPen(QColor(255, 255, 255, 90), 1, Qt.PenStyle.DashLine))
        p.drawLine(QPointF(w / 2, 0), QPointF(w / 2, h))
        for k, light in enumerate(self.doc.scene.lights):
            if light.kind != "directional":
                continue
            d = np.asarray(light.direction, np.float64)
            n = np.linalg.norm(d)
            if not n > 0:
                continue
            f = -d / n
            x = w * (0.5 + V.environment_azimuth(f) / 360.0)
            y = h * (0.5 - math.degrees(math.asin(max(-1.0, min(1.0, f[1])))) / 180.0)
            p.setPen(QPen(QColor("#101114"), 1.5))
            p.setBrush(_srgb_qcolor(light.color))
            p.drawEllipse(QPointF(x, y), 4.5, 4.5)
            p.setPen(QColor("#ffd60a"))
            p.drawText(QPointF(x + 6, y - 4), str(k))
        p.end()
        self.thumbnail.setWordWrap(False)
        self.thumbnail.setText("")
        width = max(120, self.thumbnail.width() or w)
        self.thumbnail.setPixmap(pm.scaledToWidth(min(width, 2 * w),
                                                  Qt.TransformationMode.SmoothTransformation))
        self.thumbnail.setToolTip(
            "The environment as the render turns it: the centre is behind the object seen "
            "from the front (−Z), the quarters +X and −X; dots: where each directional "
            "light comes from")


class LightsDock(SceneDock):
    """The lights (list, add, remove; the selected light's placement and fields) and the
    scene's environment."""

    def __init__(self, doc, parent=None):
        super().__init__("Lights && Environment", "dockLights", doc, parent)
        self.current = 0
        self.list: QListWidget | None = None
        self.direction: LightDirectionEditor | None = None
        self.environment: EnvironmentEditor | None = None
        doc.changed.connect(self._relabel)
        self.rebuild()

    def structure(self):
        return (tuple(light.kind for light in self.doc.scene.lights), self.current)

    def _label(self, k: int, light) -> str:
        extra = ""
        if light.kind == "directional":
            az, el = V.angles_from_direction(light.direction)
            extra = f" from az {az:.0f}° el {el:.0f}°"
        elif light.kind == "point":
            extra = " @ (" + ", ".join(f"{v:.2g}" for v in light.position) + ")"
        return f"{k}: {light.kind}{extra}  ×{light.intensity:g}"

    def build(self, layout) -> None:
        lights = self.doc.scene.lights
        self.current = min(self.current, max(len(lights) - 1, 0))
        self.list = QListWidget()
        self.list.setObjectName("lightsList")
        for k, light in enumerate(lights):
            self.list.addItem(self._label(k, light))
            self.list.item(k).setIcon(swatch_icon(light.color))
        if lights:
            self.list.setCurrentRow(self.current)
        # As tall as its rows (up to 5): a compact screen has no height to spare.
        row_h = self.list.sizeHintForRow(0) if lights else 18
        bar = self.list.horizontalScrollBar().sizeHint().height()
        self.list.setMaximumHeight(min(5, max(len(lights), 1)) * row_h
                                   + 2 * self.list.frameWidth() + bar + 2)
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

        self.direction = None
        if lights:
            light = lights[self.current]
            box = QGroupBox(f"Light {self.current}: {light.kind}")
            inner = QVBoxLayout(box)
            if light.kind == "directional":
                self.direction = LightDirectionEditor(self.doc, self.current)
                inner.addWidget(self.direction)
            inner.addWidget(Form(self.doc, LIGHT_CLASSES[light.kind], f"lights[{self.current}]"))
            layout.addWidget(box)
        self.environment = EnvironmentEditor(self.doc)
        layout.addWidget(self.environment)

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
