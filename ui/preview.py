"""The 3D preview: a pyvistaqt QtInteractor showing the scene's geometry and frames.

Shaded or wireframe meshes; tangent (red), bitangent (green) and normal (blue)
glyphs of the object's own tangent mode (``crystal_studio.mesh.tangents``, see
:mod:`ui.tbn`), in object space transformed like the mesh, with a length and a
density limit; UV seams (yellow) and left-handed triangles (tangent sign -1,
mirrored UVs; magenta); light directions as arrows; the render camera's
frustum. With "sync camera" on, orbiting here moves the render camera
(debounced, one undo step per orbit) and editing the render camera moves this
view. Every VTK call happens on the GUI thread.
"""

from __future__ import annotations

import math

import numpy as np
import pyvista as pv
from PySide6.QtCore import QTimer, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QLabel,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)
from pyvistaqt import QtInteractor

from crystal_studio.errors import CrystalStudioError
from crystal_studio.mesh import load_mesh
from renderer.transforms import model_matrix, normal_matrix

from . import tbn
from .document import QtDocument, new_drag_id
from .flow import FlowLayout

#: Paths whose change alters what the preview draws.
GEOMETRY_KEYS = ("objects", "lights", "camera", "image")



def _affects_preview(path: str) -> bool:
    """Whether an edit at ``path`` can change what the preview draws (of a material,
    only the colour shows)."""
    if path.split(".")[0].split("[")[0] not in GEOMETRY_KEYS:
        return False
    if ".material." in path:
        return path.split(".material.", 1)[1].startswith("base_color")
    return True


TANGENT, BITANGENT, NORMAL = "#ff3b30", "#34c759", "#3a8bff"


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float64)
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _segments(starts: np.ndarray, ends: np.ndarray) -> pv.PolyData:
    n = len(starts)
    pts = np.empty((2 * n, 3), np.float32)
    pts[0::2], pts[1::2] = starts, ends
    lines = np.empty((n, 3), np.int64)
    lines[:, 0] = 2
    lines[:, 1] = np.arange(0, 2 * n, 2)
    lines[:, 2] = lines[:, 1] + 1
    return pv.PolyData(pts, lines=lines.ravel())


class PreviewWidget(QWidget):
    """Toolbar of overlay switches above a QtInteractor.

    Signals
    -------
    status(str)  a short message (frames drawn, their mode) for the status bar
    """

    status = Signal(str)

    def __init__(self, doc: QtDocument, parent=None):
        super().__init__(parent)
        self.setObjectName("preview")
        self.doc = doc
        self._layer = ""
        self._layer_names: dict[str, list[str]] = {}  # layer → actor names
        self._layer_keys: dict[str, tuple] = {}  # layer → what it was drawn from
        self._obj_info: dict[int, dict] = {}  # object index → what its layer shows
        self._seams_cache: dict = {}
        self.rebuild_count = 0
        self.vtk_renders = 0  # renders this widget asked for (tests, profiling)
        self._applying_camera = False
        self._camera_initialised = False
        self._frames_cache: dict = {}
        self.glyph_count = 0
        #: Per object index: (Glyphs in object space, drawn indices, world (o, T, B, N)).
        self.drawn_glyphs: dict[int, tuple] = {}
        #: Per object index: the handedness-flipped triangles drawn.
        self.drawn_flips: dict[int, np.ndarray] = {}

        # One tool bar that wraps onto more rows when the preview is narrow.
        self.toolbar = QWidget()
        self.toolbar.setObjectName("previewToolbar")
        bar = FlowLayout(self.toolbar, spacing=6, margins=(6, 2, 6, 2))
        bar.addWidget(QLabel("<b>Preview</b>"))
        self.style_box = QComboBox()
        self.style_box.addItems(["shaded", "wireframe", "shaded + edges"])
        self.style_box.setToolTip("How the mesh is drawn")
        bar.addWidget(self.style_box)
        self.show_t = self._check(bar, "T", "Tangent glyphs (red)", True, TANGENT)
        self.show_b = self._check(bar, "B", "Bitangent glyphs (green)", True, BITANGENT)
        self.show_n = self._check(bar, "N", "Normal glyphs (blue)", True, NORMAL)
        self.length = QDoubleSpinBox()
        self.length.setRange(0.005, 10.0)
        self.length.setSingleStep(0.02)
        self.length.setValue(0.08)
        self.length.setDecimals(3)
        self.length.setToolTip("Glyph length in world units")
        self.length.setPrefix("len ")
        bar.addWidget(self.length)
        self.max_glyphs = QSpinBox()
        self.max_glyphs.setRange(10, 200000)
        self.max_glyphs.setSingleStep(500)
        self.max_glyphs.setValue(800)
        self.max_glyphs.setToolTip("At most this many frames are drawn (evenly spread)")
        self.max_glyphs.setPrefix("max ")
        bar.addWidget(self.max_glyphs)
        self.placement = QComboBox()
        self.placement.setObjectName("glyphPlacement")
        self.placement.setSizeAdjustPolicy(
            QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
        self.placement.setMinimumContentsLength(8)
        self.placement.setVisible(False)
        self.placement.addItem("per-fragment: face frames", "centroids")
        self.placement.addItem("per-fragment: seed vertices", "vertices")
        self.placement.setToolTip(
            "Objects in per_fragment mode get their frame per pixel from the triangle's "
            "dP/du, dP/dv: show that per-face frame at each triangle's centroid, or the "
            "seed vertex frames (what a mesh JSON export of this mode stores)")
        bar2 = bar
        self.show_seams = self._check(bar2, "seams", "UV seams (yellow)", True, "#ffd60a")
        self.show_flips = self._check(bar2, "flips", "Triangles with mirrored UVs (magenta)",
                                      True, "#ff2dd4")
        self.show_lights = self._check(bar2, "lights", "Light directions and positions", True)
        self.show_frustum = self._check(bar2, "frustum", "The render camera's frustum", False)
        self.frames_label = QLabel("")
        self.frames_label.setObjectName("framesLabel")
        self.frames_label.setToolTip("Which tangent frames the glyphs show, per object")
        self.frames_label.setStyleSheet("color: #aab;")
        self.frames_label.setMinimumWidth(40)
        self.sync = self._check(bar2, "sync camera",
                                "Orbiting the preview moves the render camera, and vice versa",
                                False)
        bar2.addWidget(self.placement)
        bar2.addWidget(self.frames_label)

        self.plotter = QtInteractor(self, auto_update=False)
        self.plotter.setAcceptDrops(False)  # drops go to the main window
        self.plotter.set_background("#2b2d31", top="#474a52")
        self.plotter.enable_anti_aliasing("fxaa")
        self.plotter.add_axes(line_width=2, labels_off=False)

        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.setSpacing(0)
        lay.addWidget(self.toolbar)
        lay.addWidget(self.plotter.interactor, 1)

        self._rebuild_timer = QTimer(self, singleShot=True, interval=40)
        self._rebuild_timer.timeout.connect(self.rebuild)
        self._vtk_timer = QTimer(self, singleShot=True, interval=0)
        self._vtk_timer.timeout.connect(self._render_now)
        self._camera_timer = QTimer(self, singleShot=True, interval=200)
        self._camera_timer.timeout.connect(self._push_camera)
        self._orbit_id = 0
        for w in (self.show_t, self.show_b, self.show_n, self.show_seams, self.show_flips,
                  self.show_lights, self.show_frustum):
            w.toggled.connect(self.schedule)
        self.style_box.currentIndexChanged.connect(self.schedule)
        self.length.valueChanged.connect(self.schedule)
        self.max_glyphs.valueChanged.connect(self.schedule)
        self.placement.currentIndexChanged.connect(self.schedule)
        self.sync.toggled.connect(self._sync_toggled)
        self.plotter.iren.add_observer("InteractionEvent", self._on_interaction)
        self.plotter.iren.add_observer("EndInteractionEvent", self._on_interaction_end)
        doc.changed.connect(self._on_doc_changed)
        self.schedule()

    def _check(self, bar, text, tip, on, colour=None) -> QCheckBox:
        c = QCheckBox(text)
        c.setToolTip(tip)
        c.setChecked(on)
        if colour:
            c.setStyleSheet(f"QCheckBox {{ color: {colour}; font-weight: bold; }}")
        bar.addWidget(c)
        return c

    # --- document ------------------------------------------------------------------------

    def _on_doc_changed(self, paths) -> None:
        if paths is None or any(_affects_preview(p) for p in paths):
            self.schedule()
        if self.sync.isChecked() and not self._applying_camera and (
            paths is None or any(p.startswith("camera") for p in paths)
        ):
            self.apply_scene_camera()

    def schedule(self, *_args) -> None:
        self._rebuild_timer.start()

    def invalidate(self) -> None:
        """Forget what every layer was drawn from: the next rebuild redraws all (files
        on disk may have changed)."""
        self._layer_keys.clear()
        self._frames_cache.clear()
        self._seams_cache.clear()
        self.schedule()

    # --- camera --------------------------------------------------------------------------

    def apply_scene_camera(self) -> None:
        """Point the preview camera where the render camera is."""
        cam = self.doc.scene.camera
        c = self.plotter.camera
        self._applying_camera = True
        try:
            c.position = tuple(cam.position)
            c.focal_point = tuple(cam.target)
            c.up = tuple(cam.up)
            c.view_angle = float(cam.fov_y_deg)
            self.plotter.reset_camera_clipping_range()
            self.request_render()
        finally:
            self._applying_camera = False

    def frame_all(self) -> None:
        """Look from the render camera's direction, pulled back to show lights and all."""
        self.apply_scene_camera()
        if not self.sync.isChecked():
            self.plotter.reset_camera(render=False)
            self.plotter.camera.zoom(1.1)
            self.request_render()

    def _sync_toggled(self, on: bool) -> None:
        if on:
            self.apply_scene_camera()

    def _on_interaction(self, *_args) -> None:
        if self.sync.isChecked() and not self._applying_camera:
            if not self._orbit_id:
                self._orbit_id = new_drag_id()
            self._camera_timer.start()

    def _on_interaction_end(self, *_args) -> None:
        if self.sync.isChecked() and self._orbit_id:
            self._orbit_over = True
            self._camera_timer.start(60)

    def _push_camera(self) -> None:
        c = self.plotter.camera
        value = dict(self.doc.get("camera"))
        value.update(position=[round(float(x), 5) for x in c.position],
                     target=[round(float(x), 5) for x in c.focal_point],
                     up=[round(float(x), 5) for x in c.up])
        self._applying_camera = True
        try:
            self.doc.set("camera", value, self._orbit_id)
        finally:
            self._applying_camera = False
        if getattr(self, "_orbit_over", False):  # the next orbit is a new undo step
            self._orbit_over = False
            self._orbit_id = 0

    # --- drawing -------------------------------------------------------------------------
    #
    # The preview is drawn in layers: one per object, the lights, the frustum. Each layer
    # keeps the key of what it was drawn from; rebuild() redraws only the layers whose
    # key changed, so a material edit (most of what a slider drag does) touches no VTK
    # actor, a colour edit recolours one, and a camera edit redraws only the frustum.
    # VTK renders go through one coalescing timer: a burst of edits costs one render.

    def _add(self, name: str, mesh, **kw):
        actor = self.plotter.add_mesh(mesh, name=name, reset_camera=False, render=False, **kw)
        self._layer_names.setdefault(self._layer, []).append(name)
        return actor

    def _clear_layer(self, layer: str) -> bool:
        names = self._layer_names.pop(layer, [])
        for name in names:
            self.plotter.remove_actor(name, render=False)
        self._layer_keys.pop(layer, None)
        return bool(names)

    def request_render(self) -> None:
        """Render the VTK view soon (many requests in one event-loop turn: one render)."""
        self._vtk_timer.start()

    def _render_now(self) -> None:
        if not getattr(self.plotter, "_closed", False):
            self.vtk_renders += 1
            self.plotter.render()

    def _world_mesh(self, i: int, obj) -> tuple | None:
        scene = self.doc.scene
        spec = obj.mesh.model_dump(mode="json")
        try:
            mesh = load_mesh(spec, scene.base_dir)
        except CrystalStudioError as exc:
            self.status.emit(f"preview: {exc}")
            return None
        t = obj.transform
        m = model_matrix(t.translate, t.rotate_deg, t.scale_xyz)
        nm = normal_matrix(m)
        p = mesh.positions @ m[:3, :3].T + m[:3, 3]
        return mesh, m, nm, p

    def _options_key(self) -> tuple:
        return (self.style_box.currentText(), self.show_t.isChecked(), self.show_b.isChecked(),
                self.show_n.isChecked(), self.length.value(), self.max_glyphs.value(),
                self.placement.currentData(), self.show_seams.isChecked(),
                self.show_flips.isChecked())

    @staticmethod
    def _object_key(obj) -> tuple:
        """What an object's layer is drawn from (its material, but for colour, is not)."""
        return (obj.mesh.model_dump_json(), obj.transform.model_dump_json(), obj.tangents)

    def _colour(self, obj) -> tuple:
        """The object's colour: its material's, or its file's first material's."""
        from crystal_studio.materials import object_materials
        from crystal_studio.mesh import loaded_mesh

        mesh = None
        if obj.material is None:
            mesh = loaded_mesh(obj.mesh.model_dump(mode="json"), self.doc.scene.base_dir)
        rgb = object_materials(obj, mesh)[0].material.base_color
        return tuple(min(1.0, c ** (1 / 2.2) * 1.2 + 0.05) for c in rgb)

    def rebuild(self) -> None:
        """Redraw the layers whose scene state changed (GUI thread only)."""
        scene = self.doc.scene
        opts = self._options_key()
        changed = False
        live = set()
        for i, obj in enumerate(scene.objects):
            layer = f"obj{i}"
            if not obj.visible:
                changed |= self._clear_layer(layer)
                self._obj_info.pop(i, None)
                continue
            key = (opts, self._object_key(obj))
            if self._layer_keys.get(layer) != key:
                self._clear_layer(layer)
                self._layer = layer
                self._draw_object(i, obj)
                self._layer_keys[layer] = key
                changed = True
            live.add(i)
            info = self._obj_info.get(i)
            if info is not None and info["actor"] is not None and info["colour"] != (
                    c := self._colour(obj)):
                info["actor"].prop.color = c
                info["colour"] = c
                changed = True
        for layer in [k for k in self._layer_keys if k.startswith("obj")]:
            if int(layer[3:]) not in live:
                changed |= self._clear_layer(layer)
        for i in set(self._obj_info) - live:
            del self._obj_info[i]
            self.drawn_glyphs.pop(i, None)
            self.drawn_flips.pop(i, None)
        for k in set(self._frames_cache) - live:
            del self._frames_cache[k]

        infos = [self._obj_info[i] for i in sorted(self._obj_info)]
        radius = max([1.0] + [x["radius"] for x in infos])
        lights_key = (self.show_lights.isChecked(), round(radius, 6),
                      tuple(light.model_dump_json() for light in scene.lights))
        if self._layer_keys.get("lights") != lights_key:
            changed |= self._clear_layer("lights")
            if self.show_lights.isChecked():
                self._layer = "lights"
                self._add_lights(scene, radius)
                changed = True
            self._layer_keys["lights"] = lights_key
        frustum_key = (self.show_frustum.isChecked(), scene.camera.model_dump_json(),
                       scene.image.width, scene.image.height)
        if self._layer_keys.get("frustum") != frustum_key:
            changed |= self._clear_layer("frustum")
            if self.show_frustum.isChecked():
                self._layer = "frustum"
                self._add_frustum(scene)
                changed = True
            self._layer_keys["frustum"] = frustum_key

        self.glyph_count = sum(x["glyphs"] for x in infos)
        several = len(scene.objects) > 1
        described = [f"{x['name']}: {x['described']}" if several else x["described"]
                     for x in infos]
        self.frames_label.setText(" · ".join(x["short"] for x in infos))
        self.frames_label.setToolTip("<br>".join(described))
        # Only per_fragment objects have a choice of where their frames are shown.
        self.placement.setVisible(any(o.tangents == "per_fragment" for o in scene.objects))
        self.rebuild_count += 1
        if not self._camera_initialised:
            self._camera_initialised = True
            self.frame_all()
        if changed:
            self.request_render()
            self.status.emit(f"preview: {self.glyph_count} frames drawn ({'; '.join(described)})")

    def _draw_object(self, i: int, obj) -> None:
        """Add object i's mesh, glyphs, seams and flips to the current layer."""
        self.drawn_glyphs.pop(i, None)
        self.drawn_flips.pop(i, None)
        self._obj_info.pop(i, None)
        got = self._world_mesh(i, obj)
        if got is None:
            return
        mesh, m, nm, p = got
        style = self.style_box.currentText()
        tri = mesh.triangles
        faces = np.hstack([np.full((len(tri), 1), 3, np.int64), tri]).ravel()
        poly = pv.PolyData(p.astype(np.float32), faces=faces)
        lo, hi = p.min(axis=0), p.max(axis=0)
        radius = 0.5 * float(np.linalg.norm(hi - lo))
        colour = self._colour(obj)
        if style == "wireframe":
            actor = self._add(f"mesh{i}", poly, style="wireframe", color="#c8d0e0", line_width=1)
            shown_colour = None  # the wireframe keeps its own colour
        else:
            n = (mesh.normals @ nm.T).astype(np.float32)
            poly.point_data["Normals"] = n / np.maximum(
                np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
            actor = self._add(f"mesh{i}", poly, color=colour, smooth_shading=True,
                              show_edges=style == "shaded + edges", edge_color="#1c1e22",
                              specular=0.4, specular_power=30)
            shown_colour = colour
        frames, g = self._frames(i, obj, mesh)
        glyphs = self._add_frames(i, g, m, nm)
        if mesh.uvs is not None and self.show_seams.isChecked():
            seams = self._seams(i, mesh)
            if len(seams):
                self._add(f"seams{i}", _segments(p[seams[:, 0]], p[seams[:, 1]]),
                          color="#ffd60a", line_width=3)
        if mesh.uvs is not None and self.show_flips.isChecked():
            flips = tbn.flipped_triangles(frames)
            self.drawn_flips[i] = flips
            if len(flips):
                f = tri[flips]
                ff = np.hstack([np.full((len(f), 1), 3, np.int64), f]).ravel()
                self._add(f"flips{i}", pv.PolyData(p.astype(np.float32), faces=ff),
                          color="#ff2dd4", opacity=0.85)
        self._obj_info[i] = {"name": obj.name, "radius": radius, "glyphs": glyphs,
                             "described": g.describe(), "short": g.short(),
                             "actor": actor if shown_colour is not None else None,
                             "colour": shown_colour}

    def _seams(self, i: int, mesh) -> np.ndarray:
        """UV seam edges of object i, cached by mesh content."""
        hit = self._seams_cache.get(i)
        if hit is None or hit[0] != mesh.content_hash:
            hit = (mesh.content_hash, tbn.uv_seam_edges(mesh))
            self._seams_cache[i] = hit
        return hit[1]

    def _frames(self, i, obj, mesh):
        """(TangentFrames, Glyphs) of object i, cached by mesh content, mode and placement."""
        at = self.placement.currentData()
        key = (mesh.content_hash, obj.tangents, at)
        hit = self._frames_cache.get(i)
        if hit is None or hit[0] != key:
            frames = tbn.frames_of(mesh, obj.tangents)
            hit = (key, frames, tbn.glyphs(mesh, obj.tangents, at))
            self._frames_cache[i] = hit
        return hit[1], hit[2]

    def _add_frames(self, i, g: tbn.Glyphs, m, nm) -> int:
        want = (self.show_t.isChecked(), self.show_b.isChecked(), self.show_n.isChecked())
        if not any(want) or len(g) == 0:
            return 0
        idx = tbn.sample(len(g), self.max_glyphs.value())
        sub = tbn.Glyphs(g.origins[idx], g.tangents[idx], g.bitangents[idx], g.normals[idx],
                         g.signs[idx], g.mode, g.placement, g.fallback_count)
        start, t, b, n = tbn.to_world(sub, m, nm)
        self.drawn_glyphs[i] = (g, idx, (start, t, b, n))
        length = self.length.value()
        for on, colour, tag, v in zip(want, (TANGENT, BITANGENT, NORMAL), "tbn", (t, b, n),
                                      strict=True):
            if on:
                self._add(f"glyph_{tag}{i}", _segments(start, start + length * v),
                          color=colour, line_width=2)
        return len(idx)

    def _add_lights(self, scene, radius: float) -> None:
        dist = radius * 1.7
        for j, light in enumerate(scene.lights):
            colour = tuple(min(1.0, c) for c in light.color)
            if light.kind == "directional":
                d = _unit(light.direction)
                start = -d * dist
                arrow = pv.Arrow(start=start, direction=d, scale=radius * 0.55,
                                 tip_length=0.3, tip_radius=0.08, shaft_radius=0.025)
                self._add(f"light{j}", arrow, color=colour, lighting=False)
            elif light.kind == "point":
                self._add(f"light{j}", pv.Sphere(radius=0.06 * radius, center=light.position),
                          color=colour, lighting=False)
                towards = _unit(-np.asarray(light.position))
                self._add(f"lightdir{j}",
                          _segments(np.asarray([light.position]),
                                    np.asarray([light.position]) + towards * 0.35 * radius),
                          color=colour, line_width=2)

    def _add_frustum(self, scene) -> None:
        cam = scene.camera
        eye, target = np.asarray(cam.position, float), np.asarray(cam.target, float)
        f = _unit(target - eye)
        r = _unit(np.cross(f, cam.up))
        u = np.cross(r, f)
        aspect = scene.image.width / scene.image.height
        d = float(np.linalg.norm(target - eye))
        if cam.projection == "perspective":
            hh = d * math.tan(math.radians(cam.fov_y_deg) / 2)
            apex = [eye] * 4
        else:
            hh = cam.ortho_height / 2
        hw = hh * aspect
        c = eye + f * d
        corners = [c + sx * hw * r + sy * hh * u for sx, sy in ((-1, -1), (1, -1), (1, 1),
                                                               (-1, 1))]
        if cam.projection != "perspective":
            apex = [cc - f * d for cc in corners]
        starts = np.array(apex + corners)
        ends = np.array(corners + corners[1:] + corners[:1])
        self._add("frustum", _segments(starts, ends), color="#f5f5f7", line_width=1.5)
        self._add("frustum_up", _segments(np.array([c + hh * u]), np.array([c + 1.25 * hh * u])),
                  color="#f5f5f7", line_width=3)

    def close_plotter(self) -> None:
        """Release the VTK render window (call before the widget goes away)."""
        self._rebuild_timer.stop()
        self._camera_timer.stop()
        self._vtk_timer.stop()
        self.plotter.close()
