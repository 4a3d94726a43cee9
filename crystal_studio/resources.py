"""Where referenced files are found.

A relative path resolves against the scene file's folder, then the bundled
``resources/`` folder. (Backup URLs and the download cache come later.)
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from .errors import ResourceError

#: The repository root (this package is installed editable, beside the data folders).
PROJECT_ROOT = Path(__file__).resolve().parent.parent
#: Bundled data: textures, environment maps, toon ramps, small meshes.
RESOURCES_DIR = Path(os.environ.get("CRYSTAL_STUDIO_RESOURCES", PROJECT_ROOT / "resources"))
#: Bundled looks, one JSON scene each.
PRESETS_DIR = Path(os.environ.get("CRYSTAL_STUDIO_PRESETS", PROJECT_ROOT / "presets"))


def search_dirs(base_dir: str | os.PathLike | None = None) -> list[Path]:
    """The folders a relative path is looked up in, in order."""
    dirs = []
    if base_dir is not None:
        dirs.append(Path(base_dir))
    dirs.append(RESOURCES_DIR)
    return dirs


def resolve_path(
    path: str | os.PathLike,
    base_dir: str | os.PathLike | None = None,
    *,
    what: str = "file",
    extra_dirs: Iterable[str | os.PathLike] = (),
) -> Path:
    """Find ``path`` and return it as an absolute path.

    Parameters
    ----------
    path : path-like
        Absolute, or relative to ``base_dir`` / ``extra_dirs`` / bundled resources.
    base_dir : path-like, optional
        The folder of the file that references ``path`` (a scene file's folder).
    what : str
        What the file is, for the error message ("mesh", "texture", ...).
    extra_dirs : iterable of path-like
        More folders to try after ``base_dir``.

    Raises
    ------
    ResourceError
        When the file exists nowhere; the message lists every place tried.
    """
    p = Path(os.path.expanduser(os.fspath(path)))
    tried: list[Path] = []
    if p.is_absolute():
        candidates = [p]
    else:
        dirs = search_dirs(base_dir)
        dirs[1:1] = [Path(d) for d in extra_dirs]
        candidates = [d / p for d in dirs]
        if base_dir is None:
            candidates.insert(0, Path.cwd() / p)
    for c in candidates:
        tried.append(c)
        try:
            if c.is_file():
                return c.resolve()
        except OSError as e:  # an unreadable folder on the way
            raise ResourceError(f"{what} cannot be read: {e.strerror or e}", source=c) from None
    looked = ", ".join(str(t) for t in tried)
    raise ResourceError(f"{what} not found; looked in: {looked}", source=os.fspath(path))
