"""Export Preset: a name and description; written atomically to the user preset folder
(or, with "Export to file…", anywhere). Its thumbnail is the render on screen (when it is of
the current scene), cached for the Presets dock; otherwise the dock renders one."""

from __future__ import annotations

import re

from PySide6.QtCore import Qt
from PySide6.QtGui import QPixmap
from PySide6.QtWidgets import (
    QDialog,
    QDialogButtonBox,
    QFormLayout,
    QLabel,
    QLineEdit,
)


def slug(name: str) -> str:
    """A file-name-safe preset name: ``My Ruby!`` → ``my-ruby``."""
    s = re.sub(r"[^a-z0-9]+", "-", name.strip().lower()).strip("-")
    return s or "preset"


class ExportPresetDialog(QDialog):
    """Name, description and the thumbnail the preset will get (the shown render)."""

    def __init__(self, description: str, folder: str, parent=None, thumbnail=None):
        super().__init__(parent)
        self.setWindowTitle("Export Preset")
        form = QFormLayout(self)
        self.thumbnail = QLabel()
        self.thumbnail.setObjectName("presetThumbnail")
        self.thumbnail.setFixedSize(96, 96)
        self.thumbnail.setStyleSheet("border: 1px solid #555; background: #222; color: #888;")
        self.thumbnail.setAlignment(Qt.AlignmentFlag.AlignCenter)
        if thumbnail is not None and not thumbnail.isNull():
            self.thumbnail.setPixmap(QPixmap.fromImage(thumbnail))
        else:
            self.thumbnail.setText("rendered\nlater")
        form.addRow("Thumbnail", self.thumbnail)
        self.name = QLineEdit()
        self.name.setPlaceholderText("my-crystal")
        self.description = QLineEdit(description)
        form.addRow("Name", self.name)
        form.addRow("Description", self.description)
        hint = QLabel(f"Saved to <i>{folder}</i>; it appears in the Presets dock.")
        hint.setWordWrap(True)
        form.addRow(hint)
        self.to_file = False
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Save
                                   | QDialogButtonBox.StandardButton.Cancel)
        other = buttons.addButton("Export to file…", QDialogButtonBox.ButtonRole.ActionRole)
        other.clicked.connect(self._to_file)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        form.addRow(buttons)

    def _to_file(self) -> None:
        self.to_file = True
        self.accept()
