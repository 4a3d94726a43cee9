"""Comparisons in the render panel: A/B snapshot, exposure, false colour and a histogram.

:class:`ViewTools` is a self-contained row of controls the render panel adds to its bar
(one line in :class:`~ui.render_panel.RenderPanel`); it reads the panel's frames and
draws through the panel's :class:`~ui.image_view.ImageView`:

- **Snapshot** keeps the last finished render as *A*; **A|B** then shows A left of a
  draggable divider and the live render *B* right of it (click the button to toggle,
  its menu for A alone);
- **EV** exposes the linear image by ±stops before it is encoded for the screen;
  **Display ▸ False colour** maps luminance to a ramp (:mod:`crystal_studio.display`)
  with a legend, values above 1 (clipped on screen) in their own colour;
- **Display ▸ Histogram** of the shown linear image (luminance or R, G, B), log counts.

The pixel maths is Qt-free (:mod:`crystal_studio.display`) and runs in a short-lived
worker thread (10–40 ms at 800×800 on two busy cores: more than a GUI frame), so the
view shows the last result until the next arrives. Only what is drawn changes: the
render's arrays, the pixel readout and what Save Image writes stay as rendered.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QRectF, Qt, Signal
from PySide6.QtGui import QAction, QActionGroup, QColor, QImage, QPainter, QPen
from PySide6.QtWidgets import (
    QDoubleSpinBox,
    QHBoxLayout,
    QMenu,
    QToolBar,
    QToolButton,
    QWidget,
)

from crystal_studio.display import (
    FALSE_COLOUR_LEGEND,
    Histogram,
    display_rgb8,
    expose,
    histogram,
    log_heights,
)

from .worker import LatestWorker

__all__ = ["FalseColourLegend", "HistogramView", "Snapshot", "ViewTools", "rgb8_to_qimage"]

#: Compare modes: what the view shows, and the button's text for each.
MODES = {"off": "B (live render)", "split": "A | B (drag the divider)", "a": "A (snapshot)"}
#: Histogram modes: menu text for each (None: hidden).
HISTOGRAMS = {None: "No histogram", "luminance": "Histogram: luminance",
              "rgb": "Histogram: R, G, B"}


def rgb8_to_qimage(rgb8: np.ndarray) -> QImage:
    """uint8 H×W×3 → a QImage that owns its pixels (safe to make in a worker thread)."""
    a = np.ascontiguousarray(rgb8, dtype=np.uint8)
    h, w, _ = a.shape
    return QImage(a.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()


@dataclass(frozen=True)
class Snapshot:
    """Image A: a copy of a finished render's linear pixels and its screen image."""

    rgb: np.ndarray
    image: QImage
    generation: int


def _display_job(rgb_b, rgb_a, hist_rgb, stops: float, false_colour: bool, hist_mode):
    """What the view shows (in the worker thread): B and A as displayed, when given,
    and the histogram of ``hist_rgb`` exposed by ``stops``."""
    out: dict = {"b": None, "a": None, "histogram": None}
    if rgb_b is not None:
        out["b"] = rgb8_to_qimage(display_rgb8(rgb_b, stops, false_colour))
    if rgb_a is not None:
        out["a"] = rgb8_to_qimage(display_rgb8(rgb_a, stops, false_colour))
    if hist_mode is not None and hist_rgb is not None:
        out["histogram"] = histogram(expose(hist_rgb, stops), mode=hist_mode)
    return out


class HistogramView(QWidget):
    """A small histogram over the image's corner: log-scaled bars, the clipped count."""

    # R, G and B add up (where all three overlap the bars are white, as in photo tools)
    COLOURS = {"Y": QColor(225, 225, 230, 200), "R": QColor(200, 45, 45),
               "G": QColor(45, 190, 60), "B": QColor(50, 70, 215)}

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setObjectName("histogramView")
        self.setFixedSize(212, 92)
        self.setAttribute(Qt.WidgetAttribute.WA_TransparentForMouseEvents)
        self.data: Histogram | None = None
        self.hide()

    def set_histogram(self, h: Histogram | None) -> None:
        self.data = h
        self.update()

    def paintEvent(self, event) -> None:  # noqa: N802
        p = QPainter(self)
        p.fillRect(self.rect(), QColor(16, 17, 20, 190))
        h = self.data
        plot = QRectF(6, 6, self.width() - 12, self.height() - 22)
        p.setPen(QPen(QColor(90, 92, 98), 1))
        p.drawRect(plot)
        if h is not None:
            # one scale for every channel (log of counts), the clipped bar at the right
            counts = np.concatenate([h.counts, h.over[:, None]], axis=1)
            heights = log_heights(counts)
            n = counts.shape[1]
            bar = plot.width() / n
            p.setPen(Qt.PenStyle.NoPen)
            if len(h.channels) > 1:
                p.setCompositionMode(QPainter.CompositionMode.CompositionMode_Plus)
            for k, name in enumerate(h.channels):
                colour = self.COLOURS.get(name, QColor(200, 200, 200, 160))
                for i in range(n - 1):
                    v = heights[k, i] * plot.height()
                    if v > 0:
                        p.fillRect(QRectF(plot.left() + i * bar, plot.bottom() - v, bar, v),
                                   colour)
                v = heights[k, n - 1] * plot.height()
                if v > 0:
                    p.fillRect(QRectF(plot.right() - bar, plot.bottom() - v, bar, v),
                               QColor(255, 70, 255, 200))
            p.setCompositionMode(QPainter.CompositionMode.CompositionMode_SourceOver)
            total = int(h.counts[0].sum() + h.over[0])
            over = int(h.over.max())
            p.setPen(QColor(200, 200, 205))
            text = "log counts · sRGB axis"
            if over:
                text = f"> 1: {100.0 * over / max(total, 1):.1f} %"
                p.setPen(QColor(255, 120, 255))
            p.drawText(QRectF(6, self.height() - 16, self.width() - 12, 14),
                       Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter, text)
            p.setPen(QColor(160, 160, 168))
            p.drawText(QRectF(6, self.height() - 16, self.width() - 12, 14),
                       Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter,
                       " ".join(h.channels))
        p.end()


class FalseColourLegend(QWidget):
    """Which false colour means what (brightest first), over the image's corner."""

    ROW = 15

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setObjectName("falseColourLegend")
        self.setFixedSize(132, 10 + self.ROW * len(FALSE_COLOUR_LEGEND))
        self.setAttribute(Qt.WidgetAttribute.WA_TransparentForMouseEvents)
        self.hide()

    def paintEvent(self, event) -> None:  # noqa: N802
        p = QPainter(self)
        p.fillRect(self.rect(), QColor(16, 17, 20, 190))
        for k, (label, (r, g, b)) in enumerate(FALSE_COLOUR_LEGEND):
            y = 5 + k * self.ROW
            p.fillRect(QRectF(6, y + 2, 18, self.ROW - 4), QColor(r, g, b))
            p.setPen(QColor(225, 225, 230))
            p.drawText(QRectF(30, y, self.width() - 34, self.ROW),
                       Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter, label)
        p.end()


class ViewTools(QWidget):
    """Snapshot / A|B / exposure / display controls for a render panel.

    Made as ``ViewTools(panel)``; it sets ``panel.view_tools`` to itself.

    Attributes
    ----------
    snapshot : Snapshot or None
        Image A.
    stops : float
        The exposure shown (the ``exposure`` spin box).
    false_colour : bool
    histogram_mode : {None, "luminance", "rgb"}
    histogram_data : Histogram or None
        The counts the histogram shows (of the shown image, exposure applied).
    """

    #: A result is in (``view.display`` / ``histogram_data`` are up to date then).
    displayed = Signal()

    def __init__(self, panel):
        super().__init__(panel)
        self.setObjectName("viewTools")
        panel.view_tools = self
        # the panel holds the tools; they hold it weakly (no cycle keeps a closed window's
        # panel, and its threads' wrappers, alive until a garbage collection)
        self._panel = weakref.ref(panel)
        self.view = panel.view
        self.snapshot: Snapshot | None = None
        self.stops = 0.0
        self.false_colour = False
        self.histogram_mode: str | None = None
        self.histogram_data: Histogram | None = None
        self._a_display: tuple[tuple, QImage] | None = None  # ((stops, fc), A as shown)
        self._serial = 0
        # the studio's one "latest request wins" worker (ui/worker.py), owned by the tools
        # and stopped with the render panel (RenderPanel.stop)
        self._worker = LatestWorker("displayWorker", self)
        self._worker.done.connect(self._result)

        # A tool bar: in a narrow panel what does not fit goes behind its » button, so
        # the tools never make the panel (or the window) wider than it was.
        self.bar = QToolBar(self)
        self.bar.setObjectName("viewToolsBar")
        self.bar.setMovable(False)
        self.bar.setFloatable(False)
        self.bar.setContentsMargins(0, 0, 0, 0)
        self.bar.setStyleSheet("QToolBar { border: none; padding: 0px; spacing: 2px; }")
        row = QHBoxLayout(self)
        row.setContentsMargins(0, 0, 4, 0)
        row.addWidget(self.bar)
        self.snapshot_button = QToolButton(self)
        self.snapshot_button.setText("Snapshot")
        self.snapshot_button.setToolTip("Keep the last finished render as A, to compare "
                                        "with the live render B")
        self.snapshot_button.clicked.connect(self.take_snapshot)
        self.bar.addWidget(self.snapshot_button)

        self.compare_button = QToolButton(self)
        self.compare_button.setText("A|B")
        self.compare_button.setToolTip("Show snapshot A beside the live render B (click to "
                                       "toggle; the arrow: A alone)")
        self.compare_button.setPopupMode(QToolButton.ToolButtonPopupMode.MenuButtonPopup)
        self.compare_button.setCheckable(True)
        self.compare_button.setEnabled(False)
        self.compare_button.clicked.connect(
            lambda on: self.set_mode("split" if on else "off"))
        menu = QMenu(self.compare_button)
        group = QActionGroup(menu)
        self.mode_actions: dict[str, QAction] = {}
        for mode, text in MODES.items():
            a = menu.addAction(text)
            a.setCheckable(True)
            a.setChecked(mode == "off")
            a.triggered.connect(lambda _c=False, m=mode: self.set_mode(m))
            group.addAction(a)
            self.mode_actions[mode] = a
        self.compare_button.setMenu(menu)
        self.bar.addWidget(self.compare_button)

        self.exposure = QDoubleSpinBox(self)
        self.exposure.setObjectName("exposure")
        self.exposure.setRange(-16.0, 16.0)
        self.exposure.setSingleStep(0.5)
        self.exposure.setDecimals(1)
        self.exposure.setPrefix("EV ")
        self.exposure.setToolTip("Exposure in stops, applied to the linear image before it "
                                 "is shown (+1 doubles it); never to what is saved")
        self.exposure.setFocusPolicy(Qt.FocusPolicy.StrongFocus)  # no wheel edits unfocused
        self.exposure.valueChanged.connect(self.set_exposure)
        self.bar.addWidget(self.exposure)

        self.display_button = QToolButton(self)
        self.display_button.setText("Display")
        self.display_button.setToolTip("False colour, histogram")
        self.display_button.setPopupMode(QToolButton.ToolButtonPopupMode.InstantPopup)
        dmenu = QMenu(self.display_button)
        self.false_colour_action = dmenu.addAction("False colour (luminance, > 1 clipped)")
        self.false_colour_action.setCheckable(True)
        self.false_colour_action.toggled.connect(self.set_false_colour)
        dmenu.addSeparator()
        hgroup = QActionGroup(dmenu)
        self.histogram_actions: dict[str | None, QAction] = {}
        for mode, text in HISTOGRAMS.items():
            a = dmenu.addAction(text)
            a.setCheckable(True)
            a.setChecked(mode is None)
            a.triggered.connect(lambda _c=False, m=mode: self.set_histogram(m))
            hgroup.addAction(a)
            self.histogram_actions[mode] = a
        dmenu.addSeparator()
        dmenu.addAction("Reset exposure", lambda: self.exposure.setValue(0.0))
        self.display_button.setMenu(dmenu)
        self.bar.addWidget(self.display_button)
        for b in (self.snapshot_button, self.compare_button, self.display_button):
            b.setAutoRaise(False)  # raised, like the panel's Fit / 1:1 beside them

        self.histogram_view = HistogramView(self.view)
        self.legend = FalseColourLegend(self.view)
        self.view.resized.connect(self._place_overlays)
        self.view.imageChanged.connect(self.refresh)

    @property
    def panel(self):
        """The render panel these tools belong to."""
        return self._panel()

    # --- settings -------------------------------------------------------------------------

    def take_snapshot(self) -> bool:
        """Keep the panel's last finished render (else the frame shown) as A."""
        f = self.panel.final_frame or self.panel.frame
        if f is None:
            return False
        self.snapshot = Snapshot(np.array(f.rgb, dtype=np.float32, copy=True),
                                 f.image.copy(), f.generation)
        self._a_display = None
        self.compare_button.setEnabled(True)
        if self.view.compare_mode == "off":
            self.set_mode("split")
        else:
            self.refresh()
        return True

    def set_mode(self, mode: str) -> None:
        """"off" (B only), "split" (A | B) or "a" (A only); A needs a snapshot."""
        if mode not in MODES:
            raise ValueError(f"expected one of {', '.join(MODES)}, found {mode!r}")
        if self.snapshot is None:
            mode = "off"
        self.view.compare_mode = mode
        self.mode_actions[mode].setChecked(True)
        self.compare_button.setChecked(mode != "off")
        self.compare_button.setText({"off": "A|B", "split": "A|B", "a": "A"}[mode])
        self.refresh()

    def set_exposure(self, stops: float) -> None:
        self.stops = float(stops)
        if self.exposure.value() != self.stops:
            self.exposure.setValue(self.stops)
        self.refresh()

    def set_false_colour(self, on: bool) -> None:
        self.false_colour = bool(on)
        if self.false_colour_action.isChecked() != self.false_colour:
            self.false_colour_action.setChecked(self.false_colour)
        self.legend.setVisible(self.false_colour)
        self._place_overlays()
        self.refresh()

    def set_histogram(self, mode: str | None) -> None:
        if mode not in HISTOGRAMS:
            raise ValueError(f"expected a histogram mode of {list(HISTOGRAMS)}, found {mode!r}")
        self.histogram_mode = mode
        self.histogram_actions[mode].setChecked(True)
        self.histogram_view.setVisible(mode is not None)
        if mode is None:
            self.histogram_data = None
        self._place_overlays()
        self.refresh()

    # --- what is shown --------------------------------------------------------------------

    def _live_rgb(self) -> np.ndarray | None:
        """The linear pixels of the image the view shows (the panel's frame), if known."""
        f, img = self.panel.frame, self.view.image
        if f is None or img is None or f.rgb.shape[:2] != (img.height(), img.width()):
            return None
        return f.rgb

    def refresh(self) -> None:
        """Recompute what the view draws for the current frame and settings."""
        mode = self.view.compare_mode
        a = self.snapshot if mode != "off" else None
        transform = bool(self.stops) or self.false_colour
        settings = (self.stops, self.false_colour)
        a_cached = (self._a_display[1] if self._a_display is not None
                    and self._a_display[0] == settings else None)
        a_image = None
        if a is not None and not transform:
            a_image = a.image
        elif a is not None:  # until A is done for these settings, the last A shown stays
            a_image = next(i for i in (a_cached, self.view.compare_image, a.image)
                           if i is not None)
        if not transform:
            self.view.set_display(None)
        self.view.set_compare(a_image, mode)
        rgb_b = self._live_rgb()
        if not transform and self.histogram_mode is None:
            self.displayed.emit()
            return
        self._serial += 1
        hist_rgb = a.rgb if mode == "a" and a is not None else rgb_b  # of what is shown
        job = (rgb_b if transform else None,
               a.rgb if transform and a is not None and a_cached is None else None,
               hist_rgb, self.stops, self.false_colour, self.histogram_mode)
        self._worker.submit((self._serial, settings, mode),
                            lambda j=job: _display_job(*j))

    def _result(self, key, out: dict) -> None:
        serial, settings, mode = key
        if settings != (self.stops, self.false_colour) or mode != self.view.compare_mode:
            return  # made for other settings: a newer job is coming
        transform = bool(self.stops) or self.false_colour
        if transform and out["b"] is not None:
            self.view.set_display(out["b"])
        if out["a"] is not None:
            self._a_display = (settings, out["a"])
        if transform and mode != "off" and self._a_display is not None:
            self.view.set_compare(self._a_display[1], mode)
        if self.histogram_mode is not None and out["histogram"] is not None:
            self.histogram_data = out["histogram"]
            self.histogram_view.set_histogram(self.histogram_data)
        if serial == self._serial:
            self.displayed.emit()

    # --- overlays, closing ----------------------------------------------------------------

    def _place_overlays(self) -> None:
        v = self.view
        self.histogram_view.move(8, v.height() - self.histogram_view.height() - 8)
        self.legend.move(v.width() - self.legend.width() - 8, 8)
        self.histogram_view.raise_()
        self.legend.raise_()

    def stop(self) -> None:
        """End the display worker (the window is closing)."""
        self._worker.stop()

