"""Mesh inspector dock: the statistics of ``crystal-studio mesh inspect`` per object."""

from __future__ import annotations

from PySide6.QtWidgets import QDockWidget, QTreeWidget, QTreeWidgetItem

from crystal_studio.errors import CrystalStudioError
from crystal_studio.mesh import load_mesh, mesh_stats

from ..tbn import flipped_triangles, uv_seam_edges


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.5g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return "—" if v is None else str(v)


class InspectorDock(QDockWidget):
    def __init__(self, doc, parent=None):
        super().__init__("Mesh inspector", parent)
        self.setObjectName("dockInspector")
        self.doc = doc
        self.tree = QTreeWidget()
        self.tree.setHeaderLabels(["property", "value"])
        self.tree.setColumnWidth(0, 170)
        self.setWidget(self.tree)
        self._key = None
        self.stats: list[dict] = []
        doc.changed.connect(lambda _p: self.refresh())
        self.refresh()

    def refresh(self) -> None:
        scene = self.doc.scene
        specs = [o.mesh.model_dump(mode="json") for o in scene.objects]
        key = (str(scene.base_dir), repr(specs))
        if key == self._key:
            return
        self._key = key
        self.tree.clear()
        self.stats = []
        for obj, spec in zip(scene.objects, specs, strict=True):
            top = QTreeWidgetItem([obj.name, spec.get("primitive") or spec.get("path", "")])
            self.tree.addTopLevelItem(top)
            try:
                mesh = load_mesh(spec, scene.base_dir)
            except CrystalStudioError as exc:
                top.addChild(QTreeWidgetItem(["error", str(exc)]))
                self.stats.append({})
                continue
            st = mesh_stats(mesh)
            st["uv_seam_edges"] = int(len(uv_seam_edges(mesh)))
            st["mirrored_uv_triangles"] = int(len(flipped_triangles(mesh)))
            self.stats.append(st)
            for k, v in st.items():
                if k == "bounds":
                    v = f"{_fmt(v['min'])} … {_fmt(v['max'])}"
                elif k == "content_hash":
                    v = str(v)[:12]
                top.addChild(QTreeWidgetItem([k.replace("_", " "), _fmt(v)]))
            top.setExpanded(True)
        self.tree.resizeColumnToContents(1)
