"""Object dock: which object, its mesh source (primitive + parameters, or a file),
transform (XYZ rotation sliders with spin boxes), name and visibility. An object's
fields that are parameters of a shading feature (its tangent mode, for normal mapping)
are edited beside that feature's switch in the Shading dock, not here too."""

from __future__ import annotations

import math
from pathlib import Path

from PySide6.QtCore import QObject, QSignalBlocker, Signal
from PySide6.QtGui import QAction
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSizePolicy,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from crystal_studio.edit_labels import format_value, same_value
from crystal_studio.mesh import list_primitives
from crystal_studio.scene import SceneObject, Transform, field_info

from ..fields import Form, label_text, make_field_menu
from .base import SceneDock

MESH_FILTER = "Meshes (*.obj *.ply *.stl *.json);;All files (*)"


class ObjectSelection(QObject):
    """The object the Object, Material and Shading docks edit, and which of its
    materials (``material``: a file material's name, "" for the object's own)."""

    changed = Signal(int)
    materialChanged = Signal(str)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.index = 0
        self.material = ""

    def set(self, i: int) -> None:
        if i != self.index:
            self.index = i
            self.changed.emit(i)

    def set_material(self, name: str) -> None:
        if name != self.material:
            self.material = name
            self.materialChanged.emit(name)


class PrimitiveParam(QWidget):
    """One typed parameter of a primitive, stored beside ``primitive`` in the mesh spec.

    ``spec`` is the parameter's entry of :func:`list_primitives`: an ``int`` gets a
    spin box, a ``float`` a decimal spin box with its range and unit (exclusive bounds
    nudged in by a step), a ``bool`` a check box and a ``profile`` a choice of the
    bundled profiles (a profile given as points shows as "custom" and stays).
    """

    def __init__(self, doc, path: str, spec: dict, parent=None):
        super().__init__(parent)
        self.doc, self.path, self.spec = doc, path, spec
        self.mesh_path, self.name = path.rsplit(".", 1)
        kind = spec["type"]
        self.kind = kind
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        tip = [spec.get("description", "")]
        if kind == "int":
            w = QSpinBox()
            w.setRange(int(spec["min"]), int(spec["max"]))
            w.setKeyboardTracking(False)
            w.valueChanged.connect(lambda v: self._set(int(v)))
            tip.append(f"{spec['min']}…{spec['max']}")
        elif kind == "float":
            w = QDoubleSpinBox()
            lo, hi = float(spec["min"]), float(spec["max"])
            step = 10 ** (math.floor(math.log10(max(hi - lo, 1e-9))) - 3)
            w.setDecimals(max(0, min(6, -int(math.floor(math.log10(step))))))
            w.setSingleStep(step * 10)
            w.setRange(lo + (step if spec.get("exclusive_min") else 0.0),
                       hi - (step if spec.get("exclusive_max") else 0.0))
            w.setKeyboardTracking(False)
            unit = spec.get("unit")
            if unit == "deg":
                w.setSuffix(" °")
            elif unit and unit != "world":
                w.setSuffix(f" {unit}")
            w.valueChanged.connect(lambda v: self._set(float(v)))
            left = "(" if spec.get("exclusive_min") else "["
            right = ")" if spec.get("exclusive_max") else "]"
            tip.append(f"{left}{lo:g}, {hi:g}{right}" + (f" {unit}" if unit else ""))
        elif kind == "bool":
            w = QCheckBox()
            w.toggled.connect(lambda b: self._set(bool(b)))
        elif kind == "profile":
            w = QComboBox()
            for name in spec.get("presets") or ():
                w.addItem(name, name)
            w.activated.connect(lambda k: self._profile(w.itemData(k)))
            tip.append("bundled profiles: " + ", ".join(spec.get("presets") or ()))
        else:  # a parameter type this dock does not know: show it, read-only
            w = QLabel()
        w.setToolTip("<br>".join(t for t in tip if t) + f"<br><i>{path}</i>")
        self.editor = w
        lay.addWidget(w)
        if kind != "float":
            lay.addStretch(1)
        self.refresh()
        doc.changed.connect(self._changed)

    def _set(self, value) -> None:
        """Edit the parameter as one undoable change of the whole mesh spec (a parameter
        left at its default is not in the spec, so it has no path of its own yet)."""
        spec = dict(self.doc.get(self.mesh_path))
        spec[self.name] = value
        self.doc.set(self.mesh_path, spec)

    def field_menu(self, widget=None):
        """Right-click: "Reset to default (VALUE)", the primitive's default (one step)."""
        default = self.spec.get("default")
        if self.kind not in ("int", "float", "bool", "profile") or default is None:
            return None

        def make(menu):
            act = QAction(f"Reset to default ({format_value(default)})", menu)
            act.setObjectName("resetToDefault")
            act.setEnabled(not same_value(self.value(), default))
            act.triggered.connect(lambda: self._set(default))
            return act

        return make_field_menu(self, widget, make)

    def _profile(self, value) -> None:
        if value is not None:
            self._set(value)

    def _changed(self, paths) -> None:
        try:
            self.refresh()
        except RuntimeError:  # the widget is being deleted (the dock is rebuilding)
            pass

    def value(self):
        try:
            spec = self.doc.get(self.mesh_path)
        except Exception:  # the object went away before this widget
            return self.spec["default"]
        return spec.get(self.name, self.spec["default"]) if isinstance(spec, dict) else (
            self.spec["default"])

    def refresh(self) -> None:
        v = self.value()
        w = self.editor
        with QSignalBlocker(w):
            if self.kind == "int":
                w.setValue(int(v))
            elif self.kind == "float":
                w.setValue(float(v))
            elif self.kind == "bool":
                w.setChecked(bool(v))
            elif self.kind == "profile":
                k = w.findData(v) if isinstance(v, str) else -1
                custom = w.findData(None)
                if k < 0:
                    if custom < 0:
                        w.addItem(f"custom ({len(v)} points)", None)
                        custom = w.count() - 1
                    w.setCurrentIndex(custom)
                else:
                    if custom >= 0:
                        w.removeItem(custom)
                    w.setCurrentIndex(k)
            else:
                w.setText(str(v))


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
        in_shading = tuple(fi["name"] for fi in field_info(SceneObject) if fi.get("feature"))
        QVBoxLayout(other).addWidget(
            Form(self.doc, SceneObject, prefix,
                 skip=("mesh", "transform", "material", *in_shading)))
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
        self.params: dict[str, PrimitiveParam] = {}
        if current in prims:
            for pname, spec in prims[current]["parameters"].items():
                ed = PrimitiveParam(self.doc, f"{prefix}.mesh.{pname}", spec)
                self.params[pname] = ed
                lbl = QLabel(label_text(pname))
                lbl.setToolTip(ed.editor.toolTip())
                lbl.setBuddy(ed)  # right-click the label: reset to default
                form.addRow(lbl, ed)
        else:
            row = QHBoxLayout()
            path = QLabel(Path(mesh.get("path", "")).name)
            path.setToolTip(mesh.get("path", ""))
            path.setWordWrap(True)
            path.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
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
