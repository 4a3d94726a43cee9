"""Opening paths as the studio does, without Qt: scene files, meshes, presets, images.

The studio's File ▸ Open, drag and drop and Open Recent take any path; what it is decides
what happens (see :func:`open_path`). Everything here may take seconds (a mesh is parsed,
a scene compiled to surface missing files), so the studio calls it off the GUI thread and
only swaps the document in on the GUI thread.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from . import files
from .errors import CrystalStudioError
from .framing import is_mesh_path, mesh_scene
from .scene import Scene

__all__ = [
    "IMAGE_SUFFIXES",
    "Opened",
    "check_openable",
    "document_name",
    "export_object_mesh",
    "is_image_path",
    "open_path",
    "texture_edit",
]

#: Image files: dropping or opening one makes it the selected object's colour texture.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tga", ".tif", ".tiff", ".bmp")


@dataclass(frozen=True)
class Opened:
    """What opening a path gave.

    Attributes
    ----------
    scene : Scene
        The scene to show (validated, and compiled once when ``check`` was asked).
    path : Path or None
        Where Save writes it: the scene file itself; None (untitled) for a mesh or preset,
        so that saving never overwrites the file that was open before.
    kind : {"scene", "mesh", "preset"}
    """

    scene: Scene
    path: Path | None
    kind: str

    @property
    def name(self) -> str:
        """The document's name for the window title."""
        return document_name(self.path, self.scene)


def document_name(path: Path | None, scene: Scene) -> str:
    """The name a document shows: its file's; else the preset's or mesh's it came from."""
    if path is not None:
        return Path(path).name
    source = scene.source
    return Path(source).name if source else "untitled"


def is_image_path(path: str | os.PathLike) -> bool:
    """True for the image suffixes a drop or Open applies as a colour texture."""
    return Path(path).suffix.lower() in IMAGE_SUFFIXES


def check_openable(path: str | os.PathLike) -> None:
    """Refuse at once (a ``stat``, no read) a path that is not a regular file.

    A named pipe, a device or a folder would block or mislead a reader; a preset name
    (no such file, no suffix) is let through for :func:`open_path` to look up.

    Raises
    ------
    CrystalStudioError
        Naming the path and what it is.
    """
    p = Path(path)
    if p.suffix or p.exists() or os.sep in str(path):
        files.check_regular(p, "scene, mesh or image", error=CrystalStudioError, source=p)


def open_path(path: str | os.PathLike, base: Scene | None = None, *,
              check: bool = True) -> Opened:
    """Read a scene file, a mesh or a preset name into a scene the studio can show.

    Parameters
    ----------
    path : str or path-like
        A scene JSON; a mesh (OBJ, PLY, STL, glTF, mesh JSON): it becomes the only object
        of ``base``, framed by a new camera and shown with its own materials (see
        :func:`crystal_studio.framing.mesh_scene`); or a bundled / user preset's name.
    base : Scene, optional
        The scene on screen (a mesh keeps its lights, environment and shading).
    check : bool
        Compile the scene once (meshes loaded, textures decoded, maps baked), so that a
        missing or broken file is reported now rather than by the first render.

    Returns
    -------
    Opened

    Raises
    ------
    CrystalStudioError
        The file cannot be read, is not a scene or mesh, or names a file that cannot be
        used; the message names the file and the place.
    """
    from .api import load_scene

    p = Path(path)
    if is_mesh_path(p):
        opened = Opened(mesh_scene(p, base=base), None, "mesh")
    elif p.suffix.lower() == ".json" or files.is_regular(p):
        opened = Opened(load_scene(p), p, "scene")
    else:
        opened = Opened(load_scene(str(p)), None, "preset")
    if check:
        from .compile import compile_scene  # Numba: only when something is opened

        compile_scene(opened.scene)
    return opened


def texture_edit(scene: Scene, index: int, image: str | os.PathLike) -> tuple[str, str]:
    """The edit that makes ``image`` object ``index``'s colour texture: (JSON path, value).

    The image is decoded first, so a broken file is refused before anything changes.

    Raises
    ------
    CrystalStudioError
        The image cannot be decoded, or the scene has no object ``index``.
    """
    from .images import load_image

    p = Path(image)
    load_image(p)
    if not 0 <= index < len(scene.objects):
        raise CrystalStudioError("the scene has no object to texture", source=p)
    return f"objects[{index}].material.texture", str(p.resolve())


def export_object_mesh(scene: Scene, index: int, target: str | os.PathLike,
                       mode: str | None = None) -> str:
    """Write object ``index``'s mesh as mesh JSON with its tangent frames, atomically.

    Parameters
    ----------
    scene : Scene
    index : int
        Which object.
    target : str or path-like
        The ``.json`` file to write (its folder must exist).
    mode : str, optional
        Tangent mode (``seed``, ``per_fragment``, ``mikktspace``...); None: the object's;
        ``"file"``: the frames stored in the mesh file.

    Returns
    -------
    str
        A one-line summary: the file, vertex and triangle counts and the tangent mode.

    Raises
    ------
    CrystalStudioError
        No such object, no stored frames for ``"file"``, a missing folder, a failed write.
    """
    from .mesh import load_mesh
    from .mesh.meshjson import save_mesh_json
    from .mesh.tangents import tangent_frames

    target = Path(target)
    if not 0 <= index < len(scene.objects):
        raise CrystalStudioError("the scene has no object to export", source=target)
    obj = scene.objects[index]
    mesh = load_mesh(obj.mesh.model_dump(mode="json"), scene.base_dir)
    if mode == "file" and not mesh.has_tangents:
        raise CrystalStudioError("the mesh has no stored tangent frames; choose a mode",
                                 source=target)
    use = obj.tangents if mode in (None, "file") else mode
    frames = tangent_frames(mesh, use, use_stored=mode in (None, "file"))
    if not target.parent.is_dir():
        raise CrystalStudioError("the folder does not exist", source=target.parent)
    try:
        save_mesh_json(target, mesh, frames)
    except OSError as exc:
        raise CrystalStudioError(f"cannot write: {exc.strerror or exc}", source=target) from None
    fm = frames.mesh
    return (f"exported {target} ({fm.vertex_count} vertices, {fm.triangle_count} triangles, "
            f"tangents {frames.mode})")
