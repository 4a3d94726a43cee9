"""Mesh inspector dock: every figure of ``crystal-studio mesh inspect --json``, grouped,
beside the UV layout view.

The selected object's mesh is analysed off the GUI thread (:class:`~ui.worker.LatestWorker`:
statistics, tangent frames in the object's mode, the UV layout and the background
image), again whenever its mesh, tangent mode or maps change; a newer request
replaces one not yet started.
"""

from __future__ import annotations

import json

import numpy as np
from PySide6.QtCore import QSignalBlocker, Qt
from PySide6.QtGui import QBrush, QColor, QImage
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDockWidget,
    QHBoxLayout,
    QLabel,
    QSizePolicy,
    QSplitter,
    QToolButton,
    QTreeWidget,
    QTreeWidgetItem,
    QVBoxLayout,
    QWidget,
)

from crystal_studio import glyphs
from crystal_studio.errors import CrystalStudioError
from crystal_studio.mesh import load_mesh, mesh_stats

from ..flow import FlowLayout
from ..uv_view import UVView, layout_paths, map_placement, uv_layout
from ..worker import LatestWorker

#: The groups the inspector shows, in order: (title, [(key, label, tooltip)]).
GROUPS: tuple[tuple[str, tuple[tuple[str, str, str], ...]], ...] = (
    ("Mesh", (
        ("name", "name", ""),
        ("source", "file", "The file the mesh was read from (none for a primitive)."),
        ("vertex_count", "vertices", "Welded vertices (split wherever uv or normal differ)."),
        ("triangle_count", "triangles", ""),
        ("bounds", "bounds", "Axis-aligned bounding box in object space."),
        ("surface_area", "surface area", "In object units²."),
        ("has_uvs", "UVs", ""),
        ("has_normals", "normals", "Where the normals came from: read from the file, "
                                   "analytic from the primitive, or computed (angle-weighted)."),
        ("degenerate_triangles", "degenerate triangles", "Zero area in 3D."),
        ("degenerate_uv_triangles", "degenerate UV triangles",
         "Zero area in UV space: no tangent frame from them."),
        ("materials", "materials", "MTL materials."),
        ("content_hash", "content hash", "SHA-1 of the arrays."),
    )),
    ("Topology", (
        ("watertight", "watertight", "At least one triangle, no boundary and no "
                                     "non-manifold edge."),
        ("edge_count", "edges", "Edges between distinct positions."),
        ("boundary_edges", "boundary edges", "Edges with one triangle."),
        ("non_manifold_edges", "non-manifold edges", "Edges with more than two triangles."),
        ("inconsistent_edges", "inconsistent edges",
         "Two triangles traversing the edge the same way: their windings disagree."),
        ("uv_seam_edges", "UV seam edges", "Shared in 3D, split in UV (yellow in the views)."),
        ("duplicate_vertices", "duplicate vertices",
         "Same position, normal and uv as another vertex: should have been welded."),
    )),
    ("Tangents", (
        ("tangent_mode", "mode", "The frames the renderer uses for this object."),
        ("handedness_flips", "handedness flips",
         "Left-handed triangles (sign -1: mirrored UVs; magenta in the views)."),
        ("mirrored_uv_islands", "mirrored UV islands", "UV islands with mirrored winding."),
        ("uv_islands", "UV islands", ""),
        ("max_abs_t_dot_n", "max |T·N|", "0 for tangents perpendicular to the normals."),
        ("min_tangent_length", "min |T|", "1 for unit tangents."),
        ("tangent_fallback_count", "fallback frames",
         "Vertices whose frame came from the normal alone (no usable UVs around them)."),
        ("tangent_split_vertices", "split vertices",
         "Vertices MikkTSpace added where corners need different frames."),
    )),
)
KNOWN_KEYS = {k for _g, rows in GROUPS for k, _l, _t in rows}
WARN = QColor("#ffb340")


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.5g}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_fmt(x) for x in v) if v and not isinstance(v[0], (int, float)) else (
            "[" + ", ".join(_fmt(x) for x in v) + "]")
    return "—" if v is None else str(v)


def _warning(key: str, v) -> str | None:
    """Why a value deserves attention, or None."""
    if v is None:
        return None
    if key in ("non_manifold_edges", "inconsistent_edges", "duplicate_vertices",
               "degenerate_triangles", "degenerate_uv_triangles") and v > 0:
        return "worth a look"
    if key == "max_abs_t_dot_n" and v > 1e-3:
        return "tangents not perpendicular to the normals"
    if key == "min_tangent_length" and v < 0.999:
        return "some tangents are not unit length"
    if key == "tangent_fallback_count" and v > 0:
        return "frames without UV information there"
    return None


def normals_source(spec: dict, mesh) -> str:
    if "primitive" in spec:
        return "primitive (analytic)"
    return "file" if mesh.normals_from_file else "computed (angle-weighted)"


def analyse(spec: dict, base_dir, mode: str, maps: dict) -> dict:
    """Everything the dock shows of one object (runs off the GUI thread)."""
    mesh = load_mesh(spec, base_dir)
    stats = mesh_stats(mesh)
    frames = glyphs.frames_of(mesh, mode)
    from crystal_studio.mesh.tangents import tangent_stats  # Numba, on first use

    stats.update(tangent_stats(mesh, frames))
    layout = uv_layout(mesh, frames)
    backgrounds = {}
    for which, (path, _ref) in maps.items():
        if path is None:
            continue
        from PIL import Image

        try:
            with Image.open(path) as im:
                backgrounds[which] = np.ascontiguousarray(np.asarray(im.convert("RGB")))
        except (OSError, ValueError):
            backgrounds[which] = None
    return {"stats": stats, "normals": normals_source(spec, mesh), "layout": layout,
            "paths": None if layout is None else layout_paths(layout),
            "backgrounds": backgrounds, "mode": mode, "frames_mode": frames.mode}


def _qimage(rgb: np.ndarray | None) -> QImage | None:
    if rgb is None:
        return None
    h, w, _ = rgb.shape
    return QImage(rgb.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()


class InspectorDock(QDockWidget):
    """Statistics tree and UV layout of the selected object."""

    def __init__(self, doc, selection=None, parent=None, *, held: bool = False):
        super().__init__("Mesh inspector", parent)
        self.setObjectName("dockInspector")
        self.doc = doc
        self.selection = selection
        # held: the main window starts the analysis (which loads Numba) after its first paint
        self.worker = LatestWorker("InspectorWorker", self, held=held)
        self.worker.done.connect(self._done)
        self.worker.error.connect(self._failed)
        self._key = None
        self.stats: dict = {}
        self.result: dict | None = None

        self.picker = QComboBox()
        self.picker.setObjectName("inspectorObject")
        self.picker.setToolTip("The object inspected (the Object dock's selection)")
        self.state = QLabel("")
        self.state.setStyleSheet("color: #aab;")
        self.tree = QTreeWidget()
        self.tree.setHeaderLabels(["property", "value"])
        self.tree.setColumnWidth(0, 170)
        self.tree.setAlternatingRowColors(True)
        self.tree.setUniformRowHeights(True)

        for combo in (self.picker,):
            combo.setSizeAdjustPolicy(
                QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
            combo.setMinimumContentsLength(10)
        left = QWidget()
        left.setMinimumWidth(200)
        lv = QVBoxLayout(left)
        lv.setContentsMargins(0, 0, 0, 0)
        lv.setSpacing(2)
        top = QHBoxLayout()
        top.addWidget(self.picker, 1)
        top.addWidget(self.state)
        lv.addLayout(top)
        lv.addWidget(self.tree, 1)

        self.uv = UVView()
        self.background = QComboBox()
        self.background.setObjectName("uvBackground")
        self.background.addItem("normal map", "normal_map")
        self.background.addItem("colour texture", "texture")
        self.background.addItem("no image", None)
        self.background.setToolTip("The image under the UV layout, placed as the renderer "
                                   "samples it (the map's scale, offset and rotation)")
        self.layer_boxes = {}
        uv_bar = QWidget()  # wraps onto a second row when the dock is narrow
        bar = FlowLayout(uv_bar, spacing=6, margins=(2, 0, 2, 0))
        bar.addWidget(QLabel("<b>UV layout</b>"))
        bar.addWidget(self.background)
        for key, text, colour, tip in (
            ("wire", "wire", "#dde3f0", "Triangle edges"),
            ("fill", "islands", "#7fa9ff", "A faint fill of every triangle: the islands"),
            ("seams", "seams", "#ffd60a", "UV seam edges (both sides of each seam)"),
            ("flips", "flips", "#ff2dd4", "Left-handed triangles (tangent sign -1)"),
        ):
            c = QCheckBox(text)
            c.setChecked(True)
            c.setToolTip(tip)
            c.setStyleSheet(f"QCheckBox {{ color: {colour}; font-weight: bold; }}")
            c.toggled.connect(lambda on, k=key: self.uv.set_layers(**{k: on}))
            bar.addWidget(c)
            self.layer_boxes[key] = c
        fit = QToolButton()
        fit.setText("Fit")
        fit.setToolTip("Fit the layout (double-click or F in the view)")
        fit.clicked.connect(self.uv.fit)
        bar.addWidget(fit)
        self.legend = QLabel("")
        self.legend.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.legend.setStyleSheet("color: #aab;")
        right = QWidget()
        rv = QVBoxLayout(right)
        rv.setContentsMargins(0, 0, 0, 0)
        rv.setSpacing(2)
        rv.addWidget(uv_bar)
        rv.addWidget(self.uv, 1)
        rv.addWidget(self.legend)

        self.splitter = QSplitter(Qt.Orientation.Horizontal)
        self.splitter.addWidget(left)
        self.splitter.addWidget(right)
        self.splitter.setStretchFactor(0, 0)
        self.splitter.setStretchFactor(1, 1)
        self.splitter.setSizes([340, 600])
        self.setWidget(self.splitter)

        self.background.currentIndexChanged.connect(lambda _i: self._show_background())
        self.picker.currentIndexChanged.connect(self._picked)
        doc.changed.connect(lambda _p: self.refresh())
        if selection is not None:
            selection.changed.connect(lambda _i: self.refresh())
        self.refresh()

    # --- requests ------------------------------------------------------------------------

    @property
    def index(self) -> int:
        n = len(self.doc.scene.objects)
        i = self.selection.index if self.selection is not None else 0
        return min(i, n - 1) if n else -1

    def _picked(self, i: int) -> None:
        if self.selection is not None and i >= 0:
            self.selection.set(i)

    def _maps(self, obj) -> dict:
        """Resolved paths (or None) and refs of the object's normal map and texture."""
        from crystal_studio.materials import object_materials
        from crystal_studio.mesh import loaded_mesh
        from crystal_studio.mesh.maps import find_map
        from crystal_studio.resources import resolve_path

        mesh = loaded_mesh(obj.mesh.model_dump(mode="json"), self.doc.scene.base_dir)
        first = object_materials(obj, mesh)[0]  # the file's first material, or the object's
        out = {}
        for which in ("normal_map", "texture"):
            ref = getattr(first.material, which)
            path = None
            if ref is not None and ref.path is not None:  # (a generated map has no file)
                try:
                    path = str(resolve_path(ref.path, self.doc.scene.base_dir, what="texture"))
                except CrystalStudioError:
                    path = None
            elif (fmap := first.file_map(which)) is not None and fmap.path is not None:
                found, _ = find_map(fmap, first.file)  # a map the mesh file names
                path = None if found is None else str(found)
            out[which] = (path, ref)
        return out

    def refresh(self) -> None:
        scene = self.doc.scene
        with QSignalBlocker(self.picker):
            names = [f"{k}: {o.name}" for k, o in enumerate(scene.objects)]
            if [self.picker.itemText(k) for k in range(self.picker.count())] != names:
                self.picker.clear()
                self.picker.addItems(names)
            self.picker.setCurrentIndex(self.index)
        i = self.index
        if i < 0:
            self._key = None
            self.tree.clear()
            self.uv.set_layout(None, "the scene has no objects")
            return
        obj = scene.objects[i]
        spec = obj.mesh.model_dump(mode="json")
        maps = self._maps(obj)
        key = (i, str(scene.base_dir), json.dumps(spec, sort_keys=True), obj.tangents,
               tuple((w, p, None if r is None else r.model_dump_json()) for w, (p, r)
                     in maps.items()))
        if key == self._key:
            return
        self._key = key
        self.state.setText("analysing…")
        base, mode = scene.base_dir, obj.tangents
        self.worker.submit(key, lambda: {**analyse(spec, base, mode, maps), "maps": maps})

    @property
    def busy(self) -> bool:
        return self.worker.busy or self.result is None or self.result.get("key") != self._key

    def stop(self) -> None:
        self.worker.stop()

    # --- results -------------------------------------------------------------------------

    def _failed(self, key, message: str) -> None:
        if key != self._key:
            return
        self.result = {"key": key, "error": message}
        self.stats = {}
        self.tree.clear()
        item = QTreeWidgetItem(["error", message])
        item.setForeground(1, QBrush(WARN))
        self.tree.addTopLevelItem(item)
        self.state.setText("")
        self.uv.set_layout(None, "cannot load the mesh")

    def _done(self, key, result: dict) -> None:
        if key != self._key:
            return
        result["key"] = key
        result["images"] = {k: _qimage(v) for k, v in result["backgrounds"].items()}
        self.result = result
        self.stats = result["stats"]
        self._fill_tree(result)
        self.state.setText("")
        lay = result["layout"]
        self.uv.set_layout(lay, "" if lay is not None else "this mesh has no UVs",
                           fit=getattr(self, "_fitted_key", None) != key[:3],
                           paths=result["paths"])
        self._fitted_key = key[:3]
        self._show_background()
        if lay is not None:
            self.legend.setText(
                f"{lay.triangle_count} triangles · <span style='color:#ffd60a'>"
                f"{lay.seam_count} seam edges</span> · <span style='color:#ff2dd4'>"
                f"{lay.flip_count} left-handed triangles</span>"
                + ("" if result["frames_mode"] == "file" else f" ({result['frames_mode']})"))
        else:
            self.legend.setText("")

    def _show_background(self) -> None:
        r = self.result
        which = self.background.currentData()
        if not r or "images" not in r or which is None:
            self.uv.set_background(None)
            return
        img = r["images"].get(which)
        ref = r["maps"].get(which, (None, None))[1]
        if img is None or ref is None:
            self.uv.set_background(None)
            return
        self.uv.set_background(img, map_placement(ref.scale, ref.offset, ref.rotation_deg),
                               repeat=ref.wrap == "repeat")

    def _value(self, key: str, v, result: dict) -> str:
        st = result["stats"]
        if key == "has_normals":
            return result["normals"]
        if key == "bounds":
            return f"{_fmt(v['min'])} … {_fmt(v['max'])}"
        if key == "content_hash":
            return str(v)[:12]
        if key == "source":
            return v or "—"
        if key == "materials":
            return ", ".join(v) if v else "—"
        if key == "tangent_mode":
            mode = result["mode"]
            if v == "file":
                return f"file (stored frames; the object's mode {mode} is not used)"
            if v == "per_fragment":
                return "per_fragment (per pixel; figures of the seed vertex frames)"
            return str(v)
        if key == "mirrored_uv_islands" and v is not None:
            return f"{v} of {st.get('uv_islands')}"
        if key == "uv_seam_edges" and v is None:
            return "— (no UVs)"
        return _fmt(v)

    def _fill_tree(self, result: dict) -> None:
        st = result["stats"]
        self.tree.clear()
        groups = list(GROUPS)
        extra = tuple((k, k.replace("_", " "), "") for k in st if k not in KNOWN_KEYS)
        if extra:
            groups.append(("Other", extra))
        for title, rows in groups:
            top = QTreeWidgetItem([title, ""])
            f = top.font(0)
            f.setBold(True)
            top.setFont(0, f)
            top.setFirstColumnSpanned(True)
            self.tree.addTopLevelItem(top)
            for key, label, tip in rows:
                if key not in st:
                    continue
                v = st[key]
                item = QTreeWidgetItem([label, self._value(key, v, result)])
                item.setData(0, Qt.ItemDataRole.UserRole, key)
                why = _warning(key, v)
                item.setToolTip(0, f"{tip}<br><i>{key}</i>" if tip else f"<i>{key}</i>")
                item.setToolTip(1, f"{json.dumps(v)}" + (f"<br>{why}" if why else ""))
                if why:
                    item.setForeground(1, QBrush(WARN))
                top.addChild(item)
            top.setExpanded(True)
        self.tree.resizeColumnToContents(0)

    def shown_keys(self) -> dict[str, str]:
        """{stat key: displayed value} of every row (for tests)."""
        out = {}
        for g in range(self.tree.topLevelItemCount()):
            top = self.tree.topLevelItem(g)
            for c in range(top.childCount()):
                item = top.child(c)
                key = item.data(0, Qt.ItemDataRole.UserRole)
                if key:
                    out[key] = item.text(1)
        return out
