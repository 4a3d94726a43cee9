"""A dock whose content is rebuilt when the scene's structure changes."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QDockWidget, QScrollArea, QVBoxLayout, QWidget

from ..document import QtDocument
from ..edit_guard import install_edit_guard
from ..fields import retire


class SceneDock(QDockWidget):
    """Scrollable dock content from :meth:`build`; rebuilt when :meth:`structure` changes.

    ``structure`` returns a hashable summary of what the layout depends on
    (object count, light kinds, mesh kind …); value edits only refresh editors.
    """

    def __init__(self, title: str, object_name: str, doc: QtDocument, parent=None):
        super().__init__(title, parent)
        self.setObjectName(object_name)
        self.doc = doc
        self.setAllowedAreas(Qt.DockWidgetArea.AllDockWidgetAreas)
        self.scroll = QScrollArea()
        self.scroll.setWidgetResizable(True)
        self.scroll.setFrameShape(QScrollArea.Shape.NoFrame)
        # Rows wrap before anything is cut off; a scroll bar is the last resort.
        self.scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAsNeeded)
        self.setWidget(self.scroll)
        self._structure = None
        install_edit_guard()  # the wheel edits only a focused field; undo from any field
        doc.changed.connect(self._on_changed)

    def structure(self):
        return None

    def build(self, layout: QVBoxLayout) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def rebuild(self) -> None:
        self._structure = self.structure()
        content = QWidget()
        layout = QVBoxLayout(content)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.setSpacing(6)
        self.build(layout)
        layout.addStretch(1)
        old = self.scroll.takeWidget()
        self.scroll.setWidget(content)
        if old is not None:
            retire(old)  # deleted later: until then it must not read the new scene
            old.deleteLater()

    def _on_changed(self, paths) -> None:
        if self.structure() != self._structure:
            self.rebuild()
