"""Finding the texture files a mesh file names, as artists' tools write them.

An MTL or glTF file names a texture relative to itself, but files travel: a texture
folder is flattened, a Windows path (``C:\\tex\\wood.jpg``) is kept, a name is written
with backslashes. :func:`map_candidates` lists where to look, in order:

1. the path as written (with ``\\`` read as ``/``), relative to the material file's
   folder (``base_dir``), then to the mesh file's (``extra_dirs``);
2. its file name alone, in those folders.

An absolute path that exists is used as is. A map found nowhere is not an error: the
caller warns once (naming the file, line and what was tried) and renders without it.
"""

from __future__ import annotations

import ntpath
import os
from pathlib import Path, PurePosixPath

from ..files import is_regular
from .model import FileMap, FileMaterial


def map_candidates(fmap: FileMap, material: FileMaterial) -> list[Path]:
    """The files ``fmap`` may mean, most likely first (duplicates removed)."""
    written = fmap.path or ""
    slashed = written.replace("\\", "/")
    folders = [d for d in (material.base_dir, *material.extra_dirs) if d]
    out: list[Path] = []

    def add(p: Path) -> None:
        if p not in out:
            out.append(p)

    if os.path.isabs(slashed):
        add(Path(slashed))
    drive_less = slashed
    if ntpath.splitdrive(written)[0]:  # C:\tex\wood.jpg: no such folder here
        drive_less = ""
    for folder in folders:
        if drive_less and not os.path.isabs(drive_less):
            add(Path(folder) / PurePosixPath(drive_less))
    name = PurePosixPath(slashed).name
    for folder in folders:
        if name:
            add(Path(folder) / name)
    return out


def find_map(fmap: FileMap, material: FileMaterial) -> tuple[Path | None, list[Path]]:
    """The first candidate file that exists, and every candidate tried."""
    tried = map_candidates(fmap, material)
    for p in tried:
        if is_regular(p):
            return p, tried
    return None, tried
