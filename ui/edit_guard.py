"""Safe editing for every field of the application: one event filter on the QApplication.

* **The wheel edits only a focused field.** A spin box, combo box or slider (not a
  scroll bar) gets wheel events only while it has keyboard focus; otherwise the
  wheel scrolls the scroll area the field sits in (a dock), as a user expects. Such
  widgets are given ``StrongFocus`` when polished (Qt's ``WheelFocus`` would hand them
  focus on the first wheel tick), so a click or Tab focuses them, never the wheel.
* **Undo / redo reach the document from a focused field.** A line edit or spin box
  takes Ctrl+Z for its own text undo; once its value is committed (Enter), Ctrl+Z,
  Ctrl+Shift+Z and Ctrl+Y go to the window's Undo / Redo actions instead
  (``undo_action`` / ``redo_action`` of the first ancestor that has them). While the
  field holds typing not yet committed, the field's own undo takes the typing back.
* **Right-click a field → Reset to default.** A widget with a ``field_menu(widget)``
  method (a :class:`~ui.fields.FieldEditor`), or a label whose buddy has one, shows
  that menu.

Install with :func:`install_edit_guard` (idempotent); the docks and ``ui.app`` do.
"""

from __future__ import annotations

from PySide6.QtCore import QEvent, QObject, QPointF, Qt
from PySide6.QtGui import QKeySequence, QWheelEvent
from PySide6.QtWidgets import (
    QAbstractScrollArea,
    QAbstractSlider,
    QAbstractSpinBox,
    QApplication,
    QComboBox,
    QDockWidget,
    QDoubleSpinBox,
    QLabel,
    QLineEdit,
    QPlainTextEdit,
    QScrollBar,
    QSpinBox,
    QTextEdit,
    QWidget,
)

__all__ = ["EditGuard", "install_edit_guard", "is_value_widget"]

_T = QEvent.Type
_WATCHED = frozenset({_T.Wheel, _T.ShortcutOverride, _T.Polish, _T.ContextMenu})


def is_value_widget(w: QObject) -> bool:
    """A widget the wheel would change: a spin box, a combo box, a slider (not a scroll bar)."""
    return isinstance(w, (QAbstractSpinBox, QComboBox)) or (
        isinstance(w, QAbstractSlider) and not isinstance(w, QScrollBar))


def _value_widget_of(w: QObject) -> QWidget | None:
    """``w`` or the value widget it is part of (a spin box's line edit → the spin box)."""
    while isinstance(w, QWidget):
        if is_value_widget(w):
            return w
        if w.isWindow():
            return None
        parent = w.parentWidget()
        # only a widget's own parts: a line edit inside a spin box / an editable combo
        if not isinstance(w, QLineEdit) and not is_value_widget(parent):
            return None
        w = parent
    return None


def _has_focus(w: QWidget) -> bool:
    focus = QApplication.focusWidget()
    return focus is not None and (focus is w or w.isAncestorOf(focus))


def _scroll_area_of(w: QWidget) -> QAbstractScrollArea | None:
    p = w.parentWidget()
    while p is not None:
        if isinstance(p, QAbstractScrollArea) and not is_value_widget(p):
            return p
        if p.isWindow():
            return None
        p = p.parentWidget()
    return None


def _history_key(e) -> str | None:
    """"undo" / "redo" for the key sequences the Edit menu uses, else None."""
    if e.matches(QKeySequence.StandardKey.Undo):
        return "undo"
    if e.matches(QKeySequence.StandardKey.Redo):
        return "redo"
    mods = e.modifiers() & ~Qt.KeyboardModifier.KeypadModifier
    ctrl = Qt.KeyboardModifier.ControlModifier
    if e.key() == Qt.Key.Key_Y and mods == ctrl:
        return "redo"
    if e.key() == Qt.Key.Key_Z and mods == ctrl | Qt.KeyboardModifier.ShiftModifier:
        return "redo"
    return None


def _pending_typing(w: QWidget) -> bool | None:
    """Whether a text field holds typing not yet committed; None: not a text field that
    keeps its own undo (the document's undo then works as everywhere)."""
    if isinstance(w, QLineEdit) and isinstance(w.parentWidget(), QAbstractSpinBox):
        w = w.parentWidget()
    if isinstance(w, (QSpinBox, QDoubleSpinBox)):
        if w.specialValueText() and w.value() == w.minimum():
            shown = w.specialValueText()
        else:
            shown = w.prefix() + w.textFromValue(w.value()) + w.suffix()
        return w.text() != shown
    if isinstance(w, QAbstractSpinBox):
        return False
    if isinstance(w, QLineEdit):
        return w.isModified() and not w.isReadOnly()
    if isinstance(w, (QTextEdit, QPlainTextEdit)):
        return None if w.isReadOnly() else True  # a text editor keeps its own undo
    return None


def _history_owner(w: QWidget) -> QWidget | None:
    """The window (or a floating dock's main window) with ``undo_action``."""
    while w is not None:
        if hasattr(w, "undo_action") and hasattr(w, "redo_action"):
            return w
        if w.isWindow() and not isinstance(w, QDockWidget):
            return None
        w = w.parentWidget()
    return None


def _field_of(w: QObject):
    """The nearest widget with a ``field_menu`` (a field editor) at ``w``, or the
    editor a label names as its buddy."""
    if isinstance(w, QLabel) and w.buddy() is not None and hasattr(w.buddy(), "field_menu"):
        return w.buddy()
    while isinstance(w, QWidget):
        if hasattr(w, "field_menu"):
            return w
        if w.isWindow():
            return None
        w = w.parentWidget()
    return None


class EditGuard(QObject):
    """The application-wide event filter described in the module docstring."""

    def eventFilter(self, obj: QObject, event: QEvent) -> bool:  # noqa: N802 (Qt API)
        t = event.type()
        if t not in _WATCHED:
            return False
        if t == _T.Polish:
            if is_value_widget(obj) and obj.focusPolicy() == Qt.FocusPolicy.WheelFocus:
                obj.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
            return False
        if t == _T.Wheel:
            return self._wheel(obj, event)
        if t == _T.ShortcutOverride:
            return self._shortcut_override(event)
        return self._context_menu(obj, event)

    def _wheel(self, obj: QObject, event: QWheelEvent) -> bool:
        w = _value_widget_of(obj)
        if w is None:
            return False
        if _has_focus(w):
            field = _field_of(w)
            if field is not None and hasattr(field, "wheel_step"):
                field.wheel_step()  # the ticks of one wheel turn are one undo step
            return False
        area = _scroll_area_of(w)
        if area is not None:  # scroll the dock instead, as if the field were not there
            vp = area.viewport()
            pos = QPointF(vp.mapFromGlobal(event.globalPosition().toPoint()))
            forwarded = QWheelEvent(pos, event.globalPosition(), event.pixelDelta(),
                                    event.angleDelta(), event.buttons(), event.modifiers(),
                                    event.phase(), event.inverted(), event.source())
            QApplication.sendEvent(vp, forwarded)
        return True  # the unfocused field never sees it

    def _shortcut_override(self, event) -> bool:
        which = _history_key(event)
        if which is None:
            return False
        focus = QApplication.focusWidget()
        if focus is None or _pending_typing(focus) is not False:
            return False  # not a field, or its own typing to take back first
        if _history_owner(focus) is None:
            return False
        # Not overridden: the key press goes on to the window's Undo / Redo shortcut.
        event.ignore()
        return True

    def _context_menu(self, obj: QObject, event) -> bool:
        field = _field_of(obj)
        if field is None:
            return False
        menu = field.field_menu(obj)
        if menu is None:
            return False
        menu.exec(event.globalPos())
        menu.deleteLater()
        return True


_GUARDS: dict[int, EditGuard] = {}


def install_edit_guard(app: QApplication | None = None) -> EditGuard | None:
    """Install the :class:`EditGuard` on ``app`` (the running QApplication) once.

    Returns
    -------
    EditGuard or None
        The guard (None when there is no QApplication yet).
    """
    app = app or QApplication.instance()
    if app is None:
        return None
    guard = _GUARDS.get(id(app))
    if guard is not None and guard.parent() is app:
        return guard
    guard = EditGuard(app)
    app.installEventFilter(guard)
    _GUARDS[id(app)] = guard
    return guard
