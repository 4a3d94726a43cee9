"""Text of mesh and material files as real exporters write it.

Files are UTF-8 almost always, sometimes with a byte-order mark (Windows tools), and
sometimes Latin-1 (a comment or a material name written on an old Windows or macOS
machine). Both are read without complaint; binary data is refused, naming its line.
"""

from __future__ import annotations

import os

from ..errors import MeshError
from . import limits

BOM = b"\xef\xbb\xbf"


def as_utf8(data: bytes, src: str, kind: str) -> bytes:
    """``data`` as UTF-8 without a byte-order mark: Latin-1 when it is not UTF-8.

    Raises
    ------
    MeshError
        On a NUL byte (binary data), naming its line.
    """
    if data.startswith(BOM):
        data = data[len(BOM):]
    nul = data.find(b"\x00")
    if nul >= 0:
        raise MeshError(f"binary data (NUL byte); expected a text {kind} file", source=src,
                        location=data.count(b"\n", 0, nul) + 1)
    if not data.isascii():
        try:
            data.decode("utf-8")
        except UnicodeDecodeError:
            # Every byte is a Latin-1 character: nothing is lost, line breaks stay.
            data = data.decode("latin-1").encode("utf-8")
    return data


def decode_text(path: str | os.PathLike, src: str, kind: str) -> str:
    """The text of a (size-checked) file, decoded as :func:`as_utf8` says."""
    return as_utf8(limits.read_limited(path, src), src, kind).decode("utf-8")
