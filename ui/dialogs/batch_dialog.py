"""What the turntable and sweep dialogs share: size, AA, output folder, where to render.

A :class:`BatchDialog` builds a batch spec of the *current* scene (its JSON, unsaved
edits included) and validates it with :func:`~crystal_studio.batch.plan_batch` before
it closes: a bad JSON path, an empty value list or a scheduler address that is not one
is shown in the dialog, and nothing starts. :func:`open_batch_dialog` opens one over the
main window and starts the :class:`~ui.dialogs.batch_job.BatchJob` when it is accepted.
"""

from __future__ import annotations

import os
from pathlib import Path

from PySide6.QtWidgets import (
    QDialog,
    QDialogButtonBox,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QMessageBox,
    QPushButton,
    QSpinBox,
)

from crystal_studio.batch import BatchError, plan_batch
from crystal_studio.batch.assemble import check_outputs
from crystal_studio.batch.cluster import check_scheduler
from crystal_studio.batch.manifest import MANIFEST, read_manifest
from crystal_studio.errors import CrystalStudioError
from crystal_studio.scene import Scene
from crystal_studio.scene.io import scene_to_dict

from .batch_job import BatchDoneDialog, BatchJob, BatchRequest
from .save_image import document_stem, user_output_dir

__all__ = ["BatchDialog", "open_batch_dialog", "unused_folder"]


def unused_folder(parent: Path, name: str) -> Path:
    """``parent/name``, or ``name-2``, ``name-3`` … when that exists and is not empty."""
    k, path = 1, parent / name
    while path.exists() and (not path.is_dir() or any(path.iterdir())):
        k += 1
        path = parent / f"{name}-{k}"
    return path


class BatchDialog(QDialog):
    """The shared part of "Render turntable…" and "Render sweep…".

    Subclasses add their rows to :attr:`form` (before :meth:`finish_form`) and implement
    :meth:`motion` (the spec's ``turntable`` / ``sweep`` part and any video or sheet).
    After ``accept()``, :attr:`request` holds what to run.
    """

    title = "batch"

    def __init__(self, scene: Scene, default_dir: str = "", parent=None, name: str | None = None):
        super().__init__(parent)
        self.scene = scene
        self.request: BatchRequest | None = None
        self.setWindowTitle(f"Render {self.title}")
        self.form = QFormLayout(self)
        self.width_spin, self.height_spin = QSpinBox(), QSpinBox()
        for s, v in ((self.width_spin, scene.image.width), (self.height_spin, scene.image.height)):
            s.setRange(1, 16384)
            s.setValue(v)
            s.setSuffix(" px")
        size = QHBoxLayout()
        size.addWidget(self.width_spin)
        size.addWidget(QLabel("×"))
        size.addWidget(self.height_spin)
        self._size_row = size
        self.samples = QSpinBox()
        self.samples.setRange(1, 4096)
        self.samples.setValue(scene.shading.antialiasing.samples)
        self.samples.setSuffix(" spp")
        # <user output folder>/<document name>-turntable (never the asset folder); the
        # document's name is the window's (its file, or the preset / mesh it came from)
        if name is None and callable(getattr(parent, "document_name", None)):
            name = parent.document_name()
        stem = document_stem(name or scene.source, "scene")
        parent_dir = Path(default_dir).expanduser() if default_dir else user_output_dir()
        self.folder = QLineEdit(os.fspath(unused_folder(parent_dir.resolve(),
                                                        f"{stem}-{self.title}")))
        self.folder.setObjectName("outputFolder")
        browse = QPushButton("Browse…")
        browse.clicked.connect(self._browse)
        self._folder_row = QHBoxLayout()
        self._folder_row.addWidget(self.folder, 1)
        self._folder_row.addWidget(browse)
        self.workers = QSpinBox()
        self.workers.setRange(1, 256)
        self.workers.setValue(os.cpu_count() or 1)
        self.workers.setToolTip("Frames rendered at once on this machine; each gets "
                                "cores / workers renderer threads.")
        self.scheduler = QLineEdit()
        self.scheduler.setPlaceholderText("none: render on this machine")
        self.scheduler.setToolTip("tcp://HOST:PORT of a running Dask scheduler, or its "
                                  "scheduler file (.json), to render on a cluster.")
        self.scheduler.textChanged.connect(lambda t: self.workers.setEnabled(not t.strip()))
        self.error = QLabel()
        self.error.setObjectName("batchError")
        self.error.setWordWrap(True)
        self.error.setStyleSheet("color: #e05050;")
        self.error.hide()

    def finish_form(self) -> None:
        """Add the shared rows and the buttons below the subclass's rows."""
        self.form.addRow("Frame size", self._size_row)
        self.form.addRow("Anti-aliasing", self.samples)
        self.form.addRow("Output folder", self._folder_row)
        self.form.addRow("Workers", self.workers)
        self.form.addRow("Dask scheduler", self.scheduler)
        self.form.addRow(self.error)
        self.buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok
                                        | QDialogButtonBox.StandardButton.Cancel)
        self.buttons.button(QDialogButtonBox.StandardButton.Ok).setText("Render")
        self.buttons.accepted.connect(self.accept)
        self.buttons.rejected.connect(self.reject)
        self.form.addRow(self.buttons)

    def _browse(self) -> None:
        name = QFileDialog.getExistingDirectory(self, "Output folder", self.folder.text())
        if name:
            self.folder.setText(name)

    # --- the spec --------------------------------------------------------------------------

    def motion(self) -> dict:
        """The spec's keys for what varies (``turntable`` or ``sweep``), video, sheet."""
        raise NotImplementedError

    def build_request(self) -> BatchRequest:
        """The batch to run, validated; raises BatchError naming what is wrong."""
        folder = self.folder.text().strip()
        if not folder:
            raise BatchError("output folder: expected a folder to write the frames to")
        out = Path(folder).expanduser()
        if out.exists() and not out.is_dir():
            raise BatchError("expected an output folder, found a file", source=out)
        options: dict = {}
        address = self.scheduler.text().strip()
        if address:
            check_scheduler(address)
            options["scheduler"] = address
        else:
            options["workers"] = self.workers.value()
        spec = {"scene": scene_to_dict(self.scene), "width": self.width_spin.value(),
                "height": self.height_spin.value(), "samples": self.samples.value(),
                **self.motion()}
        base = os.fspath(self.scene.base_dir or Path.cwd())
        plan = plan_batch(spec, base_dir=base)  # every frame's overrides, validated
        size = (plan.jobs[0].width, plan.jobs[0].height) if plan.jobs else None
        check_outputs(plan.spec, out, size=size)  # videos, sheet: inside the folder, fit
        return BatchRequest(self.title, spec, out, base, options)

    def accept(self) -> None:
        try:
            request = self.build_request()
        except CrystalStudioError as exc:
            self.show_error(str(exc))
            return
        if not self._may_replace(request):
            return
        self.request = request
        self.error.hide()
        super().accept()

    def show_error(self, message: str) -> None:
        self.error.setText(message)
        self.error.show()

    def _may_replace(self, request: BatchRequest) -> bool:
        """Ask before frames the new batch does not reuse would be replaced."""
        out = request.outdir
        frames = sorted(out.glob("frame_*.png")) if out.is_dir() else []
        if not frames:
            return True
        plan = plan_batch(request.spec, base_dir=request.base_dir)
        manifest = read_manifest(out) or {}
        old = {f.get("file"): f.get("key") for f in manifest.get("frames", [])
               if isinstance(f, dict)}
        keys = {j.name: j.key for j in plan.jobs}
        if all(old.get(p.name) == keys.get(p.name) for p in frames):
            return True  # the same batch: finished frames are kept (resume)
        what = "another batch" if manifest else f"something else (no {MANIFEST})"
        answer = QMessageBox.question(
            self, f"Render {self.title}",
            f"{out} holds {len(frames)} frame files of {what}. Replace them?",
            QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
            QMessageBox.StandardButton.No)
        return answer == QMessageBox.StandardButton.Yes


def open_batch_dialog(window, cls: type[BatchDialog]) -> BatchDialog:
    """Open ``cls`` over the main window for its current scene; run the batch on accept.

    The output folder it suggests is ``<user output folder>/<document name>-<title>``
    (:func:`~ui.dialogs.save_image.user_output_dir`). The started :class:`BatchJob` joins
    ``window.exports`` (so closing the studio stops it) and is kept as
    ``window.last_batch``; when it ends the outcome is logged and shown (a summary with
    the contact sheet, or the error).
    """
    d = cls(window.doc.scene, os.fspath(user_output_dir()), window)
    d.accepted.connect(lambda: start_batch(window, d.request))
    d.open()
    return d


def start_batch(window, request: BatchRequest, show_progress: bool = True) -> BatchJob:
    """Run ``request`` off the GUI thread; report to ``window`` when it ends."""
    job = BatchJob(request, window, show_progress)
    window.exports.append(job)
    window.last_batch = job
    job.finished.connect(lambda status: _batch_done(window, job, status))
    window.log.log("info", f"batch {request.title} into {request.outdir} …")
    job.start()
    return job


def _batch_done(window, job: BatchJob, status: str) -> None:
    if job in window.exports:
        window.exports.remove(job)
    if status == "failed":
        window.show_error(f"Render {job.request.title} failed", job.message)
        return
    window.log.log("info", job.message)
    window.statusBar().showMessage(job.message, 10000)
    if status == "ok":
        done = BatchDoneDialog(job, window)
        window.batch_done_dialog = done
        done.open()
