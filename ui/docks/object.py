"""Object dock: which object, its mesh source (primitive + parameters, or a file),
transform (XYZ rotation sliders with spin boxes) and tangent mode."""

from __future__ import annotations

from PySide6.QtCore import QObject, QSignalBlocker, Signal
from PySide6.QtWidgets import (
    QComboBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from crystal_studio.mesh import list_primitives
from crystal_studio.scene import SceneObject, Transform, field_info

from ..fields import Form, label_text
from .base import SceneDock

MESH_FILTER = "Meshes (*.obj *.json);;All files (*)"


class ObjectSelection(QObject):
    """The object the Object and Material docks edit."""

    changed = Signal(int)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.index = 0

    def set(self, i: int) -> None:
        if i != self.index:
            self.index = i
            self.changed.emit(i)


class PrimitiveParam(QWidget):
    """One integer parameter of a primitive (stored beside ``primitive`` in the mesh spec)."""

    def __init__(self, doc, path: str, spec: dict, parent=None):
        super().__init__(parent)
        self.doc, self.path, self.spec = doc, path, spec
        self.spin = QSpinBox()
        self.spin.setRange(spec["min"], spec["max"])
        self.spin.setKeyboardTracking(False)
        self.spin.setToolTip(f"{spec['description']}<br>{spec['min']}…{spec['max']}"
                             f"<br><i>{path}</i>")
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.spin)
        lay.addStretch(1)
        self.refresh()
        self.spin.valueChanged.connect(lambda v: self.doc.set(self.path, int(v)))
        doc.changed.connect(lambda _p: self.refresh())

    def refresh(self) -> None:
        try:
            v = self.doc.get(self.path)
        except Exception:
            v = self.spec["default"]
        with QSignalBlocker(self.spin):
            self.spin.setValue(int(v))


class ObjectDock(SceneDock):
    def __init__(self, doc, selection: ObjectSelection, parent=None):
        super().__init__("Object", "dockObject", doc, parent)
        self.selection = selection
        selection.changed.connect(lambda _i: self.rebuild())
        self.rebuild()

    def structure(self):
        objs = self.doc.scene.objects
        i = self.selection.index
        mesh = objs[i].mesh.model_dump(mode="json") if i < len(objs) else None
        kind = (mesh.get("primitive") or "file") if mesh else None
        return (tuple(o.name for o in objs), i, kind)

    def build(self, layout) -> None:
        objs = self.doc.scene.objects
        if not objs:
            layout.addWidget(QLabel("The scene has no objects."))
            return
        if self.selection.index >= len(objs):
            self.selection.index = 0
        i = self.selection.index
        prefix = f"objects[{i}]"
        pick = QComboBox()
        pick.setObjectName("objectPicker")
        for k, o in enumerate(objs):
            pick.addItem(f"{k}: {o.name}")
        pick.setCurrentIndex(i)
        pick.currentIndexChanged.connect(self.selection.set)
        layout.addWidget(pick)

        layout.addWidget(self._mesh_group(prefix))
        tbox = QGroupBox("Transform")
        QVBoxLayout(tbox).addWidget(Form(self.doc, Transform, f"{prefix}.transform",
                                         overrides={"rotate_deg": {"sliders": (-180, 180)}}))
        layout.addWidget(tbox)
        other = QGroupBox("Object")
        QVBoxLayout(other).addWidget(
            Form(self.doc, SceneObject, prefix, skip=("mesh", "transform", "material")))
        layout.addWidget(other)

    def _mesh_group(self, prefix: str) -> QGroupBox:
        box = QGroupBox("Mesh source")
        form = QFormLayout(box)
        mesh = self.doc.get(f"{prefix}.mesh")
        prims = list_primitives()
        source = QComboBox()
        source.setObjectName("meshSource")
        for name, info in prims.items():
            source.addItem(name.replace("_", " "), name)
            source.setItemData(source.count() - 1, info["description"], 3)  # ToolTipRole
        source.addItem("file…", "file")
        current = mesh.get("primitive", "file")
        source.setCurrentIndex(source.findData(current))
        tip = next(f["description"] for f in field_info(SceneObject) if f["name"] == "mesh")
        source.setToolTip(tip)
        source.activated.connect(lambda k: self._set_source(prefix, source.itemData(k)))
        form.addRow("Source", source)
        if current in prims:
            for pname, spec in prims[current]["parameters"].items():
                form.addRow(label_text(pname),
                            PrimitiveParam(self.doc, f"{prefix}.mesh.{pname}", spec))
        else:
            row = QHBoxLayout()
            path = QLabel(mesh.get("path", ""))
            path.setWordWrap(True)
            browse = QPushButton("Browse…")
            browse.clicked.connect(lambda: self._browse(prefix))
            row.addWidget(path, 1)
            row.addWidget(browse)
            holder = QWidget()
            holder.setLayout(row)
            form.addRow("File", holder)
        return box

    def _set_source(self, prefix: str, which: str) -> None:
        if which == "file":
            self._browse(prefix)
        else:
            self.doc.set(f"{prefix}.mesh", {"primitive": which})

    def _browse(self, prefix: str) -> None:
        name, _ = QFileDialog.getOpenFileName(self, "Choose a mesh", "", MESH_FILTER)
        if name:
            self.doc.set(f"{prefix}.mesh", {"path": name})
        else:
            self.rebuild()
