"""Presets dock: bundled and user presets with thumbnails, and a library of their materials.

*Scenes* tab: a click applies what the *Apply* selector says (the whole preset by default, or
its material, its lighting + environment, its render settings); a right click offers every
part. *Materials* tab: each preset object's material on a sphere (rendered off the GUI
thread, cached); a click puts it on the selected object, a right click on all objects.
The dock emits what was asked for; the window makes the scene off the GUI thread.
"""

from __future__ import annotations

import os
from pathlib import Path

from PySide6.QtCore import QSize, QStandardPaths, Qt, QThread, Signal
from PySide6.QtGui import QColor, QIcon, QImage, QPixmap
from PySide6.QtWidgets import (
    QComboBox,
    QDockWidget,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QMenu,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from crystal_studio.api import load_scene, render
from crystal_studio.errors import CrystalStudioError
from crystal_studio.preset_parts import material_entries, swatch_scene
from crystal_studio.presets import list_presets, preset_description, preset_path
from crystal_studio.resources import PRESETS_DIR
from renderer import CancelToken

from ..worker import LIVE_THREADS, rgb_to_qimage

THUMB = 96


def user_preset_dir() -> Path:
    """Where exported presets go (``CRYSTAL_STUDIO_USER_PRESETS`` overrides)."""
    env = os.environ.get("CRYSTAL_STUDIO_USER_PRESETS")
    if env:
        return Path(env)
    base = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppDataLocation)
    return Path(base or Path.home() / ".crystal-studio") / "presets"


def thumbnail_cache_dir() -> Path:
    base = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.CacheLocation)
    return Path(base or Path.home() / ".cache" / "crystal-studio") / "thumbnails"


def square_thumbnail(image: QImage, size: int = THUMB) -> QImage:
    """The centre square of ``image`` scaled to ``size`` × ``size``."""
    side = min(image.width(), image.height())
    crop = image.copy((image.width() - side) // 2, (image.height() - side) // 2, side, side)
    return crop.scaled(size, size, Qt.AspectRatioMode.IgnoreAspectRatio,
                       Qt.TransformationMode.SmoothTransformation)


def store_thumbnail(scene_hash: str, image: QImage) -> Path | None:
    """Put a preset's thumbnail in the cache the dock reads (atomically); None on failure."""
    cache = thumbnail_cache_dir()
    png = cache / f"{scene_hash}_{THUMB}.png"
    tmp = png.with_suffix(".tmp.png")
    try:
        cache.mkdir(parents=True, exist_ok=True)
        if not square_thumbnail(image).save(str(tmp), "PNG"):
            return None
        os.replace(tmp, png)
    except OSError:
        return None
    return png



def _cached_render(png: Path, make):
    """The image cached at ``png``, else ``make()``'s frame (None: cancelled) as a QImage,
    stored there for next time (a cache that cannot be written is only slower)."""
    if png.exists():
        return QImage(str(png))
    frame = make()
    if frame is None:
        return None
    img = rgb_to_qimage(frame.rgb)
    try:
        png.parent.mkdir(parents=True, exist_ok=True)
        img.save(str(png))
    except OSError:
        pass
    return img

class _RenderThread(QThread):
    """A thread rendering small images one after the other; :meth:`stop` cancels it."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.token = CancelToken()
        LIVE_THREADS.add(self)

    def stop(self) -> None:
        self.token.cancel()
        self.wait(10000)


class ThumbnailThread(_RenderThread):
    """Renders small previews of presets one after the other; ``ready(key, QImage)``."""

    ready = Signal(str, object)

    def __init__(self, items: list[tuple[str, Path]], parent=None):
        super().__init__(parent)
        self.items = items

    def run(self) -> None:
        cache = thumbnail_cache_dir()
        for key, path in self.items:
            if self.token.cancelled:
                return
            bundled = PRESETS_DIR / "thumbnails" / f"{Path(path).stem}.png"
            if key.startswith("bundled:") and bundled.is_file():
                self.ready.emit(key, QImage(str(bundled)))  # shipped with the preset
                continue
            try:
                scene = load_scene(path)
                png = cache / f"{scene.content_hash()}_{THUMB}.png"
                img = _cached_render(png, lambda s=scene: render(s, THUMB, THUMB, 1,
                                                                 cancel=self.token))
            except CrystalStudioError:
                continue
            if img is None:
                return
            self.ready.emit(key, img)


def load_preset(key: str, path) -> object:
    """The preset's scene: a bundled one by name (its ``source`` is the name), else its file."""
    return load_scene(key.split(":", 1)[1] if key.startswith("bundled:") else Path(path))


class LibraryThread(_RenderThread):
    """Finds the presets' materials, then renders a sphere swatch of each (cached on disk).

    ``entry(dict)`` once per distinct material, in preset order: ``key``, ``path``,
    ``preset`` (its label), ``index`` and ``object`` (the preset object giving it),
    ``label`` ("grass · boulder"; the preset's name alone when it has one material);
    then ``swatch(str id, QImage)`` as each sphere is ready; ``finished`` at the end.
    """

    entry = Signal(object)
    swatch = Signal(str, object)

    def __init__(self, presets: list[tuple[str, str, Path]], parent=None):
        super().__init__(parent)
        self.presets = presets

    def run(self) -> None:
        todo, seen = [], set()
        for key, label, path in self.presets:
            if self.token.cancelled:
                return
            try:
                preset = load_preset(key, path)
            except CrystalStudioError:
                continue
            found = material_entries(preset)
            for e in found:
                material = preset.objects[e.index].material.model_dump_json()
                if material in seen:  # the same floor in three presets: listed once
                    continue
                seen.add(material)
                ident = f"{key}#{e.index}"
                self.entry.emit({
                    "id": ident, "key": key, "path": str(path), "preset": label,
                    "index": e.index, "object": e.name,
                    "label": f"{label} · {e.name}" if len(found) > 1 else label,
                    "several": len(found) > 1,
                })
                todo.append((ident, preset, e.index))
        cache = thumbnail_cache_dir()
        for ident, preset, index in todo:
            if self.token.cancelled:
                return
            try:
                scene = swatch_scene(preset, index, size=THUMB)
                png = cache / f"swatch_{scene.content_hash()}_{THUMB}.png"
                img = _cached_render(png, lambda s=scene: render(s, cancel=self.token))
            except CrystalStudioError:
                continue
            if img is None:
                return
            self.swatch.emit(ident, img)


#: The Apply selector: (text, part, targets) — what a click on a preset applies.
APPLY_CHOICES = (
    ("Whole scene", "scene", "selected"),
    ("Material → selected object", "material", "selected"),
    ("Material → all objects", "material", "all"),
    ("Lighting + environment", "lighting", "selected"),
    ("Render settings", "render", "selected"),
)


class PresetsDock(QDockWidget):
    """The presets and their materials.

    Signals
    -------
    presetChosen(str key, Path path)
        Apply the whole preset (a click with the selector on *Whole scene*).
    partChosen(str key, Path path, str part, dict options)
        Apply one part (``crystal_studio.preset_parts.PARTS``); ``options`` holds
        ``targets`` ("selected" or "all") and, for a material from the library,
        ``source_object`` (the preset object's index) and ``material_of`` (its name,
        when the preset has several materials).

    Parameters
    ----------
    doc, selection : optional
        The document and object selection, for the names in menus ("Apply material to
        teapot"); default: the parent window's ``doc`` and ``selection``.
    """

    presetChosen = Signal(str, object)
    partChosen = Signal(str, object, str, object)

    def __init__(self, parent=None, *, doc=None, selection=None):
        super().__init__("Presets", parent)
        self.setObjectName("dockPresets")
        self.doc = doc if doc is not None else getattr(parent, "doc", None)
        self.selection = selection if selection is not None else getattr(parent, "selection",
                                                                           None)
        self.list = self._icon_list("presetList")
        self.list.itemClicked.connect(self._clicked)
        self.list.itemActivated.connect(self._clicked)
        self.list.customContextMenuRequested.connect(
            lambda pos: self._popup(self.list, self.preset_menu, pos))

        self.apply_mode = QComboBox()
        self.apply_mode.setObjectName("applyPart")
        for text, part, targets in APPLY_CHOICES:
            self.apply_mode.addItem(text, (part, targets))
        self.apply_mode.setToolTip("What a click on a preset applies to the current scene "
                                   "(right-click a preset for every choice)")
        scenes = QWidget()
        lay = QVBoxLayout(scenes)
        lay.setContentsMargins(2, 2, 2, 2)
        row = QHBoxLayout()
        label = QLabel("Apply:")
        label.setBuddy(self.apply_mode)
        row.addWidget(label)
        row.addWidget(self.apply_mode, 1)
        lay.addLayout(row)
        lay.addWidget(self.list)

        self.library = self._icon_list("materialLibrary")
        self.library.itemClicked.connect(self._material_clicked)
        self.library.itemActivated.connect(self._material_clicked)
        self.library.customContextMenuRequested.connect(
            lambda pos: self._popup(self.library, self.material_menu, pos))
        self.target_label = QLabel()
        self.target_label.setObjectName("materialTarget")
        self.target_label.setWordWrap(True)
        materials = QWidget()
        mlay = QVBoxLayout(materials)
        mlay.setContentsMargins(2, 2, 2, 2)
        mlay.addWidget(self.target_label)
        mlay.addWidget(self.library)

        self.tabs = QTabWidget()
        self.tabs.setObjectName("presetTabs")
        self.tabs.addTab(scenes, "Scenes")
        self.tabs.addTab(materials, "Materials")
        self.tabs.setTabToolTip(1, "The presets' materials: a click puts one on the selected "
                                   "object")
        self.tabs.currentChanged.connect(self._tab_changed)
        self.setWidget(self.tabs)
        self.setMinimumWidth(2 * (THUMB + 28) + 30)  # two columns and a scroll bar
        self.thread_: ThumbnailThread | None = None
        self.library_thread: LibraryThread | None = None
        self.items: dict[str, QListWidgetItem] = {}
        self.materials: dict[str, QListWidgetItem] = {}
        if self.selection is not None:
            self.selection.changed.connect(lambda _i: self._update_target())
        if self.doc is not None:
            self.doc.changed.connect(lambda _p: self._update_target())
        self._update_target()
        self.reload()

    def _icon_list(self, name: str) -> QListWidget:
        lst = QListWidget()
        lst.setObjectName(name)
        lst.setViewMode(QListWidget.ViewMode.IconMode)
        lst.setIconSize(QSize(THUMB, THUMB))
        lst.setGridSize(QSize(THUMB + 28, THUMB + 40))
        lst.setResizeMode(QListWidget.ResizeMode.Adjust)
        lst.setFlow(QListWidget.Flow.LeftToRight)
        lst.setMovement(QListWidget.Movement.Static)
        lst.setWordWrap(True)
        lst.setContextMenuPolicy(Qt.ContextMenuPolicy.CustomContextMenu)
        return lst

    @staticmethod
    def _placeholder() -> QIcon:
        pix = QPixmap(THUMB, THUMB)
        pix.fill(QColor("#303238"))
        return QIcon(pix)

    def entries(self) -> list[tuple[str, str, Path]]:
        """(key, label, path) of every preset: bundled first, then the user's."""
        out = [(f"bundled:{n}", n, preset_path(n)) for n in list_presets()]
        udir = user_preset_dir()
        if udir.is_dir():
            out += [(f"user:{p.stem}", f"{p.stem} (mine)", p) for p in sorted(udir.glob("*.json"))]
        return out

    def reload(self) -> None:
        """List the presets again (thumbnails in the background); the material library is
        listed again the next time its tab shows."""
        self.stop()
        self.list.clear()
        self.library.clear()
        self.items = {}
        self.materials = {}
        placeholder = self._placeholder()
        todo = []
        for key, label, path in self.entries():
            # a zero-width space after each hyphen lets long names wrap there
            item = QListWidgetItem(placeholder, label.replace("-", "-\u200b"))
            item.setData(Qt.ItemDataRole.UserRole, (key, str(path)))
            desc = preset_description(label) if key.startswith("bundled:") else ""
            item.setToolTip(f"<b>{label}</b><br>{desc}<br><i>{path}</i>")
            item.setTextAlignment(Qt.AlignmentFlag.AlignHCenter | Qt.AlignmentFlag.AlignTop)
            self.list.addItem(item)
            self.items[key] = item
            todo.append((key, path))
        self.thread_ = ThumbnailThread(todo, self)
        self.thread_.ready.connect(self._thumb)
        self.thread_.start(QThread.Priority.LowPriority)
        if self.tabs.currentIndex() == 1:
            self.load_library()

    def _thumb(self, key: str, image) -> None:
        item = self.items.get(key)
        if item is not None and not image.isNull():
            item.setIcon(QIcon(QPixmap.fromImage(image)))

    # --- what a click or a menu applies ----------------------------------------------------

    def target_name(self) -> str | None:
        """The name of the selected object (what a material goes on), None if none."""
        if self.doc is None:
            return None
        objs = self.doc.scene.objects
        if not objs:
            return None
        i = self.selection.index if self.selection is not None else 0
        return objs[min(max(i, 0), len(objs) - 1)].name

    def _update_target(self) -> None:
        name = self.target_name()
        self.target_label.setText(
            f"Click a material to put it on <b>{name}</b> (right-click: all objects)"
            if name else "The scene has no object to put a material on")

    def _emit(self, key: str, path, part: str, **options) -> None:
        if part == "scene":
            self.presetChosen.emit(key, Path(path))
        else:
            options.setdefault("targets", "selected")
            self.partChosen.emit(key, Path(path), part, options)

    def _clicked(self, item: QListWidgetItem) -> None:
        key, path = item.data(Qt.ItemDataRole.UserRole)
        part, targets = self.apply_mode.currentData()
        self._emit(key, path, part, targets=targets)

    def preset_menu(self, item: QListWidgetItem) -> QMenu:
        """The context menu of a preset: every part it can apply."""
        key, path = item.data(Qt.ItemDataRole.UserRole)
        name = self.target_name()
        menu = QMenu(self)
        menu.setObjectName("presetMenu")
        for text, part, options in (
            (f"Apply material to {name or 'the selected object'}", "material",
             {"targets": "selected"}),
            ("Apply material to all objects", "material", {"targets": "all"}),
            ("Apply lighting + environment", "lighting", {}),
            ("Apply render settings", "render", {}),
            ("Apply whole scene", "scene", {}),
        ):
            act = menu.addAction(text)
            act.setData(part)
            act.setEnabled(part != "material" or name is not None)
            act.triggered.connect(
                lambda _c=False, p=part, o=options: self._emit(key, path, p, **o))
        return menu

    def _popup(self, lst: QListWidget, make_menu, pos) -> None:
        item = lst.itemAt(pos)
        if item is not None:
            make_menu(item).popup(lst.viewport().mapToGlobal(pos))

    # --- the material library --------------------------------------------------------------

    def _tab_changed(self, index: int) -> None:
        if index == 1 and self.library_thread is None:
            self.load_library()

    def load_library(self) -> None:
        """List the presets' materials and render their swatches (in the background)."""
        if self.library_thread is not None:
            self.library_thread.stop()
        self.library.clear()
        self.materials = {}
        self.library_thread = LibraryThread(self.entries(), self)
        self.library_thread.entry.connect(self._material_entry)
        self.library_thread.swatch.connect(self._swatch)
        self.library_thread.start(QThread.Priority.LowPriority)

    def _material_entry(self, entry: dict) -> None:
        item = QListWidgetItem(self._placeholder(), entry["label"].replace("-", "-\u200b"))
        item.setData(Qt.ItemDataRole.UserRole, entry)
        item.setToolTip(f"<b>{entry['label']}</b><br>the material of {entry['object']!r} in "
                        f"preset {entry['preset']}")
        item.setTextAlignment(Qt.AlignmentFlag.AlignHCenter | Qt.AlignmentFlag.AlignTop)
        self.library.addItem(item)
        self.materials[entry["id"]] = item

    def _swatch(self, ident: str, image) -> None:
        item = self.materials.get(ident)
        if item is not None and not image.isNull():
            item.setIcon(QIcon(QPixmap.fromImage(image)))

    def apply_material(self, item: QListWidgetItem, targets: str = "selected") -> None:
        """Ask for the library material ``item`` on the selected object (or "all")."""
        e = item.data(Qt.ItemDataRole.UserRole)
        self._emit(e["key"], e["path"], "material", targets=targets,
                   source_object=e["index"], material_of=e["object"] if e["several"] else None)

    def _material_clicked(self, item: QListWidgetItem) -> None:
        if self.target_name() is not None:
            self.apply_material(item)

    def material_menu(self, item: QListWidgetItem) -> QMenu:
        """The context menu of a library material."""
        name = self.target_name()
        menu = QMenu(self)
        menu.setObjectName("materialMenu")
        one = menu.addAction(f"Apply to {name or 'the selected object'}")
        every = menu.addAction("Apply to all objects")
        for act, targets in ((one, "selected"), (every, "all")):
            act.setEnabled(name is not None)
            act.triggered.connect(lambda _c=False, t=targets: self.apply_material(item, t))
        return menu

    def stop(self) -> None:
        for name in ("thread_", "library_thread"):
            thread = getattr(self, name)
            if thread is not None:
                thread.stop()
                setattr(self, name, None)
