"""The image view of the render panel: one QImage with zoom about the cursor, pan and fit."""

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
        self.painted = False  # set by the first paint (the main window waits for it)

    # --- state ---------------------------------------------------------------------------

    def set_image(self, image: QImage) -> None:
        size_changed = self.image is None or self.image.size() != image.size()
        self.image = image
        if self.fit_mode or size_changed:
            self.fit() if self.fit_mode else self._centre()
        self.update()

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
        self.offset = QPointF((self.width() - self.image.width() * self.zoom) / 2,
                              (self.height() - self.image.height() * self.zoom) / 2)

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
            p.drawImage(target, self.image)
        if self.message:
            p.setPen(QColor(220, 220, 225))
            p.drawText(self.rect().adjusted(12, 12, -12, -12),
                       Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignTop, self.message)
        p.end()

    def resizeEvent(self, event) -> None:  # noqa: N802
        if self.fit_mode:
            self.fit()
        super().resizeEvent(event)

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

    def mousePressEvent(self, event) -> None:  # noqa: N802
        if event.button() in (Qt.MouseButton.LeftButton, Qt.MouseButton.MiddleButton):
            self._drag = event.position()
            self.setCursor(Qt.CursorShape.ClosedHandCursor)

    def mouseMoveEvent(self, event) -> None:  # noqa: N802
        if self._drag is not None:
            self.offset += event.position() - self._drag
            self._drag = event.position()
            self.fit_mode = False
            self.update()
        self.hovered.emit(*self.image_pixel(event.position()))

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802
        self._drag = None
        self.unsetCursor()

    def leaveEvent(self, event) -> None:  # noqa: N802
        self.hovered.emit(-1, -1)
