"""A bounded JSON reader for every JSON input (scenes, presets, batch specs, mesh JSON).

:func:`load_json` is :func:`json.loads` with limits, so hostile JSON is one error of ours
(naming the file, the line and the column) instead of a traceback or an exhausted machine:

- **size**: a file above :data:`crystal_studio.files.MAX_JSON_BYTES` (64 MiB,
  ``CRYSTAL_STUDIO_MAX_JSON_BYTES``) is refused before it is read, and only regular files
  are opened (see :mod:`crystal_studio.files`);
- **nesting**: arrays and objects nested deeper than :data:`MAX_DEPTH` (64,
  ``CRYSTAL_STUDIO_MAX_JSON_DEPTH``) are refused; the stdlib parser recurses once a level
  and would raise ``RecursionError`` a few hundred levels down;
- **digits**: a number with more than :data:`MAX_DIGITS` digits in a row (300,
  ``CRYSTAL_STUDIO_MAX_JSON_DIGITS``) is refused (Python refuses integers above 4300
  digits with a ``ValueError``, and converts shorter giant ones slowly);
- **range**: a number beyond the range of a double (``1e400``) is refused, rather than
  read as infinity.

``NaN``, ``Infinity`` and ``-Infinity`` are read as the stdlib reads them: the scene model
and the mesh JSON reader reject non-finite values with the JSON path of the value.

The limits are checked by a pre-scan of the bytes in O(n) time without recursion: numpy
finds the quotes (minus escaped ones) and the brackets outside strings in 8 MiB chunks and
sums the bracket depth; ``bytes.translate`` and ``bytes.find`` find long digit runs. Then
the stdlib :mod:`json` parses, with a ``parse_float`` hook only when the text has a
positive exponent (so the usual document is parsed at full speed).

The limits are module attributes, read at every call (tests and embedders can change
them); their defaults come from the environment variables above.
"""

from __future__ import annotations

import json
import math
import os
import re
from typing import Any

import numpy as np

from . import files
from .errors import CrystalStudioError, os_reason
from .files import env_limit

__all__ = ["MAX_DEPTH", "MAX_DIGITS", "load_json"]

#: Deepest nesting of arrays and objects accepted (``CRYSTAL_STUDIO_MAX_JSON_DEPTH``).
MAX_DEPTH = env_limit("CRYSTAL_STUDIO_MAX_JSON_DEPTH", 64)
#: Most digits in a row a number may have (``CRYSTAL_STUDIO_MAX_JSON_DIGITS``).
MAX_DIGITS = env_limit("CRYSTAL_STUDIO_MAX_JSON_DIGITS", 300)

_DEPTH_ENV = "CRYSTAL_STUDIO_MAX_JSON_DEPTH"
_DIGITS_ENV = "CRYSTAL_STUDIO_MAX_JSON_DIGITS"
_BYTES_ENV = "CRYSTAL_STUDIO_MAX_JSON_BYTES"
_BOM = b"\xef\xbb\xbf"
_CHUNK = 8 << 20
#: Digits of the largest double's exponent: a number of at most this many digits and no
#: exponent is finite.
_FLOAT_DIGITS = 308

# One byte class per byte: digits "0", e/E "e", signs as they are, "." as it is, the
# delimiters (white space , : [ ] { }) " ", anything else (letters, quotes) "x".
_CLASS = bytearray(b"x" * 256)
for _b in b"0123456789":
    _CLASS[_b] = ord("0")
for _b in b" \t\r\n,:[]{}":
    _CLASS[_b] = ord(" ")
_CLASS[ord("e")] = _CLASS[ord("E")] = ord("e")
_CLASS[ord("+")], _CLASS[ord("-")], _CLASS[ord(".")] = ord("+"), ord("-"), ord(".")
_CLASS = bytes(_CLASS)
_DELTA = np.zeros(256, np.int8)
_DELTA[ord("[")] = _DELTA[ord("{")] = 1
_DELTA[ord("]")] = _DELTA[ord("}")] = -1
_NOT_DIGIT = re.compile(rb"[^0]")
_POSITIVE_EXPONENT = re.compile(rb"e\+?0")
_QUOTE, _BACKSLASH = ord('"'), ord("\\")


class _Problem(Exception):
    def __init__(self, offset: int, message: str):
        super().__init__(message)
        self.offset, self.message = offset, message


class _Overflow(Exception):
    def __init__(self, token: str):
        super().__init__(token)
        self.token = token


def load_json(
    data_or_path: str | bytes | os.PathLike,
    *,
    source=None,
    max_depth: int | None = None,
    max_digits: int | None = None,
    max_bytes: int | None = None,
    error: type[CrystalStudioError] = CrystalStudioError,
    what: str = "JSON",
    bytes_env: str | None = None,
) -> Any:
    """Parse JSON within limits; every problem is one ``error`` naming the line and column.

    Parameters
    ----------
    data_or_path : str, bytes or path-like
        A path-like (:class:`pathlib.Path`) is a file to read (regular files only);
        ``str`` is JSON text; ``bytes`` is UTF-8 JSON (a BOM is skipped).
    source : str or path-like, optional
        How messages name the input (default: the path, else none).
    max_depth, max_digits, max_bytes : int, optional
        The limits; by default :data:`MAX_DEPTH`, :data:`MAX_DIGITS` and
        :data:`crystal_studio.files.MAX_JSON_BYTES` (mesh JSON passes the mesh cap).
    error : type
        The :class:`~crystal_studio.errors.CrystalStudioError` subclass raised
        (``SceneError``, ``MeshError``, ``BatchError``).
    what : str
        What the file is, for messages ("scene", "batch spec").
    bytes_env : str, optional
        The environment variable that sets ``max_bytes``, named in the message when
        ``max_bytes`` is given (by default ``CRYSTAL_STUDIO_MAX_JSON_BYTES``).

    Returns
    -------
    object
        What :func:`json.loads` returns.

    Raises
    ------
    error
        Unreadable or non-regular file, too big, not UTF-8, invalid JSON, nested too
        deeply, a number with too many digits or beyond a double's range. The location is
        the line (``str(error)`` reads ``file: line 3: invalid JSON: ... (column 7)``).
    """
    depth_env = _DEPTH_ENV if max_depth is None else None
    digits_env = _DIGITS_ENV if max_digits is None else None
    if bytes_env is None and max_bytes is None:
        bytes_env = _BYTES_ENV
    max_depth = MAX_DEPTH if max_depth is None else max_depth
    max_digits = MAX_DIGITS if max_digits is None else max_digits
    max_bytes = files.MAX_JSON_BYTES if max_bytes is None else max_bytes

    if isinstance(data_or_path, os.PathLike):
        src = source if source is not None else data_or_path
        raw = files.read_input(data_or_path, what, max_bytes, env=bytes_env, error=error,
                               source=src)
        text = None
    elif isinstance(data_or_path, (bytes, bytearray, memoryview)):
        src, raw, text = source, bytes(data_or_path), None
    elif isinstance(data_or_path, str):
        src, raw, text = source, None, data_or_path
    else:
        raise error(f"expected JSON text or a file path, found {type(data_or_path).__name__}",
                    source=source)
    size = len(raw) if raw is not None else len(text)
    if size > max_bytes:
        hint = f" (set {bytes_env} to allow more)" if bytes_env else ""
        raise error(f"{what} is {files.size_text(size)}; {what} above "
                    f"{files.size_text(max_bytes)} is refused{hint}", source=src)
    if raw is not None:
        if raw.startswith(_BOM):
            raw = raw[len(_BOM):]
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise error(f"cannot open: not UTF-8 text (byte {exc.start})", source=src) from None
    else:
        if text.startswith("\ufeff"):
            text = text[1:]
        raw = text.encode("utf-8", "surrogatepass")
    try:
        positive_exponent = _scan(raw, max_depth, max_digits, depth_env, digits_env)
    except _Problem as p:
        line, col = _line_col(raw, p.offset)
        raise error(p.message.format(column=col), source=src, location=line) from None
    except MemoryError:
        raise error("not enough memory to read the JSON", source=src) from None
    hook = _finite_float if positive_exponent or max_digits > _FLOAT_DIGITS else None
    try:
        return json.loads(text, parse_float=hook)
    except json.JSONDecodeError as exc:
        raise error(f"invalid JSON: {exc.msg} (column {exc.colno})", source=src,
                    location=exc.lineno) from None
    except _Overflow as exc:
        offset = _find_number(raw, exc.token)
        line, col = _line_col(raw, offset) if offset is not None else (None, None)
        where = f" (column {col})" if col is not None else ""
        raise error(f"invalid JSON: the number {_short(exc.token)} is beyond the range of a "
                    f"double (about ±1.8e308){where}", source=src, location=line) from None
    except RecursionError:  # not reached past the pre-scan: a last guard
        raise error("invalid JSON: nested too deeply", source=src) from None
    except MemoryError:
        raise error("not enough memory to read the JSON", source=src) from None
    except (ValueError, OverflowError) as exc:  # the int digit limit, as a last guard
        raise error(f"invalid JSON: {os_reason(exc)}", source=src) from None


def _finite_float(token: str) -> float:
    value = float(token)
    if math.isinf(value):
        raise _Overflow(token)
    return value


def _short(token: str) -> str:
    return token if len(token) <= 24 else f"{token[:12]}…{token[-8:]}"


def _line_col(raw: bytes, offset: int) -> tuple[int, int]:
    """1-based line and column (in characters, as :mod:`json` counts) of a byte offset."""
    line = raw.count(b"\n", 0, offset) + 1
    start = raw.rfind(b"\n", 0, offset) + 1
    return line, len(raw[start:offset].decode("utf-8", "replace")) + 1


def _real_quotes(b: np.ndarray, carry: int) -> np.ndarray:
    """Positions of the quotes in ``b`` not escaped by an odd run of backslashes.

    ``carry`` is the length of the backslash run that ended the previous chunk.
    """
    q = np.flatnonzero(b == _QUOTE)
    if not len(q):
        return q
    bs = np.flatnonzero(b == _BACKSLASH)
    if not len(bs) and not carry:
        return q
    if len(bs):  # the runs of backslashes, and the one that ends just before each quote
        breaks = np.flatnonzero(np.diff(bs) != 1)
        starts, ends = bs[np.r_[0, breaks + 1]], bs[np.r_[breaks, len(bs) - 1]]
        k = np.minimum(np.searchsorted(ends, q - 1), len(ends) - 1)
        hit = ends[k] == q - 1
        run = np.where(hit, ends[k] - starts[k] + 1, 0)
        from_start = hit & (starts[k] == 0)
    else:
        run, from_start = np.zeros(len(q), np.int64), np.zeros(len(q), bool)
    if carry:  # a run at the start of the chunk continues the previous chunk's
        run = run + np.where(from_start | (q == 0), carry, 0)
    return q[run % 2 == 0]


def _trailing(b: np.ndarray, value: int) -> int:
    """How many bytes equal to ``value`` end ``b``."""
    other = np.flatnonzero(b != value)
    return len(b) if not len(other) else len(b) - 1 - int(other[-1])


def _scan(raw: bytes, max_depth: int, max_digits: int, depth_env, digits_env) -> bool:
    """Check the nesting depth and digit runs; True when a number has a positive exponent.

    Raises _Problem (offset, message with a ``{column}`` field) at the first problem.
    """
    depth_hint = f"; set {depth_env} to allow more" if depth_env else ""
    digits_hint = f"; set {digits_env} to allow more" if digits_env else ""
    buf = np.frombuffer(raw, np.uint8)
    n = len(raw)
    needle = b"0" * (max_digits + 1)
    depth, in_string, bs_carry = 0, 0, 0
    run_carry, run_start, run_in_string = 0, 0, False  # a digit run crossing a chunk end
    positive_exponent = False
    start = 0
    while start < n:
        end = min(n, start + _CHUNK)
        t = raw[start:end].translate(_CLASS)
        if end < n:  # end the chunk after a delimiter: no number spans two chunks
            cut = t.rfind(b" ", max(0, len(t) - 4096))
            if cut >= 0:
                end = start + cut + 1
                t = t[: cut + 1]
        b = buf[start:end]
        problems: list[_Problem] = []
        real = _real_quotes(b, bs_carry)
        s0 = in_string

        def inside(p: int, real=real, s0=s0) -> bool:
            return bool((s0 + int(np.searchsorted(real, p))) % 2)

        # Brackets outside strings: their running sum is the depth.
        br = np.flatnonzero((b | 0x26) == 0x7F)  # [ ] { } (and Y _ y DEL, whose delta is 0)
        if len(br) and (len(real) or s0):
            br = br[(s0 + np.searchsorted(real, br)) % 2 == 0]
        if len(br):
            d = np.cumsum(_DELTA[b[br]], dtype=np.int64) + depth
            over = np.flatnonzero(d > max_depth)
            if len(over):
                problems.append(_Problem(
                    start + int(br[over[0]]), f"invalid JSON: nested more than {max_depth} "
                    f"levels deep (column {{column}}){depth_hint}"))
            depth = int(d[-1])
        # Digit runs longer than max_digits, outside strings.
        lead = len(t) - len(t.lstrip(b"0"))
        if run_carry and lead and run_carry + lead > max_digits and not run_in_string:
            raise _Problem(run_start, f"invalid JSON: a number of more than {max_digits} "
                           f"digits (column {{column}}){digits_hint}")
        pos = t.find(needle)
        while pos >= 0:
            if not inside(pos):
                problems.append(_Problem(start + pos, f"invalid JSON: a number of more than "
                                         f"{max_digits} digits (column {{column}}){digits_hint}"))
                break
            m = _NOT_DIGIT.search(t, pos)
            pos = t.find(needle, m.start()) if m else -1
        if problems:
            raise min(problems, key=lambda p: p.offset)
        if not positive_exponent and _POSITIVE_EXPONENT.search(t):
            positive_exponent = True
        # Carry the state into the next chunk.
        tail = len(t) - len(t.rstrip(b"0"))
        if tail == len(t):
            if not run_carry:
                run_start, run_in_string = start, inside(0)
            run_carry += tail
        elif tail:
            run_carry, run_start = tail, end - tail
            run_in_string = inside(len(t) - tail)
        else:
            run_carry = 0
        trailing_bs = _trailing(b, _BACKSLASH)
        bs_carry = bs_carry + trailing_bs if trailing_bs == len(b) else trailing_bs
        in_string = (s0 + len(real)) % 2
        start = end
    return positive_exponent


def _in_string(raw: bytes, offset: int) -> bool:
    """Whether byte ``offset`` lies inside a JSON string (an error path: scans the prefix)."""
    b = np.frombuffer(raw, np.uint8)[:offset]
    return bool(len(_real_quotes(b, 0)) % 2)


def _find_number(raw: bytes, token: str) -> int | None:
    """The offset of the number ``token`` in ``raw`` (outside strings), if found."""
    for m in re.finditer(re.escape(token.encode("ascii", "replace")), raw):
        before = raw[m.start() - 1: m.start()]
        after = raw[m.end(): m.end() + 1]
        if before in b"0123456789.eE+-" and before or after and after in b"0123456789.eE+-":
            continue
        if not _in_string(raw, m.start()):
            return m.start()
    return None
