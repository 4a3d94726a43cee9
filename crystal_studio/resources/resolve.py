"""Find the file a scene entry references: local folders first, then its URL.

The search order for ``{"path": p, "url": u, "sha256": h}`` (or a plain path ``p``):

1. ``p`` as given: an absolute path (``~`` expanded) is used as is; a relative one
   is taken relative to the scene file's folder (or, for a scene that has no file,
   to the current directory);
2. the extra folders the caller names (an OBJ's folder for the textures its MTL
   file names);
3. the user's data folder (:func:`~crystal_studio.resources.locations.user_data_dir`);
4. the bundled ``resources/`` folder;
5. if ``u`` is given: the download cache, else a download of ``u`` into it
   (see :mod:`crystal_studio.resources.download`).

In the user's data folder and the bundled resources a relative path may not
climb out of the folder (``../x`` is skipped there). The scene's folder may be
climbed out of (``../textures/a.png`` is ordinary). The checksum describes the
download: a local file found in steps 1-4 is used as it is.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from ..errors import ResourceError
from ..files import file_kind
from . import locations
from .download import fetch
from .ref import ResourceRef, as_ref

__all__ = ["resolve", "resolve_path", "search_dirs", "local_candidates"]

_URL_LIKE = ("http:", "https:", "file:", "data:", "ftp:")


def search_dirs(base_dir: str | os.PathLike | None = None) -> list[Path]:
    """The folders a relative path is looked up in, in order (no extra folders)."""
    dirs = [Path(base_dir) if base_dir is not None else Path.cwd()]
    dirs.append(locations.user_data_dir())
    dirs.append(locations.RESOURCES_DIR)
    return dirs


def _inside(path: Path, root: Path) -> bool:
    try:
        return os.path.commonpath([os.path.abspath(path), os.path.abspath(root)]) == \
            os.path.abspath(root)
    except ValueError:
        return False


def local_candidates(
    path: str, base_dir=None, extra_dirs: Iterable[str | os.PathLike] = ()
) -> list[Path]:
    """Every local place ``path`` is looked for, in order."""
    p = Path(os.path.expanduser(path))
    if p.is_absolute():
        return [p]
    out = [(Path(base_dir) if base_dir is not None else Path.cwd()) / p]
    out += [Path(d) / p for d in extra_dirs]
    for root in (locations.user_data_dir(), locations.RESOURCES_DIR):
        c = root / p
        if _inside(c, root):  # no climbing out of the data or bundled folders
            out.append(c)
    # The same folder twice (an extra folder that is the scene's) is tried once.
    seen: set[str] = set()
    unique = []
    for c in out:
        key = os.path.abspath(c)
        if key not in seen:
            seen.add(key)
            unique.append(c)
    return unique


def resolve(
    ref,
    base_dir: str | os.PathLike | None = None,
    *,
    what: str = "file",
    extra_dirs: Iterable[str | os.PathLike] = (),
) -> Path:
    """The local file of a resource reference, downloading it if need be.

    Parameters
    ----------
    ref : str, path-like, mapping, ResourceRef or a scene model with ``path``/``url``
        A plain path, or ``{"path": ..., "url": ..., "sha256": ...}``.
    base_dir : path-like, optional
        The folder of the scene file that references it.
    what : str
        What the file is, for messages ("mesh", "texture" ...).
    extra_dirs : iterable of path-like
        More folders to try right after ``base_dir``.

    Returns
    -------
    pathlib.Path
        An absolute path of an existing file.

    Raises
    ------
    ResourceError
        Not found anywhere (the message lists every place tried), or the download
        failed (network error, too large, truncated, checksum mismatch ...).
    """
    try:
        r = as_ref(ref)
    except ResourceError as exc:
        raise ResourceError(f"{what}: {exc.message}", source=exc.source) from None
    tried: list[Path] = []
    if r.path is not None:
        if r.path.lower().startswith(_URL_LIKE):
            raise ResourceError(f"{what} path looks like a URL; a path names a local file "
                                "(put an http(s) address under 'url')", source=r.path[:200])
        if "\x00" in r.path:
            raise ResourceError(f"{what} path contains a NUL character", source=repr(r.path))
        for c in local_candidates(r.path, base_dir, extra_dirs):
            tried.append(c)
            try:
                if c.is_file():
                    return c.resolve()
                if c.exists() and not c.is_dir():
                    # A FIFO or a device by that name: say so (opening it could block).
                    kind = file_kind(c.stat().st_mode)
                    raise ResourceError(f"{what} is {kind}, not a regular file", source=c)
            except OSError as e:  # an unreadable folder on the way, a name too long
                raise ResourceError(f"{what} cannot be read: {e.strerror or e}",
                                    source=c) from None
    if r.url is not None:
        try:
            suffix = Path(r.path).suffix if r.path is not None else ""
            return fetch(r.url, sha256=r.sha256, what=what, suffix=suffix)
        except ResourceError as exc:
            if not tried:
                raise
            looked = ", ".join(str(t) for t in tried)
            raise ResourceError(f"{exc.message}; not found locally either (looked in: "
                                f"{looked})", source=exc.source) from None
    looked = ", ".join(str(t) for t in tried)
    raise ResourceError(f"{what} not found; looked in: {looked}", source=r.label)


def resolve_path(
    path: str | os.PathLike | ResourceRef,
    base_dir: str | os.PathLike | None = None,
    *,
    what: str = "file",
    extra_dirs: Iterable[str | os.PathLike] = (),
) -> Path:
    """:func:`resolve` under its older name (a plain path or any reference)."""
    return resolve(path, base_dir, what=what, extra_dirs=extra_dirs)
