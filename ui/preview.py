"""The 3D preview: a pyvistaqt QtInteractor you can work in.

What it draws: each object's mesh shaded with its materials (the colour texture on
its UVs, the base colour per material of a multi-material file, the material's
diffuse and specular), or as a wireframe; tangent (red), bitangent (green) and
normal (blue) glyphs of the object's own tangent mode, with a length and a density
limit; UV seams (yellow) and left-handed triangles (tangent sign -1, mirrored UVs;
magenta); light directions as arrows; the render camera's frustum.

Navigation, as in a DCC viewport (:class:`Navigation`): left-drag orbits turntable
style about the world's up axis (the horizon stays level; on a directional light's
arrow it turns the light), middle-drag (or
Shift+left) pans, right-drag (or Ctrl+left) dollies, the wheel zooms toward the
point under the cursor; ``F`` frames the selected object, ``Home`` (and "Reset
view") looks from the render camera's direction at everything. With "sync camera"
on, moving this view moves the render camera (one undo step per orbit) and editing
the render camera moves this view.

Threads: the arrays drawn (mesh load, world transform, textures, tangent frames,
glyph segments, seams, flips: :mod:`crystal_studio.viewport`) are computed by a
:class:`~ui.worker.LatestWorker`; the GUI thread only makes and updates VTK actors.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pyvista as pv
from PySide6.QtCore import QEvent, QObject, Qt, QTimer, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QMenu,
    QSpinBox,
    QToolButton,
    QVBoxLayout,
    QWidget,
    QWidgetAction,
)
from pyvistaqt import QtInteractor
from vtkmodules.vtkRenderingCore import vtkPolyDataMapper

from crystal_studio import viewport as V
from crystal_studio.glyphs import segments

from .document import QtDocument, new_drag_id
from .flow import FlowLayout
from .worker import LIVE_THREADS, LatestWorker

#: Paths whose change alters what the preview draws.
GEOMETRY_KEYS = ("objects", "lights", "camera", "image")
#: The material fields the preview shows (the others are the renderer's alone).
SHOWN_MATERIAL_FIELDS = ("base_color", "texture", "diffuse", "specular", "shininess")


def _affects_preview(path: str) -> bool:
    """Whether an edit at ``path`` can change what the preview draws (of a material,
    only its colour, colour texture, diffuse and specular show)."""
    if path.split(".")[0].split("[")[0] not in GEOMETRY_KEYS:
        return False
    if ".material." in path:
        field = path.split(".material.", 1)[1]
        return field.startswith(SHOWN_MATERIAL_FIELDS) and not field.startswith(
            "specular_map")
    return True


TANGENT, BITANGENT, NORMAL = "#ff3b30", "#34c759", "#3a8bff"
SEAM, FLIP = "#ffd60a", "#ff2dd4"


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float64)
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _polydata(points: np.ndarray, cells: np.ndarray, *, lines: bool = False) -> pv.PolyData:
    """Points and (K, 3) triangles or (K, 2) segments as PolyData, wrapping the arrays
    (the worker laid them out: nothing is converted on the GUI thread)."""
    poly = pv.PolyData()
    poly.points = points
    ca = pv.CellArray.from_regular_cells(cells)
    if lines:
        poly.SetLines(ca)
    else:
        poly.SetPolys(ca)
    return poly


_ARROW: list = []


def _unit_arrow() -> pv.PolyData:
    """An arrow from the origin along +X, one unit long (made once; each light's actor
    places it with a matrix)."""
    if not _ARROW:
        _ARROW.append(pv.Arrow(start=(0, 0, 0), direction=(1, 0, 0), scale=1.0,
                               tip_length=0.3, tip_radius=0.08, shaft_radius=0.025))
    return _ARROW[0]


def _arrow_matrix(start, direction, length: float) -> np.ndarray:
    """The 4 × 4 matrix taking the unit arrow to ``start`` → ``start + length·direction``."""
    x = _unit(direction)
    helper = np.array([0.0, 1.0, 0.0]) if abs(x[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = _unit(np.cross(helper, x))
    z = np.cross(x, y)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x * length, y * length, z * length
    m[:3, 3] = start
    return m


def _lines(pts_pairs) -> pv.PolyData:
    return _polydata(*pts_pairs, lines=True)


def _segments(starts: np.ndarray, ends: np.ndarray) -> pv.PolyData:
    return _lines(segments(starts, ends))


class Navigation(QObject):
    """DCC-style navigation of a QtInteractor (an event filter on its widget).

    Left-drag: turntable orbit about the focal point around +Y, the view up kept at +Y
    (on a directional light's arrow: turn the light, one undo step per drag);
    middle-drag or Shift+left: pan (the point under the cursor follows it);
    right-drag or Ctrl+left: dolly toward the focal point; wheel: zoom toward the point
    under the cursor. ``F`` frames the selection, ``Home`` resets the view. Every other
    key is kept from VTK (its defaults would quit, switch styles or fly).
    """

    ORBIT_DEG_PER_PX = 0.4
    DOLLY_PER_PX = 1.01
    WHEEL_FACTOR = 1.15  # per notch

    def __init__(self, preview: PreviewWidget):
        super().__init__(preview)
        self.preview = preview
        self.widget = preview.plotter.interactor
        self.mode: str | None = None
        self._last = None
        self._light: int | None = None
        self._light_drag = 0
        self._over_light = False
        self._button = Qt.MouseButton.NoButton
        self.widget.installEventFilter(self)

    # --- coordinates ---------------------------------------------------------------------

    @property
    def camera(self):
        return self.preview.plotter.camera

    @property
    def renderer(self):
        return self.preview.plotter.renderer

    def _display(self, x: float, y: float) -> tuple[float, float]:
        """Qt widget coordinates → VTK display coordinates (device pixels, y up)."""
        dpr = self.widget.devicePixelRatioF()
        return x * dpr, (self.widget.height() - y) * dpr

    def world_at(self, x: float, y: float) -> np.ndarray:
        """The world point under widget point (x, y), on the plane through the focal
        point facing the camera."""
        ren = self.renderer
        f = self.camera.focal_point
        ren.SetWorldPoint(f[0], f[1], f[2], 1.0)
        ren.WorldToDisplay()
        z = ren.GetDisplayPoint()[2]
        dx, dy = self._display(x, y)
        ren.SetDisplayPoint(dx, dy, z)
        ren.DisplayToWorld()
        w = ren.GetWorldPoint()
        return np.asarray(w[:3], np.float64) / (w[3] if w[3] else 1.0)

    def to_widget(self, point) -> tuple[float, float]:
        """Widget coordinates (logical pixels, y down) of a world point."""
        ren = self.renderer
        ren.SetWorldPoint(float(point[0]), float(point[1]), float(point[2]), 1.0)
        ren.WorldToDisplay()
        x, y, _z = ren.GetDisplayPoint()
        dpr = self.widget.devicePixelRatioF()
        return x / dpr, self.widget.height() - y / dpr

    def ray(self, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
        """(origin, unit direction) of the line of sight through widget point (x, y)."""
        ren = self.renderer
        dx, dy = self._display(x, y)
        ends = []
        for z in (0.0, 1.0):
            ren.SetDisplayPoint(dx, dy, z)
            ren.DisplayToWorld()
            w = ren.GetWorldPoint()
            ends.append(np.asarray(w[:3], np.float64) / (w[3] if w[3] else 1.0))
        return ends[0], _unit(ends[1] - ends[0])

    # --- light handles -------------------------------------------------------------------

    GRAB_PX = 9.0

    def light_at(self, x: float, y: float) -> int | None:
        """The directional light whose arrow passes within :data:`GRAB_PX` of (x, y)."""
        pv = self.preview
        if not pv.show_lights.isChecked():
            return None
        centre, radius = pv._scene_sphere()
        best = None
        q = np.array([x, y])
        for j, light in enumerate(pv.doc.scene.lights):
            if light.kind != "directional":
                continue
            start, d, length = V.light_arrow(light.direction, radius, centre)
            a = np.array(self.to_widget(start))
            b = np.array(self.to_widget(start + d * length))
            ab = b - a
            t = float(np.clip(np.dot(q - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0))
            dist = float(np.linalg.norm(a + t * ab - q))
            if dist <= self.GRAB_PX and (best is None or dist < best[0]):
                best = (dist, j)
        return None if best is None else best[1]

    def drag_light(self, j: int, x: float, y: float, drag_id: int) -> None:
        """Point light ``j`` so that it comes from the point of its arrow's sphere under
        (x, y) (the side its arrow is on); one undo step per ``drag_id``."""
        pv = self.preview
        lights = pv.doc.scene.lights
        if not 0 <= j < len(lights):
            return
        centre, radius = pv._scene_sphere()
        big = 1.45 * radius
        tail = V.light_arrow(lights[j].direction, radius, centre)[0]
        o, u = self.ray(x, y)
        oc = o - centre
        b = float(np.dot(u, oc))
        disc = b * b - (float(np.dot(oc, oc)) - big * big)
        if disc >= 0:
            hits = [o + (-b - math.sqrt(disc)) * u, o + (-b + math.sqrt(disc)) * u]
            p = min(hits, key=lambda h: float(np.linalg.norm(h - tail)))
        else:  # beside the sphere: its rim toward the cursor
            p = o - b * u
        f = _unit(p - centre)
        length = float(np.linalg.norm(lights[j].direction)) or 1.0
        value = [round(float(-c * length), 6) + 0.0 for c in f]
        pv.doc.set(f"lights[{j}].direction", value, drag_id)

    # --- moves (also called by tests and the toolbar) ------------------------------------

    def orbit(self, dx: float, dy: float) -> None:
        """A turntable orbit for a drag of (dx, dy) widget pixels."""
        c = self.camera
        k = self.ORBIT_DEG_PER_PX
        c.position = tuple(V.turntable(c.position, c.focal_point, -k * dx, k * dy))
        c.up = V.WORLD_UP
        self._moved()

    def pan(self, x0: float, y0: float, x1: float, y1: float) -> None:
        """Move the view so the point under (x0, y0) comes under (x1, y1)."""
        c = self.camera
        motion = self.world_at(x0, y0) - self.world_at(x1, y1)
        c.focal_point = tuple(np.asarray(c.focal_point) + motion)
        c.position = tuple(np.asarray(c.position) + motion)
        self._moved()

    def dolly(self, factor: float) -> None:
        """Move toward the focal point (``factor`` > 1: closer)."""
        c = self.camera
        if c.parallel_projection:
            c.parallel_scale = c.parallel_scale / factor
        else:
            p, _f = V.zoom_towards(c.position, c.focal_point, c.focal_point, factor)
            if np.linalg.norm(p - np.asarray(c.focal_point)) < self.preview.min_distance():
                return
            c.position = tuple(p)
        self._moved()

    def zoom_at(self, x: float, y: float, factor: float) -> None:
        """Zoom by ``factor`` (> 1: in) toward the point under widget point (x, y)."""
        c = self.camera
        w = self.world_at(x, y)
        p, f = V.zoom_towards(c.position, c.focal_point, w, factor)
        if not c.parallel_projection and np.linalg.norm(p - f) < self.preview.min_distance():
            return
        if c.parallel_projection:
            c.parallel_scale = c.parallel_scale / factor
        c.position, c.focal_point = tuple(p), tuple(f)
        self._moved()

    def _moved(self) -> None:
        self.preview.plotter.renderer.ResetCameraClippingRange()
        self.preview.request_render()
        self.preview._on_interaction()

    # --- events --------------------------------------------------------------------------

    @staticmethod
    def _view_key(ev) -> str | None:
        if ev.modifiers() & ~Qt.KeyboardModifier.KeypadModifier:
            return None
        return {Qt.Key.Key_F: "frame", Qt.Key.Key_Home: "reset"}.get(ev.key())

    def eventFilter(self, obj, ev) -> bool:  # noqa: N802 (Qt API)
        t = ev.type()
        if t == QEvent.Type.ShortcutOverride:
            if self._view_key(ev):  # F here frames the preview, not the render (View menu)
                ev.accept()
                return True
            return False
        if t in (QEvent.Type.KeyPress, QEvent.Type.KeyRelease) and ev.key() in (
                Qt.Key.Key_Tab, Qt.Key.Key_Backtab):
            return False  # focus moves on
        if t == QEvent.Type.KeyPress:
            what = self._view_key(ev)
            if what == "frame":
                self.preview.frame_selected()
            elif what == "reset":
                self.preview.reset_view()
            return True
        if t == QEvent.Type.KeyRelease:
            return True
        if t in (QEvent.Type.MouseButtonPress, QEvent.Type.MouseButtonDblClick):
            return self._press(ev)
        if t == QEvent.Type.MouseMove and self.mode is not None:
            self._move(ev)
            return True
        if t == QEvent.Type.MouseMove:  # hovering: show which arrows can be dragged
            p = ev.position()
            over = self.light_at(p.x(), p.y()) is not None
            if over != self._over_light:
                self._over_light = over
                if over:
                    self.widget.setCursor(Qt.CursorShape.OpenHandCursor)
                else:
                    self.widget.unsetCursor()
            return False
        if t == QEvent.Type.MouseButtonRelease and self.mode is not None:
            if ev.button() != self._button:
                return True
            self._move(ev)
            was, self.mode = self.mode, None
            if was == "light":
                self._light = None
            else:
                self.preview._on_interaction_end()
            return True
        if t == QEvent.Type.Wheel:
            steps = ev.angleDelta().y() / 120.0
            if steps:
                p = ev.position()
                self.zoom_at(p.x(), p.y(), self.WHEEL_FACTOR ** steps)
                self.preview._on_wheel_end()
            ev.accept()
            return True
        return False

    def _press(self, ev) -> bool:
        b, mods = ev.button(), ev.modifiers()
        p = ev.position()
        if b == Qt.MouseButton.LeftButton and not mods and (
                j := self.light_at(p.x(), p.y())) is not None:
            self.mode, self._light, self._light_drag = "light", j, new_drag_id()
            self._last, self._button = p, b
            self.widget.setFocus(Qt.FocusReason.MouseFocusReason)
            return True
        if b == Qt.MouseButton.LeftButton:
            if mods & Qt.KeyboardModifier.ShiftModifier:
                mode = "pan"
            elif mods & Qt.KeyboardModifier.ControlModifier:
                mode = "dolly"
            else:
                mode = "orbit"
        elif b == Qt.MouseButton.MiddleButton:
            mode = "pan"
        elif b == Qt.MouseButton.RightButton:
            mode = "dolly"
        else:
            return False
        self.mode, self._button = mode, b
        self._last = ev.position()
        self.widget.setFocus(Qt.FocusReason.MouseFocusReason)
        return True

    def _move(self, ev) -> None:
        p = ev.position()
        last, self._last = self._last, p
        if last is None:
            return
        dx, dy = p.x() - last.x(), p.y() - last.y()
        if not dx and not dy:
            return
        if self.mode == "light":
            self.drag_light(self._light, p.x(), p.y(), self._light_drag)
        elif self.mode == "orbit":
            self.orbit(dx, dy)
        elif self.mode == "pan":
            self.pan(last.x(), last.y(), p.x(), p.y())
        elif self.mode == "dolly":
            self.dolly(self.DOLLY_PER_PX ** (-dy))


class PreviewWidget(QWidget):
    """Tool bar (view actions, overlay switches) above a QtInteractor.

    Parameters
    ----------
    doc : QtDocument
    selection : ObjectSelection, optional
        The selected object, which ``F`` frames (all objects without it).

    Signals
    -------
    status(str)  a short message (frames drawn, their mode) for the status bar
    """

    status = Signal(str)

    def __init__(self, doc: QtDocument, parent=None, selection=None):
        super().__init__(parent)
        self.setObjectName("preview")
        self.doc = doc
        self.selection = selection
        self._layer = ""
        self._layer_names: dict[str, list[str]] = {}  # layer → actor names
        self._layer_keys: dict[str, tuple] = {}  # layer → what it was drawn from
        self._obj_info: dict[int, dict] = {}  # object index → what its layer shows
        self._drawn: dict[int, V.ObjectArrays] = {}  # object index → the arrays drawn
        self.rebuild_count = 0
        self.vtk_renders = 0  # renders this widget asked for (tests, profiling)
        self.arrays_applied = 0  # worker results drawn (tests)
        self._applying_camera = False
        self._camera_initialised = False
        self._frame_pending = False
        self._closed = False
        self._generation = 0
        self._applied_generation = 0
        self._submitted: tuple | None = None
        self._cache = V.PreviewCache()  # used by the worker thread only
        self.glyph_count = 0
        #: Per object index: (Glyphs in object space, drawn indices, world (o, T, B, N)).
        self.drawn_glyphs: dict[int, tuple] = {}
        #: Per object index: the handedness-flipped triangles drawn.
        self.drawn_flips: dict[int, np.ndarray] = {}

        self._build_toolbar()

        self.plotter = QtInteractor(self, auto_update=False)
        self.plotter.setAcceptDrops(False)  # drops go to the main window
        self.plotter.set_background("#2b2d31", top="#474a52")
        self.plotter.enable_anti_aliasing("fxaa")
        self.plotter.add_axes(line_width=2, labels_off=False)
        self.navigation = Navigation(self)

        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.setSpacing(0)
        lay.addWidget(self.toolbar)
        lay.addWidget(self.plotter.interactor, 1)

        self.worker = LatestWorker("preview-arrays", self)
        self.worker.done.connect(self._arrays_done)
        self.worker.error.connect(self._arrays_failed)

        self._rebuild_timer = QTimer(self, singleShot=True, interval=40)
        self._rebuild_timer.timeout.connect(self.rebuild)
        self._vtk_timer = QTimer(self, singleShot=True, interval=0)
        self._last_render_end = 0.0
        self._last_render_ms = 0.0
        self._vtk_timer.timeout.connect(self._render_now)
        self._camera_timer = QTimer(self, singleShot=True, interval=200)
        self._camera_timer.timeout.connect(self._push_camera)
        self._orbit_id = 0
        self._orbit_over = False
        for w in (self.show_t, self.show_b, self.show_n, self.show_seams, self.show_flips,
                  self.show_lights, self.show_frustum):
            w.toggled.connect(self.schedule)
        self.style_box.currentIndexChanged.connect(self.schedule)
        self.length.valueChanged.connect(self.schedule)
        self.max_glyphs.valueChanged.connect(self.schedule)
        self.placement.currentIndexChanged.connect(self.schedule)
        self.sync.toggled.connect(self._sync_toggled)
        doc.changed.connect(self._on_doc_changed)
        self.schedule()

    def _build_toolbar(self) -> None:
        # One tool bar that wraps onto more rows when the preview is narrow; the overlay
        # switches sit in a drop-down panel so it rarely needs to.
        self.toolbar = QWidget()
        self.toolbar.setObjectName("previewToolbar")
        bar = FlowLayout(self.toolbar, spacing=6, margins=(6, 2, 6, 2))
        bar.addWidget(QLabel("<b>Preview</b>"))
        self.style_box = QComboBox()
        self.style_box.addItems(["shaded", "wireframe", "shaded + edges"])
        self.style_box.setToolTip("How the mesh is drawn")
        bar.addWidget(self.style_box)

        self.frame_button = QToolButton()
        self.frame_button.setObjectName("frameSelected")
        self.frame_button.setText("Frame")
        self.frame_button.setToolTip("Frame the selected object (F, with the preview "
                                     "focused)")
        self.frame_button.clicked.connect(self.frame_selected)
        bar.addWidget(self.frame_button)
        self.reset_button = QToolButton()
        self.reset_button.setObjectName("resetView")
        self.reset_button.setText("Reset view")
        self.reset_button.setToolTip("Look from the render camera's direction at every "
                                     "object and light (Home)")
        self.reset_button.clicked.connect(self.reset_view)
        bar.addWidget(self.reset_button)

        panel = QWidget()
        panel.setObjectName("previewOverlays")
        form = QFormLayout(panel)
        form.setContentsMargins(8, 6, 8, 6)
        row = QHBoxLayout()
        self.show_t = self._check(row, "T", "Tangent glyphs (red)", True, TANGENT)
        self.show_b = self._check(row, "B", "Bitangent glyphs (green)", True, BITANGENT)
        self.show_n = self._check(row, "N", "Normal glyphs (blue)", True, NORMAL)
        form.addRow("Frames", row)
        self.length = QDoubleSpinBox()
        self.length.setRange(0.005, 10.0)
        self.length.setSingleStep(0.02)
        self.length.setValue(0.08)
        self.length.setDecimals(3)
        self.length.setToolTip("Glyph length in world units")
        form.addRow("Length", self.length)
        self.max_glyphs = QSpinBox()
        self.max_glyphs.setRange(10, 200000)
        self.max_glyphs.setSingleStep(500)
        self.max_glyphs.setValue(800)
        self.max_glyphs.setToolTip("At most this many frames are drawn (evenly spread)")
        form.addRow("At most", self.max_glyphs)
        self.placement = QComboBox()
        self.placement.setObjectName("glyphPlacement")
        self.placement.addItem("per-fragment: face frames", "centroids")
        self.placement.addItem("per-fragment: seed vertex frames", "vertices")
        self.placement.setToolTip(
            "Objects in per_fragment mode get their frame per pixel from the triangle's "
            "dP/du, dP/dv: show that per-face frame at each triangle's centroid, or the "
            "seed vertex frames (what a mesh JSON export of this mode stores)")
        self.placement_label = QLabel("Placement")
        form.addRow(self.placement_label, self.placement)
        row = QHBoxLayout()
        self.show_seams = self._check(row, "seams", "UV seams (yellow)", True, SEAM)
        self.show_flips = self._check(row, "flips", "Triangles with mirrored UVs (magenta)",
                                      True, FLIP)
        form.addRow("UVs", row)
        row = QHBoxLayout()
        self.show_lights = self._check(row, "lights", "Light directions and positions", True)
        self.show_frustum = self._check(row, "frustum", "The render camera's frustum", False)
        form.addRow("Show", row)
        self._set_placement_visible(False)

        self.overlays_button = QToolButton()
        self.overlays_button.setObjectName("overlaysButton")
        self.overlays_button.setText("Overlays ▾")
        self.overlays_button.setToolTip("Tangent frames, seams, flips, lights, frustum")
        self.overlays_button.setPopupMode(QToolButton.ToolButtonPopupMode.InstantPopup)
        menu = QMenu(self.overlays_button)
        action = QWidgetAction(menu)
        action.setDefaultWidget(panel)
        menu.addAction(action)
        self.overlays_button.setMenu(menu)
        self.overlays_panel = panel
        bar.addWidget(self.overlays_button)

        self.sync = self._check(bar, "sync camera",
                                "Orbiting the preview moves the render camera, and vice versa",
                                False)
        self.frames_label = QLabel("")
        self.frames_label.setObjectName("framesLabel")
        self.frames_label.setToolTip("Which tangent frames the glyphs show, per object")
        self.frames_label.setStyleSheet("color: #aab;")
        self.frames_label.setMinimumWidth(40)
        bar.addWidget(self.frames_label)

    def _set_placement_visible(self, on: bool) -> None:
        self.placement.setVisible(on)
        self.placement_label.setVisible(on)

    def _check(self, bar, text, tip, on, colour=None) -> QCheckBox:
        c = QCheckBox(text)
        c.setToolTip(tip)
        c.setChecked(on)
        if colour:
            c.setStyleSheet(f"QCheckBox {{ color: {colour}; font-weight: bold; }}")
        bar.addWidget(c)
        return c

    # --- document ------------------------------------------------------------------------

    def _on_doc_changed(self, paths) -> None:
        if paths is None or any(_affects_preview(p) for p in paths):
            self.schedule()
        if self.sync.isChecked() and not self._applying_camera and (
            paths is None or any(p.startswith("camera") for p in paths)
        ):
            self.apply_scene_camera()

    def schedule(self, *_args) -> None:
        """Rebuild soon: 40 ms after the first of a burst of changes, so a drag (of a
        slider, a light's arrow) redraws every 40 ms instead of only once it stops."""
        if not self._rebuild_timer.isActive():
            self._rebuild_timer.start()

    def invalidate(self) -> None:
        """Forget what every layer was drawn from: the next rebuild reads and draws all
        again (files on disk may have changed)."""
        self._layer_keys.clear()
        self._drawn.clear()
        self._submitted = None
        self._cache = V.PreviewCache()
        self.schedule()

    @property
    def busy(self) -> bool:
        """Arrays are being computed, or a rebuild is scheduled (tests, framing)."""
        return self._rebuild_timer.isActive() or self._generation > self._applied_generation

    # --- camera --------------------------------------------------------------------------

    def apply_scene_camera(self) -> None:
        """Point the preview camera where the render camera is."""
        cam = self.doc.scene.camera
        c = self.plotter.camera
        self._applying_camera = True
        try:
            c.position = tuple(cam.position)
            c.focal_point = tuple(cam.target)
            c.up = tuple(cam.up)
            c.view_angle = float(cam.fov_y_deg)
            self.plotter.reset_camera_clipping_range()
            self.request_render()
        finally:
            self._applying_camera = False

    def reset_view(self) -> None:
        """Look from the render camera's direction, pulled back to show every object and
        light (with "sync camera" on: the render camera's view itself)."""
        self.frame_all()

    def frame_all(self) -> None:
        """Look from the render camera's direction at every object and light (once the
        arrays being computed are drawn)."""
        self.apply_scene_camera()
        if self.sync.isChecked():
            return
        if self.busy:
            self._frame_pending = True
            return
        self._fit(self._all_sphere())

    def frame_selected(self) -> None:
        """Centre the view on the selected object and fit it (all objects when none is
        selected or drawn); the view direction stays. With "sync camera" on this moves
        the render camera (one undo step)."""
        i = self.selection.index if self.selection is not None else -1
        arr = self._drawn.get(i)
        if arr is None or arr.error is not None:
            box = V.union_bounds((a.lo, a.hi) for a in self._drawn.values() if a.error is None)
        else:
            box = (arr.lo, arr.hi)
        self._fit(None if box is None else V.bounding_sphere(*box))
        if self.sync.isChecked():
            self._orbit_id = new_drag_id()
            self._orbit_over = True
            self._push_camera()

    def min_distance(self) -> float:
        """The closest the camera comes to its focal point."""
        return self._scene_sphere()[1] * 1e-3

    def _aspect(self) -> float:
        w = self.plotter.interactor
        return max(w.width(), 1) / max(w.height(), 1)

    def _fit(self, sphere) -> None:
        """Centre on ``sphere`` (centre, radius) and fit it, keeping the view direction."""
        if sphere is None:
            return
        centre, radius = np.asarray(sphere[0], np.float64), max(float(sphere[1]), 1e-6)
        c = self.plotter.camera
        view = np.asarray(c.focal_point, np.float64) - np.asarray(c.position, np.float64)
        d = _unit(view) if np.linalg.norm(view) > 0 else np.array([0.0, 0.0, -1.0])
        if c.parallel_projection:
            c.parallel_scale = V.fit_parallel_scale(radius, self._aspect())
            dist = max(float(np.linalg.norm(view)), 3 * radius)
        else:
            dist = V.fit_distance(radius, c.view_angle, self._aspect())
        c.focal_point = tuple(centre)
        c.position = tuple(centre - d * dist)
        self.plotter.reset_camera_clipping_range()
        self.request_render()

    def _all_sphere(self):
        """The sphere about the objects' centre that holds them and the light glyphs."""
        if not self._drawn and not self.doc.scene.lights:
            return None
        centre, radius = self._scene_sphere()
        points = [p for q in self._light_points() for p in q] if self.show_lights.isChecked() \
            else []
        return V.enclosing_sphere(centre, radius, points)

    def _scene_sphere(self) -> tuple[np.ndarray, float]:
        box = V.union_bounds((a.lo, a.hi) for a in self._drawn.values() if a.error is None)
        if box is None:
            return np.zeros(3), 1.0
        centre, radius = V.bounding_sphere(*box)
        return centre, max(radius, 1e-3)

    def _light_points(self) -> list:
        """Per light, the points its glyph spans (an arrow's tail and a little past its
        head, a point light's marker)."""
        centre, radius = self._scene_sphere()
        out = []
        for light in self.doc.scene.lights:
            if light.kind == "directional":
                start, d, _length = V.light_arrow(light.direction, radius, centre)
                out.append([start - d * 0.04 * radius])
            elif light.kind == "point":
                p = np.asarray(light.position, np.float64)
                out.append([p + 0.08 * radius * s for s in np.eye(3)] + [p])
        return out

    def _sync_toggled(self, on: bool) -> None:
        if on:
            self.apply_scene_camera()

    def _on_interaction(self, *_args) -> None:
        if self.sync.isChecked() and not self._applying_camera:
            if not self._orbit_id:
                self._orbit_id = new_drag_id()
            self._camera_timer.start()

    def _on_interaction_end(self, *_args) -> None:
        if self.sync.isChecked() and self._orbit_id:
            self._orbit_over = True
            self._camera_timer.start(60)

    def _on_wheel_end(self) -> None:
        """Wheel steps close together are one camera move (one undo step)."""
        if self.sync.isChecked() and self._orbit_id:
            self._orbit_over = True
            self._camera_timer.start(300)

    def _push_camera(self) -> None:
        c = self.plotter.camera
        value = dict(self.doc.get("camera"))
        value.update(position=[round(float(x), 5) for x in c.position],
                     target=[round(float(x), 5) for x in c.focal_point],
                     up=[round(float(x), 5) for x in c.up])
        self._applying_camera = True
        try:
            self.doc.set("camera", value, self._orbit_id)
        finally:
            self._applying_camera = False
        if self._orbit_over:  # the next orbit is a new undo step
            self._orbit_over = False
            self._orbit_id = 0

    # --- drawing -------------------------------------------------------------------------
    #
    # The preview is drawn in layers: one per object, the lights, the frustum. rebuild()
    # sends the scene to the worker when an object's arrays may have changed and redraws
    # the lights and frustum at once (cheap); the worker's arrays come back to
    # _arrays_done, which redraws only the objects whose geometry changed and recolours
    # the ones whose material did. VTK renders go through one coalescing timer: a burst
    # of edits costs one render.

    def _add(self, name: str, poly, color="#ffffff", *, line_width: float | None = None,
             lighting: bool = True, opacity: float = 1.0, style: str | None = None,
             show_edges: bool = False, edge_color=None, texture=None) -> pv.Actor:
        """Add ``poly`` as actor ``name`` of the current layer: a plain VTK mapper and
        actor (pyvista's add_mesh would build colour tables and filters for each)."""
        mapper = vtkPolyDataMapper()
        mapper.SetInputData(poly)
        mapper.ScalarVisibilityOff()
        actor = pv.Actor(mapper=mapper)
        p = actor.prop
        p.color = color
        p.lighting = lighting
        p.opacity = opacity
        if line_width is not None:
            p.line_width = line_width
        if style is not None:
            p.style = style
        if show_edges:
            p.show_edges = True
            p.edge_color = edge_color
        if texture is not None:
            actor.texture = texture
        self.plotter.add_actor(actor, name=name, reset_camera=False, render=False)
        self._layer_names.setdefault(self._layer, []).append(name)
        return actor

    def _clear_layer(self, layer: str) -> bool:
        names = self._layer_names.pop(layer, [])
        for name in names:
            self.plotter.remove_actor(name, render=False)
        self._layer_keys.pop(layer, None)
        return bool(names)

    #: The GUI thread gets at least this long between two VTK renders (ms), and at least
    #: the last render's time: a render on a software OpenGL can take a good part of a
    #: second, and a burst of requests (a drag) must leave time for everything else.
    RENDER_GAP_MS = 10
    MAX_RENDER_GAP_MS = 400

    def request_render(self) -> None:
        """Render the VTK view soon (many requests in one event-loop turn: one render;
        after a render, the GUI thread gets :data:`RENDER_GAP_MS`, or as long as that
        render took, before the next)."""
        if self._vtk_timer.isActive():
            return
        gap = min(self.MAX_RENDER_GAP_MS, max(self.RENDER_GAP_MS, self._last_render_ms))
        since = (time.perf_counter() - self._last_render_end) * 1e3
        self._vtk_timer.start(int(max(0.0, gap - since)))

    def _render_now(self) -> None:
        if not self._closed and not getattr(self.plotter, "_closed", False):
            self.vtk_renders += 1
            t0 = time.perf_counter()
            self.plotter.render()
            self._last_render_end = time.perf_counter()
            self._last_render_ms = (self._last_render_end - t0) * 1e3

    def options(self) -> V.PreviewOptions:
        """The toolbar's switches, as the arrays depend on them."""
        return V.PreviewOptions(
            self.style_box.currentText(), self.show_t.isChecked(), self.show_b.isChecked(),
            self.show_n.isChecked(), round(self.length.value(), 6), self.max_glyphs.value(),
            self.placement.currentData(), self.show_seams.isChecked(),
            self.show_flips.isChecked())

    def _colour(self, obj) -> tuple:
        """The colour the object's (first) material is drawn with: the base colour,
        lightened, or as the tint of its colour texture."""
        i = next((k for k, o in enumerate(self.doc.scene.objects) if o is obj), None)
        arr = self._drawn.get(i) if i is not None else None
        if arr is not None and arr.error is None and arr.key[0][0] == obj.model_dump_json() \
                and arr.parts:
            return arr.parts[0].look.colour
        from crystal_studio.materials import object_materials
        from crystal_studio.mesh import loaded_mesh

        mesh = None
        if obj.material is None:
            mesh = loaded_mesh(obj.mesh.model_dump(mode="json"), self.doc.scene.base_dir)
        return V.display_colour(object_materials(obj, mesh)[0].material.base_color)

    def rebuild(self) -> None:
        """Send the scene to the worker if an object may look different, and redraw the
        lights and frustum now (GUI thread only)."""
        if self._closed:
            return
        scene = self.doc.scene
        opts = self.options()
        keys = tuple((i, V.object_key(obj, scene.base_dir, opts))
                     for i, obj in enumerate(scene.objects) if obj.visible)
        self.rebuild_count += 1
        if keys != self._submitted:
            self._submitted = keys
            self._generation += 1
            cache = self._cache
            self.worker.submit(self._generation, lambda: V.scene_arrays(scene, opts, cache))
        # Only per_fragment objects have a choice of where their frames are shown.
        self._set_placement_visible(any(o.tangents == "per_fragment" for o in scene.objects))
        changed = self._update_overlays()
        if self._frame_pending and not self.busy:  # nothing new to wait for
            self._frame_pending = False
            self._fit(self._all_sphere())
            changed = True
        if changed:
            self.request_render()

    def _arrays_failed(self, generation: int, message: str) -> None:
        if generation > self._applied_generation:
            self._applied_generation = generation
        self.status.emit(f"preview: {message}")

    def _arrays_done(self, generation: int, arrays: dict) -> None:
        """Draw the worker's arrays (any result newer than the one drawn: each holds a
        whole scene)."""
        if self._closed or generation <= self._applied_generation:
            return
        self._applied_generation = generation
        self.arrays_applied += 1
        changed = False
        style = self.style_box.currentText()
        for i, arr in arrays.items():
            layer = f"obj{i}"
            old = self._drawn.get(i)
            if old is arr and layer in self._layer_keys:
                continue
            if arr.error is not None:
                changed |= self._clear_layer(layer)
                self._obj_info.pop(i, None)
                self.drawn_glyphs.pop(i, None)
                self.drawn_flips.pop(i, None)
                self._drawn[i] = arr
                self.status.emit(f"preview: {arr.error}")
                continue
            info = self._obj_info.get(i)
            same_geometry = (old is not None and old.error is None and info is not None
                             and layer in self._layer_keys and old.key[1] == arr.key[1]
                             and old.surface_key() == arr.surface_key())
            if same_geometry:
                changed |= self._restyle(info, arr, style)
            else:
                self._clear_layer(layer)
                self._layer = layer
                self._draw_object(i, arr, style)
                self._layer_keys[layer] = arr.key
                changed = True
            self._drawn[i] = arr
            for note in arr.notes:
                self.status.emit(f"preview: {arr.name}: {note}")
        for layer in [k for k in self._layer_keys if k.startswith("obj")]:
            if int(layer[3:]) not in arrays:
                changed |= self._clear_layer(layer)
        for i in set(self._drawn) - set(arrays):
            del self._drawn[i]
        for i in set(self._obj_info) - set(arrays):
            del self._obj_info[i]
            self.drawn_glyphs.pop(i, None)
            self.drawn_flips.pop(i, None)

        infos = [self._obj_info[i] for i in sorted(self._obj_info)]
        self.glyph_count = sum(x["glyphs"] for x in infos)
        several = len(self.doc.scene.objects) > 1
        described = [f"{x['name']}: {x['described']}" if several else x["described"]
                     for x in infos]
        self.frames_label.setText(" · ".join(x["short"] for x in infos))
        self.frames_label.setToolTip("<br>".join(described))
        changed |= self._update_overlays()
        if not self._camera_initialised:
            self._camera_initialised = True
            self._frame_pending = False
            self.frame_all()
        elif self._frame_pending and not self.busy:
            self._frame_pending = False
            self._fit(self._all_sphere())
        if changed:
            self.request_render()
            self.status.emit(f"preview: {self.glyph_count} frames drawn ({'; '.join(described)})")

    def _update_overlays(self) -> bool:
        """Redraw the lights and the frustum if what they show changed."""
        scene = self.doc.scene
        changed = False
        centre, radius = self._scene_sphere()
        lights_key = (self.show_lights.isChecked(), round(radius, 6),
                      tuple(round(float(c), 6) for c in centre),
                      tuple(light.model_dump_json() for light in scene.lights))
        if self._layer_keys.get("lights") != lights_key:
            changed |= self._clear_layer("lights")
            if self.show_lights.isChecked():
                self._layer = "lights"
                self._add_lights(scene, centre, radius)
                changed = True
            self._layer_keys["lights"] = lights_key
        frustum_key = (self.show_frustum.isChecked(), scene.camera.model_dump_json(),
                       scene.image.width, scene.image.height)
        if self._layer_keys.get("frustum") != frustum_key:
            changed |= self._clear_layer("frustum")
            if self.show_frustum.isChecked():
                self._layer = "frustum"
                self._add_frustum(scene)
                changed = True
            self._layer_keys["frustum"] = frustum_key
        return changed

    @staticmethod
    def _set_props(actor, look: V.PartLook) -> None:
        p = actor.prop
        p.color = tuple(float(c) for c in look.colour)
        p.ambient = look.ambient
        p.diffuse = look.diffuse
        p.specular = look.specular
        p.specular_power = look.specular_power

    def _restyle(self, info: dict, arr: V.ObjectArrays, style: str) -> bool:
        """Give the drawn actors of an object their new material looks (same geometry)."""
        if style == "wireframe":
            return False
        changed = False
        for part, actor in zip(arr.parts, info["actors"], strict=False):
            if actor is None:
                continue
            old = info["looks"].get(part.material)
            if old is None or old.props_key() != part.look.props_key():
                self._set_props(actor, part.look)
                info["looks"][part.material] = part.look
                changed = True
        return changed

    def _draw_object(self, i: int, arr: V.ObjectArrays, style: str) -> None:
        """Add object i's mesh parts, glyphs, seams and flips to the current layer."""
        self.drawn_glyphs.pop(i, None)
        self.drawn_flips.pop(i, None)
        actors, looks = [], {}
        if style == "wireframe":
            self._add(f"mesh{i}", _polydata(arr.points, arr.triangles), "#c8d0e0",
                      style="wireframe", line_width=1)
        else:
            for k, part in enumerate(arr.parts):
                poly = _polydata(arr.points, part.triangles)
                poly.point_data.active_normals = arr.normals
                tex = None
                if part.look.texture is not None and part.tcoords is not None:
                    poly.active_texture_coordinates = part.tcoords
                    h, w = part.look.texture.shape[:2]
                    grid = pv.ImageData(dimensions=(w, h, 1))
                    grid.point_data["Image"] = part.look.texture_rows  # laid out by the worker
                    tex = pv.Texture(grid)
                    tex.SetInterpolate(True)
                    tex.SetMipmap(True)
                    tex.SetRepeat(part.look.repeat)
                    tex.SetEdgeClamp(not part.look.repeat)
                actor = self._add(f"mesh{i}" if k == 0 else f"mesh{i}_{k}", poly,
                                  show_edges=style == "shaded + edges", edge_color="#1c1e22",
                                  texture=tex)
                actor.prop.interpolation = "phong"
                self._set_props(actor, part.look)
                actors.append(actor)
                looks[part.material] = part.look
        glyph_count = 0
        if arr.glyphs is not None:
            self.drawn_glyphs[i] = arr.glyphs
            glyph_count = len(arr.glyphs[1])
            for tag, colour in zip("tbn", (TANGENT, BITANGENT, NORMAL), strict=True):
                if tag in arr.glyph_lines:
                    self._add(f"glyph_{tag}{i}", _lines(arr.glyph_lines[tag]), colour,
                              line_width=2)
        if arr.seams is not None:
            self._add(f"seams{i}", _lines(arr.seams), SEAM, line_width=3)
        if arr.flips is not None:
            self.drawn_flips[i] = arr.flips
            if arr.flip_triangles is not None:
                self._add(f"flips{i}", _polydata(arr.points, arr.flip_triangles), FLIP,
                          opacity=0.85)
        self._obj_info[i] = {"name": arr.name, "radius": arr.radius, "glyphs": glyph_count,
                             "described": arr.described, "short": arr.short,
                             "actors": actors, "looks": looks}

    def _add_lights(self, scene, centre, radius: float) -> None:
        for j, light in enumerate(scene.lights):
            colour = tuple(min(1.0, float(c)) for c in light.color)
            if light.kind == "directional":
                start, d, length = V.light_arrow(light.direction, radius, centre)
                actor = self._add(f"light{j}", _unit_arrow(), color=colour, lighting=False)
                actor.user_matrix = _arrow_matrix(start, d, length)
            elif light.kind == "point":
                self._add(f"light{j}", pv.Sphere(radius=0.06 * radius, center=light.position),
                          color=colour, lighting=False)
                towards = _unit(centre - np.asarray(light.position))
                self._add(f"lightdir{j}",
                          _segments(np.asarray([light.position]),
                                    np.asarray([light.position]) + towards * 0.35 * radius),
                          color=colour, line_width=2)

    def _add_frustum(self, scene) -> None:
        cam = scene.camera
        eye, target = np.asarray(cam.position, float), np.asarray(cam.target, float)
        f = _unit(target - eye)
        r = _unit(np.cross(f, cam.up))
        u = np.cross(r, f)
        aspect = scene.image.width / scene.image.height
        d = float(np.linalg.norm(target - eye))
        if cam.projection == "perspective":
            hh = d * math.tan(math.radians(cam.fov_y_deg) / 2)
            apex = [eye] * 4
        else:
            hh = cam.ortho_height / 2
        hw = hh * aspect
        c = eye + f * d
        corners = [c + sx * hw * r + sy * hh * u for sx, sy in ((-1, -1), (1, -1), (1, 1),
                                                               (-1, 1))]
        if cam.projection != "perspective":
            apex = [cc - f * d for cc in corners]
        starts = np.array(apex + corners)
        ends = np.array(corners + corners[1:] + corners[:1])
        self._add("frustum", _segments(starts, ends), color="#f5f5f7", line_width=1.5)
        self._add("frustum_up", _segments(np.array([c + hh * u]), np.array([c + 1.25 * hh * u])),
                  color="#f5f5f7", line_width=3)

    def close_plotter(self) -> None:
        """Stop the worker and release the VTK render window (call before the widget
        goes away)."""
        self._closed = True
        self._rebuild_timer.stop()
        self._camera_timer.stop()
        self._vtk_timer.stop()
        self.worker.stop()
        # Stopped, it cannot leak; out of the registry, a wrapper that outlives the C++
        # thread (this widget sits in reference cycles until the next GC) is never asked.
        if not self.worker.isRunning():
            LIVE_THREADS.discard(self.worker)
        self.plotter.close()
