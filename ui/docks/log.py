"""Log dock: warnings and errors, newest last."""

from __future__ import annotations

import time

from PySide6.QtGui import QTextCursor
from PySide6.QtWidgets import QDockWidget, QPlainTextEdit


class LogDock(QDockWidget):
    COLOURS = {"info": "#9aa0a6", "warning": "#f9ab00", "error": "#f28b82"}

    def __init__(self, parent=None):
        super().__init__("Log", parent)
        self.setObjectName("dockLog")
        self.text = QPlainTextEdit()
        self.text.setReadOnly(True)
        self.text.setMaximumBlockCount(2000)
        self.setWidget(self.text)
        self.entries: list[tuple[str, str]] = []

    def log(self, level: str, message: str) -> None:
        self.entries.append((level, message))
        stamp = time.strftime("%H:%M:%S")
        colour = self.COLOURS.get(level, "#e8eaed")
        safe = message.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
        self.text.appendHtml(f'<span style="color:#777">{stamp}</span> '
                             f'<span style="color:{colour}"><b>{level}</b> {safe}</span>')
        self.text.moveCursor(QTextCursor.MoveOperation.End)
