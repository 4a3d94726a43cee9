"""The error types raised on bad input.

Every load (OBJ, JSON, image, URL) either succeeds or raises one subclass of
:class:`CrystalStudioError` whose message names the file, the line or JSON path,
and what was expected.
"""

from __future__ import annotations

import os


class CrystalStudioError(Exception):
    """Base class of every error Crystal Studio raises on bad input.

    Parameters
    ----------
    message : str
        What was wrong, ideally "expected X, found Y".
    source : str or os.PathLike, optional
        The file (or URL, or preset name) the problem is in.
    location : str or int, optional
        A line number (int) or a JSON path such as ``objects[0].transform``.
    """

    def __init__(self, message: str, *, source=None, location=None):
        self.message = message
        self.source = os.fspath(source) if source is not None else None
        self.location = location
        super().__init__(self._format())

    def _format(self) -> str:
        parts = []
        if self.source:
            parts.append(short_name(self.source))
        if self.location is not None and self.location != "":
            parts.append(
                f"line {self.location}" if isinstance(self.location, int) else str(self.location)
            )
        prefix = ": ".join(parts)
        text = f"{prefix}: {self.message}" if prefix else self.message
        # One line: the CLI prints it as is.
        return " ".join(text.split("\n"))


#: Longest file name or URL a message shows whole.
NAME_LIMIT = 200


def short_name(name: str) -> str:
    """``name``, or for one past :data:`NAME_LIMIT` characters its start and end with the
    length between, so that a message stays one readable line."""
    if len(name) <= NAME_LIMIT:
        return name
    return f"{name[:100]}…{name[-60:]} ({len(name)} characters)"


def os_reason(exc: BaseException) -> str:
    """The short reason of an OS error ("No such file or directory"), else its text."""
    return getattr(exc, "strerror", None) or str(exc)


class SceneError(CrystalStudioError):
    """A scene or preset JSON that does not validate."""


class MeshError(CrystalStudioError):
    """A mesh file (OBJ, MTL, mesh JSON) or primitive spec that cannot be read."""


class ImageError(CrystalStudioError):
    """An image file that cannot be decoded or is unsuitable."""


class ResourceError(CrystalStudioError):
    """A referenced file that cannot be found or fetched."""


class SceneWarning(UserWarning):
    """Something in a scene was ignored (for example an unknown key)."""
