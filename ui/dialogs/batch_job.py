"""A batch (turntable or sweep) running off the GUI thread, with its progress and its outcome.

:class:`BatchJob` runs :func:`crystal_studio.batch.run_batch` on a QThread, shows frames
done / total, the rate and the ETA in a progress dialog whose Cancel stops the batch
cleanly (frames being rendered end without writing, the local cluster shuts down), and
then either a summary with *Open Folder* / *Open Contact Sheet*, or the error naming the
frames that failed.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from PySide6.QtCore import QObject, Qt, QThread, QUrl, Signal
from PySide6.QtGui import QDesktopServices, QPixmap
from PySide6.QtWidgets import (
    QDialog,
    QDialogButtonBox,
    QLabel,
    QProgressDialog,
    QVBoxLayout,
    QWidget,
)

from crystal_studio.batch import BatchProgress, BatchResult, FrameFailure, run_batch
from crystal_studio.batch.command import format_eta
from crystal_studio.errors import CrystalStudioError
from renderer import CancelToken

from ..worker import LIVE_THREADS

__all__ = ["BatchDoneDialog", "BatchJob", "BatchRequest", "failure_message", "progress_text"]


@dataclass
class BatchRequest:
    """Everything :func:`run_batch` needs, as a dialog filled it in."""

    title: str  #: "turntable", "sweep": for window titles and messages
    spec: dict
    outdir: Path
    base_dir: str  #: where the scene's relative paths resolve
    options: dict = field(default_factory=dict)  #: workers / scheduler


def progress_text(title: str, p: BatchProgress) -> str:
    """``Rendering turntable: 12 / 36 frames`` and a second line with rate and ETA."""
    rate = p.frames_per_second
    extra = "".join(f", {n} {what}" for n, what in
                    ((p.skipped, "already done"), (p.failed, "failed"), (p.retried, "retried"))
                    if n)
    return (f"Rendering {title}: {p.finished} / {p.total} frames{extra}\n"
            f"{f'{rate:.2f}' if rate else '–'} frames/s · ETA {format_eta(p.eta)}")


def failure_message(result: BatchResult) -> str:
    """Which frames failed and why, one line each (at most ten)."""
    total = len(result.plan.jobs)
    lines = [f"{len(result.failures)} of {total} frames failed in {result.outdir}:"]
    for f in result.failures[:10]:
        lines.append(_failure_line(f))
    if len(result.failures) > 10:
        lines.append(f"… and {len(result.failures) - 10} more")
    lines.append("Frames that rendered are kept; render again to retry the others.")
    return "\n".join(lines)


def _failure_line(f: FrameFailure) -> str:
    return f"frame {f.name} ({f.label}) after {f.attempts} attempts: {f.error}"


class _BatchThread(QThread):
    progress = Signal(object)  # BatchProgress
    done = Signal(object)  # BatchResult
    failed = Signal(str)

    def __init__(self, request: BatchRequest, parent=None):
        super().__init__(parent)
        self.request = request
        self.token = CancelToken()
        LIVE_THREADS.add(self)

    def run(self) -> None:
        r = self.request
        try:
            result = run_batch(r.spec, r.outdir, base_dir=r.base_dir, progress=self.progress.emit,
                               cancel=self.token, **r.options)
        except CrystalStudioError as exc:
            self.failed.emit(str(exc))
            return
        except Exception as exc:  # noqa: BLE001 — Dask or the OS: report it, keep the studio
            self.failed.emit(f"{type(exc).__name__}: {exc}")
            return
        self.done.emit(result)


class BatchJob(QObject):
    """One batch with its progress dialog.

    Signals: ``finished(status: str)`` — ``"ok"``, ``"failed"`` or ``"cancelled"``;
    then :attr:`result` (None when the batch could not start) and :attr:`message` hold
    the details.
    """

    finished = Signal(str)

    def __init__(self, request: BatchRequest, parent: QWidget | None = None,
                 show_progress: bool = True):
        super().__init__(parent)
        self.request = request
        self.thread = _BatchThread(request, self)
        self.result: BatchResult | None = None
        self.status: str | None = None
        self.message = ""
        self.last_progress: BatchProgress | None = None
        self.dialog: QProgressDialog | None = None
        if show_progress:
            d = QProgressDialog(f"Starting the {request.title}…", "Cancel", 0, 0, parent)
            d.setObjectName("batchProgress")
            d.setWindowTitle(f"Render {request.title}")
            d.setWindowModality(Qt.WindowModality.NonModal)  # the studio stays usable
            d.setMinimumDuration(0)
            d.setAutoClose(False)
            d.setAutoReset(False)
            d.setMinimumWidth(420)
            d.canceled.connect(self.cancel)
            self.dialog = d
        self.thread.progress.connect(self._progress)
        self.thread.done.connect(self._done)
        self.thread.failed.connect(self._failed)

    def start(self) -> None:
        if self.dialog is not None:
            self.dialog.show()
        self.thread.start()

    def cancel(self) -> None:
        """Stop the batch: frames being rendered end without writing anything."""
        self.thread.token.cancel()
        if self.dialog is not None:
            self.dialog.setLabelText(f"Cancelling the {self.request.title}…")
            self.dialog.setCancelButtonText("Cancelling…")

    def stop(self) -> None:
        """Cancel and wait for the thread (closing the studio)."""
        self.cancel()
        self.thread.wait(60000)

    def is_running(self) -> bool:
        return self.thread.isRunning()

    def _progress(self, p: BatchProgress) -> None:
        self.last_progress = p
        if self.dialog is None or self.thread.token.cancelled:
            return
        self.dialog.setMaximum(p.total)
        self.dialog.setValue(p.finished)
        self.dialog.setLabelText(progress_text(self.request.title, p))

    def _done(self, result: BatchResult) -> None:
        self.result = result
        total = len(result.plan.jobs)
        if result.cancelled:
            kept = len(result.rendered) + len(result.skipped)
            self._end("cancelled", f"{self.request.title} cancelled: {kept} of {total} "
                                   f"frames in {result.outdir}")
        elif result.failures:
            self._end("failed", failure_message(result))
        else:
            self._end("ok", f"{self.request.title}: {len(result.rendered)} frames rendered"
                            + (f", {len(result.skipped)} already done" if result.skipped else "")
                            + f" in {result.seconds:.1f} s into {result.outdir}")

    def _failed(self, message: str) -> None:
        self._end("failed", message)

    def _end(self, status: str, message: str) -> None:
        self.thread.wait()
        if self.dialog is not None:
            self.dialog.reset()
            self.dialog.hide()
            self.dialog.deleteLater()
            self.dialog = None
        self.status, self.message = status, message
        self.finished.emit(status)


class BatchDoneDialog(QDialog):
    """What a finished batch wrote: the summary, the contact sheet (if any), and buttons to
    open the output folder or the sheet in the desktop's viewer."""

    def __init__(self, job: BatchJob, parent=None):
        super().__init__(parent)
        result = job.result
        self.setObjectName("batchDone")
        self.setWindowTitle(f"Render {job.request.title}: done")
        layout = QVBoxLayout(self)
        summary = QLabel(job.message)
        summary.setWordWrap(True)
        summary.setObjectName("batchSummary")
        layout.addWidget(summary)
        written = [p.name for p in result.outputs]
        if written:
            layout.addWidget(QLabel("Wrote " + ", ".join(written)))
        self.sheet = next((p for p in result.outputs if p.name.endswith(".png")), None)
        self.preview = QLabel()
        self.preview.setObjectName("contactSheet")
        if self.sheet is not None:
            pix = QPixmap(os.fspath(self.sheet))
            if not pix.isNull():
                self.preview.setPixmap(pix.scaled(560, 420, Qt.AspectRatioMode.KeepAspectRatio,
                                                  Qt.TransformationMode.SmoothTransformation))
            layout.addWidget(self.preview)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Close)
        self.open_folder = buttons.addButton("Open Folder",
                                             QDialogButtonBox.ButtonRole.ActionRole)
        self.open_folder.clicked.connect(lambda: self.open_path(result.outdir))
        self.open_sheet = None
        if self.sheet is not None:
            self.open_sheet = buttons.addButton("Open Contact Sheet",
                                                QDialogButtonBox.ButtonRole.ActionRole)
            self.open_sheet.clicked.connect(lambda: self.open_path(self.sheet))
        buttons.rejected.connect(self.reject)
        layout.addWidget(buttons)

    @staticmethod
    def open_path(path) -> bool:
        """Show ``path`` in the desktop's file manager or image viewer."""
        return QDesktopServices.openUrl(QUrl.fromLocalFile(os.fspath(Path(path).resolve())))
