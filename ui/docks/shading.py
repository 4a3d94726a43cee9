"""Shading dock: one group per feature, with its enable switch and every parameter.

Generated from the scene model. Each boolean field of
:class:`~crystal_studio.scene.Shading` is a feature: a checkable group bound
to that switch. Its parameters are the fields anywhere in the scene whose
metadata names the feature (``fld(..., feature="crystal")``): scene-wide ones
(the environment crystals reflect), those of the selected object and its
material (crystal, facets, maps, normal strength, tangent mode) and those of
each light (which lights cast shadows). Other sub-models of ``Shading``
(antialiasing) are groups of their own. So a new switch, a new parameter or a
new field inside a parameter's sub-model appears here without UI code.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from PySide6.QtCore import QSignalBlocker, Qt
from PySide6.QtWidgets import QFormLayout, QGroupBox, QLabel, QVBoxLayout, QWidget

from crystal_studio.document import path_affects
from crystal_studio.scene import Material, SceneObject, Shading, field_info
from crystal_studio.scene.base import SceneModel

from ..fields import FieldEditor, Form, label_text, make_editor
from .base import SceneDock
from .material import WHOLE, MaterialView


@functools.cache
def _fields(cls) -> tuple:
    return tuple(field_info(cls))


@dataclass(frozen=True)
class FeatureParam:
    """One field that is a parameter of a shading feature."""

    path: str  # JSON path in the scene
    info: dict
    owner: str  # "" for scene-wide, else e.g. "Object “ball”" or "Light 0 (directional)"

    @property
    def is_group(self) -> bool:
        """A sub-model shown as a form of its own (crystal, facets, environment)."""
        t = self.info["type"]
        return (self.info.get("model") is not None and "TextureMap" not in t
                and not t.startswith("list") and " | " not in t)


def _owner(list_name: str, k: int, item) -> str:
    if list_name == "objects":
        return f"Object “{getattr(item, 'name', k)}”"
    if list_name == "lights":
        return f"Light {k} ({getattr(item, 'kind', '?')})"
    return f"{label_text(list_name)} {k}"


def feature_params(scene, selected: int, material=None) -> dict[str, list[FeatureParam]]:
    """Feature name → its parameters in ``scene`` (objects: only the selected one).

    ``material`` is ``(JSON path prefix, Material)``: the selected object's material the
    docks edit (a file material, or an omitted one's defaults); by default its
    ``material`` field.
    """
    out: dict[str, list[FeatureParam]] = {}

    def walk(model, prefix: str, owner: str) -> None:
        for fi in _fields(type(model)):
            name = fi["name"]
            path = f"{prefix}.{name}" if prefix else name
            value = getattr(model, name)
            if isinstance(model, SceneObject) and name == "material":
                if material is not None:
                    path, value = material
                elif value is None:
                    value = Material()  # an omitted material: its defaults
                walk(value, path, owner)
            elif fi.get("feature"):
                out.setdefault(fi["feature"], []).append(FeatureParam(path, fi, owner))
            elif isinstance(value, SceneModel):
                walk(value, path, owner)
            elif isinstance(value, list) and value and isinstance(value[0], SceneModel):
                ks = ([selected] if 0 <= selected < len(value) else []) if name == "objects" \
                    else range(len(value))
                for k in ks:
                    walk(value[k], f"{path}[{k}]", _owner(name, k, value[k]))

    walk(scene, "", "")
    return out


def feature_names() -> list[str]:
    """The shading switches, in the model's order."""
    return [fi["name"] for fi in _fields(Shading) if fi["type"] == "bool"
            and not fi.get("feature")]


class FeatureGroup(QGroupBox):
    """A checkable group bound to one shading switch, holding the feature's parameters.

    Unchecked, its parameters are greyed out (Qt disables a checkable group's
    children) but stay visible, so what a switch would bring back is in sight.
    """

    def __init__(self, doc, path: str, info: dict, params: list[FeatureParam], parent=None):
        super().__init__(label_text(info["name"]), parent)
        self.doc, self.path, self.params = doc, path, params
        self.setObjectName(f"feature_{info['name']}")
        self.setCheckable(True)
        self.setToolTip(f"{info['description']}<br><i>{path}</i>")
        self.editors: list[FieldEditor] = []  # every editor inside, nested forms included
        lay = QVBoxLayout(self)
        lay.setContentsMargins(6, 2, 6, 4)
        lay.setSpacing(2)
        self.description = QLabel(info["description"])
        self.description.setWordWrap(True)
        self.description.setStyleSheet("color: palette(mid);")
        lay.addWidget(self.description)
        owner = None
        form = None
        for p in params:
            if p.owner != owner or form is None:
                owner = p.owner
                if owner:
                    head = QLabel(owner)
                    head.setObjectName("featureOwner")
                    head.setStyleSheet("font-weight: bold; margin-top: 4px;")
                    lay.addWidget(head)
                holder = QWidget()
                form = QFormLayout(holder)
                form.setContentsMargins(4, 0, 0, 0)
                form.setFieldGrowthPolicy(QFormLayout.FieldGrowthPolicy.AllNonFixedFieldsGrow)
                form.setRowWrapPolicy(QFormLayout.RowWrapPolicy.WrapLongRows)
                lay.addWidget(holder)
            if p.is_group:
                box = QGroupBox(label_text(p.info["name"]))
                box.setToolTip(f"{p.info['description']}<br><i>{p.path}</i>")
                inner = QVBoxLayout(box)
                inner.setContentsMargins(2, 6, 2, 2)
                sub = Form(doc, p.info["model"], p.path, parent=box)
                inner.addWidget(sub)
                self.editors.extend(sub.all_editors())
                form.addRow(box)
                continue
            ed = make_editor(doc, p.path, p.info)
            if ed is None:
                continue
            lbl = QLabel(label_text(p.info["name"]))
            lbl.setToolTip(ed.toolTip())
            form.addRow(lbl, ed)
            self.editors.append(ed)
            doc.changed.connect(ed.on_changed)
        if not params:
            none = QLabel("<i>no parameters</i>")
            none.setStyleSheet("color: palette(mid);")
            lay.addWidget(none)
        self.refresh()
        self.toggled.connect(self._toggled)
        doc.changed.connect(self._changed)

    def _toggled(self, on: bool) -> None:
        self.doc.set(self.path, bool(on))
        self.description.setEnabled(True)

    def _changed(self, paths) -> None:
        if paths is None or any(path_affects(p, self.path) for p in paths):
            self.refresh()

    def refresh(self) -> None:
        with QSignalBlocker(self):
            self.setChecked(bool(self.doc.get(self.path)))
        self.description.setEnabled(True)  # keep the description readable when off


class ShadingDock(SceneDock):
    def __init__(self, doc, selection=None, parent=None):
        super().__init__("Shading", "dockShading", doc, parent)
        self.selection = selection
        if selection is not None:
            selection.changed.connect(lambda _i: self.rebuild())
            if hasattr(selection, "materialChanged"):
                selection.materialChanged.connect(lambda _n: self.rebuild())
        self.groups: dict[str, FeatureGroup] = {}
        self.other_groups: dict[str, Form] = {}
        self.rebuild()

    def _selected(self) -> int:
        return self.selection.index if self.selection is not None else 0

    def _view(self) -> MaterialView | None:
        """The material of the selected object the Material dock edits, as a document."""
        i = self._selected()
        if not 0 <= i < len(self.doc.scene.objects):
            return None
        return MaterialView(self.doc, i, getattr(self.selection, "material", WHOLE))

    def _params(self):
        view = self._view()
        material = None
        if view is not None:
            material = (view.prefix, Material.model_validate(view.effective()))
        return feature_params(self.doc.scene, self._selected(), material), view

    def structure(self):
        params, _ = self._params()
        return tuple((k, tuple((p.path, p.owner) for p in v)) for k, v in params.items())

    def build(self, layout: QVBoxLayout) -> None:
        self.groups, self.other_groups = {}, {}
        params, view = self._params()
        doc = view if view is not None else self.doc
        for fi in _fields(Shading):
            path = f"shading.{fi['name']}"
            if fi.get("feature"):
                continue  # a parameter of a feature: inside that feature's group
            if fi["type"] == "bool":
                g = FeatureGroup(doc, path, fi, params.get(fi["name"], []))
                self.groups[fi["name"]] = g
                layout.addWidget(g)
            elif fi.get("model") is not None:
                box = QGroupBox(label_text(fi["name"]))
                box.setObjectName(f"feature_{fi['name']}")
                box.setToolTip(fi["description"])
                form = Form(self.doc, fi["model"], path)
                QVBoxLayout(box).addWidget(form)
                self.other_groups[fi["name"]] = form
                layout.addWidget(box)
        unknown = sorted(set(params) - set(self.groups))
        for name in unknown:  # parameters naming a switch the model does not have
            box = QGroupBox(f"{label_text(name)} (no such switch)")
            lay = QVBoxLayout(box)
            lay.addWidget(QLabel(", ".join(p.path for p in params[name])))
            layout.addWidget(box)

    def show_feature(self, name: str) -> None:
        """Bring the dock forward with the group of feature ``name`` in view."""
        self.show()
        self.raise_()
        g = self.groups.get(name) or self.findChild(QGroupBox, f"feature_{name}")
        if g is not None:
            self.scroll.ensureWidgetVisible(g, 0, 0)
            g.setFocus(Qt.FocusReason.OtherFocusReason)
