"""The studio's autosave: unsaved work written every N seconds, offered back after a crash.

:class:`Autosaver` keeps this window's :class:`~crystal_studio.autosave.AutosaveSession`:
while the document is dirty it writes the scene every ``autosave/interval_s`` seconds
(QSettings, default :data:`DEFAULT_INTERVAL_S`) and soon after a whole-scene change
(preset, opened mesh, undo of one); a saved or reverted document clears it and a clean
exit removes it. At start it looks for autosaves of sessions that did not exit cleanly
and offers the newest: *Restore* loads it as an unsaved document titled after its
original file, *Discard* deletes it; closing the box keeps it for the next start.
"""

from __future__ import annotations

import datetime
import time

from PySide6.QtCore import QObject, QTimer
from PySide6.QtWidgets import QMessageBox

from crystal_studio.autosave import AutosaveSession, Orphan, find_orphans
from crystal_studio.errors import CrystalStudioError

#: Seconds between autosaves of a dirty document.
DEFAULT_INTERVAL_S = 30.0
#: Delay after a whole-scene change before it is autosaved (coalesces bursts).
SOON_MS = 1000


class Autosaver(QObject):
    """Autosaves ``window.doc`` and offers to restore a crashed session's work.

    Parameters
    ----------
    window : ui.main_window.MainWindow
    interval_s : float, optional
        Seconds between autosaves; default the ``autosave/interval_s`` setting.
    """

    def __init__(self, window, interval_s: float | None = None):
        super().__init__(window)
        # The window is this object's Qt parent, not a Python attribute: no reference
        # cycle keeps a closed window's wrapper alive after Qt deleted it.
        self.doc = window.doc
        if interval_s is None:
            interval_s = float(window.settings.value("autosave/interval_s",
                                                     DEFAULT_INTERVAL_S))
        self.interval_s = max(0.1, float(interval_s))
        self.offer_box: QMessageBox | None = None
        self.orphan: Orphan | None = None
        self._changed = False
        try:
            self.session: AutosaveSession | None = AutosaveSession()
        except CrystalStudioError as exc:  # e.g. a read-only home: work on, say so
            self.session = None
            window.log.log("warning", f"autosave is off: {exc}")
        self.timer = QTimer(self, interval=int(self.interval_s * 1000))
        self.timer.timeout.connect(self.save_now)
        self._soon = QTimer(self, singleShot=True, interval=SOON_MS)
        self._soon.timeout.connect(self.save_now)
        self.doc.changed.connect(self._doc_changed)
        self.doc.dirtyChanged.connect(self._dirty_changed)

    @property
    def window(self):
        return self.parent()

    # --- writing -------------------------------------------------------------------------

    @property
    def path(self):
        """This session's autosave file (None when autosave is off)."""
        return self.session.path if self.session is not None else None

    def _doc_changed(self, paths) -> None:
        self._changed = True
        if self.doc.model.dirty and not self.timer.isActive():
            self.timer.start()
        if paths is None:  # a whole new scene: a preset, a mesh, an undo of one
            self._soon.start()

    def _dirty_changed(self, dirty: bool) -> None:
        if dirty:
            self._changed = True
            self.timer.start()
            return
        self.timer.stop()
        self._soon.stop()
        self._changed = False
        if self.session is not None:
            self.session.clear()  # saved, or undone back to the saved state

    def save_now(self) -> bool:
        """Write the document if it has unsaved changes not autosaved yet."""
        if self.session is None or not self.doc.model.dirty or not self._changed:
            return False
        t0 = time.perf_counter()
        try:
            self.session.save(self.doc.scene, self.doc.model.path)
        except CrystalStudioError as exc:
            self.window.log.log("warning", f"autosave failed: {exc}")
            return False
        self._changed = False
        self.window.log.log("debug", f"autosaved to {self.session.path} "
                            f"({(time.perf_counter() - t0) * 1e3:.0f} ms)")
        return True

    def close(self) -> None:
        """A clean exit: stop and remove this session's autosave (idempotent)."""
        self.timer.stop()
        self._soon.stop()
        if self.offer_box is not None:
            self.offer_box.close()
        if self.orphan is not None:
            self.orphan.release()  # undecided: offered again next start
            self.orphan = None
        if self.session is not None:
            self.session.close()
            self.session = None

    # --- restoring -----------------------------------------------------------------------

    def offer_restore(self) -> QMessageBox | None:
        """Offer the newest autosave of a crashed session (a window-modal, non-blocking
        box named ``restoreAutosaveBox``); None when there is none."""
        if self.session is None or self.offer_box is not None:
            return None
        orphans = find_orphans(self.session.root)
        if not orphans:
            return None
        self.orphan, rest = orphans[0], orphans[1:]
        for o in rest:
            o.release()  # one at a time: the older ones come up at the next start
        o = self.orphan
        if "error" in o.info:
            where = o.keep_broken()
            self.orphan = None
            self.window.show_error("Cannot restore", f"{o.info['error']} (kept as {where})")
            return None
        when = datetime.datetime.fromtimestamp(o.saved_at).strftime("%Y-%m-%d %H:%M:%S")
        where = (f"“{o.original.name}” (in {o.original.parent})" if o.original
                 else f"the untitled scene “{o.title}”")
        box = QMessageBox(QMessageBox.Icon.Question, "Restore unsaved work?",
                          f"Crystal Studio did not close normally last time. Unsaved changes "
                          f"to {where} were autosaved at {when}.", parent=self.window)
        box.setObjectName("restoreAutosaveBox")
        box.setInformativeText("Restore them as an unsaved document, or discard them?")
        restore = box.addButton("Restore", QMessageBox.ButtonRole.AcceptRole)
        restore.setObjectName("restoreButton")
        discard = box.addButton("Discard", QMessageBox.ButtonRole.DestructiveRole)
        discard.setObjectName("discardButton")
        box.setDefaultButton(restore)
        box.buttonClicked.connect(lambda b: self._answer(b is restore, b is discard))
        box.finished.connect(self._offer_closed)
        self.offer_box = box
        box.open()
        return box

    def _offer_closed(self, _result=None) -> None:
        if self.orphan is not None:  # closed without an answer: keep it for next time
            self.orphan.release()
            self.orphan = None
        self.offer_box = None

    def _answer(self, restore: bool, discard: bool) -> None:
        o, self.orphan = self.orphan, None
        if o is None:
            return
        if discard:
            o.discard()
            self.window.log.log("info", f"discarded the autosave of {o.title}")
        elif restore:
            self.restore(o)
        else:
            o.release()

    def restore(self, orphan: Orphan) -> bool:
        """Load ``orphan`` as an unsaved document named after its original file; its
        files go once this session has autosaved it."""
        try:
            scene = orphan.load()
        except CrystalStudioError as exc:
            where = orphan.keep_broken()
            self.window.show_error("Cannot restore", f"{exc} (kept as {where})")
            return False
        w = self.window
        w.doc.replace(scene, "Restore autosave", path=orphan.original, undoable=False)
        w.doc.undo_stack.resetClean()  # unsaved until saved, even after undo/redo
        w.selection.set(0)
        if w.preview is not None:
            w.preview.frame_all()
        self._changed = True
        if self.save_now():  # this session now holds the work: the old copy can go
            orphan.discard()
        else:
            orphan.release()
        w.log.log("info", f"restored the autosave of {orphan.title}")
        w.statusBar().showMessage(f"restored unsaved changes to {orphan.title}", 8000)
        return True
