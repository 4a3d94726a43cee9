"""Wavefront OBJ reader.

Two parsers produce the same intermediate data (:class:`_ObjData`):

* a fast, vectorised one: lines are classified by their first bytes in NumPy, the
  ``v`` / ``vt`` / ``vn`` blocks go to ``np.loadtxt`` in one call each, and face
  lines that share a layout (corner count and ``v/vt/vn`` form) are parsed as one
  rectangular integer block;
* a slow per-line one, used when the fast one meets anything unusual. It is exact
  about errors: it raises on the first bad line, naming it.

The intermediate data is then triangulated (fan for convex polygons, ear clipping
for concave ones), welded by (v, vt, vn) triple and given normals: the file's, or
computed (smoothing groups ``s N`` / ``s off`` honoured, creased at an angle when the
file has no groups, see :func:`crystal_studio.mesh.normals.creased_normals`).

Real files: a UTF-8 byte-order mark is skipped and text that is not UTF-8 is read as
Latin-1; faces that name undefined normals or texture coordinates keep their geometry
(with a warning); lines and points are skipped (with a warning).
"""

from __future__ import annotations

import io
import math
import os
import re
import warnings
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MeshError, SceneWarning
from ..files import is_regular
from . import limits
from .model import FileMaterial, Mesh
from .mtl import read_mtl
from .normals import creased_normals, vertex_normals
from .text import as_utf8
from .triangulate import triangulate

# Statements that carry nothing a triangle mesh needs (free-form geometry, groups, ...).
_IGNORED = frozenset(
    "o g vp mg cstype deg bmat step curv curv2 surf parm trim hole scrv sp end con "
    "bevel c_interp d_interp lod usemap maplib shadow_obj trace_obj ctech stech call csh".split()
)

_K_SKIP, _K_V, _K_VT, _K_VN, _K_F, _K_SPECIAL = range(6)
_FLOAT32_MAX = float(np.finfo(np.float32).max)
_WS = np.zeros(256, dtype=bool)
_WS[[9, 10, 32]] = True
_FACE_TO_SPACES = bytes.maketrans(b"/f", b"  ")
#: Crease angle of computed normals when a file has neither normals nor smoothing
#: groups: edges sharper than this stay sharp (a CAD model's 90° edges), a low-poly
#: sphere's 30° steps stay smooth.
AUTO_SMOOTH_DEG = 60.0


class _Fallback(Exception):
    """The fast parser met something it does not handle; re-read line by line."""


@dataclass
class _FaceGroup:
    """Faces with the same corner count ``c``."""

    face_ids: np.ndarray  # (n,) int64: index of each face in file order
    corners: np.ndarray  # (n, c, 3) int64: zero-based v, vt, vn; -1 = absent


@dataclass
class _ObjData:
    """What an OBJ file says, before triangulation and welding."""

    positions: np.ndarray  # (Nv, 3) float64
    texcoords: np.ndarray  # (Nt, 2) float64
    normals: np.ndarray  # (Nn, 3) float64
    groups: list[_FaceGroup]
    face_count: int
    face_material: np.ndarray  # (F,) int32 index into material_names, -1 = none
    face_smooth: np.ndarray | None = None  # (F,) int64 smoothing group, 0 = off
    material_names: list[str] = field(default_factory=list)
    mtllibs: list[list[str]] = field(default_factory=list)
    unknown: dict[str, int] = field(default_factory=dict)  # keyword -> first line
    skipped: dict[str, list[int]] = field(default_factory=dict)  # "l"/"p" -> [count, line]
    dropped: dict[str, list[int]] = field(default_factory=dict)  # "normal"/... -> [n, line]
    has_groups: bool = False


class _Statements:
    """State shared by both parsers for the statements that are not geometry."""

    def __init__(self, src: str):
        self.src = src
        self.material_names: list[str] = []
        self._material_index: dict[str, int] = {}
        self.current_material = -1
        self.current_smooth = 0
        self.has_groups = False
        self.mtllibs: list[list[str]] = []
        self.unknown: dict[str, int] = {}
        self.skipped: dict[str, list[int]] = {}
        self.dropped: dict[str, list[int]] = {}

    def drop(self, what: str, lineno: int) -> None:
        """Note a face corner whose ``what`` index names nothing (it is dropped)."""
        entry = self.dropped.setdefault(what, [0, lineno])
        entry[0] += 1

    def data(self, **arrays) -> _ObjData:
        """The intermediate data: the geometry given plus these statements' state."""
        return _ObjData(**arrays, material_names=self.material_names, mtllibs=self.mtllibs,
                        unknown=self.unknown, skipped=self.skipped, dropped=self.dropped,
                        has_groups=self.has_groups)

    def other(self, tokens: list[str], lineno: int) -> None:
        """Handle a statement that is not v / vt / vn / f."""
        kw = tokens[0]
        if kw == "usemtl":
            if len(tokens) < 2:
                raise MeshError("usemtl: expected a material name", source=self.src,
                                location=lineno)
            name = " ".join(tokens[1:])
            if name not in self._material_index:
                self._material_index[name] = len(self.material_names)
                self.material_names.append(name)
            self.current_material = self._material_index[name]
        elif kw == "mtllib":
            if len(tokens) < 2:
                raise MeshError("mtllib: expected a file name", source=self.src, location=lineno)
            self.mtllibs.append(tokens[1:])
        elif kw == "s":
            # `s off`, `s 0`: flat; `s N`: smoothing group N (a name: one group per name).
            arg = tokens[1].lower() if len(tokens) > 1 else "off"
            self.has_groups = True
            if arg in ("off", "0"):
                self.current_smooth = 0
            else:
                try:
                    self.current_smooth = int(arg)
                except ValueError:
                    self.current_smooth = 1 + (zlib.crc32(arg.encode()) & 0x3FFFFFFF)
        elif kw in ("l", "p"):
            entry = self.skipped.setdefault(kw, [0, lineno])
            entry[0] += 1
        elif kw in _IGNORED:
            pass
        elif kw.isascii() and kw.replace("_", "").isalpha():
            self.unknown.setdefault(kw, lineno)
        else:
            shown = kw if len(kw) <= 20 else kw[:20] + "..."
            raise MeshError(
                f"expected a statement keyword such as v, vt, vn or f, found '{shown}'",
                source=self.src,
                location=lineno,
            )


# --------------------------------------------------------------------------- slow path


def _coords(tokens: list[str], need: int, take: int, src: str, lineno: int) -> list[float]:
    """The first ``take`` numbers after the keyword (at least ``need``), all finite."""
    values = tokens[1 : 1 + take]
    if len(tokens) - 1 < need:
        raise MeshError(
            f"'{tokens[0]}' needs {need} numbers, found {len(tokens) - 1}",
            source=src,
            location=lineno,
        )
    out = []
    for tok in values:
        try:
            x = float(tok)
        except ValueError:
            raise MeshError(f"'{tokens[0]}': expected a number, found '{tok}'", source=src,
                            location=lineno) from None
        if not math.isfinite(x):
            raise MeshError(f"'{tokens[0]}': non-finite coordinate '{tok}'; expected a finite "
                            "number", source=src, location=lineno)
        if abs(x) > _FLOAT32_MAX:
            raise MeshError(f"'{tokens[0]}': coordinate '{tok}' is beyond float32 range; "
                            "expected a number below about 3.4e38", source=src, location=lineno)
        out.append(x)
    return out


def _index(tok: str, count: int, what: str, corner: str, src: str, lineno: int) -> int:
    """A 1-based (or negative, relative) OBJ index to a zero-based one."""
    try:
        i = int(tok)
    except ValueError:
        raise MeshError(f"bad face corner '{corner}': expected integer indices", source=src,
                        location=lineno) from None
    if 0 < i <= count:
        return i - 1
    if -count <= i < 0:
        return count + i
    expected = f"1..{count} or -{count}..-1" if count else f"no {what} defined yet"
    raise MeshError(f"{what} index {i} out of range; expected {expected}", source=src,
                    location=lineno)


def _optional(tok: str, count: int, what: str, corner: str, src: str, lineno: int,
              st: _Statements | None) -> int:
    """A vt / vn index: -1 when absent, or (with ``st``) when it names nothing."""
    if not tok:
        return -1
    if st is None:
        return _index(tok, count, what, corner, src, lineno)
    try:
        i = int(tok)
    except ValueError:
        raise MeshError(f"bad face corner '{corner}': expected integer indices", source=src,
                        location=lineno) from None
    if 0 < i <= count or -count <= i < 0:
        return i - 1 if i > 0 else count + i
    st.drop(what, lineno)
    return -1


def _face(tokens: list[str], nv: int, nt: int, nn: int, src: str, lineno: int,
          st: _Statements | None = None) -> list:
    """Corners (v, vt, vn) of one ``f`` statement, zero-based, -1 where absent.

    With ``st``, a texture coordinate or normal index that names nothing is dropped
    (-1) and noted there; without, it is an error.
    """
    if len(tokens) < 4:
        raise MeshError(f"a face needs at least 3 corners, found {len(tokens) - 1}",
                        source=src, location=lineno)
    corners = []
    for tok in tokens[1:]:
        parts = tok.split("/")
        if len(parts) > 3 or parts[0] == "" or (len(parts) > 1 and parts[-1] == ""):
            raise MeshError(f"bad face corner '{tok}': expected v, v/vt, v//vn or v/vt/vn",
                            source=src, location=lineno)
        v = _index(parts[0], nv, "vertex", tok, src, lineno)
        t = _optional(parts[1] if len(parts) > 1 else "", nt, "texture coordinate", tok, src,
                      lineno, st)
        n = _optional(parts[2] if len(parts) > 2 else "", nn, "normal", tok, src, lineno, st)
        corners.append((v, t, n))
    return corners


def _groups_from_lists(faces: list[list], face_ids: list[int]) -> list[_FaceGroup]:
    """Group Python face lists by corner count."""
    by_size: dict[int, tuple[list, list]] = {}
    for fid, corners in zip(face_ids, faces, strict=True):
        ids, cs = by_size.setdefault(len(corners), ([], []))
        ids.append(fid)
        cs.append(corners)
    return [
        _FaceGroup(np.asarray(ids, dtype=np.int64),
                   np.asarray(cs, dtype=np.int64).reshape(len(ids), size, 3))
        for size, (ids, cs) in sorted(by_size.items())
    ]


def _parse_slow(text: str, src: str) -> _ObjData:
    """Parse line by line; raise MeshError on the first bad line."""
    st = _Statements(src)
    pos: list[list[float]] = []
    tex: list[list[float]] = []
    nrm: list[list[float]] = []
    faces: list[list] = []
    face_mat: list[int] = []
    face_smooth: list[int] = []
    lines = text.split("\n")
    i = 0
    while i < len(lines):
        lineno, line = i + 1, lines[i]
        i += 1
        # A trailing backslash continues the statement on the next line.
        while line.rstrip().endswith("\\") and i < len(lines):
            line = line.rstrip()[:-1] + " " + lines[i]
            i += 1
        tokens = line.split("#", 1)[0].split()
        if not tokens:
            continue
        kw = tokens[0]
        if kw == "v":
            pos.append(_coords(tokens, 3, 3, src, lineno))
        elif kw == "vt":
            uv = _coords(tokens, 1, 2, src, lineno)
            tex.append(uv if len(uv) == 2 else [uv[0], 0.0])
        elif kw == "vn":
            nrm.append(_coords(tokens, 3, 3, src, lineno))
        elif kw == "f":
            faces.append(_face(tokens, len(pos), len(tex), len(nrm), src, lineno, st))
            face_mat.append(st.current_material)
            face_smooth.append(st.current_smooth)
        else:
            st.other(tokens, lineno)
    return st.data(
        positions=np.asarray(pos, dtype=np.float64).reshape(-1, 3),
        texcoords=np.asarray(tex, dtype=np.float64).reshape(-1, 2),
        normals=np.asarray(nrm, dtype=np.float64).reshape(-1, 3),
        groups=_groups_from_lists(faces, list(range(len(faces)))),
        face_count=len(faces),
        face_material=np.asarray(face_mat, dtype=np.int32),
        face_smooth=np.asarray(face_smooth, dtype=np.int64),
    )


# --------------------------------------------------------------------------- fast path


def _prefix_table() -> np.ndarray:
    """Line kind by its first two bytes (c0 << 8 | c1); 6+ = "look at the third byte"."""
    table = np.full(1 << 16, _K_SPECIAL, dtype=np.int8)
    ws = (9, 10, 32)
    table[ord("#") << 8 : (ord("#") + 1) << 8] = _K_SKIP
    table[10 << 8 : 11 << 8] = _K_SKIP  # empty line
    for w in ws:
        table[ord("v") << 8 | w] = _K_V
        table[ord("f") << 8 | w] = _K_F
        for c in "og":
            table[ord(c) << 8 | w] = _K_SKIP
    table[ord("v") << 8 | ord("t")] = 6 + _K_VT
    table[ord("v") << 8 | ord("n")] = 6 + _K_VN
    table[ord("v") << 8 | ord("p")] = 6 + _K_SKIP
    return table


_PREFIX = _prefix_table()


def _classify(buf: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """The kind of every line, from its first (two or three) bytes."""
    last = len(buf) - 1
    code = buf[starts].astype(np.uint16) << 8
    code |= buf[np.minimum(starts + 1, last)]
    kind = _PREFIX[code]
    # "vt", "vn", "vp" must be followed by white space to be those statements.
    maybe = np.flatnonzero(kind >= 6)
    ok = _WS[buf[np.minimum(starts[maybe] + 2, last)]]
    kind[maybe] = np.where(ok, kind[maybe] - 6, _K_SPECIAL)
    return kind


def _gather(data: bytes, starts: np.ndarray, ends: np.ndarray, rows: np.ndarray) -> bytes:
    """The text of lines ``rows`` (sorted line indices), newlines included."""
    if len(rows) == 0:
        return b""
    # Consecutive lines form runs; copy each run with one slice.
    brk = np.flatnonzero(np.diff(rows) != 1)
    first = rows[np.concatenate(([0], brk + 1))]
    last = rows[np.concatenate((brk, [len(rows) - 1]))]
    a, b = starts[first].tolist(), (ends[last] + 1).tolist()
    if len(a) == 1:
        return data[a[0] : b[0]]
    return b"".join([data[s:e] for s, e in zip(a, b, strict=True)])


def _floats(text: bytes, nrows: int, ncols: int) -> np.ndarray:
    """Columns 1..ncols of ``nrows`` lines such as ``v x y z``: finite float64."""
    if nrows == 0:
        return np.zeros((0, ncols))
    try:
        arr = np.loadtxt(io.BytesIO(text), dtype=np.float64, usecols=range(1, ncols + 1),
                         ndmin=2, comments="#")
    except ValueError:
        raise _Fallback from None
    if arr.shape != (nrows, ncols) or not (np.abs(arr) <= _FLOAT32_MAX).all():
        raise _Fallback  # NaN, inf or beyond float32: the slow path names the line
    return arr


def _layout(skeleton: bytes) -> list[int] | None:
    """Slash count per corner of a face line's skeleton (``b"f / / /"``), or None."""
    parts = skeleton.split(b" ")
    if parts[0] != b"f" or len(parts) < 4:
        return None
    if any(p not in (b"", b"/", b"//") for p in parts[1:]):
        return None
    return [len(p) for p in parts[1:]]


def _rows_of(before: np.ndarray, sel) -> np.ndarray:
    """``before`` for the face lines ``sel`` (it may be one row for all)."""
    return before if len(before) == 1 else before[sel]


def _face_block(text: bytes, layout: list[int], before: np.ndarray, markers: bool):
    """Parse face lines that share ``layout`` in one go.

    ``before`` (n or 1, 3) holds the v / vt / vn counts defined before each line.
    With ``markers``, a vt of 0 on a v/vt/vn corner is the empty vt of "v//vn".
    Returns the (n, c, 3) zero-based corners (-1 = absent) and the markers met.
    """
    c = len(layout)
    ncols = sum(s + 1 for s in layout)
    try:
        arr = np.loadtxt(io.BytesIO(text.translate(_FACE_TO_SPACES)), dtype=np.int64, ndmin=2,
                         comments=None)
    except ValueError:
        raise _Fallback from None
    nrows = len(arr)
    if arr.shape[1:] != (ncols,) or (len(before) != 1 and len(before) != nrows):
        raise _Fallback
    lim = before[:, None, :]  # (n or 1, 1, 3)
    if all(s == 2 for s in layout):
        raw = arr.reshape(nrows, c, 3)
        present = None
    else:
        # Absent fields hold a placeholder 1 (valid wherever that kind was defined).
        raw = np.ones((nrows, c, 3), dtype=np.int64)
        present = np.zeros((c, 3), dtype=bool)
        col = 0
        for k, s in enumerate(layout):
            raw[:, k, : s + 1] = arr[:, col : col + s + 1]
            present[k, : s + 1] = True
            col += s + 1
    marker = None
    if markers and 2 in layout:
        marker = (raw[:, :, 1] == 0) & (np.asarray(layout) == 2)
        raw[:, :, 1][marker] = 1
    if before.min() >= 1 and raw.min() > 0 and (raw <= lim).all():
        out = raw - 1  # the common case: positive indices, all in range
    else:
        valid = np.ones(raw.shape, dtype=bool) if present is None else np.broadcast_to(
            present, raw.shape).copy()
        if marker is not None:
            valid[:, :, 1] &= ~marker
        # 1-based -> i - 1; negative (relative) -> count so far + i.
        out = np.where(raw > 0, raw - 1, raw + lim)
        if (((raw == 0) | (out < 0) | (out >= lim)) & valid).any():
            raise _Fallback
    if present is not None:
        out[:, ~present] = -1
    if marker is None:
        return out, 0
    out[:, :, 1][marker] = -1
    return out, int(marker.sum())


_DIGITS = b"0123456789-"


def _uniform_faces(text: bytes, nf: int, before: np.ndarray) -> np.ndarray | None:
    """All face lines in one block when they share one layout; None otherwise."""
    first = text[: text.find(b"\n") + 1]
    n_dd = 0
    if b"//" in first:
        n_dd = text.count(b"//")
        text = text.replace(b"//", b"/0/")
        first = text[: text.find(b"\n") + 1]
    # The skeleton of a line is what is left without digits and signs: "f / / /".
    first_skeleton = first.translate(None, _DIGITS)
    layout = _layout(first_skeleton[:-1])
    if layout is None:
        return None
    # Cheap test first: equal skeletons mean equal byte counts of '/' and ' '.
    if text.count(b" ") != first.count(b" ") * nf:
        return None
    skeleton = text.translate(None, _DIGITS)
    if len(skeleton) != len(first_skeleton) * nf or skeleton != first_skeleton * nf:
        return None
    try:
        corners, markers = _face_block(text, layout, before, n_dd > 0)
    except _Fallback:
        return None  # e.g. a later "v//vn" line: the general path sorts it out
    return corners if markers == n_dd else None


def _skeleton_groups(skeleton: bytes, nf: int, limit: int = 32):
    """Group face lines by skeleton: ``{skeleton: line numbers}`` plus irregular lines.

    Lines are first bucketed by skeleton length, then compared byte for byte with a
    representative, all in NumPy. More than ``limit`` distinct skeletons: the rest
    are returned as irregular.
    """
    buf = np.frombuffer(skeleton, dtype=np.uint8)
    ends = np.flatnonzero(buf == 10)[:nf]
    starts = np.concatenate(([0], ends[:-1] + 1))
    length = ends - starts
    groups: dict[bytes, np.ndarray] = {}
    rest = np.arange(nf)
    while len(rest) and len(groups) < limit:
        r0 = rest[0]
        rep = skeleton[starts[r0] : ends[r0]]
        cand = rest[length[rest] == len(rep)]
        if len(rep):
            rows = buf[starts[cand][:, None] + np.arange(len(rep))]
            cand = cand[(rows == np.frombuffer(rep, dtype=np.uint8)).all(axis=1)]
        groups[rep] = cand
        keep = np.ones(len(rest), dtype=bool)
        keep[np.searchsorted(rest, cand)] = False
        rest = rest[keep]
    return groups, rest


def _lines_text(text: bytes, sel: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> bytes:
    """Lines ``sel`` of ``text`` (offsets ``starts`` / ``ends``), newlines included."""
    if len(sel) == len(starts):
        return text
    return _gather(text, starts, ends, sel)


def _mixed_faces(data, starts, ends, rows, before, src, text=None) -> list[_FaceGroup]:
    """Face lines grouped by layout, each group vectorised; irregular lines one by one."""
    nf = len(rows)
    text = _gather(data, starts, ends, rows) if text is None else text
    n_dd = text.count(b"//")
    if n_dd:
        text = text.replace(b"//", b"/0/")
    skeleton = text.translate(None, _DIGITS)
    if b"\t" in skeleton or b"  " in skeleton or b" \n" in skeleton:
        # Odd spacing: one space between tokens, none at the end of a line.
        text = re.sub(rb"[ \t]+", b" ", text).replace(b" \n", b"\n")
        skeleton = text.translate(None, _DIGITS)
    by_skeleton, odd = _skeleton_groups(skeleton, nf)
    tbuf = np.frombuffer(text, dtype=np.uint8)
    t_ends = np.flatnonzero(tbuf == 10)[:nf]
    t_starts = np.concatenate(([0], t_ends[:-1] + 1))
    groups: list[_FaceGroup] = []
    markers = 0
    odd_list = odd.tolist()
    for sk, sel in by_skeleton.items():
        layout = _layout(sk)
        if layout is None:
            odd_list.extend(sel.tolist())
            continue
        block = _lines_text(text, sel, t_starts, t_ends)
        corners, m = _face_block(block, layout, _rows_of(before, sel), n_dd > 0)
        markers += m
        groups.append(_FaceGroup(sel, corners))
    faces = []
    odd_list.sort()
    for i in odd_list:
        # Irregular lines (comments, signs, ...) go through the per-line parser.
        r = int(rows[i])
        line = data[starts[r] : ends[r]]
        n_dd -= line.count(b"//")
        tokens = line.decode("utf-8").split("#", 1)[0].split()
        nv, nt, nn = (int(x) for x in _rows_of(before, [i])[0])
        try:
            faces.append(_face(tokens, nv, nt, nn, src, r + 1))
        except MeshError:
            raise _Fallback from None
    if markers != n_dd:
        raise _Fallback  # a real 0 index somewhere: let the slow path report it
    groups.extend(_groups_from_lists(faces, odd_list))
    return groups


def _parse_faces(data, starts, ends, rows, before, src) -> list[_FaceGroup]:
    """All face lines ``rows`` (line indices); ``before`` as in :func:`_face_block`."""
    text = _gather(data, starts, ends, rows)
    corners = _uniform_faces(text, len(rows), before)
    if corners is not None:
        return [_FaceGroup(np.arange(len(rows)), corners)]
    return _mixed_faces(data, starts, ends, rows, before, src, text)


def _lines(data: bytes):
    """The bytes as uint8 and the start / newline offsets of every line."""
    buf = np.frombuffer(data, dtype=np.uint8)
    ends = np.flatnonzero(buf == 10)
    starts = np.empty_like(ends)
    starts[0] = 0
    starts[1:] = ends[:-1] + 1
    return buf, starts, ends


def _parse_fast(data: bytes, src: str) -> _ObjData:
    """Vectorised parse; raises _Fallback on anything it does not handle."""
    if b"\\\n" in data:
        raise _Fallback  # line continuations
    buf, starts, ends = _lines(data)
    first_bytes = buf[starts]
    if ((first_bytes == 32) | (first_bytes == 9)).any():
        # Indented lines (rare): strip the indent, which keeps the line numbers.
        data = re.sub(rb"(?m)^[ \t]+", b"", data)
        buf, starts, ends = _lines(data)
    kind = _classify(buf, starts)

    st = _Statements(src)
    mat_rows, mat_ids = [], []
    smooth_rows, smooth_ids = [], []
    for r in np.flatnonzero(kind == _K_SPECIAL).tolist():
        tokens = data[starts[r] : ends[r]].decode("utf-8").split("#", 1)[0].split()
        if not tokens:
            continue
        if tokens[0] in ("v", "vt", "vn", "f"):
            raise _Fallback
        try:
            st.other(tokens, r + 1)
        except MeshError:
            raise _Fallback from None
        if tokens[0] == "usemtl":
            mat_rows.append(r)
            mat_ids.append(st.current_material)
        elif tokens[0] == "s":
            smooth_rows.append(r)
            smooth_ids.append(st.current_smooth)

    masks = [kind == k for k in (_K_V, _K_VT, _K_VN)]
    rows = [np.flatnonzero(m) for m in masks]
    positions = _floats(_gather(data, starts, ends, rows[0]), len(rows[0]), 3)
    texcoords = _floats(_gather(data, starts, ends, rows[1]), len(rows[1]), 2)
    normals = _floats(_gather(data, starts, ends, rows[2]), len(rows[2]), 3)

    frows = np.flatnonzero(kind == _K_F)
    groups: list[_FaceGroup] = []
    face_mat = np.full(len(frows), -1, dtype=np.int32)
    face_smooth = np.zeros(len(frows), dtype=np.int64)
    if len(frows):
        # How many v / vt / vn were defined before each face line (for relative indices);
        # one row for all when every vertex statement comes before the first face.
        if all(len(r) == 0 or r[-1] < frows[0] for r in rows):
            before = np.array([[len(r) for r in rows]], dtype=np.int64)
        else:
            before = np.stack([np.cumsum(m, dtype=np.int64)[frows] for m in masks], axis=1)
        groups = _parse_faces(data, starts, ends, frows, before, src)
        if mat_rows:
            k = np.searchsorted(np.asarray(mat_rows), frows) - 1
            face_mat = np.where(k >= 0, np.asarray(mat_ids, dtype=np.int32)[k], -1)
        if smooth_rows:
            k = np.searchsorted(np.asarray(smooth_rows), frows) - 1
            face_smooth = np.where(k >= 0, np.asarray(smooth_ids, dtype=np.int64)[k], 0)
    return st.data(
        positions=positions,
        texcoords=texcoords,
        normals=normals,
        groups=groups,
        face_count=len(frows),
        face_material=face_mat.astype(np.int32),
        face_smooth=face_smooth,
    )


# --------------------------------------------------------------------------- triangulation


def _weld(corners: np.ndarray, nv: int, nt: int, nn: int):
    """Unique (v, vt, vn) triples.

    Returns the triple of each output vertex (three arrays) and, for every corner,
    its output vertex. Output vertices are ordered by (v, vt, vn).
    """
    v, t, n = corners[:, 0], corners[:, 1], corners[:, 2]
    # Common case: each v index always comes with the same vt and vn (tried on a
    # sample first, which is enough to rule it out for most meshes with UV seams).
    tv = np.full(nv, -2, dtype=np.int64)
    nv_ = np.full(nv, -2, dtype=np.int64)
    k = min(len(v), 1 << 16)
    tv[v[:k]], nv_[v[:k]] = t[:k], n[:k]
    same = (tv[v[:k]] == t[:k]).all() and (nv_[v[:k]] == n[:k]).all()
    if same:
        tv[v], nv_[v] = t, n
    if same and (tv[v] == t).all() and (nv_[v] == n).all():
        used = tv > -2
        sel = np.flatnonzero(used)
        remap = np.cumsum(used) - 1
        return sel, tv[sel], nv_[sel], remap[v]
    if nv * (nt + 1) * (nn + 1) < 2**62:
        key = (v * (nt + 1) + (t + 1)) * (nn + 1) + (n + 1)
        uniq, inv = np.unique(key, return_inverse=True)
        rest, un = np.divmod(uniq, nn + 1)
        uv_, ut = np.divmod(rest, nt + 1)
        return uv_, ut - 1, un - 1, inv.reshape(-1)
    uniq, inv = np.unique(corners, axis=0, return_inverse=True)
    return uniq[:, 0], uniq[:, 1], uniq[:, 2], inv.reshape(-1)


# --------------------------------------------------------------------------- materials


def library_names(args: list[str]) -> list[str]:
    """The file names an ``mtllib`` statement may mean, most likely first.

    Exporters write names with spaces escaped (``my\\ lib.mtl``), quoted
    (``"my lib.mtl"``) or bare (``my lib.mtl``, which the specification reads as two
    libraries), and Windows tools use backslashes as folder separators.
    """
    whole = " ".join(args)
    names = [whole.replace("\\ ", " "), whole]
    if len(whole) >= 2 and whole[0] == whole[-1] and whole[0] in "\"'":
        names.insert(0, whole[1:-1])
    if len(args) > 1 and "\\ " not in whole:
        names += args
    out: list[str] = []
    for name in names:
        for candidate in (name, name.replace("\\", "/")):
            if candidate not in out:
                out.append(candidate)
    return out


def _materials(d: _ObjData, src: str) -> tuple[FileMaterial, ...]:
    """usemtl names in order of first use, then the libraries' other materials."""
    base = Path(src).resolve().parent
    library: dict[str, FileMaterial] = {}
    order: list[str] = []
    loaded_any = False
    for args in d.mtllibs:
        names = library_names(args)
        path = next((base / nm for nm in names if is_regular(base / nm)), None)
        if path is None:
            path = next((base / Path(nm).name for nm in names
                         if is_regular(base / Path(nm).name)), None)
        if path is None:
            warnings.warn(f"{src}: material library '{' '.join(args)}' not found in {base}; "
                          "its materials are ignored", SceneWarning, stacklevel=4)
            continue
        loaded_any = True
        for m in read_mtl(path, extra_dirs=(str(base),)):
            if m.name not in library:
                library[m.name] = m
                order.append(m.name)
    missing = [nm for nm in d.material_names if nm not in library]
    if missing and loaded_any:
        warnings.warn(f"{src}: material(s) {', '.join(missing)} not found in the material "
                      "libraries", SceneWarning, stacklevel=4)
    names = list(d.material_names) + [nm for nm in order if nm not in d.material_names]
    return tuple(library.get(nm) or FileMaterial(name=nm) for nm in names)


def _warn_skipped(d: _ObjData, src: str) -> None:
    """One warning for the lines and points skipped, one for the indices dropped."""
    if d.skipped:
        what = {"l": "line", "p": "point"}
        listed = ", ".join(f"{n} {what[k]} statement(s) from line {line}"
                           for k, (n, line) in sorted(d.skipped.items()))
        warnings.warn(f"{src}: skipped {listed}: only faces are rendered", SceneWarning,
                      stacklevel=4)
    if d.dropped:
        listed = ", ".join(f"{n} face corner(s) name an undefined {k} (first at line {line})"
                           for k, (n, line) in sorted(d.dropped.items()))
        warnings.warn(f"{src}: {listed}: those indices are dropped and the faces kept",
                      SceneWarning, stacklevel=4)


# --------------------------------------------------------------------------- assembly


def _computed_normals(d: _ObjData, corners, tri, per_face, smooth_angle_deg):
    """Normals for the triangle corners that need them: (ids, table) or None.

    ``ids`` (3T,) indexes ``table`` (K, 3) for the corners given none by the file (all
    of them when ``smooth_angle_deg`` is set), -1 for the others. Smoothing groups
    decide which faces smooth together; the angle (or, with neither groups nor an
    angle, :data:`AUTO_SMOOTH_DEG`) creases the rest.
    """
    missing = (corners[tri, 2] < 0).reshape(-1)
    if smooth_angle_deg is None and not missing.any():
        return None
    if smooth_angle_deg is not None:
        missing[:] = True
    face = np.repeat(np.arange(d.face_count), per_face)
    if d.has_groups and d.face_smooth is not None:
        group = d.face_smooth[face]
        cls = np.where(group > 0, group, -1)
    else:
        cls = np.zeros(len(tri), dtype=np.int64)
    angle = smooth_angle_deg
    if angle is None and not d.has_groups:
        angle = AUTO_SMOOTH_DEG
    cos = None if angle is None else math.cos(math.radians(angle))
    cn, ids = creased_normals(d.positions, corners[tri, 0], cls, cos, faces=face,
                              return_ids=True)
    # One normal per id: corners with the same id weld.
    table = np.zeros((int(ids.max()) + 1 if len(ids) else 0, 3))
    table[ids] = cn.reshape(-1, 3)
    return np.where(missing, ids, -1), table


def _build(d: _ObjData, src: str, smooth_angle_deg: float | None = None) -> Mesh:
    """Triangulate, weld and shade the parsed data into a Mesh."""
    if d.face_count == 0:
        raise MeshError("contains no faces", source=src)
    if d.unknown:
        listed = ", ".join(f"'{k}' (line {n})" for k, n in list(d.unknown.items())[:5])
        warnings.warn(f"{src}: ignored unknown statement(s) {listed}", SceneWarning,
                      stacklevel=3)
    # Triangles go in file order: face f's c_f - 2 triangles start at tri_start[f].
    sizes = np.zeros(d.face_count, dtype=np.int64)
    for g in d.groups:
        sizes[g.face_ids] = g.corners.shape[1]
    per_face = sizes - 2
    limits.check_triangles(int(per_face.sum()), src)
    tri_start = np.cumsum(per_face) - per_face
    single = len(d.groups) == 1 and d.groups[0].corners.shape[1] == 3
    tri = None if single else np.empty((int(per_face.sum()), 3), dtype=np.int64)
    chunks = []
    offset = 0  # of the group's first corner in `corners`
    for g in d.groups:
        n, c, _ = g.corners.shape
        chunks.append(g.corners.reshape(-1, 3))
        if single:
            break
        if c > limits.MAX_POLYGON_CORNERS:  # a face continued over lines
            limits.check_polygon_corners(c, src, f"face {int(g.face_ids[0]) + 1}")
        local = triangulate(d.positions, g.corners[:, :, 0])  # (n, c - 2, 3)
        dest = tri_start[g.face_ids][:, None] + np.arange(c - 2)
        tri[dest] = offset + (np.arange(n) * c)[:, None, None] + local
        offset += n * c
    corners = chunks[0] if len(chunks) == 1 else np.concatenate(chunks)
    if single:
        tri = np.arange(len(corners)).reshape(-1, 3)

    normal_table = d.normals
    computed = _computed_normals(d, corners, tri, per_face, smooth_angle_deg)
    if computed is not None:
        # Weld triangle corners: a polygon corner may get one normal per triangle.
        ids, table = computed
        corners = corners[tri].reshape(-1, 3).copy()
        need = ids >= 0
        corners[need, 2] = len(d.normals) + ids[need]
        tri = np.arange(len(corners)).reshape(-1, 3)
        normal_table = np.concatenate([d.normals, table]) if len(d.normals) else table
    nv, nt, nn = len(d.positions), len(d.texcoords), len(normal_table)
    sel_v, sel_t, sel_n, vertex_of_corner = _weld(corners, nv, nt, nn)
    triangles = vertex_of_corner[tri]

    uvs = None
    if (sel_t >= 0).any():
        uvs = np.where((sel_t >= 0)[:, None], d.texcoords[np.maximum(sel_t, 0)], 0.0)

    fn = normal_table[np.maximum(sel_n, 0)]
    length = np.linalg.norm(fn, axis=1)
    ok = (sel_n >= 0) & (length > 0)
    normals = np.where(ok[:, None], fn / np.where(ok, length, 1.0)[:, None], 0.0)
    if not ok.all():
        # A zero-length file normal: the smooth normal of its position.
        per_position = vertex_normals(d.positions, corners[tri, 0])
        normals[~ok] = per_position[sel_v[~ok]]

    materials = _materials(d, src)
    # usemtl names come first in `materials`, in order of first use.
    tri_mat = np.repeat(d.face_material, per_face).astype(np.int32)
    if materials and (tri_mat < 0).any():
        # Faces before any usemtl: a material of their own.
        taken = {m.name for m in materials}
        name = next(n for n in ("default", *(f"default_{i}" for i in range(1, 99)))
                    if n not in taken)
        tri_mat[tri_mat < 0] = len(materials)
        materials = (*materials, FileMaterial(name=name))
    tri_mat = np.maximum(tri_mat, 0)
    _warn_skipped(d, src)

    return Mesh(
        positions=d.positions[sel_v],
        normals=normals,
        uvs=uvs,
        triangles=triangles,
        triangle_material=tri_mat,
        materials=materials,
        name=Path(src).stem,
        source=src,
        normals_from_file=computed is None and bool(ok.all()),
    )


# --------------------------------------------------------------------------- entry point


def _line_of(data: bytes, offset: int) -> int:
    return data.count(b"\n", 0, offset) + 1


def _normalize_text(data: bytes) -> bytes:
    """Unix newlines and a final newline."""
    if b"\r" in data:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    if not data.endswith(b"\n"):
        data += b"\n"
    return data


#: Bytes scanned at a time by the pre-checks (bounds their temporaries).
_SCAN_BLOCK = 1 << 22


def _count_face_lines(data: bytes) -> int:
    """How many lines are face statements: ``f`` and a blank after optional spaces / tabs.

    Normalised text (``\\n`` newlines, one at the end). Without indented lines two byte
    counts do; otherwise each ``f`` + blank is checked, block by block in NumPy, for a
    newline (or the start) as the last byte before it that is not a blank.
    """
    count = data.count(b"\nf ") + data.count(b"\nf\t") + data.startswith((b"f ", b"f\t"))
    if b"\n " not in data and b"\n\t" not in data and not data.startswith((b" ", b"\t")):
        return count
    count, last_solid = 0, 10  # the start of the data counts as a newline
    for start in range(0, len(data) - 1, _SCAN_BLOCK):
        size = min(_SCAN_BLOCK, len(data) - 1 - start)
        b = np.frombuffer(data, np.uint8, count=size + 1, offset=start)  # + 1 byte ahead
        solid = np.flatnonzero((b[:size] != 32) & (b[:size] != 9))
        cand = solid[(b[solid] == 102) & ((b[solid + 1] == 32) | (b[solid + 1] == 9))]
        k = np.searchsorted(solid, cand) - 1
        before = np.where(k >= 0, b[solid[np.maximum(k, 0)]], last_solid)
        count += int((before == 10).sum())
        if len(solid):
            last_solid = int(b[solid[-1]])
    return count


def _check_long_faces(data: bytes, src: str) -> None:
    """Refuse, naming its line, a face line with more corners than the polygon limit.

    Only lines longer than ``2 * limit`` bytes can hold that many corners: windows of
    that size with no newline find them (a few thousand ``rfind`` calls for 512 MiB),
    then their tokens are counted in NumPy. A face continued over lines (``\\``) is
    checked at triangulation instead.
    """
    limit = limits.MAX_POLYGON_CORNERS
    window = 2 * limit + 2  # "f" and limit + 1 corners of one digit, blank separated
    pos = 0
    while pos + window < len(data):
        nl = data.rfind(b"\n", pos, pos + window)
        if nl >= 0:
            pos = nl + 1
            continue
        end = data.find(b"\n", pos + window)
        head = data[pos : pos + 64].lstrip(b" \t")
        if head[:1] == b"f" and head[1:2] in (b" ", b"\t"):
            hash_at = data.find(b"#", pos, end)
            stop = end if hash_at < 0 else hash_at
            corners, blank_before = -1, True  # the "f" is a token, not a corner
            for s in range(pos, stop, _SCAN_BLOCK):
                b = np.frombuffer(data, np.uint8, count=min(_SCAN_BLOCK, stop - s), offset=s)
                blank = (b == 32) | (b == 9)
                corners += int((~blank[0] & blank_before) + (~blank[1:] & blank[:-1]).sum())
                blank_before = bool(blank[-1])
                if corners > limit:
                    break
            limits.check_polygon_corners(corners, src, _line_of(data, pos))
        pos = end + 1


def _parse_bytes(data: bytes, src: str = "<obj>", *, fast: bool = True) -> _ObjData:
    """Parse OBJ bytes into the intermediate data (no triangulation).

    ``fast=False`` forces the per-line parser (the tests compare the two).
    """
    data = _normalize_text(as_utf8(data, src, "OBJ"))
    # Every face is at least one triangle: refuse a huge file before parsing it.
    limits.check_triangles(_count_face_lines(data), src, at_least=True)
    _check_long_faces(data, src)
    if fast:
        try:
            return _parse_fast(data, src)
        except _Fallback:
            pass
    return _parse_slow(data.decode("utf-8"), src)


def read_obj(path: str | os.PathLike, *, fast: bool = True,
             smooth_angle_deg: float | None = None) -> Mesh:
    """Read a Wavefront OBJ file into a welded triangle mesh.

    Parameters
    ----------
    path : path-like
        The ``.obj`` file. ``mtllib`` files resolve against its folder.
    fast : bool
        Use the vectorised parser (default). False forces the per-line parser.
    smooth_angle_deg : float, optional
        Compute every normal (the file's are not used), smooth within smoothing
        groups and creased where faces meet at more than this angle. Without it,
        the file's normals are used, and corners without one get computed normals
        (creased at :data:`AUTO_SMOOTH_DEG` when the file has no smoothing groups).

    Returns
    -------
    Mesh
        Corners welded by (v, vt, vn) triple, polygons triangulated with their
        winding kept, normals from the file (normalised) or computed (angle
        weighted, shared across UV seams, see ``smooth_angle_deg``).

    Raises
    ------
    MeshError
        When the file cannot be opened, is not text, has a malformed line (the
        message names the line) or contains no faces.
    """
    src = os.fspath(path)
    data = limits.read_limited(src, src)
    return _build(_parse_bytes(data, src, fast=fast), src, smooth_angle_deg)
