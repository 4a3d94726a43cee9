"""The main window: preview and render panel in a splitter, docks, menus, file handling.

Every edit goes through the :class:`~ui.document.QtDocument`; each change
asks the :class:`~ui.worker.RenderWorker` for a new render (the running one
is cancelled, the newest state wins). Loading anything (scene, mesh, image)
either succeeds or shows a message naming the file and the problem, and the
last good scene stays on screen.
"""

from __future__ import annotations

import contextlib
import threading
import time
import warnings
from pathlib import Path

from PySide6.QtCore import QSettings, Qt, QTimer
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import (
    QApplication,
    QFileDialog,
    QLabel,
    QMainWindow,
    QMessageBox,
    QSplitter,
)

from crystal_studio.api import load_scene
from crystal_studio.errors import CrystalStudioError
from crystal_studio.mesh import load_mesh
from crystal_studio.opening import (
    Opened,
    check_openable,
    document_name,
    export_object_mesh,
    is_image_path,
    open_path,
    texture_edit,
)
from crystal_studio.presets import DEFAULT_PRESET
from crystal_studio.scene import Scene, save_scene, set_by_path

from .autosave import Autosaver
from .dialogs import ExportMeshDialog, ExportPresetDialog, ImageExport, SaveImageDialog
from .dialogs.export_preset import slug
from .docks import (
    CameraDock,
    InspectorDock,
    LightsDock,
    LogDock,
    MaterialDock,
    ObjectDock,
    PresetsDock,
    ShadingDock,
)
from .docks.object import ObjectSelection
from .docks.presets import square_thumbnail, store_thumbnail, user_preset_dir
from .document import QtDocument
from .render_panel import RenderPanel
from .theme import apply_theme
from .unsaved import ask_to_save
from .worker import DRAG_THROTTLE_S, FunctionThread, LatestWorker, RenderedFrame, RenderWorker

SCENE_FILTER = ("Scenes and meshes (*.json *.obj *.ply *.stl *.gltf *.glb);;Scene JSON (*.json);;"
                "Meshes (*.obj *.ply *.stl *.gltf *.glb *.json);;All files (*)")
MAX_RECENT = 10
#: Screens narrower or shorter than this get the compact (laptop) dock layout.
COMPACT_WIDTH, COMPACT_HEIGHT = 1500, 900


def _prepare(make, check: bool):
    """Run in the open worker: make the scene, and compile it once when asked."""
    result = make()
    if check:
        from crystal_studio.compile import compile_scene

        compile_scene(result.scene if isinstance(result, Opened) else result)
    return result


def _import_preview() -> None:
    import importlib

    with contextlib.suppress(Exception):  # the GUI thread's import reports any error
        importlib.import_module("ui.preview")


class MainWindow(QMainWindow):
    """The studio window.

    Parameters
    ----------
    path : str, optional
        A scene JSON, a mesh (OBJ) or a preset name; the default preset if None.
    settings : QSettings, optional
        Where layout, recent files and the theme are kept (tests pass their own).
    warm_up : bool
        Load / compile the renderer kernels in the worker before the first render.
    confirm_close : bool
        Ask before closing with unsaved changes.
    """

    def __init__(self, path: str | None = None, *, settings: QSettings | None = None,
                 warm_up: bool = True, confirm_close: bool = True):
        super().__init__()
        self._t0 = time.perf_counter()
        #: Seconds after construction began: "painted" (first paint of the render panel),
        #: "preview" (the 3D preview made), "first_frame", "final_frame".
        self.startup: dict[str, float] = {}
        self.setObjectName("CrystalStudioMainWindow")
        self.settings = settings or QSettings("crystal-studio", "Crystal Studio")
        self.confirm_close = confirm_close
        self._closing = False
        self.last_error: str | None = None
        self._error_box: QMessageBox | None = None
        self.exports: list[ImageExport] = []
        self._fit_to_screen(1600, 1000)
        self.setAcceptDrops(True)
        # The theme before any widget exists: a style change afterwards re-polishes every
        # widget (0.2-0.4 s of start-up).
        app = QApplication.instance()
        if app is not None:
            apply_theme(app, self._dark_setting())

        # Import VTK / pyvista (seconds) off the GUI thread once the window has painted
        # (an import holds the GIL most of the time, so sooner would delay the window);
        # the preview widget itself is made on the GUI thread once the import is done.
        self._preview_import = threading.Thread(target=_import_preview, name="import-vtk",
                                                daemon=True)
        scene, scene_path = self._initial_scene(path)
        self.doc = QtDocument(scene, scene_path, self)
        self.selection = ObjectSelection(self)
        # Opening files, applying presets: made off the GUI thread, newest request wins.
        self.open_worker = LatestWorker("openWorker", self)
        self.open_worker.done.connect(self._adopt_ready)
        self.open_worker.error.connect(self._adopt_failed)
        self._open_seq = 0
        self._open_jobs: dict[int, tuple] = {}
        self._jobs: list = []  # one-off background jobs (mesh export) still running
        self._scene_digest = scene.content_hash()  # of the last whole scene adopted

        # --- central splitter ------------------------------------------------------------
        # The 3D preview (pyvista/VTK: the slow import) is created just after the window
        # is first shown, so the window appears at once.
        self.preview = None
        self._preview_placeholder = QLabel("loading the 3D preview…")
        self._preview_placeholder.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.panel = RenderPanel(self)
        self.splitter = QSplitter(Qt.Orientation.Horizontal, self)
        self.splitter.setObjectName("centralSplitter")
        self.splitter.addWidget(self._preview_placeholder)
        self.splitter.addWidget(self.panel)
        self.splitter.setStretchFactor(0, 1)
        self.splitter.setStretchFactor(1, 1)
        self.setCentralWidget(self.splitter)

        # --- docks -----------------------------------------------------------------------
        self.log = LogDock(self)
        self.object_dock = ObjectDock(self.doc, self.selection, self)
        self.camera_dock = CameraDock(self.doc, self)
        self.lights_dock = LightsDock(self.doc, self)
        self.material_dock = MaterialDock(self.doc, self.selection, self)
        self.shading_dock = ShadingDock(self.doc, self.selection, self)
        self.material_dock.showFeature.connect(self.shading_dock.show_feature)
        self.presets_dock = PresetsDock(self)
        self.inspector_dock = InspectorDock(self.doc, self.selection, self, held=True)
        self.docks = [self.presets_dock, self.object_dock, self.camera_dock, self.lights_dock,
                      self.material_dock, self.shading_dock, self.inspector_dock, self.log]
        for d in (self.object_dock, self.camera_dock, self.lights_dock, self.material_dock,
                  self.shading_dock):
            d.setMinimumWidth(240)
        self._arrange_docks()
        self._default_layout = True

        # --- worker ----------------------------------------------------------------------
        # A request during a drag lets the running render show its coarse frame first
        # (at most DRAG_THROTTLE_S), so a continuous drag keeps showing coarse frames.
        self.worker = RenderWorker(self, warm_up=warm_up, throttle_s=DRAG_THROTTLE_S)
        self.worker.warming.connect(self._warming)
        self.worker.warmedUp.connect(self._warmed)
        self.worker.kernelsPending.connect(self.panel.kernels_pending)
        self.worker.renderStarted.connect(self.panel.begin)
        self.worker.frameReady.connect(self._frame)
        self.worker.failed.connect(self._render_failed)
        # Edits within 15 ms make one request (the timer is not restarted by each edit,
        # so a stream of edits still requests every 15 ms; the last edit always renders).
        self._render_timer = QTimer(self, singleShot=True, interval=15)
        self._render_timer.timeout.connect(self.request_render)

        self._build_actions()
        self.doc.changed.connect(self._doc_changed)
        self.doc.dirtyChanged.connect(lambda _d: self._update_title())
        self.doc.editFailed.connect(lambda m: self.show_error("Invalid value", m, modal=False))
        self.presets_dock.presetChosen.connect(self.apply_preset)
        self.presets_dock.partChosen.connect(self._preset_part_chosen)
        self._install_warning_hook()

        self._restore_settings()
        self._update_title()
        self.panel.object_names = [o.name for o in scene.objects]
        self.autosave = Autosaver(self)  # and, once the event loop runs, the restore offer
        QTimer.singleShot(0, self.autosave.offer_restore)
        self.request_render()  # runs once the worker starts, after the first paint

    # --- start-up ------------------------------------------------------------------------

    def _initial_scene(self, path: str | None) -> tuple[Scene, Path | None]:
        """The scene the window opens on (read before the window exists; the first render
        reports a file the scene names that cannot be used)."""
        self._startup_error = None
        if path:
            try:
                check_openable(path)
                opened = open_path(path, None, check=False)
                return opened.scene, opened.path
            except CrystalStudioError as exc:
                self._startup_error = str(exc)
        return load_scene(DEFAULT_PRESET), None

    def _create_preview_after_paint(self) -> None:
        """Create the preview once the window has been painted and VTK imported (in a
        background thread): both take seconds on a loaded machine, and meanwhile the user
        sees the window, its "loading" placeholder and the first render.

        The first call (right after the window is shown, before it is painted) gives the
        window the OpenGL surface the VTK widget needs (ui.gl_surface): done later, the
        window would be re-created, black, while VTK starts up."""
        if not self._closing:
            from .gl_surface import prepare_window

            prepare_window(self)
        self._preview_tries += 1
        if self.panel.view.painted and "painted" not in self.startup:
            self._mark("painted")
        if self.panel.view.painted or self._preview_tries > 100:
            self._start_background()
        waiting = not self.panel.view.painted or self._preview_import.is_alive()
        if waiting and self._preview_tries < 2000:  # at most about 30 s, then block
            QTimer.singleShot(15, self._create_preview_after_paint)
            return
        self._create_preview()

    def _start_background(self) -> None:
        """Start the render worker (it imports Numba and loads the kernels) and the VTK
        import, once: after the window's first paint, so neither delays it."""
        if self._closing:
            return
        if not self.worker.isRunning() and not self.worker.isFinished():
            self.worker.start()
        self.inspector_dock.worker.release()
        if self._preview_import.ident is None:
            self._preview_import.start()

    def _create_preview(self) -> None:
        if self.preview is not None or self._closing:
            return
        from .gl_surface import prepare_window
        from .preview import PreviewWidget

        prepare_window(self)  # done already unless the window was never shown
        sizes = self.splitter.sizes()
        # Built off screen (a new child of a shown window stays hidden), then shown in the
        # placeholder's place: the placeholder stays painted until the preview's first frame.
        self.preview = PreviewWidget(self.doc, self, selection=self.selection)
        self.preview.status.connect(lambda m: self.statusBar().showMessage(m, 4000))
        self.splitter.replaceWidget(0, self.preview)
        self._preview_placeholder.deleteLater()
        self.splitter.setSizes(sizes)
        self._mark("preview")
        self.log.log("info", "window painted {painted:.2f} s, 3D preview ready {preview:.2f} s "
                     "after start".format(painted=self.startup.get("painted", float("nan")),
                                          preview=self.startup["preview"]))

    def _mark(self, what: str) -> None:
        self.startup.setdefault(what, time.perf_counter() - self._t0)

    def _fit_to_screen(self, width: int, height: int) -> None:
        """Start at ``width`` × ``height``, or the screen's free area if that is smaller
        (a restored geometry replaces this)."""
        screen = QApplication.primaryScreen()
        if screen is None:
            self.resize(width, height)
            return
        free = screen.availableGeometry()
        w, h = min(width, free.width()), min(height, free.height())
        self.resize(w, h)
        if w < width or h < height:
            self.move(free.topLeft())

    def _arrange_docks(self) -> None:
        """The default layout: Object / Camera / Lights tabs over the Material on the left,
        the Shading dock the full height on the right, Presets beside the Mesh inspector
        and Log tabs at the bottom."""
        left = Qt.DockWidgetArea.LeftDockWidgetArea
        right = Qt.DockWidgetArea.RightDockWidgetArea
        bottom = Qt.DockWidgetArea.BottomDockWidgetArea
        for d in self.docks:
            self.removeDockWidget(d)
        self.addDockWidget(left, self.object_dock)
        # split before tabifying: splitting a tabbed dock would add a tab instead
        self.splitDockWidget(self.object_dock, self.material_dock, Qt.Orientation.Vertical)
        self.tabifyDockWidget(self.object_dock, self.camera_dock)
        self.tabifyDockWidget(self.camera_dock, self.lights_dock)
        if self._compact_screen():
            # A laptop screen (1280×800): Shading joins Material's column as a tab, so the
            # preview and the render share the width the right column took.
            self.tabifyDockWidget(self.material_dock, self.shading_dock)
        else:
            self.addDockWidget(right, self.shading_dock)
        self.addDockWidget(bottom, self.presets_dock)
        self.splitDockWidget(self.presets_dock, self.inspector_dock, Qt.Orientation.Horizontal)
        self.tabifyDockWidget(self.inspector_dock, self.log)
        for d in self.docks:
            d.setFloating(False)
            d.show()
        self.object_dock.raise_()
        self.material_dock.raise_()
        self.inspector_dock.raise_()
        self.setCorner(Qt.Corner.BottomLeftCorner, left)
        self.setCorner(Qt.Corner.BottomRightCorner, right)

    def _compact_screen(self) -> bool:
        """True on a screen narrower than 1500 px (or shorter than 900): a laptop layout."""
        screen = self.screen() or QApplication.primaryScreen()
        if screen is None:
            return False
        free = screen.availableGeometry()
        return free.width() < COMPACT_WIDTH or free.height() < COMPACT_HEIGHT

    def _size_docks(self) -> None:
        """Dock sizes as shares of the window: the render and preview get at least half
        the width and about two thirds of the height on any screen."""
        w, h = max(self.width(), 800), max(self.height(), 600)
        side = int(min(360, max(250, 0.22 * w)))
        docks = [self.object_dock] + ([] if self._compact_screen() else [self.shading_dock])
        self.resizeDocks(docks, [side] * len(docks), Qt.Orientation.Horizontal)
        self.resizeDocks([self.object_dock, self.material_dock], [int(0.42 * h), int(0.58 * h)],
                         Qt.Orientation.Vertical)
        self.resizeDocks([self.presets_dock], [int(min(300, max(180, 0.26 * h)))],
                         Qt.Orientation.Vertical)
        self.resizeDocks([self.presets_dock, self.inspector_dock], [290, 1000],
                         Qt.Orientation.Horizontal)
        self.splitter.setSizes([10000, 10000])  # preview and render half and half

    def showEvent(self, event) -> None:  # noqa: N802
        super().showEvent(event)
        if self.preview is None:
            self._preview_tries = 0
            QTimer.singleShot(0, self._create_preview_after_paint)
        if self._default_layout:
            self._default_layout = False
            self._size_docks()
        if self._startup_error:
            msg, self._startup_error = self._startup_error, None
            QTimer.singleShot(0, lambda: self.show_error("Cannot open", msg))

    def _warming(self, message: str) -> None:
        # The render panel shows the wait itself (worker.kernelsPending); this is the log's.
        self.log.log("info", message)

    def _warmed(self, seconds: float, what: str) -> None:
        if seconds < 0:  # the background warm-up of every bundled preset's kernels is done
            self.log.log("info", what)
        else:
            self.log.log("info", f"renderer kernels ready in {seconds:.1f} s ({what})")

    # --- actions -------------------------------------------------------------------------

    def open_batch(self, dialog: str) -> None:
        """Open "TurntableDialog" or "SweepDialog" on the current scene (Dask loads now)."""
        from . import dialogs

        dialogs.open_batch_dialog(self, getattr(dialogs, dialog))

    def _action(self, menu, text, slot, shortcut=None, tip="") -> QAction:
        a = QAction(text, self)
        if shortcut is not None:
            a.setShortcut(QKeySequence(shortcut))
        if tip:
            a.setStatusTip(tip)
        a.triggered.connect(slot)
        menu.addAction(a)
        return a

    def _build_actions(self) -> None:
        mb = self.menuBar()
        f = mb.addMenu("&File")
        self._action(f, "&Open…", self.open_dialog, QKeySequence.StandardKey.Open,
                     "Open a scene JSON, an OBJ mesh or a mesh JSON")
        self.recent_menu = f.addMenu("Open &Recent")
        f.addSeparator()
        self._action(f, "&Save", self.save, QKeySequence.StandardKey.Save)
        self._action(f, "Save &As…", self.save_as, QKeySequence("Ctrl+Shift+S"))
        f.addSeparator()
        self._action(f, "Save &Image…", self.save_image_dialog, QKeySequence("Ctrl+E"),
                     "Render at any resolution and save PNG, JPEG, TIFF, EXR or PFM")
        self._action(f, "Export &Preset…", self.export_preset_dialog)
        self.export_mesh_action = self._action(f, "Export &Mesh (JSON with TBN)…",
                                               self.export_mesh_dialog)
        f.addSeparator()
        self._action(f, "&Quit", self.close, QKeySequence.StandardKey.Quit)

        e = mb.addMenu("&Edit")
        undo = self.doc.undo_stack.createUndoAction(self, "&Undo")
        undo.setShortcut(QKeySequence.StandardKey.Undo)
        redo = self.doc.undo_stack.createRedoAction(self, "&Redo")
        redo.setShortcuts([QKeySequence.StandardKey.Redo, QKeySequence("Ctrl+Y")])
        e.addAction(undo)
        e.addAction(redo)
        self.undo_action, self.redo_action = undo, redo

        v = mb.addMenu("&View")
        self._action(v, "&Re-render", self.rerender, QKeySequence("F5"))
        self._action(v, "&Fit render", self.panel.view.fit, QKeySequence("F"))
        self._action(v, "Actual &pixels", self.panel.view.actual_size, QKeySequence("1"))
        self.dark_action = self._action(v, "&Dark theme", self.toggle_theme)
        self.dark_action.setCheckable(True)
        v.addSeparator()
        for d in self.docks:
            v.addAction(d.toggleViewAction())
        v.addSeparator()
        self._action(v, "Reset &layout", self.reset_layout)

        r = mb.addMenu("&Render")  # batches of the current scene on Dask (ui/dialogs/batch_*)
        self._action(r, "Render &turntable…", lambda: self.open_batch("TurntableDialog"),
                     tip="Frames of the objects turning (or the camera orbiting); MP4 / GIF")
        self._action(r, "Render s&weep…", lambda: self.open_batch("SweepDialog"),
                     tip="Every combination of scene values by JSON path; a contact sheet")

        h = mb.addMenu("&Help")
        from .dialogs import about  # the shortcut list is read from the actions on open

        self._action(h, "&Keyboard shortcuts…", lambda: about.ShortcutsDialog(self).open(),
                     QKeySequence("F1"), "Every action's shortcut")
        self._action(h, "&About", lambda: about.show_about(self),
                     tip="Crystal Studio's version")
        self.panel.rerender_button.clicked.connect(self.rerender)
        self._refresh_recent()

    # --- rendering -----------------------------------------------------------------------

    def render_size(self) -> tuple[int, int, int]:
        img = self.doc.scene.image
        return img.width, img.height, self.doc.scene.shading.antialiasing.samples

    def request_render(self) -> int:
        """Ask the worker for the current scene (cancels the running render)."""
        w, h, n = self.render_size()
        gen = self.worker.request(self.doc.scene, w, h, n)
        self.panel.begin(gen)
        return gen

    def rerender(self) -> None:
        """Render again from scratch (files on disk may have changed): the preview too."""
        if self.preview is not None:
            self.preview.invalidate()
        self.request_render()

    def _frame(self, f: RenderedFrame) -> None:
        # A frame of an older request is shown too (a drag's coarse frames): the panel
        # marks it stale and never goes back to an older one.
        self._mark("first_frame")
        if f.final and f.generation == self.worker.generation:
            self._mark("final_frame")
        self.panel.show_frame(f)

    def _render_failed(self, generation: int, message: str) -> None:
        if generation == self.worker.generation:
            self.panel.fail(generation, message)
            self.log.log("error", message)
            self.statusBar().showMessage(message, 8000)

    def _doc_changed(self, paths) -> None:
        self.panel.object_names = [o.name for o in self.doc.scene.objects]
        if paths is None:  # a new scene (preset, file): its render starts fitted
            digest = self.doc.scene.content_hash()
            if digest != self._scene_digest:  # not the same scene saved and read back
                self.panel.view.fit()
            self._scene_digest = digest
        if not self._render_timer.isActive():
            self._render_timer.start()
        self._update_title()

    # --- title, settings -----------------------------------------------------------------

    def document_name(self) -> str:
        """The document's name as the title shows it: its file's, else its preset's or
        mesh's."""
        return document_name(self.doc.model.path, self.doc.scene)

    def _update_title(self) -> None:
        name = self.document_name()
        self.setWindowModified(self.doc.model.dirty)
        self.setWindowTitle(f"{name}[*] — Crystal Studio")

    def _restore_settings(self) -> None:
        s = self.settings
        geo, state = s.value("window/geometry"), s.value("window/state")
        self.restored_geometry = geo is not None and self.restoreGeometry(geo)
        if state is not None:
            self._default_layout = not self.restoreState(state)
        split = s.value("window/splitter")
        if split is not None:
            self.splitter.restoreState(split)
        self.dark_action.setChecked(self._dark_setting())

    def show_initial(self) -> None:
        """Show the window as a desktop tool opens: at its last geometry, else maximised on
        the screen's free area (a 1920×1080 screen gets all of it, not 1600×1000)."""
        if self.restored_geometry:
            self.show()
            return
        screen = self.screen() or QApplication.primaryScreen()
        if screen is not None:  # also where no window manager maximises (Xvfb, kiosks)
            self.setGeometry(screen.availableGeometry())
        self.showMaximized()

    def _dark_setting(self) -> bool:
        return self.settings.value("view/dark", True) in (True, "true", "1", 1)

    def _save_settings(self) -> None:
        s = self.settings
        s.setValue("window/geometry", self.saveGeometry())
        s.setValue("window/state", self.saveState())
        s.setValue("window/splitter", self.splitter.saveState())
        s.setValue("view/dark", self.dark_action.isChecked())
        s.sync()

    def reset_layout(self) -> None:
        """Every dock back in its default place and size."""
        self._arrange_docks()
        self._size_docks()
        self.splitter.setSizes([1, 1])

    def toggle_theme(self) -> None:
        apply_theme(QApplication.instance(), self.dark_action.isChecked())

    # --- errors and the log --------------------------------------------------------------

    def show_error(self, title: str, message: str, modal: bool = True) -> None:
        """Log the error, put it in the status bar and (window-modal, non-blocking) a box."""
        self.last_error = message
        self.log.log("error", message)
        self.statusBar().showMessage(message, 10000)
        if not modal:
            return
        if self._error_box is not None:
            self._error_box.close()
        box = QMessageBox(QMessageBox.Icon.Warning, title, message, QMessageBox.StandardButton.Ok,
                          self)
        box.setObjectName("errorBox")
        box.open()
        self._error_box = box

    def _install_warning_hook(self) -> None:
        self._old_showwarning = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):
            try:
                self.log.log("warning", str(message))
            except RuntimeError:
                self._old_showwarning(message, category, filename, lineno, file, line)

        warnings.showwarning = show

    # --- opening -------------------------------------------------------------------------

    def adopt_scene(self, make, label: str, *, path=..., undoable: bool = True,
                    dirty: bool = True, check: bool = True, on_done=None) -> int:
        """Make a scene off the GUI thread, then swap it in as the document.

        Parameters
        ----------
        make : callable
            Runs in the open worker: returns a Scene, or an
            :class:`~crystal_studio.opening.Opened` (whose ``path`` then is where Save
            writes). It may take seconds (meshes parsed, files read).
        label : str
            The undo step's text ("Open teapot.obj", "Apply preset marble-teapot"); the
            status bar says "<label>…" meanwhile.
        path : Path or None, optional
            Where Save writes afterwards (default: unchanged; an Opened's own path wins).
        undoable : bool
            One undo step (True), or a fresh document with an empty undo stack.
        dirty : bool
            With ``undoable``: False keeps the document clean (nothing the user made is
            at stake), undo still returns the old scene.
        check : bool
            Compile the scene once in the worker (missing meshes / textures are reported
            now, and the renderer finds its meshes and maps already built).
        on_done : callable, optional
            Called on the GUI thread with the adopted scene.

        Returns
        -------
        int
            The request's number; a newer request supersedes an older one still running
            (its result is dropped). Errors are shown and the scene on screen stays.
        """
        self._open_seq += 1
        key = self._open_seq
        self._open_jobs[key] = (label, path, undoable, dirty, on_done)
        self.statusBar().showMessage(f"{label}…")
        self.open_worker.submit(key, lambda: _prepare(make, check))
        return key

    @property
    def opening(self) -> bool:
        """True while a scene is being opened / prepared off the GUI thread."""
        return bool(self._open_jobs)

    def _finish_open(self, key):
        """Forget request ``key`` and every older one (a pending older job was dropped by
        the worker); its job if it is still the newest request, else None."""
        job = self._open_jobs.get(key)
        for k in [k for k in self._open_jobs if k <= key]:
            del self._open_jobs[k]
        return job if key == self._open_seq and not self._closing else None

    def _adopt_ready(self, key, result) -> None:
        job = self._finish_open(key)
        if job is None:
            return  # superseded by a newer open
        label, path, undoable, dirty, on_done = job
        scene = result
        if isinstance(result, Opened):
            scene, path = result.scene, result.path
            # A scene file starts a fresh document (its own undo history); a mesh or a
            # preset opened is one undo step.
            undoable = undoable and result.kind != "scene"
        self.doc.replace(scene, label, path=path, undoable=undoable)
        if undoable and not dirty:
            self.doc.undo_stack.setClean()
        self.statusBar().showMessage(label, 4000)
        if on_done is not None:
            on_done(scene)

    def _adopt_failed(self, key, message: str) -> None:
        job = self._finish_open(key)
        if job is None:
            return
        self.show_error("Cannot open" if job[0].startswith("Open") else job[0], message)

    def load_path(self, path, *, undoable: bool = True) -> bool:
        """Open a scene, mesh, preset name or image (as the selected object's colour texture).

        A pipe, device or folder is refused at once; the file itself is read off the GUI
        thread (:meth:`adopt_scene`; :attr:`opening` is True meanwhile). Returns False when
        refused at once, True when the open started (an error later is shown the same way).
        """
        p = Path(path)
        try:
            check_openable(p)
        except CrystalStudioError as exc:
            self.show_error("Cannot open", str(exc))
            return False
        if is_image_path(p):
            return self._apply_texture(p)
        base = self.doc.scene

        def done(scene: Scene) -> None:
            self.selection.set(0)
            if self.preview is not None:
                self.preview.frame_all()
            self._add_recent(str(p.resolve()))
            self.log.log("info", f"opened {p}")

        def make() -> Opened:
            return open_path(p, base, check=False)  # adopt_scene compiles it, once

        self.adopt_scene(make, f"Open {p.name}", path=None, undoable=undoable, on_done=done)
        return True

    def _apply_texture(self, p: Path) -> bool:
        try:
            edit_path, value = texture_edit(self.doc.scene, self.selection.index, p)
        except CrystalStudioError as exc:
            self.show_error("Cannot use image", str(exc))
            return False
        self.doc.set(edit_path, value)
        self.log.log("info", f"{p.name} is now the colour texture of object "
                             f"{self.selection.index}")
        return True

    def apply_preset(self, key: str, path: Path) -> None:
        """Apply a whole preset (one undo step, made off the GUI thread); the scene keeps
        its file name.

        An untitled document without unsaved edits is simply replaced: it stays clean (undo
        still returns the old scene). A document with a file or unsaved edits is changed,
        and marked unsaved.
        """
        self.apply_preset_part(key, path, "scene")

    def apply_preset_part(self, key: str, path, part: str = "scene", *,
                          targets: str | int = "selected", source_object: int = 0,
                          material_of: str | None = None) -> int | None:
        """Apply one part of a preset to the current scene (:mod:`crystal_studio.preset_parts`):
        ``"scene"`` (the whole preset), ``"material"``, ``"lighting"`` or ``"render"``.

        ``targets`` picks the objects taking a material: "selected" (the selected object),
        "all", or an object index; ``source_object`` the preset object giving it
        (``material_of`` names it in the undo label). Each apply is one undo step
        ("Apply marble-teapot material to teapot"); a part is always an edit (the document
        becomes unsaved). The preset is read and the scene made and checked off the GUI
        thread (:meth:`adopt_scene`); returns its request number, None when refused at once.
        """
        from crystal_studio.preset_parts import PARTS, apply_part, part_label

        path = Path(path)
        name = path.stem
        current = self.doc.scene
        objs = current.objects
        chosen: str | int = 0
        to = None
        if part not in PARTS:
            self.show_error("Cannot apply preset", f"{name}: unknown part {part!r}; expected "
                            f"one of {', '.join(PARTS)}")
            return None
        if part == "material":
            if not objs:
                self.show_error("Cannot apply preset", f"{name}: the scene has no object to "
                                "give the material to")
                return None
            if targets == "all":
                chosen, to = "all", "all objects" if len(objs) > 1 else objs[0].name
            else:
                i = self.selection.index if targets == "selected" else int(targets)
                chosen = min(max(i, 0), len(objs) - 1)
                to = objs[chosen].name
        label = part_label(name, part, to=to, material_of=material_of)
        # Nothing the user made is at stake: a whole preset over an untitled, unedited
        # document keeps it clean.
        clean = part == "scene" and self.doc.model.path is None and not self.doc.model.dirty
        preset_source = key.split(":", 1)[1] if key.startswith("bundled:") else path

        def make():
            preset = load_scene(preset_source)
            return apply_part(current, preset, part, targets=chosen,
                              source_object=source_object, name=name)

        def done(_scene) -> None:
            if part == "scene":
                self.selection.set(0)
                if self.preview is not None and self.preview.sync.isChecked():
                    self.preview.apply_scene_camera()
            self.log.log("info", label[0].lower() + label[1:])

        return self.adopt_scene(make, label, dirty=not clean, on_done=done)

    def _preset_part_chosen(self, key: str, path, part: str, options: dict) -> None:
        self.apply_preset_part(key, path, part, **options)

    def open_dialog(self) -> None:
        name, _ = QFileDialog.getOpenFileName(self, "Open", self._last_dir(), SCENE_FILTER)
        if name:
            self.load_path(name)

    def _last_dir(self) -> str:
        p = self.doc.model.path
        return str(p.parent) if p else str(self.settings.value("files/last_dir", ""))

    def _add_recent(self, path: str) -> None:
        recent = [r for r in self.recent_files() if r != path]
        recent.insert(0, path)
        self.settings.setValue("files/recent", recent[:MAX_RECENT])
        self.settings.setValue("files/last_dir", str(Path(path).parent))
        self._refresh_recent()

    def recent_files(self) -> list[str]:
        v = self.settings.value("files/recent", [])
        if isinstance(v, str):
            v = [v]
        return [str(x) for x in (v or [])]

    def _refresh_recent(self) -> None:
        self.recent_menu.clear()
        files = self.recent_files()
        for k, f in enumerate(files):
            a = self.recent_menu.addAction(f"&{k + 1} {Path(f).name}")
            a.setToolTip(f)
            a.triggered.connect(lambda _c=False, f=f: self.load_path(f))
        self.recent_menu.setEnabled(bool(files))

    # --- drag and drop -------------------------------------------------------------------

    def dragEnterEvent(self, event) -> None:  # noqa: N802
        if event.mimeData().hasUrls():
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:  # noqa: N802
        for url in event.mimeData().urls():
            if url.isLocalFile():
                self.load_path(url.toLocalFile())
        event.acceptProposedAction()

    # --- saving --------------------------------------------------------------------------

    def save(self) -> bool:
        if self.doc.model.path is None:
            return self.save_as()
        return self.save_to(self.doc.model.path)

    def save_as(self) -> bool:
        name, _ = QFileDialog.getSaveFileName(self, "Save scene", self._last_dir(),
                                              "Scene JSON (*.json)")
        if not name:
            return False
        if not name.lower().endswith(".json"):
            name += ".json"
        return self.save_to(Path(name))

    def save_to(self, path) -> bool:
        path = Path(path)
        try:
            save_scene(self.doc.scene, path)
        except CrystalStudioError as exc:
            self.show_error("Cannot save", str(exc))
            return False
        scene = load_scene(path)  # relative paths now resolve against the new folder
        self.doc.model.replace(scene, path=path, dirty=False)
        self.doc.mark_saved(path)
        self._add_recent(str(path.resolve()))
        self._update_title()
        self.statusBar().showMessage(f"saved {path}", 4000)
        return True

    def save_image(self, path, width: int, height: int, samples: int,
                   show_progress: bool = True) -> ImageExport:
        """Render the current scene at any size off the GUI thread and write it."""
        job = ImageExport(self.doc.scene, path, width, height, samples, self, show_progress)
        job.finished.connect(lambda ok, msg: self._export_done(job, ok, msg))
        self.exports.append(job)
        job.start()
        return job

    def _export_done(self, job: ImageExport, ok: bool, message: str) -> None:
        if job in self.exports:
            self.exports.remove(job)
        if ok:
            self.log.log("info", f"saved image {message}")
            # "Saved NAME — Show in folder", non-modal, at the right of the status bar
            notice = getattr(self, "saved_notice", None)
            if notice is None:
                from .dialogs.save_image import SavedNotice

                notice = self.saved_notice = SavedNotice(self)
                self.statusBar().addPermanentWidget(notice)
            notice.show_saved(message)
        elif message != "cancelled":
            self.show_error("Cannot save image", message)

    def save_image_dialog(self) -> SaveImageDialog:
        """Save Image…: suggests ``<user output folder>/<document name>.png`` and the last
        size, samples, format and folder (window-modal; the render starts on Save)."""
        d = SaveImageDialog(self.doc.scene, Path(self.document_name()).stem, self.settings,
                            self)
        d.accepted.connect(lambda: self.save_image(*d.values()))
        d.finished.connect(d.deleteLater)
        d.open()
        return d

    def export_preset(self, name: str, description: str, path=None) -> Path | None:
        """Write the scene as a preset (user folder by default), atomically."""
        target = Path(path) if path else user_preset_dir() / f"{slug(name)}.json"
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            scene = set_by_path(self.doc.scene, "description", description)
            save_scene(scene, target)
        except (CrystalStudioError, OSError) as exc:
            self.show_error("Cannot export preset", str(exc))
            return None
        thumb = self.current_thumbnail()
        if thumb is not None:
            try:
                store_thumbnail(load_scene(target).content_hash(), thumb)
            except CrystalStudioError:
                pass  # the dock renders one
        self.presets_dock.reload()
        self.log.log("info", f"exported preset {target}")
        return target

    def current_thumbnail(self):
        """A preset thumbnail from the render on screen, if it shows the current scene."""
        f = self.panel.frame
        if f is None or f.generation != self.worker.generation or f.pass_name == "preview":
            return None
        return square_thumbnail(f.image)

    def export_preset_dialog(self) -> None:
        d = ExportPresetDialog(self.doc.scene.description, str(user_preset_dir()), self,
                               thumbnail=self.current_thumbnail())
        if not d.exec():
            return
        path = None
        if d.to_file:
            path, _ = QFileDialog.getSaveFileName(self, "Export preset",
                                                  f"{slug(d.name.text())}.json",
                                                  "Scene JSON (*.json)")
            if not path:
                return
        self.export_preset(d.name.text() or "preset", d.description.text(), path)

    def export_mesh(self, path, mode: str | None = None, index: int | None = None):
        """Write object ``index``'s mesh (default: the selected one) as mesh JSON with its
        tangent frames in ``mode`` (default: the object's; ``"file"``: the stored ones),
        atomically, off the GUI thread (:func:`crystal_studio.opening.export_object_mesh`).

        Returns the running job (a :class:`~ui.worker.FunctionThread`): ``done(summary)``
        when written (logged, in the status bar), ``error(message)`` (shown and logged).
        """
        i = self.selection.index if index is None else index
        scene, target = self.doc.scene, Path(path)
        return self._background(lambda: export_object_mesh(scene, i, target, mode),
                                f"exporting {target.name}…", self._mesh_exported,
                                "Cannot export mesh")

    def _mesh_exported(self, summary: str) -> None:
        self.log.log("info", summary)
        self.statusBar().showMessage(summary, 6000)

    def _background(self, fn, busy: str, done, error_title: str):
        """Run ``fn`` in its own thread; ``done(result)`` or an error box on the GUI thread."""
        job = FunctionThread(fn, self)
        self._jobs.append(job)

        def finish(*_args) -> None:
            if job in self._jobs:
                self._jobs.remove(job)

        job.done.connect(done)
        job.error.connect(lambda message: self.show_error(error_title, message))
        job.finished.connect(finish)
        self.statusBar().showMessage(busy)
        job.start()
        return job

    def export_mesh_dialog(self) -> None:
        """Ask where and with which tangent frames (the mesh is read off the GUI thread
        first: the dialog offers "as stored" only when the file has frames)."""
        objs = self.doc.scene.objects
        if not objs:
            self.show_error("Cannot export mesh", "the scene has no object to export")
            return
        obj, base = objs[self.selection.index], self.doc.scene.base_dir

        def ask(mesh) -> None:
            d = ExportMeshDialog(obj.name, obj.tangents, mesh.has_tangents, self._last_dir(),
                                 self)
            if d.exec():
                path, mode = d.values()
                self.export_mesh(path, mode)

        self._background(lambda: load_mesh(obj.mesh.model_dump(mode="json"), base),
                         f"reading {obj.name}…", ask, "Cannot export mesh")

    # --- closing -------------------------------------------------------------------------

    def closeEvent(self, event) -> None:  # noqa: N802
        if self.confirm_close and self.doc.model.dirty and not self._closing:
            answer = ask_to_save(self, self.document_name())
            if answer not in (QMessageBox.StandardButton.Save,
                              QMessageBox.StandardButton.Discard) or (
                answer == QMessageBox.StandardButton.Save and not self.save()
            ):
                event.ignore()  # Cancel, Escape, or the save did not happen
                return
        self._save_settings()
        self.shutdown()
        super().closeEvent(event)

    def shutdown(self) -> None:
        """Stop every thread and release the VTK window (idempotent)."""
        self._render_timer.stop()
        self.autosave.close()
        self.worker.stop()
        self.open_worker.stop()
        self.panel.stop()
        self.presets_dock.stop()
        self.inspector_dock.stop()
        for job in list(self.exports):
            job.stop()
        for job in list(self._jobs):  # mesh exports: a few seconds at most, then done
            job.wait(30000)
        if self._error_box is not None:
            self._error_box.close()
        if getattr(self, "_old_showwarning", None) is not None:
            warnings.showwarning = self._old_showwarning
            self._old_showwarning = None
        self._closing = True
        if self.preview is not None:
            self.preview.close_plotter()
