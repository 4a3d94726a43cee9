"""Save Image: any resolution and AA, independent of the window, rendered off the GUI thread.

PNG / JPEG / TIFF are sRGB-encoded 8-bit; EXR and PFM keep 32-bit float linear radiance.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QObject, QThread, Signal
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QProgressDialog,
    QPushButton,
    QSpinBox,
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
    "OpenEXR (32-bit float, linear)": ".exr",
    "PFM (32-bit float, linear)": ".pfm",
}


def write_image(path: Path, rgb) -> Path:
    """Write by suffix through the domain's ``save_render`` (the CLI's writer too): 8-bit
    sRGB PNG / JPEG / TIFF, 32-bit float linear EXR / PFM, atomically."""
    from crystal_studio.images import save_render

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
    """Asks for file, format, resolution and AA samples."""

    def __init__(self, scene: Scene, default_dir: str = "", parent=None):
        super().__init__(parent)
        self.setWindowTitle("Save Image")
        self.setObjectName("saveImageDialog")
        form = QFormLayout(self)
        self.width_spin = QSpinBox()
        self.height_spin = QSpinBox()
        for s, v in ((self.width_spin, scene.image.width), (self.height_spin, scene.image.height)):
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
        self.samples.setValue(max(scene.shading.antialiasing.samples, 16))
        self.samples.setSuffix(" spp")
        form.addRow("Anti-aliasing", self.samples)
        self.format = QComboBox()
        self.format.addItems(list(FORMATS))
        self.format.currentTextChanged.connect(self._format_changed)
        form.addRow("Format", self.format)
        name = Path(scene.source or "render").stem + ".png"
        self.path = QLineEdit(str(Path(default_dir or ".") / name))
        browse = QPushButton("Browse…")
        browse.clicked.connect(self._browse)
        row = QHBoxLayout()
        row.addWidget(self.path, 1)
        row.addWidget(browse)
        form.addRow("File", row)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Save
                                   | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        form.addRow(buttons)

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

    def values(self) -> tuple[Path, int, int, int]:
        p = Path(self.path.text())
        if p.suffix.lower() not in FORMATS.values() and p.suffix.lower() not in (".jpeg",
                                                                                 ".tiff"):
            p = p.with_suffix(FORMATS[self.format.currentText()])
        return p, self.width_spin.value(), self.height_spin.value(), self.samples.value()
