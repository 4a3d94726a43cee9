"""The UV layout view of the mesh inspector.

Islands drawn flat (triangle wireframe over a faint fill), UV seam edges in
yellow (both sides of every seam, from :func:`crystal_studio.glyphs.seam_half_edges`),
left-handed triangles (tangent sign -1, mirrored UVs) tinted magenta, over the
object's normal map or colour texture placed as the renderer samples it (the
map's scale / offset / rotation, tiled when it repeats). Wheel zooms about the
cursor, dragging pans, double-click (or F) fits.

Drawing stays fast for 100k+ triangles: each layer is one ``QPainterPath``
built straight from the arrays (:func:`segments_path` writes Qt's binary path
format and streams it in, no Python loop per edge), painted with cosmetic pens
into a cached image; panning and zooming move the cached image and repaint it
once the view is still.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PySide6.QtCore import QByteArray, QDataStream, QIODevice, QPointF, QRectF, Qt, QTimer
from PySide6.QtGui import (
    QBrush,
    QColor,
    QImage,
    QPainter,
    QPainterPath,
    QPen,
    QTransform,
)
from PySide6.QtWidgets import QWidget

from crystal_studio import glyphs
from crystal_studio.mesh import Mesh

SEAM = QColor("#ffd60a")
FLIP = QColor(255, 45, 212, 120)
FILL = QColor(120, 170, 255, 34)
WIRE = QColor(230, 236, 255, 150)
BACKGROUND = QColor("#1e1f23")
TILE = QColor(255, 255, 255, 40)
#: Re-render the cached layers this long after the view stopped moving (ms).
SETTLE_MS = 60
MAX_TILES = 64

_PATH_DTYPE = np.dtype([("type", ">i4"), ("x", ">f8"), ("y", ">f8")])
_MOVE, _LINE = 0, 1


def _path_from_elements(types: np.ndarray, xy: np.ndarray, winding: bool) -> QPainterPath:
    """A QPainterPath with the given element types and points, through QDataStream.

    Qt's stream format of a path: int32 element count, then per element int32
    type, float64 x, float64 y, then int32 start of the current subpath and int32
    fill rule (all big-endian).
    """
    n = len(types)
    path = QPainterPath()
    if n == 0:
        return path
    rec = np.empty(n, _PATH_DTYPE)
    rec["type"] = types
    rec["x"] = xy[:, 0]
    rec["y"] = xy[:, 1]
    head = np.array([n], ">i4").tobytes()
    tail = np.array([int(np.flatnonzero(types == _MOVE)[-1]), 1 if winding else 0],
                    ">i4").tobytes()
    data = QByteArray(head + rec.tobytes() + tail)
    stream = QDataStream(data, QIODevice.OpenModeFlag.ReadOnly)
    stream >> path
    return path


def segments_path(a: np.ndarray, b: np.ndarray) -> QPainterPath:
    """One path of K separate line segments a[k] → b[k] ((K, 2) points)."""
    k = len(a)
    types = np.tile(np.array([_MOVE, _LINE], np.int32), k)
    xy = np.empty((2 * k, 2), np.float64)
    xy[0::2], xy[1::2] = a, b
    return _path_from_elements(types, xy, winding=False)


def triangles_path(corners: np.ndarray) -> QPainterPath:
    """One (winding-filled) path of closed triangles ((M, 3, 2) points)."""
    m = len(corners)
    types = np.tile(np.array([_MOVE, _LINE, _LINE, _LINE], np.int32), m)
    xy = np.concatenate([corners, corners[:, :1]], axis=1).reshape(-1, 2).astype(np.float64)
    return _path_from_elements(types, xy, winding=True)


@dataclass(frozen=True)
class UVLayout:
    """The arrays the view draws, in view coordinates (x = u, y = 1 - v: image rows down).

    ``edges`` (E, 2, 2) unique triangle edges, ``seams`` (S, 2, 2) seam half-edges,
    ``flipped`` (F, 3, 2) and ``regular`` (R, 3, 2) triangles, ``bounds`` (x0, y0,
    x1, y1) of every uv, and counts for the legend.
    """

    edges: np.ndarray
    seams: np.ndarray
    flipped: np.ndarray
    regular: np.ndarray
    bounds: tuple[float, float, float, float]
    triangle_count: int
    seam_count: int
    flip_count: int


def uv_layout(mesh: Mesh, frames=None) -> UVLayout | None:
    """The layout of a mesh's UVs (None without UVs). ``frames``: its TangentFrames,
    for the left-handed triangles (see :func:`crystal_studio.glyphs.flipped_triangles`)."""
    if mesh.uvs is None:
        return None
    q = mesh.uvs.astype(np.float64).copy()
    q[:, 1] = 1.0 - q[:, 1]
    tri = mesh.triangles.astype(np.int64)
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    e = np.sort(e, axis=1)
    n = max(len(q), 1)
    e = np.unique(e[:, 0] * n + e[:, 1])
    e = np.stack([e // n, e % n], axis=1)
    half = glyphs.seam_half_edges(mesh)
    f, c = np.nonzero(half)
    seams = np.stack([q[tri[f, c]], q[tri[f, (c + 1) % 3]]], axis=1)
    flip = np.zeros(len(tri), bool)
    if frames is not None:
        flip[glyphs.flipped_triangles(frames)] = True
    corners = q[tri]
    if len(q):
        lo, hi = q.min(axis=0), q.max(axis=0)
        bounds = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    else:
        bounds = (0.0, 0.0, 1.0, 1.0)
    return UVLayout(np.stack([q[e[:, 0]], q[e[:, 1]]], axis=1), seams, corners[flip],
                    corners[~flip], bounds, int(len(tri)), int(len(glyphs.uv_seam_edges(mesh))),
                    int(flip.sum()))


def layout_paths(layout: UVLayout) -> dict[str, QPainterPath]:
    """The painter paths of a layout's layers (plain values: any thread may build them)."""
    return {
        "wire": segments_path(layout.edges[:, 0], layout.edges[:, 1]),
        "seams": segments_path(layout.seams[:, 0], layout.seams[:, 1]),
        "flips": triangles_path(layout.flipped),
        "fill": triangles_path(layout.regular),
    }


def load_background(path: str | Path) -> QImage | None:
    """An image file as a QImage, pixels as stored (a normal map stays its colours)."""
    from PIL import Image

    try:
        with Image.open(path) as im:
            rgb = np.ascontiguousarray(np.asarray(im.convert("RGB")))
    except (OSError, ValueError):
        return None
    h, w, _ = rgb.shape
    return QImage(rgb.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()


def map_placement(scale=(1.0, 1.0), offset=(0.0, 0.0), rotation_deg=0.0) -> QTransform:
    """Image square (0..1, rows down) → mesh-UV view coordinates, for a map sampled at
    uv' = R(θ)(diag(scale)·uv + offset - c) + c, c = (0.5, 0.5)
    (:func:`renderer.transforms.uv_affine`)."""
    cs, sn = math.cos(math.radians(rotation_deg)), math.sin(math.radians(rotation_deg))
    su, sv = float(scale[0]), float(scale[1])
    lin = np.array([[cs, -sn], [sn, cs]]) @ np.diag([su, sv])
    t = np.array([[cs, -sn], [sn, cs]]) @ (np.asarray(offset, np.float64) - 0.5) + 0.5
    a = np.eye(3)
    a[:2, :2], a[:2, 2] = lin, t
    # view (x, y) = (u, 1 - v): F = [[1, 0, 0], [0, -1, 1], [0, 0, 1]] (its own inverse)
    flip = np.array([[1.0, 0, 0], [0, -1, 1], [0, 0, 1]])
    m = flip @ np.linalg.inv(a) @ flip  # image (x', y') → view (x, y)
    # QTransform(m11, m12, m21, m22, dx, dy) maps x' = m11 x + m21 y + dx.
    return QTransform(m[0, 0], m[1, 0], m[0, 1], m[1, 1], m[0, 2], m[1, 2])


class UVView(QWidget):
    """Custom-painted UV layout with zoom and pan.

    Call :meth:`set_layout` with a :class:`UVLayout` (or None) and
    :meth:`set_background` with an image, its placement and whether it repeats.
    """

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setObjectName("uvView")
        self.setMinimumSize(160, 120)
        self.setMouseTracking(True)
        self.setFocusPolicy(Qt.FocusPolicy.ClickFocus)
        self.layout_data: UVLayout | None = None
        self.message = "no mesh"
        self.background: QImage | None = None
        self.background_placement = QTransform()
        self.background_repeat = True
        self.show_wire = self.show_seams = self.show_flips = self.show_fill = True
        self.zoom = 1.0
        self.centre = QPointF(0.5, 0.5)
        self._paths: dict[str, QPainterPath] = {}
        self._cache: QImage | None = None
        self._cache_key = None
        self._drag: QPointF | None = None
        self._settle = QTimer(self, singleShot=True, interval=SETTLE_MS)
        self._settle.timeout.connect(self.update)
        self.cursor_uv: tuple[float, float] | None = None

    # --- data ----------------------------------------------------------------------------

    def set_layout(self, layout: UVLayout | None, message: str = "", fit: bool = True,
                   paths: dict | None = None) -> None:
        """Show ``layout``; ``paths`` from :func:`layout_paths` when built elsewhere (a
        worker thread), else they are built here."""
        self.layout_data = layout
        self.message = message
        self._paths = {}
        if layout is not None:
            self._paths = paths if paths is not None else layout_paths(layout)
        self._cache = None
        if fit:
            self.fit()
        self.update()

    def set_background(self, image: QImage | None, placement: QTransform | None = None,
                       repeat: bool = True) -> None:
        self.background = image
        self.background_placement = placement or QTransform()
        self.background_repeat = repeat
        self.update()

    def set_layers(self, **on: bool) -> None:
        """Switch layers: ``wire``, ``seams``, ``flips``, ``fill``."""
        for k, v in on.items():
            setattr(self, f"show_{k}", bool(v))
        self._cache = None
        self.update()

    # --- view ----------------------------------------------------------------------------

    def _content_rect(self) -> QRectF:
        x0, y0, x1, y1 = (0.0, 0.0, 1.0, 1.0)
        if self.layout_data is not None:
            bx0, by0, bx1, by1 = self.layout_data.bounds
            x0, y0, x1, y1 = min(x0, bx0), min(y0, by0), max(x1, bx1), max(y1, by1)
        return QRectF(QPointF(x0, y0), QPointF(x1, y1))

    def fit(self) -> None:
        r = self._content_rect()
        w, h = max(self.width(), 1), max(self.height(), 1)
        self.zoom = 0.94 * min(w / max(r.width(), 1e-9), h / max(r.height(), 1e-9))
        self.centre = r.center()
        self.update()

    def view_transform(self, w: int | None = None, h: int | None = None) -> QTransform:
        """View coordinates (u, 1 - v) → widget pixels."""
        w = self.width() if w is None else w
        h = self.height() if h is None else h
        t = QTransform()
        t.translate(w / 2, h / 2)
        t.scale(self.zoom, self.zoom)
        t.translate(-self.centre.x(), -self.centre.y())
        return t

    def to_uv(self, pos: QPointF) -> tuple[float, float]:
        inv, _ = self.view_transform().inverted()
        p = inv.map(QPointF(pos))
        return p.x(), 1.0 - p.y()

    def wheelEvent(self, event) -> None:  # noqa: N802
        steps = event.angleDelta().y() / 120.0
        if not steps:
            return
        pos = event.position()
        inv, _ = self.view_transform().inverted()
        before = inv.map(pos)
        self.zoom = float(np.clip(self.zoom * 1.2 ** steps, 1.0, 1e6))
        inv, _ = self.view_transform().inverted()
        after = inv.map(pos)
        self.centre += before - after
        self._moved()

    def mousePressEvent(self, event) -> None:  # noqa: N802
        self._drag = event.position()
        self.setCursor(Qt.CursorShape.ClosedHandCursor)

    def mouseMoveEvent(self, event) -> None:  # noqa: N802
        self.cursor_uv = self.to_uv(event.position())
        if self._drag is not None:
            d = event.position() - self._drag
            self._drag = event.position()
            self.centre -= QPointF(d.x() / self.zoom, d.y() / self.zoom)
            self._moved()
        u, v = self.cursor_uv
        self.setToolTip(f"u {u:.4f}  v {v:.4f}")

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802
        self._drag = None
        self.unsetCursor()

    def mouseDoubleClickEvent(self, event) -> None:  # noqa: N802
        self.fit()

    def keyPressEvent(self, event) -> None:  # noqa: N802
        if event.key() == Qt.Key.Key_F:
            self.fit()
        else:
            super().keyPressEvent(event)

    def resizeEvent(self, event) -> None:  # noqa: N802
        super().resizeEvent(event)
        self._cache = None

    # --- painting ------------------------------------------------------------------------

    def _paint_background(self, p: QPainter, xf: QTransform, w: int, h: int) -> None:
        p.fillRect(0, 0, w, h, BACKGROUND)
        img = self.background
        if img is not None and not img.isNull():
            place = self.background_placement
            unit = QRectF(0, 0, 1, 1)
            tiles = [(0, 0)]
            if self.background_repeat:
                inv, ok = place.inverted()
                visible = xf.inverted()[0].mapRect(QRectF(0, 0, w, h))
                r = inv.mapRect(visible) if ok else unit
                i0, i1 = math.floor(r.left()), math.ceil(r.right())
                j0, j1 = math.floor(r.top()), math.ceil(r.bottom())
                if (i1 - i0) * (j1 - j0) <= MAX_TILES:
                    tiles = [(i, j) for i in range(i0, i1) for j in range(j0, j1)]
            p.save()
            p.setRenderHint(QPainter.RenderHint.SmoothPixmapTransform, self._drag is None)
            for i, j in tiles:
                t = QTransform()
                t.translate(i, j)
                t.scale(1.0 / img.width(), 1.0 / img.height())
                p.setTransform(t * place * xf)
                p.setOpacity(0.85 if (i, j) == (0, 0) else 0.3)
                p.drawImage(0, 0, img)
            p.restore()
        # the 0..1 square
        p.save()
        p.setTransform(xf)
        pen = QPen(TILE, 1.0)
        pen.setCosmetic(True)
        pen.setStyle(Qt.PenStyle.DashLine)
        p.setPen(pen)
        p.setBrush(Qt.BrushStyle.NoBrush)
        p.drawRect(QRectF(0, 0, 1, 1))
        p.restore()

    def _render_layers(self, w: int, h: int, xf: QTransform, dpr: float = 1.0) -> QImage:
        img = QImage(int(w * dpr), int(h * dpr), QImage.Format.Format_ARGB32_Premultiplied)
        img.setDevicePixelRatio(dpr)
        img.fill(Qt.GlobalColor.transparent)
        if not self._paths:
            return img
        p = QPainter(img)
        p.setTransform(xf)
        p.setRenderHint(QPainter.RenderHint.Antialiasing, self.layout_data.triangle_count < 60000)
        p.setPen(Qt.PenStyle.NoPen)
        if self.show_fill:
            p.setBrush(QBrush(FILL))
            p.drawPath(self._paths["fill"])
        if self.show_flips:
            p.setBrush(QBrush(FLIP))
            p.drawPath(self._paths["flips"])
        p.setBrush(Qt.BrushStyle.NoBrush)
        if self.show_wire:
            pen = QPen(WIRE, 0.0 if self.layout_data.triangle_count > 20000 else 1.0)
            pen.setCosmetic(True)
            p.setPen(pen)
            p.drawPath(self._paths["wire"])
        if self.show_seams:
            pen = QPen(SEAM, 2.0)
            pen.setCosmetic(True)
            p.setPen(pen)
            p.drawPath(self._paths["seams"])
        p.end()
        return img

    def _key(self, w, h):
        xf = self.view_transform(w, h)
        return (w, h, xf.m11(), xf.m31(), xf.m32(), self.show_wire, self.show_seams,
                self.show_flips, self.show_fill, id(self.layout_data))

    def _moved(self) -> None:
        """The view changed: show the cached layers moved until it settles."""
        self._settle.start()
        self.update()

    def paintEvent(self, event) -> None:  # noqa: N802
        w, h = self.width(), self.height()
        xf = self.view_transform(w, h)
        p = QPainter(self)
        self._paint_background(p, xf, w, h)
        key = self._key(w, h)
        if self._cache is None or (self._cache_key != key and not self._settle.isActive()):
            self._cache = self._render_layers(w, h, xf, self.devicePixelRatioF())
            self._cache_key, self._cache_xf = key, xf
        if self._cache_key == key:
            p.drawImage(0, 0, self._cache)
        else:  # moving: the cached layers where they are now
            inv, _ = self._cache_xf.inverted()
            p.setTransform(inv * xf)
            p.drawImage(0, 0, self._cache)
            p.resetTransform()
        if self.layout_data is None:
            p.setPen(QColor("#aab"))
            p.drawText(self.rect(), Qt.AlignmentFlag.AlignCenter, self.message or "no UVs")
        p.end()

    def render_image(self, w: int, h: int, background: bool = True) -> QImage:
        """The view as an image of w×h pixels, fitted (for tests and export)."""
        saved = (self.zoom, QPointF(self.centre))
        r = self._content_rect()
        self.zoom = 0.94 * min(w / max(r.width(), 1e-9), h / max(r.height(), 1e-9))
        self.centre = r.center()
        xf = self.view_transform(w, h)
        out = QImage(w, h, QImage.Format.Format_ARGB32_Premultiplied)
        p = QPainter(out)
        if background:
            self._paint_background(p, xf, w, h)
        else:
            p.fillRect(0, 0, w, h, BACKGROUND)
        p.drawImage(0, 0, self._render_layers(w, h, xf))
        p.end()
        self.zoom, self.centre = saved
        return out
