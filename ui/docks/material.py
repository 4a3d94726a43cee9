"""Material dock: colours, coefficients and the texture / normal / specular map slots
(the only dock with them: the Shading dock's map features point here).

An object whose mesh file defines materials (MTL, glTF) shades each face with its
own; a picker chooses which one the form edits: "Whole object" (the object's
``material``, which replaces them all) or one of the file's by name, whose edits are
kept as a patch in ``objects[i].materials[name]`` over the file's values. The form
always shows the values in effect (the file's, until something changes them).

A material's feature sub-models (crystal, solid facets: fields whose metadata
names a shading feature and that are forms of their own) are edited in that
feature's group of the Shading dock, beside its switch; a link here leads there.
"""

from __future__ import annotations

import json
from typing import Any

from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtWidgets import QComboBox, QFormLayout, QGroupBox, QLabel, QVBoxLayout

from crystal_studio.errors import SceneError
from crystal_studio.materials import object_materials
from crystal_studio.mesh import loaded_mesh
from crystal_studio.scene import Material, field_info, parse_path

from ..fields import Form, label_text
from .base import SceneDock
from .object import ObjectSelection

#: The picker's entry for the object's own ``material``.
WHOLE = ""


def feature_groups(model_cls) -> list[dict]:
    """The fields of ``model_cls`` that the Shading dock shows as forms of their own."""
    return [fi for fi in field_info(model_cls) if fi.get("feature") and fi.get("model")
            is not None and "TextureMap" not in fi["type"]]


def file_material_names(doc, i: int) -> list[str] | None:
    """The names of object ``i``'s file materials ([] for none; None while its mesh
    has not been loaded yet: nothing is read on the GUI thread)."""
    obj = doc.scene.objects[i]
    spec = obj.mesh.model_dump(mode="json")
    if "primitive" in spec:
        return []
    mesh = loaded_mesh(spec, doc.scene.base_dir)
    if mesh is None:
        return None
    return [m.name for m in mesh.materials]


def _set_in(data: dict, parts: list, value: Any) -> dict:
    """A copy of ``data`` with ``value`` at ``parts`` (missing objects created)."""
    out = dict(data)
    head = parts[0]
    if len(parts) == 1:
        out[head] = value
    else:
        inner = out.get(head)
        out[head] = _set_in(inner if isinstance(inner, dict) else {}, parts[1:], value)
    return out


class MaterialView:
    """The document as the Material form sees it: one of an object's materials.

    Reads give the values in effect (an omitted material's defaults, a file material's
    values under its patch); the first edit of an omitted material sets the whole
    ``material``, an edit of a file material sets the object's ``materials`` patches,
    so that one undo step takes each edit back exactly. Everything else is the
    document's.
    """

    def __init__(self, doc, index: int, name: str):
        self._doc, self.index, self.name = doc, index, name
        whole = f"objects[{index}].material"
        key = json.dumps(name, ensure_ascii=False)
        self.prefix = whole if name == WHOLE else f"objects[{index}].materials[{key}]"
        self._memo: tuple | None = None  # (scene, effective material data)

    def __getattr__(self, attr):
        return getattr(self._doc, attr)

    def _obj(self):
        objs = self._doc.scene.objects
        if not 0 <= self.index < len(objs):  # the scene changed under a form being replaced
            raise SceneError("no such object", location=f"objects[{self.index}]")
        return objs[self.index]

    def effective(self) -> dict:
        """The material in effect, as JSON data (texture maps in their object form).

        Worked out once per scene: every editor of the form reads it on each change,
        and each change makes a new scene object (so an old result is never reused)."""
        scene = self._doc.scene
        if self._memo is None or self._memo[0] is not scene:
            self._memo = (scene, self._effective())
        return self._memo[1]

    def _effective(self) -> dict:
        obj = self._obj()
        if self.name == WHOLE:
            mat = obj.material if obj.material is not None else Material()
        else:
            mesh = loaded_mesh(obj.mesh.model_dump(mode="json"), self._doc.scene.base_dir)
            mats = {om.name: om.material for om in object_materials(obj, mesh)}
            mat = mats.get(self.name, Material())
        return mat.model_dump(mode="json", context={"expand_textures": True})

    def _sub(self, path: str) -> list | None:
        if path == self.prefix:
            return []
        if path.startswith(self.prefix + ".") or path.startswith(self.prefix + "["):
            return parse_path(path)[len(parse_path(self.prefix)):]
        return None

    def get(self, path: str) -> Any:
        sub = self._sub(path)
        if sub is None:
            return self._doc.get(path)
        node: Any = self.effective()
        for part in sub:
            try:
                node = node[part]
            except (KeyError, IndexError, TypeError):
                raise SceneError("no such value", location=path) from None
        return node

    def set(self, path: str, value: Any, drag_id: int = 0) -> bool:
        sub = self._sub(path)
        if sub is None or not sub:
            return self._doc.set(path, value, drag_id)
        try:
            obj = self._obj()
        except SceneError as exc:
            self._doc.editFailed.emit(str(exc))
            return False
        if self.name == WHOLE and obj.material is not None:
            return self._doc.set(path, value, drag_id)
        # The undo label names the field edited, from the value in effect before.
        shown = (path, self.get(path), value)
        if self.name == WHOLE:
            return self._doc.set(self.prefix, _set_in(self.effective(), sub, value), drag_id,
                                 shown=shown)
        patches = {n: obj.material_patch(n) for n in obj.materials}
        patches[self.name] = _set_in(patches.get(self.name, {}), sub, value)
        return self._doc.set(f"objects[{self.index}].materials", patches, drag_id,
                             shown=shown)


class MaterialDock(SceneDock):
    """Signals: ``showFeature(str)`` when a link to a shading feature's group is clicked."""

    showFeature = Signal(str)

    def __init__(self, doc, selection: ObjectSelection, parent=None):
        super().__init__("Material", "dockMaterial", doc, parent)
        self.selection = selection
        self.picked: dict[int, str] = {}  # object index -> the material the form edits
        selection.changed.connect(lambda _i: self.rebuild())
        self.form: Form | None = None
        self.picker: QComboBox | None = None
        self.view: MaterialView | None = None
        #: The group titled with the edited object's name ("Material of “ball”").
        self.header: QGroupBox | None = None
        self.rebuild()

    def _index(self) -> int:
        """The selected object, kept inside the scene (a scene with fewer objects may
        have come in, by undo or a preset, before the selection is told)."""
        n = len(self.doc.scene.objects)
        return min(max(self.selection.index, 0), n - 1) if n else -1

    def header_text(self) -> str:
        objs, i = self.doc.scene.objects, self._index()
        return f"Material of “{objs[i].name}”" if i >= 0 else "Material"

    def _on_changed(self, paths) -> None:
        super()._on_changed(paths)
        if self.header is not None:  # a rename without a rebuild: the title follows
            self.header.setTitle(self.header_text())

    def structure(self):
        objs = self.doc.scene.objects
        i = self._index()
        if i < 0:
            return (len(objs), i)
        names = file_material_names(self.doc, i)
        return (len(objs), i, objs[i].name, objs[i].material is None,
                None if names is None else tuple(names))

    def refresh_materials(self) -> None:
        """Rebuild if the selected object's file materials became known (after a load);
        look again later while the render worker is still loading the mesh."""
        if self.structure() != self._structure:
            self.rebuild()
            return
        i = self._index()
        if i >= 0 and file_material_names(self.doc, i) is None:
            QTimer.singleShot(300, self.refresh_materials)

    def _choice(self, i: int, names: list[str]) -> str:
        obj = self.doc.scene.objects[i]
        picked = self.picked.get(i)
        if picked is not None and (picked == WHOLE or picked in names):
            return picked
        return names[0] if names and obj.material is None else WHOLE

    def pick(self, name: str) -> None:
        """Edit the file material ``name`` ("" for the whole object's material)."""
        self.picked[self._index()] = name
        self.rebuild()

    def show_field(self, name: str) -> None:
        """Bring the dock forward with the editor of material field ``name`` in view."""
        self.show()
        self.raise_()
        ed = next((e for e in (self.form.editors if self.form else ())
                   if e.path.rsplit(".", 1)[-1] == name), None)
        if ed is not None:
            self.scroll.ensureWidgetVisible(ed, 0, 20)
            ed.setFocus(Qt.FocusReason.OtherFocusReason)

    def _file_maps(self, i: int, name: str) -> str:
        """A line on the maps the file names for material ``name`` and whether each was
        found (the same search the renderer makes)."""
        from crystal_studio.mesh.maps import find_map

        mesh = loaded_mesh(self.doc.scene.objects[i].mesh.model_dump(mode="json"),
                           self.doc.scene.base_dir)
        fm = next((m for m in (mesh.materials if mesh else ()) if m.name == name), None)
        if fm is None:
            return ""
        parts = []
        for what, fmap in (("colour", fm.diffuse_map), ("specular", fm.specular_map),
                           ("normal", fm.normal_map)):
            if fmap is None:
                continue
            if fmap.data is not None:
                parts.append(f"{what}: embedded image")
                continue
            found, _ = find_map(fmap, fm)
            state = "" if found is not None else " — not found, not used"
            parts.append(f"{what}: {fmap.path}{state}")
        return "From the file: " + "; ".join(parts) if parts else ""

    def build(self, layout) -> None:
        objs = self.doc.scene.objects
        i = self._index()
        self.picker = None
        self.header = None
        if i < 0:
            layout.addWidget(QLabel("The scene has no objects."))
            self.form = None
            return
        names = file_material_names(self.doc, i)
        choice = self._choice(i, names or [])
        box = QGroupBox(self.header_text())
        box.setObjectName("materialHeader")
        self.header = box
        lay = QVBoxLayout(box)
        if names:
            row = QFormLayout()
            self.picker = QComboBox()
            self.picker.setObjectName("materialPicker")
            self.picker.addItem("Whole object (replaces the file's materials)", WHOLE)
            for n in names:
                patched = " (changed)" if n in objs[i].materials else ""
                self.picker.addItem(f"{n}{patched}", n)
            self.picker.setCurrentIndex(self.picker.findData(choice))
            self.picker.setToolTip("Which material the form edits: one of the mesh file's, "
                                   "by name, or the whole object's")
            self.picker.currentIndexChanged.connect(
                lambda k: self.pick(self.picker.itemData(k)))
            row.addRow("Edit", self.picker)
            lay.addLayout(row)
            maps = self._file_maps(i, choice)
            if maps:
                label = QLabel(maps)
                label.setObjectName("fileMaps")
                label.setWordWrap(True)
                label.setToolTip("Maps the mesh file names for this material; a map set "
                                 "below replaces the file's")
                lay.addWidget(label)
            if choice == WHOLE and objs[i].material is None:
                note = QLabel("The faces use the file's materials; a change here gives the "
                              "whole object one material.")
                note.setWordWrap(True)
                lay.addWidget(note)
        elif names is None:
            lay.addWidget(QLabel("Reading the mesh's materials…"))
            QTimer.singleShot(300, self.refresh_materials)  # the render worker loads it
        moved = feature_groups(Material)
        self.view = MaterialView(self.doc, i, choice)
        if hasattr(self.selection, "set_material"):
            self.selection.set_material(choice)  # the Shading dock edits the same one
        self.form = Form(self.view, Material, self.view.prefix,
                         skip=tuple(fi["name"] for fi in moved))
        lay.addWidget(self.form)
        if moved:
            colour = "#5b9bff"  # readable on the dark and the light theme
            links = ", ".join(f'<a style="color: {colour}" href="{fi["feature"]}">'
                              f'{label_text(fi["name"])}</a>' for fi in moved)
            note = QLabel(f"{links}: with their switches in the Shading dock")
            note.setObjectName("featureLinks")
            note.setWordWrap(True)
            note.linkActivated.connect(self.showFeature.emit)
            lay.addWidget(note)
        layout.addWidget(box)


__all__ = ["MaterialDock", "MaterialView", "feature_groups", "file_material_names"]
