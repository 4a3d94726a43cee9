"""Autosaves of unsaved work, and finding those a crashed session left behind.

Each running studio owns one folder ``<user data>/autosave/<pid>-<random>/``:

``lock``           held (``flock`` / ``msvcrt.locking``) for as long as the process lives;
                   the system releases it when the process dies, however it dies.
``session.json``   who owns the folder: ``{"format", "version", "pid", "host", "started"}``.
``autosave.json``  the unsaved document, written atomically: ``{"format", "version",
                   "saved_at", "original", "base_dir", "source", "scene"}``. ``original``
                   is the file the document belongs to (null when untitled), ``base_dir``
                   the folder its relative paths resolve against.

A clean exit removes the folder. A folder whose lock can be taken belongs to a session
that ended without doing so: if it holds an autosave it is an :class:`Orphan` to offer
for restoring, otherwise it is removed. An autosave that cannot be read is renamed
``….broken`` and kept (never deleted without being asked).
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import secrets
import shutil
import time
from pathlib import Path

from .atomic import atomic_write_text
from .errors import SceneError
from .resources.locations import user_data_dir
from .scene import Scene, load_scene
from .scene.io import scene_to_dict

__all__ = ["AutosaveSession", "Orphan", "autosave_root", "find_orphans"]

FORMAT = "crystal-studio-autosave"
VERSION = 1
SCENE_FILE = "autosave.json"
SESSION_FILE = "session.json"
LOCK_FILE = "lock"
BROKEN_SUFFIX = ".broken"


def autosave_root() -> Path:
    """``<user data folder>/autosave`` (``CRYSTAL_STUDIO_DATA`` overrides the data folder)."""
    return user_data_dir() / "autosave"


class _Lock:
    """An exclusive lock on a file, held until :meth:`release` or the process ends."""

    def __init__(self, path: Path):
        self.path = path
        self._fd: int | None = None

    def acquire(self) -> bool:
        """Take the lock without waiting; False when another process holds it."""
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o600)
        try:
            if os.name == "nt":  # pragma: no cover - Windows
                import msvcrt

                msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
            else:
                import fcntl

                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return False
        self._fd = fd
        return True

    def release(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._fd)  # closing the descriptor drops the lock
            self._fd = None


def _remove(folder: Path) -> None:
    shutil.rmtree(folder, ignore_errors=True)


def _write_json(path: Path, data: dict) -> None:
    try:
        atomic_write_text(path, json.dumps(data, indent=1, ensure_ascii=False,
                                           allow_nan=False) + "\n")
    except (OSError, ValueError) as exc:
        raise SceneError(f"cannot write the autosave: {exc}", source=path) from exc


class AutosaveSession:
    """This process's autosave folder: created and locked at once, removed by :meth:`close`.

    Parameters
    ----------
    root : path-like, optional
        The folder holding every session's folder (default :func:`autosave_root`).

    Raises
    ------
    SceneError
        The folder cannot be created (the message names it).
    """

    def __init__(self, root: str | os.PathLike | None = None):
        self.root = Path(root) if root is not None else autosave_root()
        name = f"{os.getpid()}-{secrets.token_hex(4)}"
        self.folder = self.root / name
        # Made under a hidden name (which scans skip), locked, then renamed into place:
        # another studio never sees it unlocked. The lock is on the file, not its name.
        staging = self.root / f".{name}"
        try:
            staging.mkdir(parents=True)
            self._lock: _Lock | None = _Lock(staging / LOCK_FILE)
            if not self._lock.acquire():  # pragma: no cover - a fresh, unique folder
                raise OSError("cannot lock it")
            _write_json(staging / SESSION_FILE, {
                "format": FORMAT, "version": VERSION, "pid": os.getpid(),
                "host": platform.node(), "started": time.time()})
            staging.rename(self.folder)
        except (OSError, SceneError) as exc:
            _remove(staging)
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
            raise SceneError(f"cannot create the autosave folder: {reason}",
                             source=self.folder) from exc
        self.saved_at: float | None = None

    @property
    def path(self) -> Path:
        """The autosave file (it exists once :meth:`save` has run)."""
        return self.folder / SCENE_FILE

    def save(self, scene: Scene, original: str | os.PathLike | None) -> Path:
        """Write ``scene`` (belonging to the file ``original``, or untitled) atomically."""
        base = scene.base_dir
        data = {"format": FORMAT, "version": VERSION, "saved_at": time.time(),
                "original": os.fspath(original) if original is not None else None,
                "base_dir": os.fspath(base) if base is not None else None,
                "source": scene.source, "scene": scene_to_dict(scene)}
        _write_json(self.path, data)
        self.saved_at = data["saved_at"]
        return self.path

    def clear(self) -> None:
        """Forget the autosave (the document was saved or its changes discarded)."""
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()
        self.saved_at = None

    def close(self) -> None:
        """A clean exit: remove the folder and release the lock (idempotent)."""
        if self._lock is not None:
            _remove(self.folder)
            self._lock.release()
            self._lock = None


class Orphan:
    """The autosave of a session that ended without closing it (crash, kill, power cut).

    Holds that session's lock while it exists, so two studios starting at once do
    not both offer it. Call :meth:`load`, then :meth:`discard` (or :meth:`release`
    to leave it for the next start).
    """

    def __init__(self, folder: Path, lock: _Lock, info: dict, session: dict):
        self.folder, self._lock = folder, lock
        self.info, self.session = info, session
        self.saved_at = float(info.get("saved_at") or 0.0)
        self.pid = session.get("pid")
        orig = info.get("original")
        self.original: Path | None = Path(orig) if orig else None
        self.source: str | None = info.get("source")

    @property
    def path(self) -> Path:
        return self.folder / SCENE_FILE

    @property
    def title(self) -> str:
        """What the studio calls the document: the original file's name, or its source."""
        return self.original.name if self.original else (self.source or "untitled")

    def load(self) -> Scene:
        """The autosaved scene, its relative paths resolving where the original's did.

        Raises
        ------
        SceneError
            The autosave does not validate (the message names the file).
        """
        if "error" in self.info:
            raise SceneError(self.info["error"])
        if not isinstance(self.info.get("scene"), dict):
            raise SceneError("the autosave holds no scene", source=self.path)
        base = self.info.get("base_dir")
        name = os.fspath(self.path)
        return load_scene(self.info["scene"], name_hint=name, base_dir=base).with_origin(
            Path(base) if base else None, self.source)

    def discard(self) -> None:
        """Delete this autosave."""
        _remove(self.folder)
        self.release()

    def keep_broken(self) -> Path:
        """Set an unreadable autosave aside (renamed ``….broken``; never offered again)."""
        target = self.folder.with_name(self.folder.name + BROKEN_SUFFIX)
        with contextlib.suppress(OSError):
            self.folder.rename(target)
        self.release()
        return target

    def release(self) -> None:
        """Let go of the folder without deciding (it is offered again next time)."""
        self._lock.release()


def _read_json(path: Path) -> dict:
    data = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"not a {FORMAT} file")
    return data


def find_orphans(root: str | os.PathLike | None = None) -> list[Orphan]:
    """Autosaves of sessions that are no longer running, newest first.

    Folders of ended sessions without an autosave are removed on the way. An autosave
    that cannot be read is set aside as ``….broken`` and reported by raising nothing:
    its ``Orphan`` has ``info["error"]`` set, so the caller can say so and keep it.
    """
    root = Path(root) if root is not None else autosave_root()
    try:
        folders = [p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")
                   and not p.name.endswith(BROKEN_SUFFIX)]
    except OSError:
        return []
    found: list[Orphan] = []
    for folder in folders:
        lock = _Lock(folder / LOCK_FILE)
        try:
            if not lock.acquire():
                continue  # its process is alive
        except OSError:
            continue  # unreadable folder: leave it alone
        try:
            session = _read_json(folder / SESSION_FILE)
        except (OSError, ValueError):
            session = {}
        try:
            info = _read_json(folder / SCENE_FILE)
        except FileNotFoundError:
            _remove(folder)  # ended with nothing unsaved (or before the first autosave)
            lock.release()
            continue
        except (OSError, ValueError) as exc:
            info = {"error": f"{folder / SCENE_FILE}: cannot read the autosave: {exc}"}
        found.append(Orphan(folder, lock, info, session))
    found.sort(key=lambda o: o.saved_at, reverse=True)
    return found
