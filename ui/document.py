"""The Qt side of the scene document: change signals and undo/redo.

:class:`QtDocument` wraps a :class:`crystal_studio.document.SceneDocument`.
Every edit is a :class:`SetValueCommand` (one JSON path, old and new value)
or a :class:`ReplaceSceneCommand` pushed on a ``QUndoStack``; commands that
share a non-zero *drag id* (one slider drag, one camera orbit) merge into one
undo step. A step reads as the user named things: "Shininess 40 → 35"
(:func:`crystal_studio.edit_labels.edit_label`); a merged drag shows its first old
and its last new value.
"""

from __future__ import annotations

import contextlib
import itertools
from typing import Any

from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QUndoCommand, QUndoStack

from crystal_studio.document import SceneDocument
from crystal_studio.edit_labels import edit_label
from crystal_studio.errors import CrystalStudioError
from crystal_studio.scene import Scene

_SET_ID = 4201
_drag_ids = itertools.count(1)


def new_drag_id() -> int:
    """A fresh id: edits carrying it merge into one undo step."""
    return next(_drag_ids)


class SetValueCommand(QUndoCommand):
    """One edit: ``path`` from ``old`` to ``new``.

    ``shown`` is what the label names: ``(path, old, new)`` as the user sees them,
    when the path set differs from the field edited (a file material's patch, the
    first edit of an omitted material); by default the edit itself.
    """

    def __init__(self, doc: QtDocument, path: str, old: Any, new: Any, drag_id: int = 0,
                 shown: tuple[str, Any, Any] | None = None):
        super().__init__()
        self.doc, self.path, self.old, self.new, self.drag_id = doc, path, old, new, drag_id
        self.shown = shown if shown is not None else (path, old, new)
        self._first = True
        self._relabel()

    def _relabel(self) -> None:
        self.setText(edit_label(self.doc.scene, *self.shown))

    def id(self) -> int:
        return _SET_ID if self.drag_id else -1

    def mergeWith(self, other: QUndoCommand) -> bool:  # noqa: N802 (Qt API)
        if not isinstance(other, SetValueCommand):
            return False
        if other.drag_id != self.drag_id or other.path != self.path:
            return False
        self.new = other.new
        # the drag's first old value, its last new one
        self.shown = (other.shown[0], self.shown[1], other.shown[2])
        self._relabel()
        return True

    def redo(self) -> None:
        if self._first:  # the value was applied (and validated) before the push
            self._first = False
            return
        self.doc.model.set(self.path, self.new)

    def undo(self) -> None:
        self.doc.model.set(self.path, self.old)


class ReplaceSceneCommand(QUndoCommand):
    def __init__(self, doc: QtDocument, old: Scene, new: Scene, text: str):
        super().__init__(text)
        self.doc, self.old, self.new = doc, old, new
        self._first = True

    def redo(self) -> None:
        if self._first:
            self._first = False
            return
        self.doc.model.replace(self.new)

    def undo(self) -> None:
        self.doc.model.replace(self.old)


class QtDocument(QObject):
    """The scene document for widgets: Qt signals, an undo stack and error reporting.

    Signals
    -------
    changed(object)
        A tuple of changed JSON paths, or None when the whole scene changed.
    dirtyChanged(bool)
    editFailed(str)
        An edit was rejected (the message names the path and what was expected).
    """

    changed = Signal(object)
    dirtyChanged = Signal(bool)
    editFailed = Signal(str)

    def __init__(self, scene: Scene, path=None, parent: QObject | None = None):
        super().__init__(parent)
        self.model = SceneDocument(scene, path)
        self.undo_stack = QUndoStack(self)
        self.model.changed.connect(self._forward_changed)
        self.model.dirty_changed.connect(self._forward_dirty)
        self.undo_stack.cleanChanged.connect(self._clean_changed)

    # The stack and this object can go in either order at teardown: forward quietly.
    def _forward_changed(self, paths) -> None:
        with contextlib.suppress(RuntimeError):
            self.changed.emit(paths)

    def _forward_dirty(self, dirty: bool) -> None:
        with contextlib.suppress(RuntimeError):
            self.dirtyChanged.emit(dirty)

    def _clean_changed(self, clean: bool) -> None:
        self.model.set_dirty(not clean)

    @property
    def scene(self) -> Scene:
        return self.model.scene

    def get(self, path: str) -> Any:
        return self.model.get(path)

    def set(self, path: str, value: Any, drag_id: int = 0,
            shown: tuple[str, Any, Any] | None = None) -> bool:
        """Apply one edit as an undoable step; False (and ``editFailed``) if rejected.

        Parameters
        ----------
        path, value
            The JSON path and its new value.
        drag_id : int
            Non-zero: merge with the previous step of the same drag (:func:`new_drag_id`).
        shown : tuple, optional
            ``(path, old, new)`` the undo label names instead of the edit itself.
        """
        try:
            old = self.model.get(path)
        except CrystalStudioError as exc:
            self.editFailed.emit(str(exc))
            return False
        if old == value or (isinstance(value, tuple) and old == list(value)):
            return True
        try:
            self.model.set(path, value)
        except CrystalStudioError as exc:
            self.editFailed.emit(str(exc))
            self.changed.emit((path,))  # let the widget show the value that stayed
            return False
        new = self.model.get(path)
        self.undo_stack.push(SetValueCommand(self, path, old, new, drag_id, shown))
        return True

    def replace(self, scene: Scene, text: str = "Replace scene", *, path=...,
                undoable: bool = True) -> None:
        """Swap in a whole scene (preset, opened file); undoable unless told otherwise."""
        old = self.model.scene
        if undoable:
            self.model.replace(scene, path=path)
            self.undo_stack.push(ReplaceSceneCommand(self, old, scene, text))
        else:
            self.undo_stack.clear()
            self.model.replace(scene, path=path, dirty=False)
            self.undo_stack.setClean()

    def mark_saved(self, path) -> None:
        self.model.path = path
        self.undo_stack.setClean()
        self.model.set_dirty(False)
