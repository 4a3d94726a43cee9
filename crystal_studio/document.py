"""An observable scene document: the current Scene, its file, and change events.

This is the Qt-free half of the studio's model (napari style): widgets read
values by JSON path, change the scene only through :meth:`SceneDocument.set`
(which validates with :func:`~crystal_studio.scene.set_by_path` and replaces the scene), and
subscribe to :attr:`SceneDocument.changed`. Undo lives in the UI layer, which
records ``(path, old, new)`` and calls :meth:`set` again.

>>> from crystal_studio.document import SceneDocument, get_by_path
>>> doc = SceneDocument(load_scene("crystal-sphere"))          # doctest: +SKIP
>>> doc.changed.connect(lambda paths: print(paths))            # doctest: +SKIP
>>> doc.set("camera.fov_y_deg", 30)                             # doctest: +SKIP
('camera.fov_y_deg',)
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from .errors import SceneError
from .scene import Scene, parse_path
from .scene.paths import set_by_path

__all__ = ["EventEmitter", "SceneDocument", "get_by_path", "plain", "path_affects"]


class EventEmitter:
    """A minimal synchronous signal: ``connect(callback)``, ``emit(*args)``."""

    def __init__(self) -> None:
        self._callbacks: list[Callable[..., Any]] = []

    def connect(self, callback: Callable[..., Any]) -> None:
        self._callbacks.append(callback)

    def disconnect(self, callback: Callable[..., Any]) -> None:
        self._callbacks = [c for c in self._callbacks if c != callback]

    def emit(self, *args: Any) -> None:
        for callback in list(self._callbacks):
            callback(*args)


def plain(scene: Scene) -> dict:
    """The scene as JSON data with texture maps always in their object form."""
    return scene.model_dump(mode="json", context={"expand_textures": True})


def get_by_path(data: Any, path: str) -> Any:
    """The value at ``path`` in JSON-like ``data`` (a dict from :func:`plain`).

    Raises
    ------
    SceneError
        When the path does not exist.
    """
    node = data
    for part in parse_path(path):
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            raise SceneError("no such value", location=path) from None
    return node


def path_affects(changed: str | None, path: str) -> bool:
    """Whether a change at ``changed`` (None: everything) can alter the value at ``path``."""
    if changed is None:
        return True
    a, b = changed, path
    return a == b or b.startswith(a + ".") or b.startswith(a + "[") or a.startswith(
        b + "."
    ) or a.startswith(b + "[")


class SceneDocument:
    """The scene being edited, the file it belongs to and whether it is saved.

    Events
    ------
    changed(paths)
        After every change; ``paths`` is a tuple of the JSON paths set, or
        None when the whole scene was replaced.
    dirty_changed(dirty)
        When the saved/unsaved state flips.
    """

    def __init__(self, scene: Scene, path: str | Path | None = None) -> None:
        self._scene = scene
        self._data = plain(scene)
        self.path: Path | None = Path(path) if path is not None else None
        self._dirty = False
        self.changed = EventEmitter()
        self.dirty_changed = EventEmitter()

    # --- reading -------------------------------------------------------------------------

    @property
    def scene(self) -> Scene:
        """The current scene (treat it as read-only; change it with :meth:`set`)."""
        return self._scene

    @property
    def data(self) -> dict:
        """The current scene as JSON data (cached; do not modify)."""
        return self._data

    def get(self, path: str) -> Any:
        """The JSON value at ``path``."""
        return get_by_path(self._data, path)

    @property
    def dirty(self) -> bool:
        return self._dirty

    def set_dirty(self, dirty: bool) -> None:
        if dirty != self._dirty:
            self._dirty = dirty
            self.dirty_changed.emit(dirty)

    # --- changing ------------------------------------------------------------------------

    def set(self, path: str, value: Any) -> None:
        """Validate and apply one change (raises SceneError, leaving the scene as it was)."""
        new = set_by_path(self._scene, path, value)
        self._apply(new, (path,))

    def replace(self, scene: Scene, *, path: str | Path | None = ..., dirty: bool = True) -> None:
        """Swap in a whole new scene (a preset, a loaded file, an undo of one)."""
        if path is not ...:
            self.path = Path(path) if path is not None else None
        self._apply(scene, None, dirty=dirty)

    def _apply(self, scene: Scene, paths: tuple[str, ...] | None, dirty: bool = True) -> None:
        self._scene = scene
        self._data = plain(scene)
        self.set_dirty(dirty)
        self.changed.emit(paths)
