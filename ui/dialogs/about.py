"""Help ▸ About (with the version) and Help ▸ Keyboard shortcuts.

The shortcut list is read from the window's QActions each time it opens, so it
always matches the menus.
"""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import (
    QDialog,
    QDialogButtonBox,
    QHeaderView,
    QMenu,
    QMessageBox,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
)

__all__ = ["ShortcutsDialog", "about_text", "show_about", "shortcut_rows", "version"]


def version() -> str:
    """The installed distribution's version, else the package's ``__version__``."""
    from importlib import metadata

    try:
        return metadata.version("crystal-studio")
    except metadata.PackageNotFoundError:
        import crystal_studio

        return crystal_studio.__version__


def about_text() -> str:
    return (f"<b>Crystal Studio {version()}</b><br>"
            "Design and render crystal-like materials on any mesh.<br>"
            "Preview: PyVista; render: our Numba software renderer.")


def show_about(window) -> None:
    QMessageBox.about(window, "About Crystal Studio", about_text())


def _clean(text: str) -> str:
    return text.replace("&&", "\0").replace("&", "").replace("\0", "&").rstrip(".…")


def _menu_paths(window) -> dict[QAction, str]:
    """Each action in the menu bar → "File ▸ Save Image" (submenus included)."""
    out: dict[QAction, str] = {}

    def walk(menu: QMenu, prefix: str) -> None:
        for a in menu.actions():
            if a.menu() is not None:
                walk(a.menu(), f"{prefix}{_clean(a.text())} ▸ ")
            elif not a.isSeparator():
                out.setdefault(a, prefix + _clean(a.text()))

    for top in window.menuBar().actions():
        if top.menu() is not None:
            walk(top.menu(), f"{_clean(top.text())} ▸ ")
    return out


def shortcut_rows(window) -> list[tuple[str, str]]:
    """(action, shortcuts) of every action of ``window`` that has a shortcut, in menu
    order, then the others by name; shortcuts in the platform's notation ("Ctrl+Z")."""
    paths = _menu_paths(window)
    rows, seen = [], set()
    for a in [*paths, *window.findChildren(QAction)]:
        if a in seen:
            continue
        seen.add(a)
        keys = [k.toString(QKeySequence.SequenceFormat.NativeText) for k in a.shortcuts()]
        keys = [k for k in keys if k]
        if keys:
            rows.append((paths.get(a, _clean(a.text())), ", ".join(keys)))
    return rows


class ShortcutsDialog(QDialog):
    """A table of every action's shortcut, built from the window's actions."""

    def __init__(self, window):
        super().__init__(window)
        self.setObjectName("shortcutsDialog")
        self.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
        self.setWindowTitle("Keyboard shortcuts")
        self.rows = shortcut_rows(window)
        self.table = QTableWidget(len(self.rows), 2, self)
        self.table.setHorizontalHeaderLabels(["Action", "Shortcut"])
        self.table.verticalHeader().hide()
        self.table.setEditTriggers(QTableWidget.EditTrigger.NoEditTriggers)
        for r, (name, keys) in enumerate(self.rows):
            self.table.setItem(r, 0, QTableWidgetItem(name))
            self.table.setItem(r, 1, QTableWidgetItem(keys))
        header = self.table.horizontalHeader()
        header.setSectionResizeMode(0, QHeaderView.ResizeMode.Stretch)
        header.setSectionResizeMode(1, QHeaderView.ResizeMode.ResizeToContents)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Close)
        buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addWidget(self.table)
        layout.addWidget(buttons)
        self.resize(460, 420)
