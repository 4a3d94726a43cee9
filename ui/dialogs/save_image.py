"""Save Image: any resolution and AA, independent of the window, rendered off the GUI thread.

PNG / JPEG / TIFF are sRGB-encoded 8-bit; EXR and PFM keep 32-bit float linear radiance.
An EXR from the studio is multi-layer: ``R G B A`` (A = coverage, 0 on background) and
the depth (``Z``), normal (``N.x N.y N.z``) and object id (``object_id``) layers.

The dialog suggests ``<user output folder>/<document name>.png`` (:func:`user_output_dir`,
never the asset folder) and remembers the last size, samples, format and folder in the
window's QSettings. After a save, :class:`SavedNotice` says "Saved NAME" in the status
bar with a "Show in folder" button.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
from PySide6.QtCore import QObject, QStandardPaths, QThread, QTimer, QUrl, Signal
from PySide6.QtGui import QDesktopServices
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QMessageBox,
    QProgressDialog,
    QPushButton,
    QSpinBox,
    QToolButton,
    QWidget,
)

from crystal_studio.errors import CrystalStudioError
from crystal_studio.scene import Scene
from renderer import CancelToken

from ..worker import LIVE_THREADS

#: label → suffix
FORMATS = {
    "PNG (8-bit sRGB)": ".png",
    "JPEG (8-bit sRGB)": ".jpg",
    "TIFF (8-bit sRGB)": ".tif",
    "OpenEXR (32-bit float linear: RGBA, depth, normal, object id)": ".exr",
    "PFM (32-bit float, linear)": ".pfm",
}
#: Other spellings of the suffixes above.
SUFFIX_ALIASES = {".jpeg": ".jpg", ".tiff": ".tif"}
#: The AOV layers a studio EXR holds beside RGBA (:data:`crystal_studio.images.EXR_AOV_CHANNELS`).
EXR_LAYERS = ("depth", "normal", "object_id")
#: Set it to a folder to put the studio's images and batches there (tests do).
OUTPUT_DIR_ENV = "CRYSTAL_STUDIO_OUTPUT_DIR"
#: Where the dialog keeps what it remembers (keys under the window's QSettings).
SETTINGS_GROUP = "save_image"


def user_output_dir() -> Path:
    """The user's output folder: ``$CRYSTAL_STUDIO_OUTPUT_DIR``, else the Pictures folder's
    ``Crystal Studio`` (``~/Pictures/Crystal Studio``; the home folder's when there is no
    Pictures location). It may not exist yet: a save into it creates it."""
    env = os.environ.get(OUTPUT_DIR_ENV, "").strip()
    if env:
        return Path(env).expanduser()
    pictures = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.PicturesLocation)
    return Path(pictures or Path.home()) / "Crystal Studio"


def document_stem(name: str | None, default: str = "render") -> str:
    """A file-name stem for a document name: ``"scene.json"`` → ``"scene"``, a preset's
    path → its name; characters a file name cannot hold become ``_``."""
    stem = Path(str(name or "")).stem if name else ""
    stem = re.sub(r'[\\/:*?"<>|\x00-\x1f]', "_", stem).strip(" .")
    return stem or default


def unused_file(folder: Path, stem: str, suffix: str) -> Path:
    """``folder/stem.suffix``, or ``stem-2``, ``stem-3`` … when that file exists."""
    k, path = 1, folder / f"{stem}{suffix}"
    while path.exists():
        k += 1
        path = folder / f"{stem}-{k}{suffix}"
    return path


def _suffix(path: Path) -> str:
    s = path.suffix.lower()
    return SUFFIX_ALIASES.get(s, s)


def write_image(path: Path, rgb, alpha=None, aovs=None) -> Path:
    """Write by suffix through the domain's ``save_render`` (the CLI's writer too): 8-bit
    sRGB PNG / JPEG / TIFF, 32-bit float linear EXR / PFM, atomically. An EXR also gets
    ``alpha`` as its ``A`` channel and ``aovs`` as layers, in the one file."""
    from crystal_studio.images import save_render

    if _suffix(Path(path)) == ".exr":
        return save_render(path, rgb, aovs, alpha=alpha, sidecars=False)
    return save_render(path, rgb)


class _ExportThread(QThread):
    progress = Signal(int, int)
    done = Signal(str)
    failed = Signal(str)
    cancelled = Signal()

    def __init__(self, scene: Scene, path: Path, width: int, height: int, samples: int,
                 parent=None):
        super().__init__(parent)
        self.scene, self.path = scene, path
        self.width_, self.height_, self.samples = width, height, samples
        self.token = CancelToken()
        LIVE_THREADS.add(self)

    def run(self) -> None:
        from crystal_studio.api import render_progressive
        from crystal_studio.images import check_render_output

        final = None
        try:
            check_render_output(self.path)  # format, folder, writable: before the render
            for f in render_progressive(self.scene, self.width_, self.height_, self.samples,
                                        cancel=self.token, preview=False):
                self.progress.emit(f.samples, f.total_samples)
                if f.final:
                    final = f
            if final is None:
                self.cancelled.emit()
                return
            if _suffix(self.path) == ".exr":  # the AOVs are computed here, when read
                aovs = {name: np.asarray(final.aovs[name]) for name in EXR_LAYERS}
                write_image(self.path, final.rgb, final.alpha, aovs)
            else:
                write_image(self.path, final.rgb)
        except CrystalStudioError as exc:
            self.failed.emit(str(exc))
            return
        except OSError as exc:
            self.failed.emit(f"{self.path}: cannot write: {exc}")
            return
        self.done.emit(str(self.path))


class ImageExport(QObject):
    """One Save Image job with an (optional) cancellable progress dialog.

    Signals: ``finished(ok: bool, message: str)`` — the path written, or why not.
    """

    finished = Signal(bool, str)

    def __init__(self, scene: Scene, path, width: int, height: int, samples: int,
                 parent: QWidget | None = None, show_progress: bool = True):
        super().__init__(parent)
        self.path = Path(path)
        self.thread = _ExportThread(scene, self.path, width, height, samples, self)
        self.dialog = None
        if show_progress:
            self.dialog = QProgressDialog(
                f"Rendering {width}×{height} at {samples} spp…", "Cancel", 0, samples, parent)
            self.dialog.setWindowTitle("Save Image")
            self.dialog.setMinimumDuration(300)
            self.dialog.canceled.connect(self.cancel)
        self.thread.progress.connect(self._progress)
        self.thread.done.connect(lambda p: self._end(True, p))
        self.thread.failed.connect(lambda m: self._end(False, m))
        self.thread.cancelled.connect(lambda: self._end(False, "cancelled"))
        self.result: tuple[bool, str] | None = None

    def start(self) -> None:
        self.thread.start()

    def cancel(self) -> None:
        self.thread.token.cancel()

    def stop(self) -> None:
        self.cancel()
        self.thread.wait(10000)

    def _progress(self, s: int, total: int) -> None:
        if self.dialog is not None:
            self.dialog.setMaximum(total)
            self.dialog.setValue(s)

    def _end(self, ok: bool, message: str) -> None:
        self.thread.wait()
        if self.dialog is not None:
            self.dialog.reset()
            self.dialog.deleteLater()
            self.dialog = None
        self.result = (ok, message)
        self.finished.emit(ok, message)


class SaveImageDialog(QDialog):
    """Asks for file, format, resolution and AA samples.

    Parameters
    ----------
    scene : Scene
        Its size and AA are the first defaults.
    name : str
        The document's name: the suggested file is ``<folder>/<name>.<format>``.
    settings : QSettings, optional
        What the last save chose (size, samples, format, folder) is read from and, on
        accept, written to it.
    """

    def __init__(self, scene: Scene, name: str = "render", settings=None, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Save Image")
        self.setObjectName("saveImageDialog")
        self.settings = settings
        self.stem = document_stem(name)
        #: Ask before replacing an existing file (a test may turn it off).
        self.confirm_overwrite = True
        self._browsed: Path | None = None
        form = QFormLayout(self)
        self.width_spin = QSpinBox()
        self.height_spin = QSpinBox()
        width = self._remembered("width", scene.image.width)
        height = self._remembered("height", scene.image.height)
        for s, v in ((self.width_spin, width), (self.height_spin, height)):
            s.setRange(1, 16384)
            s.setValue(v)
            s.setSuffix(" px")
        size = QHBoxLayout()
        size.addWidget(self.width_spin)
        size.addWidget(QLabel("×"))
        size.addWidget(self.height_spin)
        presets = QComboBox()
        presets.addItems(["scene size", "1920×1080", "2560×1440", "3840×2160", "1600×1600",
                          "4096×4096"])
        presets.activated.connect(lambda i: self._size_preset(presets.itemText(i), scene))
        size.addWidget(presets)
        form.addRow("Resolution", size)
        self.samples = QSpinBox()
        self.samples.setRange(1, 4096)
        self.samples.setValue(self._remembered("samples",
                                               max(scene.shading.antialiasing.samples, 16)))
        self.samples.setSuffix(" spp")
        form.addRow("Anti-aliasing", self.samples)
        self.format = QComboBox()
        self.format.addItems(list(FORMATS))
        suffix = self._value("format", ".png")
        label = next((k for k, v in FORMATS.items() if v == suffix), "PNG (8-bit sRGB)")
        self.format.setCurrentText(label)
        self.format.currentTextChanged.connect(self._format_changed)
        form.addRow("Format", self.format)
        folder = Path(self._value("folder", "") or user_output_dir())
        if not folder.is_dir() and folder != user_output_dir():
            folder = user_output_dir()  # the remembered folder is gone
        self.path = QLineEdit(str(unused_file(folder, self.stem, FORMATS[label])))
        self.path.setObjectName("saveImagePath")
        browse = QPushButton("Browse…")
        browse.clicked.connect(self._browse)
        row = QHBoxLayout()
        row.addWidget(self.path, 1)
        row.addWidget(browse)
        form.addRow("File", row)
        self.error = QLabel()
        self.error.setObjectName("saveImageError")
        self.error.setWordWrap(True)
        self.error.setStyleSheet("color: #e05050;")
        self.error.hide()
        form.addRow(self.error)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Save
                                   | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        self.buttons = buttons
        form.addRow(buttons)
        self.setMinimumWidth(560)

    # --- memory ---------------------------------------------------------------------------

    def _value(self, key: str, default):
        if self.settings is None:
            return default
        v = self.settings.value(f"{SETTINGS_GROUP}/{key}", default)
        return default if v is None else v

    def _remembered(self, key: str, default: int) -> int:
        try:
            return max(1, int(self._value(key, default)))
        except (TypeError, ValueError):
            return default

    def remember(self) -> None:
        """Keep size, samples, format and folder for the next Save Image."""
        if self.settings is None:
            return
        path, w, h, n = self.values()
        for key, value in (("width", w), ("height", h), ("samples", n),
                           ("format", _suffix(path)), ("folder", str(path.parent))):
            self.settings.setValue(f"{SETTINGS_GROUP}/{key}", value)

    # --- editing --------------------------------------------------------------------------

    def _size_preset(self, text: str, scene: Scene) -> None:
        if "×" in text:
            w, h = (int(v) for v in text.split("×"))
        else:
            w, h = scene.image.width, scene.image.height
        self.width_spin.setValue(w)
        self.height_spin.setValue(h)

    def _format_changed(self, label: str) -> None:
        p = Path(self.path.text())
        self.path.setText(str(p.with_suffix(FORMATS[label])))

    def _browse(self) -> None:
        suffix = FORMATS[self.format.currentText()]
        name, _ = QFileDialog.getSaveFileName(self, "Save Image", self.path.text(),
                                              f"{self.format.currentText()} (*{suffix})")
        if name:
            self.path.setText(name)
            self._browsed = Path(name)  # the file dialog asked about replacing it

    def values(self) -> tuple[Path, int, int, int]:
        p = Path(self.path.text().strip()).expanduser()
        if p.suffix.lower() not in FORMATS.values() and p.suffix.lower() not in SUFFIX_ALIASES:
            p = p.with_suffix(FORMATS[self.format.currentText()])
        return p, self.width_spin.value(), self.height_spin.value(), self.samples.value()

    def accept(self) -> None:
        """Close only for a file that can be written: the default folder is made, any
        other must exist; an existing file is replaced only when the user says so."""
        from crystal_studio.images import check_render_output

        path = self.values()[0]
        if not self.path.text().strip() or not path.name:
            self._refuse("File: expected a file name to write")
            return
        try:
            if path.parent == user_output_dir():
                path.parent.mkdir(parents=True, exist_ok=True)
            check_render_output(path)
        except CrystalStudioError as exc:
            self._refuse(str(exc))
            return
        except OSError as exc:
            self._refuse(f"{path.parent}: cannot create the folder: {exc.strerror or exc}")
            return
        if self.confirm_overwrite and path.exists() and path != self._browsed:
            answer = QMessageBox.question(
                self, "Save Image", f"{path.name} exists in {path.parent}. Replace it?",
                QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
                QMessageBox.StandardButton.No)
            if answer != QMessageBox.StandardButton.Yes:
                return
        self.error.hide()
        self.remember()
        super().accept()

    def _refuse(self, message: str) -> None:
        self.error.setText(message)
        self.error.show()


class SavedNotice(QWidget):
    """"Saved NAME — Show in folder": a non-modal note for the status bar.

    It stays :data:`SHOW_MS` milliseconds (or until the next save replaces it); its
    button opens the folder of the file in the desktop's file manager.
    """

    SHOW_MS = 15000

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setObjectName("savedNotice")
        self.path: Path | None = None
        row = QHBoxLayout(self)
        row.setContentsMargins(4, 0, 4, 0)
        self.label = QLabel()
        self.label.setObjectName("savedNoticeLabel")
        self.button = QToolButton()
        self.button.setText("Show in folder")
        self.button.setObjectName("showInFolder")
        self.button.clicked.connect(self.show_folder)
        close = QToolButton()
        close.setText("×")
        close.setToolTip("Dismiss")
        close.setAutoRaise(True)
        close.clicked.connect(self.hide)
        row.addWidget(self.label)
        row.addWidget(self.button)
        row.addWidget(close)
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.timeout.connect(self.hide)
        self.hide()

    def show_saved(self, path) -> None:
        """Say that ``path`` was written, with its full path as the tooltip."""
        self.path = Path(path)
        self.label.setText(f"Saved {self.path.name} —")
        self.label.setToolTip(str(self.path))
        self.button.setToolTip(f"Open {self.path.parent}")
        self.show()
        self._timer.start(self.SHOW_MS)

    def folder_url(self) -> QUrl:
        """The URL "Show in folder" opens: the saved file's folder."""
        if self.path is None:
            return QUrl()
        return QUrl.fromLocalFile(os.fspath(self.path.resolve().parent))

    def show_folder(self) -> bool:
        """Open the folder in the desktop's file manager."""
        url = self.folder_url()
        return bool(url.isValid()) and QDesktopServices.openUrl(url)
