"""Presets dock: bundled and user presets with thumbnails; a click applies one at once."""

from __future__ import annotations

import os
from pathlib import Path

from PySide6.QtCore import QSize, QStandardPaths, Qt, QThread, Signal
from PySide6.QtGui import QColor, QIcon, QImage, QPixmap
from PySide6.QtWidgets import QDockWidget, QListWidget, QListWidgetItem, QVBoxLayout, QWidget

from crystal_studio.api import load_scene, render
from crystal_studio.errors import CrystalStudioError
from crystal_studio.presets import list_presets, preset_description, preset_path
from crystal_studio.resources import PRESETS_DIR
from renderer import CancelToken

from ..worker import LIVE_THREADS, rgb_to_qimage

THUMB = 96


def user_preset_dir() -> Path:
    """Where exported presets go (``CRYSTAL_STUDIO_USER_PRESETS`` overrides)."""
    env = os.environ.get("CRYSTAL_STUDIO_USER_PRESETS")
    if env:
        return Path(env)
    base = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppDataLocation)
    return Path(base or Path.home() / ".crystal-studio") / "presets"


def thumbnail_cache_dir() -> Path:
    base = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.CacheLocation)
    return Path(base or Path.home() / ".cache" / "crystal-studio") / "thumbnails"


def square_thumbnail(image: QImage, size: int = THUMB) -> QImage:
    """The centre square of ``image`` scaled to ``size`` × ``size``."""
    side = min(image.width(), image.height())
    crop = image.copy((image.width() - side) // 2, (image.height() - side) // 2, side, side)
    return crop.scaled(size, size, Qt.AspectRatioMode.IgnoreAspectRatio,
                       Qt.TransformationMode.SmoothTransformation)


def store_thumbnail(scene_hash: str, image: QImage) -> Path | None:
    """Put a preset's thumbnail in the cache the dock reads (atomically); None on failure."""
    cache = thumbnail_cache_dir()
    png = cache / f"{scene_hash}_{THUMB}.png"
    tmp = png.with_suffix(".tmp.png")
    try:
        cache.mkdir(parents=True, exist_ok=True)
        if not square_thumbnail(image).save(str(tmp), "PNG"):
            return None
        os.replace(tmp, png)
    except OSError:
        return None
    return png


class ThumbnailThread(QThread):
    """Renders small previews of presets one after the other; ``ready(key, QImage)``."""

    ready = Signal(str, object)

    def __init__(self, items: list[tuple[str, Path]], parent=None):
        super().__init__(parent)
        self.items = items
        self.token = CancelToken()
        LIVE_THREADS.add(self)

    def stop(self) -> None:
        self.token.cancel()
        self.wait(10000)

    def run(self) -> None:
        cache = thumbnail_cache_dir()
        for key, path in self.items:
            if self.token.cancelled:
                return
            bundled = PRESETS_DIR / "thumbnails" / f"{Path(path).stem}.png"
            if key.startswith("bundled:") and bundled.is_file():
                self.ready.emit(key, QImage(str(bundled)))  # shipped with the preset
                continue
            try:
                scene = load_scene(path)
                png = cache / f"{scene.content_hash()}_{THUMB}.png"
                if png.exists():
                    self.ready.emit(key, QImage(str(png)))
                    continue
                frame = render(scene, THUMB, THUMB, 1, cancel=self.token)
            except CrystalStudioError:
                continue
            if frame is None:
                return
            img = rgb_to_qimage(frame.rgb)
            try:
                cache.mkdir(parents=True, exist_ok=True)
                img.save(str(png))
            except OSError:
                pass
            self.ready.emit(key, img)


class PresetsDock(QDockWidget):
    """Signals: ``presetChosen(str key, Path path)`` as soon as an item is clicked."""

    presetChosen = Signal(str, object)

    def __init__(self, parent=None):
        super().__init__("Presets", parent)
        self.setObjectName("dockPresets")
        self.list = QListWidget()
        self.list.setObjectName("presetList")
        self.list.setViewMode(QListWidget.ViewMode.IconMode)
        self.list.setIconSize(QSize(THUMB, THUMB))
        self.list.setGridSize(QSize(THUMB + 28, THUMB + 40))
        self.list.setResizeMode(QListWidget.ResizeMode.Adjust)
        self.list.setFlow(QListWidget.Flow.LeftToRight)
        self.list.setMovement(QListWidget.Movement.Static)
        self.list.setWordWrap(True)
        self.list.itemClicked.connect(self._clicked)
        self.list.itemActivated.connect(self._clicked)
        holder = QWidget()
        lay = QVBoxLayout(holder)
        lay.setContentsMargins(2, 2, 2, 2)
        lay.addWidget(self.list)
        self.setWidget(holder)
        self.setMinimumWidth(2 * (THUMB + 28) + 30)  # two columns and a scroll bar
        self.thread_: ThumbnailThread | None = None
        self.items: dict[str, QListWidgetItem] = {}
        self.reload()

    def entries(self) -> list[tuple[str, str, Path]]:
        """(key, label, path) of every preset: bundled first, then the user's."""
        out = [(f"bundled:{n}", n, preset_path(n)) for n in list_presets()]
        udir = user_preset_dir()
        if udir.is_dir():
            out += [(f"user:{p.stem}", f"{p.stem} (mine)", p) for p in sorted(udir.glob("*.json"))]
        return out

    def reload(self) -> None:
        self.stop()
        self.list.clear()
        self.items = {}
        placeholder = QPixmap(THUMB, THUMB)
        placeholder.fill(QColor("#303238"))
        todo = []
        for key, label, path in self.entries():
            # a zero-width space after each hyphen lets long names wrap there
            item = QListWidgetItem(QIcon(placeholder), label.replace("-", "-\u200b"))
            item.setData(Qt.ItemDataRole.UserRole, (key, str(path)))
            desc = preset_description(label) if key.startswith("bundled:") else ""
            item.setToolTip(f"<b>{label}</b><br>{desc}<br><i>{path}</i>")
            item.setTextAlignment(Qt.AlignmentFlag.AlignHCenter | Qt.AlignmentFlag.AlignTop)
            self.list.addItem(item)
            self.items[key] = item
            todo.append((key, path))
        self.thread_ = ThumbnailThread(todo, self)
        self.thread_.ready.connect(self._thumb)
        self.thread_.start(QThread.Priority.LowPriority)

    def _thumb(self, key: str, image) -> None:
        item = self.items.get(key)
        if item is not None and not image.isNull():
            item.setIcon(QIcon(QPixmap.fromImage(image)))

    def _clicked(self, item: QListWidgetItem) -> None:
        key, path = item.data(Qt.ItemDataRole.UserRole)
        self.presetChosen.emit(key, Path(path))

    def stop(self) -> None:
        if self.thread_ is not None:
            self.thread_.stop()
            self.thread_ = None
