"""Atomic file writes: temp file in the same folder, fsync, rename.

A failed or interrupted save leaves the previous file untouched. :func:`atomic_paths`
replaces several files together (an image and its AOVs): all are written and fsynced
first, then renamed; a rename that fails puts back the files already replaced.

A temp file is hidden and named after its target, ``.NAME.XXXXXXXX.tmp`` (or
``.NAME.XXXXXXXX.SUFFIX`` where a writer needs the suffix). A process killed during a save
leaves it behind: the next save into that folder removes every such file of ours that
has not changed for :data:`STALE_SECONDS` (once a minute a folder at most, so a folder of
many frames is not listed at every save).
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

#: A temp file untouched for this long (seconds) belongs to a save that died.
STALE_SECONDS = 60.0
#: A folder is swept for stale temp files at most this often (seconds) by one process.
SWEEP_EVERY = 60.0
#: Our temp names: "." + target name + "." + mkstemp's 8 random characters + suffix.
_TEMP = re.compile(r"\.(?P<name>.+)\.[a-z0-9_]{8}(?P<suffix>\.[^.]+)")

_swept: dict[str, float] = {}
_swept_lock = threading.Lock()


def _read_umask() -> int:
    # os.umask can only be read by setting it: do that once, at import, not while
    # other threads may be creating files.
    umask = os.umask(0o022)
    os.umask(umask)
    return umask


_UMASK = _read_umask()


def is_temp_name(name: str) -> bool:
    """Is ``name`` one of our temp files (``.NAME.XXXXXXXX.tmp``, ``.NAME.XXXXXXXX.mp4``)?"""
    m = _TEMP.fullmatch(name)
    if m is None:
        return False
    suffix = m.group("suffix")
    return suffix == ".tmp" or Path(m.group("name")).suffix == suffix


def clean_stale_temps(folder: str | os.PathLike, *, older_than: float = STALE_SECONDS,
                      force: bool = False) -> list[Path]:
    """Remove our temp files in ``folder`` that have not changed for ``older_than`` seconds.

    Only names of our own pattern (:func:`is_temp_name`) and only regular files are
    removed. Without ``force`` a folder is swept once every :data:`SWEEP_EVERY` seconds.
    Returns what was removed; errors are ignored (the save goes on).
    """
    key = os.path.abspath(folder)
    now = time.time()
    with _swept_lock:
        if not force and now - _swept.get(key, -float("inf")) < SWEEP_EVERY:
            return []
        _swept[key] = now
    removed = []
    try:
        with os.scandir(key) as entries:
            for entry in entries:
                if not entry.name.startswith(".") or not is_temp_name(entry.name):
                    continue
                with contextlib.suppress(OSError):
                    st = entry.stat(follow_symlinks=False)
                    if entry.is_file(follow_symlinks=False) and now - st.st_mtime >= older_than:
                        os.unlink(entry.path)
                        removed.append(Path(entry.path))
    except OSError:
        pass
    return removed


def _temp_beside(final: Path, suffix: str) -> Path:
    fd, tmp_name = tempfile.mkstemp(prefix=f".{final.name}.", suffix=suffix, dir=final.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    # mkstemp makes the file 0600; give it the old file's mode, or the umask's default.
    try:
        mode = final.stat().st_mode & 0o777
    except OSError:
        mode = 0o666 & ~_UMASK
    try:
        os.chmod(tmp, mode)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return tmp


def _fsync_file(path: Path) -> None:
    with open(path, "rb+") as fh:
        os.fsync(fh.fileno())


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        dir_fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path``.

    Parameters
    ----------
    path : path-like
        The final destination. Its folder must exist.
    suffix : str
        The temp file's suffix (a writer that picks the format by suffix wants the
        target's own).

    Yields
    ------
    pathlib.Path
        Where to write. It is fsynced and renamed over ``path`` when the block
        exits normally, and removed if the block raises.
    """
    with atomic_paths([path], suffixes=[suffix]) as (tmp,):
        yield tmp


@contextlib.contextmanager
def atomic_paths(paths: Sequence[str | os.PathLike],
                 suffixes: Sequence[str] | None = None) -> Iterator[list[Path]]:
    """Yield a temporary path beside each of ``paths``; on success all replace theirs.

    Every temp file is written (by the block) and fsynced before any target is touched;
    then each is renamed over its target. Should a rename fail, the targets already
    replaced get their old contents back (kept meanwhile as hard links, where the file
    system has them) or, when they did not exist, are removed: the files are replaced
    together or not at all. Any failure removes every temp file.
    """
    finals = [Path(p) for p in paths]
    suffixes = list(suffixes) if suffixes is not None else [".tmp"] * len(finals)
    for folder in dict.fromkeys(f.parent for f in finals):
        clean_stale_temps(folder)
    temps: list[Path] = []
    backups: list[tuple[bool, Path | None]] = []
    try:
        for final, suffix in zip(finals, suffixes, strict=True):
            temps.append(_temp_beside(final, suffix))
        yield list(temps)
        for tmp in temps:
            _fsync_file(tmp)
        if len(finals) > 1:
            for final in finals:
                backups.append(_backup(final))
        done: list[int] = []
        try:
            for k, (tmp, final) in enumerate(zip(temps, finals, strict=True)):
                os.replace(tmp, final)
                done.append(k)
        except BaseException:
            for k in reversed(done):
                _restore(finals[k], *backups[k])
            raise
        for folder in dict.fromkeys(f.parent for f in finals):
            _fsync_dir(folder)
    except BaseException:
        for tmp in temps:
            with contextlib.suppress(OSError):
                tmp.unlink()
        raise
    finally:
        for _, link in backups:
            if link is not None:
                with contextlib.suppress(OSError):
                    link.unlink()


def _backup(final: Path) -> tuple[bool, Path | None]:
    """Whether ``final`` exists, and a hard link to its current file under a hidden temp
    name (None without a file, or where the file system has no hard links)."""
    if not final.is_file():
        return os.path.lexists(final), None
    for _ in range(8):
        name = final.parent / f".{final.name}.{os.urandom(4).hex()}.tmp"
        try:
            os.link(final, name)
            return True, name
        except FileExistsError:
            continue
        except OSError:
            break
    return True, None


def _restore(final: Path, existed: bool, link: Path | None) -> None:
    # Put back what ``final`` was before it was replaced (nothing, or the linked file).
    with contextlib.suppress(OSError):
        if link is not None:
            os.replace(link, final)
        elif not existed:
            final.unlink()


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode(encoding))
