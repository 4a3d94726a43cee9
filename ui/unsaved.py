"""The question asked before unsaved changes could be lost (closing the window)."""

from __future__ import annotations

from PySide6.QtWidgets import QMessageBox

Button = QMessageBox.StandardButton


def ask_to_save(window, name: str) -> QMessageBox.StandardButton:
    """Ask whether to save the changes to ``name``: Save, Discard or Cancel.

    A modal box named ``unsavedChangesBox`` (Save is the default, Escape cancels).
    """
    box = QMessageBox(QMessageBox.Icon.Warning, "Unsaved changes",
                      f"Save the changes to “{name}” before closing?",
                      Button.Save | Button.Discard | Button.Cancel, window)
    box.setObjectName("unsavedChangesBox")
    box.setInformativeText("If you don't save, your changes since the last save are lost.")
    box.setDefaultButton(Button.Save)
    box.setEscapeButton(Button.Cancel)
    box.button(Button.Discard).setText("Don't Save")
    try:
        return Button(box.exec())  # the button clicked (Escape / closing the box: Cancel)
    finally:
        box.deleteLater()
