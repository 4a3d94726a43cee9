"""PLY reader (ASCII and binary): our header check and validation, meshio's parser.

Vertices are used as the file shares them. Optional vertex properties: normals
``nx, ny, nz`` and texture coordinates as ``s, t``, ``u, v``, ``texture_u,
texture_v`` or ``texture_s, texture_t``. Faces are the ``vertex_indices`` (or
``vertex_index``) lists of the ``face`` element; polygons are triangulated.

meshio (MIT) decodes the numbers, but its PLY reader trusts the file: it accepts
ASCII face rows whose count and values disagree, silently drops faces of a
truncated binary file and knows only a fixed header layout. So this module
parses and checks the header itself, checks the data against it (every ASCII row's
value count; binary sizes, counts and index ranges) and hands meshio a canonical
copy: the ``vertex`` element, then a ``face`` element holding only the index list,
with property types spelled the way meshio decodes them correctly. Whatever is
wrong raises :class:`~crystal_studio.errors.MeshError` naming the file, the line
(ASCII) and what was expected; no library exception escapes.

Unsupported, with a clear error: list properties of the vertex element, and (binary
only) face properties besides the index list or other elements holding lists.
"""

from __future__ import annotations

import io
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MeshError
from . import limits
from .model import Mesh
from .normals import vertex_normals
from .triangulate import triangulate

#: Vertex property pairs read as texture coordinates, in order of preference.
UV_NAMES = (("s", "t"), ("u", "v"), ("texture_u", "texture_v"), ("texture_s", "texture_t"))
_FACE_LISTS = ("vertex_indices", "vertex_index")

#: PLY type names (the spec's and the sized aliases) and their numpy types.
_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
#: How the canonical header spells each numpy type for meshio. Its binary reader has
#: no signed 16-bit type (and reads "uchar" as signed), so int16 travels as uint16 and
#: is turned back with :func:`_signed16`.
_MESHIO_ASCII = {"i1": "int8", "u1": "uint8", "i2": "short", "u2": "uint16",
                 "i4": "int32", "u4": "uint32", "f4": "float", "f8": "double"}
_MESHIO_BINARY = {**_MESHIO_ASCII, "i2": "uint16"}
_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
#: Most digits an element count may have (10^18 rows is beyond any file already).
_COUNT_DIGITS = 18
_HEADER_HELP = "expected a PLY header ('ply', 'format ...', elements, 'end_header')"


@dataclass(frozen=True)
class _Prop:
    name: str
    dtype: np.dtype  # the value type (of a list: its items)
    count: np.dtype | None  # a list's length type; None for a scalar


@dataclass(frozen=True)
class _Element:
    name: str
    count: int
    props: tuple[_Prop, ...]

    @property
    def scalar(self) -> bool:
        return all(p.count is None for p in self.props)


@dataclass(frozen=True)
class _Header:
    endian: str | None  # "<" / ">" for binary, None for ASCII
    elements: tuple[_Element, ...]
    data_start: int  # byte offset of the data (just past the end_header line)
    lines: int  # header lines, for ASCII line numbers


def _bad(message: str, src: str, line: int | None = None) -> MeshError:
    return MeshError(f"malformed PLY: {message}", source=src, location=line)


# -- header --------------------------------------------------------------------------


def _ply_type(word: str, src: str, line: int) -> np.dtype:
    if word not in _TYPES:
        raise _bad(f"unknown property type '{word}'; expected one of "
                   f"{', '.join(_TYPES)}", src, line)
    return np.dtype(_TYPES[word])


def _parse_header(data: bytes, src: str) -> _Header:
    """The header's format and elements; raises MeshError on any malformed line."""
    if not data.strip():
        raise _bad(f"empty file; {_HEADER_HELP}", src)
    pos, line = 0, 0
    endian: str | None = None
    have_format = False
    elements: list[tuple[str, int, int, list[_Prop]]] = []  # name, count, line, props
    while True:
        end = data.find(b"\n", pos)
        if end < 0:
            raise _bad(f"the header has no 'end_header' line; {_HEADER_HELP}", src)
        raw, pos, line = data[pos:end], end + 1, line + 1
        try:
            text = raw.decode("ascii").strip()
        except UnicodeDecodeError:
            if line == 1:
                raise _bad(f"expected 'ply' on the first line; {_HEADER_HELP}", src) from None
            raise _bad("expected an ASCII header line, found other bytes", src, line) from None
        words = text.split()
        if line == 1:
            if text != "ply":
                raise _bad(f"expected 'ply' on the first line, found '{text[:40]}'; "
                           f"{_HEADER_HELP}", src, line)
            continue
        if not words or words[0] in ("comment", "obj_info"):
            continue
        key = words[0]
        if key == "end_header":
            break
        if key == "format":
            if have_format or elements:
                raise _bad("expected one 'format' line, before the elements", src, line)
            if len(words) != 3 or words[1] not in _FORMATS or words[2] not in ("1.0", "1"):
                raise _bad(f"expected 'format ascii 1.0', 'format binary_little_endian 1.0' "
                           f"or 'format binary_big_endian 1.0', found '{text}'", src, line)
            endian, have_format = _FORMATS[words[1]], True
        elif key == "element":
            if not have_format:
                raise _bad(f"expected a 'format' line before '{text}'", src, line)
            if len(words) != 3 or not (words[2].isascii() and words[2].isdigit()):
                raise _bad(f"expected 'element <name> <count>', found '{text[:80]}'", src, line)
            digits = words[2].lstrip("0")
            if len(digits) > _COUNT_DIGITS:
                raise _bad(f"element '{words[1][:40]}': a count of {len(digits)} digits; "
                           f"expected at most {_COUNT_DIGITS}", src, line)
            if any(e[0] == words[1] for e in elements):
                raise _bad(f"element '{words[1]}' declared twice", src, line)
            elements.append((words[1], int(digits or "0"), line, []))
        elif key == "property":
            if not elements:
                raise _bad(f"expected an 'element' line before '{text}'", src, line)
            if len(words) == 5 and words[1] == "list":
                prop = _Prop(words[4], _ply_type(words[3], src, line),
                             _ply_type(words[2], src, line))
                if prop.count.kind == "f":
                    raise _bad(f"list '{prop.name}': expected an integer count type, found "
                               f"'{words[2]}'", src, line)
            elif len(words) == 3 and words[1] != "list":
                prop = _Prop(words[2], _ply_type(words[1], src, line), None)
            else:
                raise _bad(f"expected 'property <type> <name>' or 'property list <count "
                           f"type> <type> <name>', found '{text}'", src, line)
            props = elements[-1][3]
            if any(p.name == prop.name for p in props):
                raise _bad(f"element '{elements[-1][0]}': property '{prop.name}' declared "
                           "twice", src, line)
            props.append(prop)
        else:
            raise _bad(f"expected 'format', 'element', 'property', 'comment' or "
                       f"'end_header', found '{text[:40]}'", src, line)
    if not have_format:
        raise _bad("the header has no 'format' line", src)
    return _Header(endian, tuple(_Element(n, c, tuple(p)) for n, c, _, p in elements),
                   pos, line)


def _mesh_layout(header: _Header, src: str) -> tuple[_Element, _Element, _Prop]:
    """The vertex element, the face element and its index list, checked."""
    by_name = {e.name: e for e in header.elements}
    vertex, face = by_name.get("vertex"), by_name.get("face")
    if vertex is None:
        raise MeshError(f"no 'vertex' element; expected one with x, y, z, found "
                        f"{', '.join(by_name) or 'no elements'}", source=src)
    props = {p.name: p for p in vertex.props}
    missing = [c for c in "xyz" if c not in props]
    if missing:
        raise MeshError(f"vertex element: expected properties x, y, z, missing "
                        f"{', '.join(missing)}", source=src)
    lists = [p.name for p in vertex.props if p.count is not None]
    if lists:
        raise MeshError(f"vertex element: list properties ({', '.join(lists)}) are not "
                        "supported; expected scalar properties only", source=src)
    if face is None:
        raise MeshError("no 'face' element; expected a mesh with faces (point clouds "
                        "cannot be rendered)", source=src)
    index = next((p for k in _FACE_LISTS for p in face.props if p.name == k), None)
    if index is None:
        raise MeshError(f"face element: expected a list property 'vertex_indices', found "
                        f"{', '.join(p.name for p in face.props) or 'none'}", source=src)
    if index.count is None:
        raise MeshError(f"face property '{index.name}': expected a list of vertex indices, "
                        "found a scalar", source=src)
    if index.dtype.kind not in "iu":
        raise MeshError(f"face property '{index.name}': expected integer indices, found "
                        f"{index.dtype}", source=src)
    if vertex.count == 0:
        raise MeshError("no vertices; expected at least one", source=src)
    if face.count == 0:
        raise MeshError("no faces; expected at least one face", source=src)
    return vertex, face, index


def _canonical_header(fmt: str, vertex: _Element, nv: int, face_count: int, index: _Prop,
                      names: dict[str, str]) -> bytes:
    """The header meshio reads: vertex columns renamed x, y, z, p3, ..., then the faces.

    meshio takes the first three vertex columns as the points (and, in ASCII, only
    when they are called x, y, z), so the columns keep their order under those names.
    """
    out = ["ply", f"format {fmt} 1.0", f"element vertex {nv}"]
    out += [f"property {names[p.dtype.str[1:]]} {_column_name(i)}"
            for i, p in enumerate(vertex.props)]
    out += [f"element face {face_count}",
            f"property list {names[index.count.str[1:]]} {names[index.dtype.str[1:]]} "
            "vertex_indices", "end_header", ""]
    return "\n".join(out).encode()


def _column_name(i: int) -> str:
    return "xyz"[i] if i < 3 else f"p{i}"


# -- ASCII ---------------------------------------------------------------------------


def _ascii_rows(data: bytes, header: _Header, src: str) -> dict[str, list[tuple[int, bytes]]]:
    """Each element's data rows (line number, text), in file order; checks the row count."""
    lines = data[header.data_start:].split(b"\n")
    first = header.lines + 1
    rows = [(first + i, ln) for i, ln in enumerate(lines) if ln.strip()]
    out, at = {}, 0
    for e in header.elements:
        part = rows[at:at + e.count]
        if len(part) < e.count:
            raise _bad(f"truncated: element '{e.name}' declares {e.count} rows, found "
                       f"{len(part)}", src)
        out[e.name] = part
        at += e.count
    if at < len(rows):
        declared = ", ".join(f"{e.name} {e.count}" for e in header.elements)
        raise _bad(f"expected the end of the data after the declared rows ({declared}), "
                   f"found '{rows[at][1].strip()[:40].decode(errors='replace')}'", src,
                   rows[at][0])
    return out


def _list_length(tok: bytes, element: str, r: int, prop: str, src: str, line: int) -> int:
    try:
        n = int(tok)
    except ValueError:
        n = -1
    if n < 0:
        raise _bad(f"element '{element}' row {r}: list '{prop}': expected a count of "
                   f"values, found '{tok.decode(errors='replace')[:20]}'", src, line)
    return n


def _check_rows(e: _Element, rows, src: str, keep: str | None = None) -> list[bytes] | None:
    """Check every row's value count against the element's properties.

    Returns, when ``keep`` names a list property, each row reduced to that list
    (its count and values); else None.
    """
    nprops = len(e.props)
    if e.scalar:
        for r, (line, text) in enumerate(rows):
            found = len(text.split())
            if found != nprops:
                raise _bad(f"element '{e.name}' row {r}: expected {nprops} values "
                           f"({', '.join(p.name for p in e.props)}), found {found}", src, line)
        return None
    if nprops == 1:  # a lone list (the usual face element): its count leads the row
        name = e.props[0].name
        for r, (line, text) in enumerate(rows):
            toks = text.split()
            n = _list_length(toks[0], e.name, r, name, src, line)
            if n != len(toks) - 1:
                raise _bad(f"element '{e.name}' row {r}: the leading count says {n} values "
                           f"of '{name}', found {len(toks) - 1}", src, line)
        return [text for _, text in rows] if keep else None
    kept = [] if keep else None
    for r, (line, text) in enumerate(rows):
        toks = text.split()
        i, short = 0, False
        for p in e.props:
            if p.count is None:
                i += 1
                continue
            if i >= len(toks):
                short = True
                break
            n = _list_length(toks[i], e.name, r, p.name, src, line)
            if p.name == keep:
                kept.append(b" ".join(toks[i:i + 1 + n]))
            i += 1 + n
        if short or i != len(toks):
            want = f"at least {len(toks) + 1}" if short else str(i)
            raise _bad(f"element '{e.name}' row {r}: its properties and list counts call "
                       f"for {want} values, found {len(toks)}", src, line)
    return kept


def _token_error(tok: bytes, dtype: np.dtype) -> str | None:
    """Why ``tok`` is not a value of ``dtype`` (None when it is)."""
    try:
        if dtype.kind == "f":
            float(tok)
            return None
        value = int(tok)
    except ValueError:
        kind = "a number" if dtype.kind == "f" else "an integer"
        return f"expected {kind}, found '{tok.decode(errors='replace')[:20]}'"
    info = np.iinfo(dtype)
    if not info.min <= value <= info.max:
        return f"expected an integer in {info.min}..{info.max}, found {value}"
    return None


def _diagnose_ascii(rows, vertex: _Element, index: _Prop, face_rows, src: str) -> None:
    """Raise for the first value that does not parse as its declared type, if any."""
    for r, (line, text) in enumerate(rows["vertex"]):
        for p, tok in zip(vertex.props, text.split(), strict=True):
            why = _token_error(tok, p.dtype)
            if why:
                raise MeshError(f"vertex {r}: property '{p.name}': {why}", source=src,
                                location=line)
    for r, ((line, _), text) in enumerate(zip(rows["face"], face_rows, strict=True)):
        for tok in text.split()[1:]:
            why = _token_error(tok, index.dtype)
            if why:
                raise MeshError(f"face {r}: vertex index: {why}", source=src, location=line)


def _ascii_input(data: bytes, header: _Header, vertex: _Element, face: _Element,
                 index: _Prop, src: str):
    """meshio's input for an ASCII file, after checking every row; also the rows."""
    rows = _ascii_rows(data, header, src)
    face_rows = None
    for e in header.elements:
        kept = _check_rows(e, rows[e.name], src, keep=index.name if e is face else None)
        if e is face:
            face_rows = kept
    vrows = [text for _, text in rows["vertex"]]
    if len(vrows) == 1:
        vrows *= 2  # meshio cannot read a single ASCII vertex row; the copy is dropped
    head = _canonical_header("ascii", vertex, len(vrows), face.count, index, _MESHIO_ASCII)
    body = b"\n".join(vrows) + b"\n" + b"\n".join(face_rows) + b"\n"
    return head + body, rows, face_rows


# -- binary --------------------------------------------------------------------------


def _binary_input(data: bytes, header: _Header, vertex: _Element, face: _Element,
                  index: _Prop, src: str) -> tuple[bytes, int]:
    """meshio's input for a binary file (vertex data, then face data) and the face bytes."""
    for e in header.elements:
        if e is not face and not e.scalar:
            raise MeshError(f"binary PLY: element '{e.name}' has list properties; only the "
                            "face element's index list is supported", source=src)
    if len(face.props) != 1:
        others = ", ".join(p.name for p in face.props if p is not index)
        raise MeshError(f"binary PLY: face properties besides '{index.name}' ({others}) are "
                        "not supported", source=src)
    size = {e.name: e.count * sum(p.dtype.itemsize for p in e.props)
            for e in header.elements if e is not face}
    have = len(data) - header.data_start
    face_bytes = have - sum(size.values())
    least = face.count * index.count.itemsize  # every face row holds at least its count
    if face_bytes < least:
        parts = ", ".join(f"{e.name} {e.count}" for e in header.elements)
        raise MeshError(f"truncated binary PLY: the header declares {parts}, at least "
                        f"{have - face_bytes + least} bytes of data, found {have}", source=src)
    size["face"] = face_bytes
    spans, at = {}, header.data_start
    for e in header.elements:
        spans[e.name] = data[at:at + size[e.name]]
        at += size[e.name]
    fmt = "binary_little_endian" if header.endian == "<" else "binary_big_endian"
    head = _canonical_header(fmt, vertex, vertex.count, face.count, index, _MESHIO_BINARY)
    return head + spans["vertex"] + spans["face"], face_bytes


def _check_binary_faces(blocks, face: _Element, index: _Prop, face_bytes: int,
                        src: str) -> None:
    """The face lists meshio found must cover exactly the face data the header implies."""
    rows = sum(len(b) for b in blocks)
    used = sum(len(b) * (index.count.itemsize + b.shape[1] * index.dtype.itemsize)
               for b in blocks)
    if rows != face.count or used > face_bytes:
        raise MeshError(f"truncated binary PLY: the face lists run past the end of the file "
                        f"(the header declares {face.count} faces, {face_bytes} bytes hold "
                        f"{rows})", source=src)
    if used < face_bytes:
        raise MeshError(f"binary PLY: {face_bytes - used} bytes after the last face (its "
                        f"lists end after {used} of {face_bytes} bytes); the header and the "
                        "data disagree", source=src)
    if index.count.kind == "i":
        limit = 2 ** (8 * index.count.itemsize - 1)
        start = 0
        for b in blocks:
            if b.shape[1] >= limit:
                raise MeshError(f"face {start}: expected a non-negative count of vertex "
                                f"indices, found {b.shape[1] - 2 * limit}", source=src)
            start += len(b)


# -- parsing and assembly ------------------------------------------------------------


def _signed16(values: np.ndarray) -> np.ndarray:
    """int16 values that meshio read as uint16 (any dtype holding them) back to signed."""
    values = values.astype(np.int64) if values.dtype.kind in "iu" else values
    return np.where(values >= 32768, values - 65536, values)


def _meshio_read(buffer: bytes, src: str):
    """meshio's parse of a canonical buffer; a MeshError on any failure."""
    import meshio

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return meshio.read(io.BytesIO(buffer), file_format="ply"), None
    except Exception as exc:  # whatever the library raises becomes a MeshError
        return None, exc


def _detail(exc: Exception) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}"


def _library_error(exc: Exception, src: str) -> MeshError:
    return _bad(f"cannot decode the data ({_detail(exc)}); expected the values the header "
                "declares", src)


def _faces(blocks: list[np.ndarray], nv: int, positions: np.ndarray, src: str,
           lines=None) -> np.ndarray:
    """Triangles of the faces, blocks of equal-sized polygons in file order, (M, 3) int64.

    ``lines`` (ASCII) holds each face's (line number, text), for error locations.
    """
    def where(face: int) -> int | None:
        return None if lines is None else lines[face][0]

    groups: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
    start = 0
    for b in blocks:
        c = b.shape[1]
        if c < 3:
            raise MeshError(f"face {start}: expected at least 3 vertex indices, found {c}",
                            source=src, location=where(start))
        limits.check_polygon_corners(c, src, where(start) or f"face {start}")
        bad = np.flatnonzero(((b < 0) | (b >= nv)).any(axis=1))
        if len(bad):
            row = b[bad[0]]
            value = row[(row < 0) | (row >= nv)][0]
            raise MeshError(f"face {start + bad[0]}: vertex index {value} out of range; "
                            f"expected 0..{nv - 1}", source=src, location=where(start + bad[0]))
        groups.setdefault(c, []).append((np.arange(start, start + len(b)), b))
        start += len(b)
    tris, order = [], []
    for c, parts in groups.items():
        vidx = np.concatenate([b for _, b in parts]) if len(parts) > 1 else parts[0][1]
        local = triangulate(positions, vidx)  # (n, c - 2, 3) corners
        tris.append(np.take_along_axis(vidx[:, None, :], local, axis=2).reshape(-1, 3)
                    if c > 3 else vidx)
        if len(groups) > 1:
            order.append(np.repeat(np.concatenate([f for f, _ in parts]), c - 2))
    if len(tris) == 1:
        return tris[0]
    # Keep file order: triangles of face k before those of face k + 1.
    tri = np.concatenate(tris)
    return tri[np.argsort(np.concatenate(order), kind="stable")]


def _vertex_column(parsed, vertex: _Element, i: int, binary: bool, rows,
                   src: str) -> np.ndarray:
    """Vertex property ``i`` as float64, checked: declared type (ASCII) and finite."""
    prop = vertex.props[i]
    values = parsed.points[:, i] if i < 3 else parsed.point_data[_column_name(i)]
    values = np.asarray(values).reshape(-1)[:vertex.count]
    if binary and prop.dtype.str[1:] == "i2":
        values = _signed16(values)
    if rows is not None and prop.dtype.kind in "iu":
        # meshio (numpy.genfromtxt) turns a bad integer into -1, or truncates '0.5' to 0.
        for r, (line, text) in enumerate(rows):
            why = _token_error(text.split()[i], prop.dtype)
            if why:
                raise MeshError(f"vertex {r}: property '{prop.name}': {why}", source=src,
                                location=line)
    values = np.asarray(values, dtype=np.float64)
    if not np.isfinite(values).all():
        r = int(np.flatnonzero(~np.isfinite(values))[0])
        why = None if rows is None else _token_error(rows[r][1].split()[i], prop.dtype)
        # A token that is no number at all (meshio reads it as nan) is named as it stands.
        raise MeshError(f"vertex {r}: property '{prop.name}': "
                        f"{why or f'expected a finite number, found {values[r]}'}",
                        source=src, location=None if rows is None else rows[r][0])
    return values


def read_ply(path: str | os.PathLike) -> Mesh:
    """Read a PLY file (ASCII or binary) into a triangle mesh.

    Parameters
    ----------
    path : path-like
        The ``.ply`` file.

    Returns
    -------
    Mesh
        Vertices as in the file; normals from ``nx, ny, nz`` when present
        (``normals_from_file`` True), else smooth area-weighted ones; uvs from
        the first of :data:`UV_NAMES` present, else None.

    Raises
    ------
    MeshError
        A malformed header, data that disagree with it (value counts, sizes,
        truncation), missing x / y / z or faces, bad indices, non-finite values or
        an unsupported layout; the message names the file (and, for ASCII, the
        line) and what was wrong.
    """
    path = Path(path)
    src = str(path)
    data = limits.read_limited(path, src)
    header = _parse_header(data, src)
    vertex, face, index = _mesh_layout(header, src)
    rows = face_rows = None
    if header.endian is None:
        buffer, rows, face_rows = _ascii_input(data, header, vertex, face, index, src)
    else:
        buffer, face_bytes = _binary_input(data, header, vertex, face, index, src)
    del data
    # The data hold face.count faces (checked above): refuse before meshio decodes them.
    limits.check_triangles(face.count, src, at_least=True)
    parsed, exc = _meshio_read(buffer, src)
    del buffer
    if parsed is None:
        if rows is not None:
            _diagnose_ascii(rows, vertex, index, face_rows, src)
            raise _library_error(exc, src)
        if isinstance(exc, ValueError):  # numpy: a block of lists longer than the data
            raise MeshError(f"truncated binary PLY: the {face.count} face lists the header "
                            f"declares run past the end of the file ({_detail(exc)})",
                            source=src)
        raise _library_error(exc, src)
    blocks = [np.asarray(c.data) for c in parsed.cells]
    blocks = [b if b.ndim == 2 else b.reshape(len(b), -1) for b in blocks]
    if header.endian is not None:
        _check_binary_faces(blocks, face, index, face_bytes, src)
    if index.dtype.str[1:] == "i2" and header.endian is not None:
        blocks = [_signed16(b) for b in blocks]
    blocks = [b.astype(np.int64, copy=False) for b in blocks]

    nv = vertex.count
    column_of = {p.name: i for i, p in enumerate(vertex.props)}

    def column(name: str) -> np.ndarray:
        return _vertex_column(parsed, vertex, column_of[name], header.endian is not None,
                              rows["vertex"] if rows else None, src)

    positions = np.stack([column(c) for c in "xyz"], axis=1)
    triangles = _faces(blocks, nv, positions, src, rows["face"] if rows else None)
    limits.check_triangles(len(triangles), src)
    from_file = {"nx", "ny", "nz"} <= column_of.keys()
    normals = vertex_normals(positions, triangles)
    if from_file:
        given = np.stack([column(c) for c in ("nx", "ny", "nz")], axis=1)
        length = np.linalg.norm(given, axis=1)
        ok = length > 0  # zero normals in the file fall back to computed ones
        normals = normals.astype(np.float64)
        normals[ok] = given[ok] / length[ok, None]
    uvs = None
    for a, b in UV_NAMES:
        if a in column_of and b in column_of:
            uvs = np.stack([column(a), column(b)], axis=1)
            break
    return Mesh(
        positions=positions,
        normals=normals,
        uvs=uvs,
        triangles=triangles,
        triangle_material=np.zeros(len(triangles), dtype=np.int32),
        name=path.stem,
        source=src,
        normals_from_file=from_file,
    )
