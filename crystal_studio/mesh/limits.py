"""How big a mesh file the readers accept, so a huge file is refused, not a machine brought down.

Measured on the OBJ and mesh JSON readers (1 M triangles, 0.5 M vertices): the peak
memory while reading is about 650 bytes per triangle, about 20 times the size of the
text file. Binary STL and PLY take about a fifth of that. So:

- files larger than :data:`MAX_FILE_BYTES` (default 512 MiB) are refused before they are
  read (``CRYSTAL_STUDIO_MAX_MESH_BYTES``), and so is anything but a regular file (a
  folder, a named pipe, a device, also through a symbolic link: see
  :mod:`crystal_studio.files`);
- meshes with more than :data:`MAX_TRIANGLES` triangles (default 4 M, ≈ 2.6 GB peak while
  reading; ``CRYSTAL_STUDIO_MAX_TRIANGLES``) are refused, as early as the format allows:
  from the header (binary STL, PLY), from a count of face lines before parsing (OBJ), or
  after the JSON is decoded and before any array is built (mesh JSON).

Both limits are read at every call (module attributes, so tests and embedders can
change them).
"""

from __future__ import annotations

import os

from .. import files
from ..errors import MeshError
from ..files import env_limit

MAX_FILE_BYTES = env_limit("CRYSTAL_STUDIO_MAX_MESH_BYTES", 512 * 1024 * 1024)
MAX_TRIANGLES = env_limit("CRYSTAL_STUDIO_MAX_TRIANGLES", 4_000_000)


def check_file_size(path: str | os.PathLike, src=None, verb: str = "open") -> int:
    """The size of ``path`` in bytes; a MeshError when it cannot be opened, is not a
    regular file (a folder, a FIFO, a device; links are followed) or is too big."""
    st = files.check_regular(path, "mesh", error=MeshError, source=src or path, verb=verb)
    if st.st_size > MAX_FILE_BYTES:
        raise MeshError(
            f"file is {st.st_size / 2**20:.0f} MiB; mesh files above "
            f"{MAX_FILE_BYTES / 2**20:.0f} MiB are refused (set CRYSTAL_STUDIO_MAX_MESH_BYTES "
            "to allow more)", source=src or path)
    return st.st_size


def read_limited(path: str | os.PathLike, src=None, verb: str = "open") -> bytes:
    """The bytes of ``path`` after :func:`check_file_size`; never more than the cap."""
    check_file_size(path, src, verb)
    return files.read_input(path, "mesh", MAX_FILE_BYTES, env="CRYSTAL_STUDIO_MAX_MESH_BYTES",
                            error=MeshError, source=src or path, verb=verb)


def check_triangles(count: int, src=None, *, at_least: bool = False) -> None:
    """A MeshError when ``count`` (or, with ``at_least``, a lower bound) is over the limit."""
    if count > MAX_TRIANGLES:
        n = f"at least {count}" if at_least else f"{count}"
        raise MeshError(
            f"{n} triangles; at most {MAX_TRIANGLES} are read (reading takes about 650 bytes "
            "of memory a triangle; set CRYSTAL_STUDIO_MAX_TRIANGLES to allow more)", source=src)


#: Polygons with more corners than this are refused by the readers
#: (``CRYSTAL_STUDIO_MAX_POLYGON_CORNERS``): triangulation is fast for any polygon up to it
#: (at 65 536 corners, a spiky star takes about 4 s; see crystal_studio.mesh.triangulate).
MAX_POLYGON_CORNERS = int(os.environ.get("CRYSTAL_STUDIO_MAX_POLYGON_CORNERS", 65_536))


def check_polygon_corners(corners: int, src=None, location=None) -> None:
    """A MeshError naming ``location`` (a line number) when a polygon has too many corners."""
    if corners > MAX_POLYGON_CORNERS:
        raise MeshError(
            f"a face with {corners} corners; faces with at most {MAX_POLYGON_CORNERS} corners "
            "are read (set CRYSTAL_STUDIO_MAX_POLYGON_CORNERS to allow more)",
            source=src, location=location)
