"""Export Mesh: the selected object's mesh as mesh JSON with its tangent frames.

The file is written by :func:`crystal_studio.mesh.meshjson.save_mesh_json`
(atomic: a failed export leaves an existing file intact), in object space,
with the frames of the chosen mode (``crystal-studio mesh convert`` writes
the same file).
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QPushButton,
    QWidget,
)

from crystal_studio.mesh.tangents import MODES

#: What each choice writes (shown under the choice).
MODE_NOTES = {
    "file": "the frames stored in the mesh file, unchanged",
    "seed": "per-vertex UV-gradient frames, averaged and orthogonalised (the student "
            "project's method)",
    "per_fragment": "per_fragment frames are made per pixel by the renderer; the file "
                    "stores the seed vertex frames",
    "mikktspace": "MikkTSpace frames (matches Blender / Substance bakes); vertices whose "
                  "corners need different frames are split",
}


class ExportMeshDialog(QDialog):
    """Choose the file and the tangent mode; ``values()`` → (path, mode or "file")."""

    def __init__(self, object_name: str, mode: str, has_stored: bool, folder: str,
                 parent=None):
        super().__init__(parent)
        self.setWindowTitle("Export Mesh (JSON with TBN)")
        self.setMinimumWidth(480)
        form = QFormLayout(self)
        self.path = QLineEdit(str(Path(folder or ".") / f"{object_name}.json"))
        self.path.setObjectName("exportMeshPath")
        browse = QPushButton("Browse…")
        browse.clicked.connect(self._browse)
        row = QHBoxLayout()
        row.setContentsMargins(0, 0, 0, 0)
        row.addWidget(self.path, 1)
        row.addWidget(browse)
        holder = QWidget()
        holder.setLayout(row)
        form.addRow("File", holder)
        self.mode = QComboBox()
        self.mode.setObjectName("exportMeshMode")
        if has_stored:
            self.mode.addItem("as stored in the file", "file")
        for m in MODES:
            self.mode.addItem(m + (" (the object's mode)" if m == mode else ""), m)
        self.mode.setCurrentIndex(self.mode.findData("file" if has_stored else mode))
        form.addRow("Tangent frames", self.mode)
        self.note = QLabel()
        self.note.setWordWrap(True)
        self.note.setStyleSheet("color: #aab;")
        form.addRow(self.note)
        self.mode.currentIndexChanged.connect(self._note)
        self._note()
        hint = QLabel("Positions, normals, uvs, tan / binorm / tangent_sign and triangles, "
                      "in object space; floats are exact (the file loads back bit for bit).")
        hint.setWordWrap(True)
        form.addRow(hint)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Save
                                   | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        form.addRow(buttons)

    def _note(self) -> None:
        self.note.setText(MODE_NOTES.get(self.mode.currentData(), ""))

    def _browse(self) -> None:
        name, _ = QFileDialog.getSaveFileName(self, "Export mesh", self.path.text(),
                                              "Mesh JSON (*.json)")
        if name:
            self.path.setText(name)

    def values(self) -> tuple[Path, str]:
        p = self.path.text().strip()
        if p and not p.lower().endswith(".json"):
            p += ".json"
        return Path(p), self.mode.currentData()
