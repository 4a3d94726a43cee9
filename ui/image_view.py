"""The image view of the render panel: one QImage with zoom about the cursor, pan and fit.

For comparisons (:mod:`ui.compare`) it can draw, instead of the panel's image, a
*display* image of the same size (exposure or false colour applied), and a snapshot
"A" beside it: left of a draggable vertical divider (``compare_mode == "split"``) or
alone (``"a"``). The panel's image stays the one that sizes, fits and is read out.
"""

from __future__ import annotations

import math

from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QColor, QImage, QPainter, QPen
from PySide6.QtWidgets import QSizePolicy, QWidget


class ImageView(QWidget):
    """Shows one QImage; wheel zooms about the cursor, drag pans; fit or 1:1.

    Signals
    -------
    hovered(int, int)  image pixel under the cursor (-1, -1 when outside)
    zoomChanged(float)
    """

    hovered = Signal(int, int)
    zoomChanged = Signal(float)
    #: The panel set a new image (after :meth:`set_image`); comparisons redraw theirs.
    imageChanged = Signal()
    #: The A | B divider moved (fraction of the image width).
    splitChanged = Signal(float)
    #: The view's size changed (overlays keep to its corners).
    resized = Signal()

    #: How close (widget px) to the divider a press grabs it.
    SPLIT_GRAB_PX = 6

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setObjectName("renderImageView")
        self.setMouseTracking(True)
        self.setMinimumSize(160, 120)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.image: QImage | None = None
        self.zoom = 1.0
        self.offset = QPointF(0, 0)  # widget position of the image's top-left corner
        self.fit_mode = True
        self._drag: QPointF | None = None
        self.message = ""
        #: The image is not the render of the current scene: drawn dimmed, with
        #: ``message`` (why) in a box over it.
        self.dimmed = False
        self.painted = False  # set by the first paint (the main window waits for it)
        # comparisons (ui.compare): what is drawn, not what is rendered
        self.display: QImage | None = None  # the image as shown (exposure, false colour)
        self.compare_image: QImage | None = None  # snapshot A, drawn in the image's rect
        self.compare_mode = "off"  # "off": B only; "split": A | B; "a": A only
        self.split = 0.5  # the divider, as a fraction of the image width
        self._split_drag = False

    # --- state ---------------------------------------------------------------------------

    def set_image(self, image: QImage) -> None:
        size_changed = self.image is None or self.image.size() != image.size()
        self.image = image
        if size_changed:
            self.display = None  # a display of the old size never stretches over the new
        if self.fit_mode or size_changed:
            self.fit() if self.fit_mode else self._centre()
        self.update()
        self.imageChanged.emit()

    def set_display(self, image: QImage | None) -> None:
        """Draw ``image`` (the same size as the panel's) instead of it; None: the panel's."""
        if image is not None and (self.image is None or image.size() != self.image.size()):
            return  # computed for an image no longer shown
        self.display = image
        self.update()

    def set_compare(self, image: QImage | None, mode: str | None = None) -> None:
        """Snapshot A (drawn in the image's rectangle) and how: "off", "split" or "a"."""
        if mode is not None:
            if mode not in ("off", "split", "a"):
                raise ValueError(f"expected compare mode 'off', 'split' or 'a', found {mode!r}")
            self.compare_mode = mode
        self.compare_image = image
        self.update()

    def set_split(self, fraction: float) -> None:
        """Move the A | B divider to ``fraction`` of the image width (clamped to 0…1)."""
        self.split = min(max(float(fraction), 0.0), 1.0)
        self.splitChanged.emit(self.split)
        self.update()

    def image_rect(self) -> QRectF:
        """Where the image is drawn, in widget coordinates (empty without an image)."""
        if self.image is None:
            return QRectF()
        return QRectF(self.offset.x(), self.offset.y(), self.image.width() * self.zoom,
                      self.image.height() * self.zoom)

    def splitting(self) -> bool:
        """A and B are both shown, side by side."""
        return self.compare_mode == "split" and self.compare_image is not None

    def divider_x(self) -> float:
        """The divider's widget x (A left of it, B right)."""
        r = self.image_rect()
        return r.left() + self.split * r.width()

    def fit(self) -> None:
        self.fit_mode = True
        if self.image is None or self.image.width() == 0:
            return
        self.zoom = min(self.width() / self.image.width(), self.height() / self.image.height())
        self._centre()
        self.zoomChanged.emit(self.zoom)
        self.update()

    def actual_size(self) -> None:
        self.fit_mode = False
        self.zoom = 1.0
        self._centre()
        self.zoomChanged.emit(self.zoom)
        self.update()

    def _centre(self) -> None:
        if self.image is None:
            return
        # whole pixels: at 1:1 an image pixel is one screen pixel, not two half ones
        self.offset = QPointF(round((self.width() - self.image.width() * self.zoom) / 2),
                              round((self.height() - self.image.height() * self.zoom) / 2))

    def image_pixel(self, pos: QPointF) -> tuple[int, int]:
        if self.image is None:
            return -1, -1
        x = (pos.x() - self.offset.x()) / self.zoom
        y = (pos.y() - self.offset.y()) / self.zoom
        if 0 <= x < self.image.width() and 0 <= y < self.image.height():
            return int(x), int(y)
        return -1, -1

    # --- events --------------------------------------------------------------------------

    def paintEvent(self, event) -> None:  # noqa: N802
        self.painted = True
        p = QPainter(self)
        p.fillRect(self.rect(), QColor(32, 33, 36))
        # A checker so the image edge is visible on dark backgrounds.
        if self.image is not None:
            target = QRectF(self.offset.x(), self.offset.y(), self.image.width() * self.zoom,
                            self.image.height() * self.zoom)
            p.setPen(QPen(QColor(70, 72, 78), 1))
            p.drawRect(target.adjusted(-1, -1, 0, 0))
            p.setRenderHint(QPainter.RenderHint.SmoothPixmapTransform, self.zoom < 1.0)
            self._draw_content(p, target)
            if self.dimmed:
                p.fillRect(target, QColor(20, 21, 24, 165))
        if self.message and self.dimmed:
            # The reason the image is stale, in a box at the top of the view.
            f = p.font()
            f.setPointSizeF(f.pointSizeF() * 1.15)
            f.setBold(True)
            p.setFont(f)
            flags = Qt.AlignmentFlag.AlignCenter | Qt.TextFlag.TextWordWrap
            room = self.rect().adjusted(16, 16, -16, -16)
            box = p.boundingRect(room, flags, self.message).adjusted(-14, -8, 14, 8)
            box.moveTop(room.top())
            p.setPen(Qt.PenStyle.NoPen)
            p.setBrush(QColor(0, 0, 0, 190))
            p.drawRoundedRect(box, 6, 6)
            p.setPen(QColor(255, 214, 102))
            p.drawText(box, flags, self.message)
        elif self.message:
            p.setPen(QColor(220, 220, 225))
            p.drawText(self.rect().adjusted(12, 12, -12, -12),
                       Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignTop, self.message)
        p.end()

    def _draw_content(self, p: QPainter, target: QRectF) -> None:
        """The image as shown: B (display or the panel's), and snapshot A per the mode."""
        b = self.display if self.display is not None else self.image
        a = self.compare_image
        if self.compare_mode == "a" and a is not None:
            p.drawImage(target, a)
            self._corner_label(p, target.topLeft(), "A", Qt.AlignmentFlag.AlignLeft)
            return
        p.drawImage(target, b)
        if not self.splitting():
            return
        x = self.divider_x()
        p.save()
        p.setClipRect(QRectF(target.left(), target.top(), x - target.left(), target.height()))
        p.drawImage(target, a)  # A in the same rectangle: the columns line up
        p.restore()
        p.save()
        p.setPen(QPen(QColor(255, 255, 255, 220), 1))
        p.drawLine(QPointF(x, target.top()), QPointF(x, target.bottom()))
        p.setBrush(QColor(255, 255, 255, 220))
        p.drawEllipse(QPointF(x, target.center().y()), 4.5, 4.5)
        p.restore()
        self._corner_label(p, QPointF(x, target.top()), "A", Qt.AlignmentFlag.AlignRight)
        self._corner_label(p, QPointF(x, target.top()), "B", Qt.AlignmentFlag.AlignLeft)

    def _corner_label(self, p: QPainter, at: QPointF, text: str, side) -> None:
        # a small tag just below the image's top edge, left or right of ``at``
        box = QRectF(0, 0, 18, 16)
        box.moveTop(at.y() + 4)
        if side == Qt.AlignmentFlag.AlignRight:
            box.moveRight(at.x() - 4)
        else:
            box.moveLeft(at.x() + 4)
        p.save()
        p.setPen(Qt.PenStyle.NoPen)
        p.setBrush(QColor(0, 0, 0, 150))
        p.drawRoundedRect(box, 3, 3)
        p.setPen(QColor(235, 235, 240))
        p.drawText(box, Qt.AlignmentFlag.AlignCenter, text)
        p.restore()

    def resizeEvent(self, event) -> None:  # noqa: N802
        if self.fit_mode:
            self.fit()
        super().resizeEvent(event)
        self.resized.emit()

    def wheelEvent(self, event) -> None:  # noqa: N802
        if self.image is None:
            return
        steps = event.angleDelta().y() / 120.0
        factor = math.pow(1.25, steps)
        new_zoom = min(max(self.zoom * factor, 0.05), 64.0)
        pos = event.position()
        # Keep the image point under the cursor fixed.
        self.offset = pos - (pos - self.offset) * (new_zoom / self.zoom)
        self.zoom = new_zoom
        self.fit_mode = False
        self.zoomChanged.emit(self.zoom)
        self.update()

    def _near_divider(self, pos: QPointF) -> bool:
        r = self.image_rect()
        return (self.splitting() and abs(pos.x() - self.divider_x()) <= self.SPLIT_GRAB_PX
                and r.top() <= pos.y() <= r.bottom())

    def mousePressEvent(self, event) -> None:  # noqa: N802
        if event.button() == Qt.MouseButton.LeftButton and self._near_divider(event.position()):
            self._split_drag = True  # the divider, not a pan
            return
        if event.button() in (Qt.MouseButton.LeftButton, Qt.MouseButton.MiddleButton):
            self._drag = event.position()
            self.setCursor(Qt.CursorShape.ClosedHandCursor)

    def mouseMoveEvent(self, event) -> None:  # noqa: N802
        if self._split_drag:
            r = self.image_rect()
            if r.width() > 0:
                self.set_split((event.position().x() - r.left()) / r.width())
        elif self._drag is None:
            if self._near_divider(event.position()):
                self.setCursor(Qt.CursorShape.SplitHCursor)
            else:
                self.unsetCursor()
        if self._drag is not None:
            self.offset += event.position() - self._drag
            self._drag = event.position()
            self.fit_mode = False
            self.update()
        self.hovered.emit(*self.image_pixel(event.position()))

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802
        self._drag = None
        self._split_drag = False
        self.unsetCursor()

    def leaveEvent(self, event) -> None:  # noqa: N802
        self.hovered.emit(-1, -1)
