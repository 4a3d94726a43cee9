"""Shading dock: one group per feature, with its enable switch and every parameter.

Generated from the scene model. Each boolean field of
:class:`~crystal_studio.scene.Shading` is a feature: a checkable group bound
to that switch. Its parameters are the fields anywhere in the scene whose
metadata names the feature (``fld(..., feature="crystal")``): scene-wide ones
(the environment crystals reflect), those of the selected object and its
material's feature forms (crystal, facets, noise, tangent mode) and those of
each light (which lights cast shadows). Other sub-models of ``Shading``
(antialiasing) are groups of their own. So a new switch, a new parameter or a
new field inside a parameter's sub-model appears here without UI code.

No control is in two docks: a material's own fields that belong to a feature (the
texture, normal and specular map slots, normal strength and convention) are edited in
the Material dock only, the feature's group names them with a link there; a light's
(which lights cast shadows) and the environment crystals reflect in the Lights &
Environment dock, the group says which lights have it and that the environment is there.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from PySide6.QtCore import QSignalBlocker, Qt
from PySide6.QtWidgets import (
    QDockWidget,
    QFormLayout,
    QGroupBox,
    QLabel,
    QVBoxLayout,
    QWidget,
)

from crystal_studio.document import path_affects
from crystal_studio.edit_labels import format_value
from crystal_studio.errors import SceneError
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

    def __init__(self, doc, path: str, info: dict, params: list[FeatureParam], parent=None,
                 elsewhere: list[FeatureParam] = (), of_lights: list[FeatureParam] = ()):
        super().__init__(label_text(info["name"]), parent)
        self.doc, self.path, self.params = doc, path, params
        #: Parameters edited in the Material dock (map slots …): named here with a link.
        self.elsewhere = list(elsewhere)
        #: The lights' and the environment's parameters (edited in the Lights &
        #: Environment dock): summed up here.
        self.of_lights = list(of_lights)
        self.material_links: QLabel | None = None
        self.lights_summary: QLabel | None = None
        self.retired = False  # set when the dock rebuilds this group away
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
            lbl.setBuddy(ed)  # right-click the label: the field's menu
            form.addRow(lbl, ed)
            self.editors.append(ed)
            doc.changed.connect(ed.on_changed)
        if self.elsewhere:
            colour = "#5b9bff"  # readable on the dark and the light theme
            links = ", ".join(f'<a style="color: {colour}" href="{p.info["name"]}">'
                              f'{label_text(p.info["name"])}</a>' for p in self.elsewhere)
            self.material_links = QLabel(f"{links}: in the Material dock")
            self.material_links.setObjectName("materialLinks")
            self.material_links.setWordWrap(True)
            self.material_links.linkActivated.connect(self._show_material_field)
            lay.addWidget(self.material_links)
        if self.of_lights:
            self.lights_summary = QLabel()
            self.lights_summary.setObjectName("lightsSummary")
            self.lights_summary.setWordWrap(True)
            lay.addWidget(self.lights_summary)
        if not params and not self.elsewhere and not self.of_lights:
            none = QLabel("<i>no parameters</i>")
            none.setStyleSheet("color: palette(mid);")
            lay.addWidget(none)
        self.refresh()
        self.toggled.connect(self._toggled)
        doc.changed.connect(self._changed)

    def _show_material_field(self, name: str) -> None:
        """Lead to the Material dock's editor of field ``name`` (a sibling dock)."""
        w = self.parentWidget()
        while w is not None and not isinstance(w, ShadingDock):
            w = w.parentWidget()
        main = w.parentWidget() if w is not None else None
        dock = main.findChild(QDockWidget, "dockMaterial") if main is not None else None
        if dock is not None and hasattr(dock, "show_field"):
            dock.show_field(name)

    def _toggled(self, on: bool) -> None:
        self.doc.set(self.path, bool(on))
        self.description.setEnabled(True)

    def _changed(self, paths) -> None:
        if paths is None or any(path_affects(p, self.path) or p.startswith("lights")
                                for p in paths):
            self.refresh()

    def lights_text(self) -> str:
        """What the Lights & Environment dock holds of this feature: which lights have
        its switch on (or their values) and the scene's environment."""
        on, values, groups = [], [], []
        for p in self.of_lights:
            if p.is_group:
                groups.append(label_text(p.info["name"]))
                continue
            try:
                v = self.doc.get(p.path)
            except SceneError:
                continue
            if p.info["type"] == "bool":
                if v:
                    on.append(p.owner)
            else:
                values.append(f"{p.owner}: {label_text(p.info['name']).lower()} "
                              f"{format_value(v, p.info)}")
        names = sorted({p.info["name"] for p in self.of_lights
                        if not p.is_group and p.info["type"] == "bool"})
        parts = []
        if names:
            what = ", ".join(label_text(n) for n in names)
            parts.append(f"{what} on: {', '.join(on) if on else 'no light'}")
        parts.extend(values)
        parts.extend(dict.fromkeys(groups))
        return "; ".join(parts) + " — set in the Lights & Environment dock"

    def refresh(self) -> None:
        if self.retired:
            return
        with QSignalBlocker(self):
            self.setChecked(bool(self.doc.get(self.path)))
        self.description.setEnabled(True)  # keep the description readable when off
        if self.lights_summary is not None:
            self.lights_summary.setText(self.lights_text())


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
        """The selected object, kept inside the scene (as the Material dock does)."""
        i = self.selection.index if self.selection is not None else 0
        n = len(self.doc.scene.objects)
        return min(max(i, 0), n - 1) if n else -1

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

    @staticmethod
    def _split(params: dict, view) -> tuple[dict, dict, dict]:
        """The parameters edited here, those the Material dock edits (the material's own
        fields that are not forms of their own: map slots …) and the lights' and the
        environment's (edited in the Lights & Environment dock)."""
        here: dict[str, list[FeatureParam]] = {}
        material: dict[str, list[FeatureParam]] = {}
        lights: dict[str, list[FeatureParam]] = {}
        for name, ps in params.items():
            for p in ps:
                if view is not None and p.path.startswith(view.prefix + ".") and (
                        not p.is_group):
                    material.setdefault(name, []).append(p)
                elif p.path.startswith(("lights[", "environment")):
                    lights.setdefault(name, []).append(p)  # the Lights & Environment dock
                else:
                    here.setdefault(name, []).append(p)
        return here, material, lights

    def structure(self):
        params, _ = self._params()
        return tuple((k, tuple((p.path, p.owner) for p in v)) for k, v in params.items())

    def build(self, layout: QVBoxLayout) -> None:
        self.groups, self.other_groups = {}, {}
        params, view = self._params()
        params, elsewhere, of_lights = self._split(params, view)
        doc = view if view is not None else self.doc
        for fi in _fields(Shading):
            path = f"shading.{fi['name']}"
            if fi.get("feature"):
                continue  # a parameter of a feature: inside that feature's group
            if fi["type"] == "bool":
                g = FeatureGroup(doc, path, fi, params.get(fi["name"], []),
                                 elsewhere=elsewhere.get(fi["name"], []),
                                 of_lights=of_lights.get(fi["name"], []))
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
        unknown = sorted((set(params) | set(elsewhere) | set(of_lights)) - set(self.groups))
        for name in unknown:  # parameters naming a switch the model does not have
            box = QGroupBox(f"{label_text(name)} (no such switch)")
            lay = QVBoxLayout(box)
            lay.addWidget(QLabel(", ".join(
                p.path for p in params.get(name, []) + elsewhere.get(name, [])
                + of_lights.get(name, []))))
            layout.addWidget(box)

    def show_feature(self, name: str) -> None:
        """Bring the dock forward with the group of feature ``name`` in view."""
        self.show()
        self.raise_()
        g = self.groups.get(name) or self.findChild(QGroupBox, f"feature_{name}")
        if g is not None:
            self.scroll.ensureWidgetVisible(g, 0, 0)
            g.setFocus(Qt.FocusReason.OtherFocusReason)
