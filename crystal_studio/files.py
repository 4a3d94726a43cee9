"""Open input files safely: only regular files, and only up to a size.

Every reader of user files (scenes, batch specs, mesh files, images, PFM environments)
goes through :func:`check_regular` or :func:`open_input` before it reads a byte:

- only a regular file is opened. ``os.stat`` follows symbolic links, so a link to
  ``/dev/zero`` is refused like ``/dev/zero`` itself; a named pipe (FIFO), a device, a
  socket or a folder is refused with one line instead of blocking forever or reading
  without end. The file is then opened with ``O_NONBLOCK`` and checked again on the open
  descriptor, so a path swapped for a FIFO between the two checks cannot block either;
- a file larger than the reader's cap is refused before it is read, and a read never
  takes more than the cap (a file that grows meanwhile is refused too).

The caps (module attributes, read at every call so tests and embedders can change them;
their defaults come from environment variables):

- :data:`MAX_JSON_BYTES` (64 MiB, ``CRYSTAL_STUDIO_MAX_JSON_BYTES``): scene, preset and
  batch-spec JSON; mesh JSON uses the mesh cap (:mod:`crystal_studio.mesh.limits`);
- :data:`MAX_IMAGE_BYTES` (1 GiB, ``CRYSTAL_STUDIO_MAX_IMAGE_BYTES``): image files
  (textures, backgrounds, toon textures, environments, PFM).
"""

from __future__ import annotations

import os
import stat
import warnings
from typing import BinaryIO

from .errors import CrystalStudioError, os_reason

__all__ = [
    "MAX_IMAGE_BYTES",
    "MAX_JSON_BYTES",
    "check_regular",
    "env_limit",
    "file_kind",
    "is_regular",
    "open_input",
    "read_input",
    "size_text",
]


def env_limit(name: str, default: int) -> int:
    """The positive whole number in the environment variable ``name``, else ``default``.

    A value that is not a positive whole number (``_`` separators are fine) warns once
    and the default is used: a typo in a variable must not stop every command.
    """
    text = os.environ.get(name)
    if text is None or not text.strip():
        return default
    try:
        value = int(text.strip().replace("_", ""))
    except ValueError:
        value = 0
    if value < 1:
        # Named after the environment, not a source line: one line, as the CLI prints it.
        warnings.warn_explicit(f"{name}={text!r}: expected a positive whole number; using "
                               f"the default {default}", RuntimeWarning, "environment", 0)
        return default
    return value


MAX_JSON_BYTES = env_limit("CRYSTAL_STUDIO_MAX_JSON_BYTES", 64 * 1024 * 1024)
MAX_IMAGE_BYTES = env_limit("CRYSTAL_STUDIO_MAX_IMAGE_BYTES", 1024 * 1024 * 1024)

_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a named pipe (FIFO)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def is_regular(path: str | os.PathLike) -> bool:
    """True when ``path`` is a regular file (links followed); False for anything else,
    including a name the system refuses (too long, a NUL byte, a link loop)."""
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except (OSError, ValueError):
        return False


def file_kind(mode: int) -> str:
    """What a non-regular ``st_mode`` is, in words ("a named pipe (FIFO)" ...)."""
    for test, name in _KINDS:
        if test(mode):
            return name
    return "not a regular file"


def size_text(n: int) -> str:
    """``n`` bytes in words: "3 MiB", "12 KiB", "100 bytes"."""
    if n >= 2**20:
        return f"{n / 2**20:.0f} MiB"
    if n >= 2**10:
        return f"{n / 2**10:.0f} KiB"
    return f"{n} bytes"


def _open_error(exc: BaseException) -> str:
    if isinstance(exc, FileNotFoundError):
        return "no such file"
    if isinstance(exc, IsADirectoryError):
        return "it is a folder, not a file"
    return os_reason(exc)


def _not_regular(path, mode: int) -> str:
    kind = file_kind(mode)
    if kind == "a folder":
        return "it is a folder, not a file"
    target = ""
    try:
        real = os.path.realpath(path)
        if real != os.path.abspath(path):
            target = f" ({real})"
    except (OSError, ValueError):
        pass
    return f"it is {kind}{target}, not a regular file"


def check_regular(
    path: str | os.PathLike,
    what: str = "input",
    *,
    error: type[CrystalStudioError] = CrystalStudioError,
    source=None,
    verb: str = "open",
) -> os.stat_result:
    """``os.stat(path)`` (links followed) when it is a regular file; else one ``error``.

    Parameters
    ----------
    path : path-like
    what : str
        What the file should be ("scene", "mesh", "image"), for the message.
    error : type
        The :class:`~crystal_studio.errors.CrystalStudioError` subclass to raise.
    source : str, optional
        How to name the file in the message (default: ``path``).
    verb : str
        "open" or "read", as in "cannot open: no such file".

    Raises
    ------
    error
        Missing or unreadable, or a folder, FIFO, device or socket: "cannot open: it is
        a named pipe (FIFO), not a regular file; expected a scene file".
    """
    src = source if source is not None else path
    try:
        st = os.stat(path)
    except (OSError, ValueError) as exc:
        raise error(f"cannot {verb}: {_open_error(exc)}", source=src) from None
    if not stat.S_ISREG(st.st_mode):
        raise error(f"cannot {verb}: {_not_regular(path, st.st_mode)}; expected {_a(what)} "
                    "file", source=src)
    return st


def _a(what: str) -> str:
    return f"an {what}" if what[:1].lower() in "aeiou" else f"a {what}"


def _too_big(size: int, what: str, max_bytes: int, env: str | None, error, src):
    hint = f" (set {env} to allow more)" if env else ""
    return error(f"file is {size_text(size)}; {what} files above {size_text(max_bytes)} are "
                 f"refused{hint}", source=src)


def open_input(
    path: str | os.PathLike,
    what: str,
    max_bytes: int,
    *,
    env: str | None = None,
    error: type[CrystalStudioError] = CrystalStudioError,
    source=None,
    verb: str = "open",
) -> BinaryIO:
    """Open a regular file of at most ``max_bytes`` for binary reading.

    Parameters
    ----------
    path : path-like
    what : str
        What the file should be, for messages ("scene", "mesh", "image").
    max_bytes : int
        The cap; a larger file is refused before it is opened.
    env : str, optional
        The environment variable that sets the cap, named in the message.
    error, source, verb
        As for :func:`check_regular`.

    Returns
    -------
    file object
        Opened ``rb``; the caller closes it (``with open_input(...) as fh``).

    Raises
    ------
    error
        See :func:`check_regular`; or the file is larger than ``max_bytes``.
    """
    src = source if source is not None else path
    st = check_regular(path, what, error=error, source=src, verb=verb)
    if st.st_size > max_bytes:
        raise _too_big(st.st_size, what, max_bytes, env, error, src)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    flags |= getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except (OSError, ValueError) as exc:
        raise error(f"cannot {verb}: {_open_error(exc)}", source=src) from None
    try:
        st = os.fstat(fd)  # what was opened, not what the path named a moment ago
        if not stat.S_ISREG(st.st_mode):
            raise error(f"cannot {verb}: {_not_regular(path, st.st_mode)}; expected "
                        f"{_a(what)} file", source=src)
        if st.st_size > max_bytes:
            raise _too_big(st.st_size, what, max_bytes, env, error, src)
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_input(
    path: str | os.PathLike,
    what: str,
    max_bytes: int,
    *,
    env: str | None = None,
    error: type[CrystalStudioError] = CrystalStudioError,
    source=None,
    verb: str = "open",
) -> bytes:
    """The bytes of a regular file of at most ``max_bytes`` (see :func:`open_input`).

    At most ``max_bytes`` are read even if the file grows while it is read (then it is
    refused); running out of memory is one ``error`` too.
    """
    src = source if source is not None else path
    with open_input(path, what, max_bytes, env=env, error=error, source=src, verb=verb) as fh:
        try:
            # Read what fstat says (one allocation of the file's size, not of the cap), then
            # on to the end in small pieces, so a file that grew is refused past the cap.
            parts = [fh.read(min(os.fstat(fh.fileno()).st_size, max_bytes))]
            total = len(parts[0])
            while total <= max_bytes:
                chunk = fh.read(min(1 << 20, max_bytes + 1 - total))
                if not chunk:
                    break
                parts.append(chunk)
                total += len(chunk)
            data = parts[0] if len(parts) == 1 else b"".join(parts)
        except (OSError, ValueError) as exc:
            raise error(f"cannot {verb}: {_open_error(exc)}", source=src) from None
        except MemoryError:
            raise error("not enough memory to read the file", source=src) from None
    if len(data) > max_bytes:
        raise _too_big(len(data), what, max_bytes, env, error, src)
    return data

