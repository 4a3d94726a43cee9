"""glTF 2.0 reader: ``.gltf`` (JSON; buffers in files or ``data:`` URIs) and ``.glb``.

pygltflib parses the JSON into typed objects. The GLB container is split here and the
accessors are decoded here with NumPy, so every error names the JSON path, accessor,
buffer view or buffer at fault. What is read:

- every triangle primitive (modes TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN) of every mesh
  instance reachable from the default scene, with its nodes' transforms baked in; points
  and lines are skipped with one warning;
- POSITION, NORMAL (flat normals when a primitive has none, as the specification asks),
  TEXCOORD_0 and TANGENT, with sparse, normalized and interleaved accessors;
- the materials the primitives use, as :class:`FileMaterial`: base colour and opacity,
  the base colour and normal textures with their sampler's wrap and KHR_texture_transform.

Ignored: other texture coordinate sets, vertex colours, skins, morph targets, animations,
cameras, lights and every extension but KHR_texture_transform (a file that *requires*
another extension, other than a KHR_materials_* one, is refused).

Conventions, each checked numerically in tests/domain/test_gltf.py:

- File coordinates are scene coordinates: glTF's +Y up is kept, nothing is rotated.
- UVs: glTF puts v = 0 at the top of the image, the mesh at the bottom: v_mesh = 1 - v.
- Tangents: glTF's bitangent w · (N × T) is the normal map's +Y, the image's up, which is
  the direction of increasing v_mesh (glTF's w matches MikkTSpace run on v-up UVs; see
  KhronosGroup/glTF-Sample-Models#174). So the stored sign is w itself, times the sign of
  the node transform's determinant (a mirror flips the frame's handedness).
"""

from __future__ import annotations

import base64
import binascii
import json
import math
import os
import re
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, unquote_to_bytes, urlsplit

import numpy as np

from ..errors import MeshError, SceneWarning
from ..files import is_regular
from ..jsonio import load_json
from . import limits
from .model import IDENTITY_UV, FileMap, FileMaterial, Mesh
from .normals import FALLBACK_NORMAL, face_normals

_GLB_MAGIC = b"glTF"
_CHUNK_JSON, _CHUNK_BIN = 0x4E4F534A, 0x004E4942  # "JSON", "BIN\0" little-endian

_FLOAT = 5126
#: componentType -> (little-endian dtype, name).
_COMPONENTS = {
    5120: ("i1", "BYTE"),
    5121: ("u1", "UNSIGNED_BYTE"),
    5122: ("<i2", "SHORT"),
    5123: ("<u2", "UNSIGNED_SHORT"),
    5125: ("<u4", "UNSIGNED_INT"),
    _FLOAT: ("<f4", "FLOAT"),
}
_INDEX_COMPONENTS = (5121, 5123, 5125)
_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}

_TRIANGLES, _STRIP, _FAN = 4, 5, 6
_CLAMP_TO_EDGE = 33071
#: Top-level arrays whose entries must be JSON objects.
_ARRAYS = ("accessors", "bufferViews", "buffers", "images", "materials", "meshes", "nodes",
           "samplers", "scenes", "textures")
_SUPPORTED_REQUIRED = "KHR_texture_transform, KHR_materials_*"


@dataclass(frozen=True)
class _Rule:
    """What an accessor may hold for one use: its types, component types and normalization."""

    types: tuple[str, ...]
    components: tuple[int, ...]
    expected: str
    normalized_ints: bool = False  # integer components must be normalized (else must not be)


_RULES = {
    "POSITION": _Rule(("VEC3",), (_FLOAT,), "VEC3 of FLOAT"),
    "NORMAL": _Rule(("VEC3",), (_FLOAT,), "VEC3 of FLOAT"),
    "TANGENT": _Rule(("VEC4",), (_FLOAT,), "VEC4 of FLOAT"),
    "TEXCOORD_0": _Rule(("VEC2",), (_FLOAT, 5121, 5123),
                        "VEC2 of FLOAT, or of normalized UNSIGNED_BYTE or UNSIGNED_SHORT", True),
    "indices": _Rule(("SCALAR",), _INDEX_COMPONENTS,
                     "SCALAR of UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT"),
}


# --------------------------------------------------------------------------- the file


class _Gltf:
    """A parsed glTF document, its messages' names, and its buffers, read on first use."""

    def __init__(self, path: Path, doc, bin_chunk: bytes | None):
        self.src = str(path)
        self.label = f'"{path.name}"'
        self.folder = path.parent
        self.doc = doc
        self.bin_chunk = bin_chunk
        self._buffers: dict[int, memoryview] = {}

    def error(self, message: str, location: str | None = None) -> MeshError:
        """A MeshError naming this file and ``location`` (a JSON path)."""
        return MeshError(message, source=self.src, location=location)

    def warn(self, message: str) -> None:
        """A SceneWarning that starts with this file's name."""
        warnings.warn(f"{self.src}: {message}", SceneWarning, stacklevel=2)

    def item(self, array: str, index, loc: str):
        """``doc.<array>[index]``, where ``loc`` holds the reference to it."""
        items = getattr(self.doc, array) or []
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(items):
            expected = f"0..{len(items) - 1}" if items else f"none: the file has no {array}"
            raise self.error(f"expected an index into {array} ({expected}), found {index!r}",
                             loc)
        return items[index]

    def buffer(self, index, loc: str) -> memoryview:
        """The bytes of ``buffers[index]``: the GLB BIN chunk, a data: URI or a file."""
        buf = self.item("buffers", index, loc)
        if index in self._buffers:
            return self._buffers[index]
        bloc = f"buffers[{index}]"
        if buf.uri is None:
            if index != 0 or self.bin_chunk is None:
                raise self.error("expected a 'uri': only the first buffer of a .glb with a BIN "
                                 "chunk may leave it out", bloc)
            data = self.bin_chunk
        elif not isinstance(buf.uri, str):
            raise self.error(f"expected a string, found {buf.uri!r}", f"{bloc}.uri")
        elif buf.uri.startswith("data:"):
            data = _data_uri(self, buf.uri, f"{bloc}.uri")
        else:
            data = self._buffer_file(buf.uri, f"{bloc}.uri")
        declared = _int(self, buf.byteLength, f"{bloc}.byteLength", 1)
        if len(data) < declared:
            raise self.error(f"holds {len(data)} bytes; expected byteLength {declared}", bloc)
        self._buffers[index] = memoryview(data)[:declared]
        return self._buffers[index]

    def _buffer_file(self, uri: str, loc: str) -> bytes:
        name = _file_uri(uri)
        if name is None:
            raise self.error(f"expected a relative file name or a data: URI, found "
                             f"'{_short(uri)}'", loc)
        path = self.folder / name
        if not is_regular(path):
            raise self.error(f"buffer file '{name}' not found in {self.folder.resolve()}; "
                             "expected it beside the .gltf", loc)
        return limits.read_limited(path)

    def view(self, index, loc: str) -> memoryview:
        """The bytes of ``bufferViews[index]``, checked to lie inside its buffer."""
        bv = self.item("bufferViews", index, loc)
        vloc = f"bufferViews[{index}]"
        buf_index = _int(self, bv.buffer, f"{vloc}.buffer")
        data = self.buffer(buf_index, f"{vloc}.buffer")
        start = _int(self, bv.byteOffset or 0, f"{vloc}.byteOffset")
        length = _int(self, bv.byteLength, f"{vloc}.byteLength", 1)
        if start + length > len(data):
            raise self.error(f"out of range: bytes {start}..{start + length} of "
                             f"buffers[{buf_index}], which holds {len(data)} bytes; expected "
                             "the view inside its buffer", vloc)
        return data[start:start + length]


def _int(g: _Gltf, value, loc: str, minimum: int = 0) -> int:
    """``value`` as an int of at least ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise g.error(f"expected an integer >= {minimum}, found {value!r}", loc)
    return value


def _floats(g: _Gltf, value, n: int, loc: str, default=None) -> tuple[float, ...]:
    """``value`` as ``n`` finite numbers (``default`` when it is absent)."""
    if value is None and default is not None:
        return tuple(float(x) for x in default)
    ok = isinstance(value, (list, tuple)) and len(value) == n and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
        for x in value)
    if not ok:
        raise g.error(f"expected {n} finite numbers, found {_short(repr(value))}", loc)
    return tuple(float(x) for x in value)


def _short(text: str, n: int = 60) -> str:
    return text if len(text) <= n else text[:n] + "..."


def _data_uri(g: _Gltf, uri: str, loc: str) -> bytes:
    """The bytes of a ``data:[<type>][;base64],<data>`` URI."""
    header, sep, payload = uri[5:].partition(",")
    if not sep:
        raise g.error("malformed data: URI; expected data:[<type>][;base64],<data>", loc)
    if not header.endswith(";base64"):
        return unquote_to_bytes(payload)
    try:
        return base64.b64decode("".join(payload.split()), validate=True)
    except (binascii.Error, ValueError) as exc:
        raise g.error(f"bad base64 in data: URI ({exc}); expected base64 text", loc) from None


def _file_uri(uri: str) -> str | None:
    """The file name in a relative (or ``file:``) URI, percent-decoded; None for a URL."""
    scheme = re.match(r"([A-Za-z][A-Za-z0-9+.-]*):", uri)
    if scheme and len(scheme.group(1)) > 1:  # one letter: a Windows drive, not a scheme
        if scheme.group(1).lower() != "file":
            return None
        return unquote(urlsplit(uri).path)
    return unquote(uri)


# --------------------------------------------------------------------------- parsing


def _split_glb(src: str, data: bytes) -> tuple[bytes, bytes | None]:
    """The JSON chunk and the BIN chunk (or None) of a GLB container."""
    def fail(message, location=None):
        return MeshError(message, source=src, location=location)

    if len(data) < 12:
        raise fail(f"truncated GLB header: expected 12 bytes, found {len(data)}")
    magic, version, length = data[:4], *struct.unpack("<II", data[4:12])
    if magic != _GLB_MAGIC:
        raise fail(f"bad GLB magic: expected b'glTF', found {magic!r}")
    if version != 2:
        raise fail(f"unsupported GLB container version {version}; expected 2 (glTF 2.0)")
    if length > len(data):
        raise fail(f"truncated GLB: the header says {length} bytes, found {len(data)}")
    chunks, at = [], 12
    while at < length:
        if at + 8 > length:
            raise fail(f"truncated chunk header at byte {at}; expected 8 bytes",
                       f"GLB chunk {len(chunks)}")
        size, kind = struct.unpack("<II", data[at:at + 8])
        if at + 8 + size > length:
            raise fail(f"chunk of {size} bytes at byte {at} runs past the end of the file "
                       f"({length} bytes)", f"GLB chunk {len(chunks)}")
        chunks.append((kind, data[at + 8:at + 8 + size]))
        at += 8 + size
    if not chunks or chunks[0][0] != _CHUNK_JSON:
        found = f"type 0x{chunks[0][0]:08x}" if chunks else "no chunk"
        raise fail(f"expected a JSON chunk first, found {found}", "GLB chunk 0")
    bins = [body for kind, body in chunks[1:] if kind == _CHUNK_BIN]
    return chunks[0][1], (bins[0] if bins else None)  # other chunk types are ignored


def _decode_json(src: str, text: bytes) -> dict:
    """The glTF JSON object, its asset version and required extensions checked."""
    try:
        text.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MeshError(f"not UTF-8 text ({exc.reason} at byte {exc.start}); expected glTF "
                        "JSON or a .glb", source=src) from None
    # Bounded: nesting depth, number digits and size, each refused in one line.
    raw = load_json(text.removeprefix(b"\xef\xbb\xbf"), source=src, error=MeshError,
                    max_bytes=limits.MAX_FILE_BYTES, what="glTF JSON")
    if not isinstance(raw, dict):
        raise MeshError(f"expected a JSON object, found {type(raw).__name__}", source=src)
    asset = raw.get("asset")
    version = asset.get("version") if isinstance(asset, dict) else None
    if not isinstance(version, str) or not re.fullmatch(r"2\.\d+", version):
        raise MeshError(f"unsupported glTF version {version!r}; expected '2.0' (2.x)",
                        source=src, location="asset.version")
    min_version = asset.get("minVersion")
    if min_version is not None and min_version != "2.0":
        raise MeshError(f"unsupported minVersion {min_version!r}; expected '2.0'",
                        source=src, location="asset.minVersion")
    required = raw.get("extensionsRequired") or []
    for i, name in enumerate(required if isinstance(required, list) else [required]):
        if name != "KHR_texture_transform" and not str(name).startswith("KHR_materials_"):
            raise MeshError(f"the file requires extension '{name}', which is not supported; "
                            f"expected only {_SUPPORTED_REQUIRED}", source=src,
                            location=f"extensionsRequired[{i}]")
    for key in _ARRAYS:
        value = raw.get(key, [])
        if not isinstance(value, list):
            raise MeshError(f"expected an array, found {type(value).__name__}", source=src,
                            location=key)
        for i, entry in enumerate(value):
            if not isinstance(entry, dict):
                raise MeshError(f"expected an object, found {type(entry).__name__}",
                                source=src, location=f"{key}[{i}]")
    return raw


def _load(path: Path) -> _Gltf:
    """Read and parse the file (JSON or GLB)."""
    from pygltflib import GLTF2

    src = str(path)
    data = limits.read_limited(path)
    bin_chunk = None
    if data[:4] == _GLB_MAGIC or path.suffix.lower() == ".glb":
        text, bin_chunk = _split_glb(src, data)
    else:
        text = data
    raw = _decode_json(src, text)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            doc = GLTF2.gltf_from_json(json.dumps(raw))
    except (TypeError, ValueError, KeyError, AttributeError, IndexError) as exc:
        raise MeshError(f"malformed glTF: {exc}; expected the glTF 2.0 schema",
                        source=src) from None
    return _Gltf(path, doc, bin_chunk)


# --------------------------------------------------------------------------- accessors


def _describe(kind, ctype, normalized: bool) -> str:
    name = _COMPONENTS.get(ctype, (None, f"componentType {ctype!r}"))[1]
    return f"{kind} of {'normalized ' if normalized else ''}{name}"


def _elements(g: _Gltf, view, offset, count: int, width: int, dtype: np.dtype, loc: str,
              strided: bool = True) -> np.ndarray:
    """A (count, width) view of ``count`` elements in a buffer view, range-checked."""
    data = g.view(view, f"{loc}.bufferView")
    offset = _int(g, offset or 0, f"{loc}.byteOffset")
    element = width * dtype.itemsize
    stride = element
    bv_stride = g.doc.bufferViews[view].byteStride
    if strided and bv_stride is not None:
        stride = _int(g, bv_stride, f"bufferViews[{view}].byteStride", 1)
        if stride < element:
            raise g.error(f"byteStride {stride} is less than the {element}-byte elements of "
                          f"{loc}; expected at least {element}", f"bufferViews[{view}].byteStride")
    end = offset + stride * (count - 1) + element
    if end > len(data):
        raise g.error(f"out of range: its {count} elements of {element} bytes (stride "
                      f"{stride}) from byteOffset {offset} end at byte {end}, beyond the "
                      f"{len(data)} bytes of bufferViews[{view}]; expected them inside it", loc)
    # Element i starts at offset + i·stride; unaligned views are fine for NumPy.
    return np.ndarray((count, width), dtype, buffer=data, offset=offset,
                      strides=(stride, dtype.itemsize))


def _sparse(g: _Gltf, sparse, values: np.ndarray, loc: str) -> np.ndarray:
    """``values`` with the sparse substitutions of an accessor applied."""
    sloc = f"{loc}.sparse"
    n = _int(g, sparse.count, f"{sloc}.count", 1)
    if sparse.indices is None or sparse.values is None:
        raise g.error("expected 'indices' and 'values'", sloc)
    ictype = sparse.indices.componentType
    if ictype not in _INDEX_COMPONENTS:
        raise g.error(f"expected UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT, found "
                      f"{_describe('SCALAR', ictype, False)}", f"{sloc}.indices.componentType")
    idx = _elements(g, sparse.indices.bufferView, sparse.indices.byteOffset, n, 1,
                    np.dtype(_COMPONENTS[ictype][0]), f"{sloc}.indices", strided=False)
    idx = idx[:, 0].astype(np.int64)
    new = _elements(g, sparse.values.bufferView, sparse.values.byteOffset, n,
                    values.shape[1], values.dtype, f"{sloc}.values", strided=False)
    if idx.max() >= len(values):
        bad = int(np.argmax(idx >= len(values)))
        raise g.error(f"index {idx[bad]} (entry {bad}) is out of range; expected "
                      f"0..{len(values) - 1}", f"{sloc}.indices")
    out = np.array(values)  # a writable copy
    out[idx] = new
    return out


def _accessor(g: _Gltf, index, use: str, loc: str) -> np.ndarray:
    """Accessor ``index``, referenced at ``loc`` for ``use`` (a key of ``_RULES``), decoded.

    Returns (count, width) float64, normalized integers mapped to [0, 1] (unsigned) or
    [-1, 1] (signed); indices as a (count,) int64 array.
    """
    acc = g.item("accessors", index, loc)
    aloc = f"accessors[{index}]"
    rule = _RULES[use]
    ctype, kind, norm = acc.componentType, acc.type, bool(acc.normalized)
    is_int = ctype != _FLOAT
    if (kind not in rule.types or ctype not in rule.components
            or norm != (is_int and rule.normalized_ints)):
        raise g.error(f"{use} accessor: expected {rule.expected}, found "
                      f"{_describe(kind, ctype, norm)}", f"{loc} ({aloc})")
    count = _int(g, acc.count, f"{aloc}.count", 1)
    dtype, width = np.dtype(_COMPONENTS[ctype][0]), _WIDTHS[kind]
    if acc.bufferView is None:
        most = 3 * limits.MAX_TRIANGLES  # no bytes back it: bound what it may allocate
        if count > most:
            raise g.error(f"{count} elements with no bufferView; expected at most {most}",
                          aloc)
        values = np.zeros((count, width), dtype)
    else:
        values = _elements(g, acc.bufferView, acc.byteOffset, count, width, dtype, aloc)
    if acc.sparse is not None:
        values = _sparse(g, acc.sparse, values, aloc)
    if use == "indices":
        return values[:, 0].astype(np.int64)
    out = values.astype(np.float64)
    if norm:  # unsigned: x / (2^b - 1); signed: max(x / (2^(b-1) - 1), -1)
        out /= np.iinfo(dtype).max
        np.maximum(out, -1.0, out=out)
    if not np.isfinite(out).all():
        raise g.error(f"{use}: expected finite numbers, found nan or inf", f"{loc} ({aloc})")
    return out


def _count(g: _Gltf, index, loc: str) -> int:
    """The element count of accessor ``index`` (for the triangle bound)."""
    acc = g.item("accessors", index, loc)
    return _int(g, acc.count, f"accessors[{index}].count", 1)


# --------------------------------------------------------------------------- scene graph


def _quaternion(g: _Gltf, q: tuple[float, ...], loc: str) -> np.ndarray:
    """The rotation matrix of a unit quaternion (x, y, z, w)."""
    length = math.sqrt(sum(c * c for c in q))
    if length == 0:
        raise g.error("expected a unit quaternion [x, y, z, w], found length 0", loc)
    x, y, z, w = (c / length for c in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _local_matrix(g: _Gltf, node, loc: str) -> np.ndarray:
    """A node's 4x4 local transform: its column-major ``matrix``, else T·R·S."""
    if node.matrix is not None:
        return np.array(_floats(g, node.matrix, 16, f"{loc}.matrix")).reshape(4, 4).T
    t = _floats(g, node.translation, 3, f"{loc}.translation", (0, 0, 0))
    q = _floats(g, node.rotation, 4, f"{loc}.rotation", (0, 0, 0, 1))
    s = _floats(g, node.scale, 3, f"{loc}.scale", (1, 1, 1))
    m = np.eye(4)
    m[:3, :3] = _quaternion(g, q, f"{loc}.rotation") * np.array(s)  # R · diag(s)
    m[:3, 3] = t
    return m


def _roots(g: _Gltf) -> list[tuple[int, str]]:
    """The root nodes to draw, each with the JSON path that names it."""
    doc = g.doc
    if doc.scene is not None or doc.scenes:
        s = 0 if doc.scene is None else doc.scene
        scene = g.item("scenes", s, "scene")
        nodes = scene.nodes or []
        return [(n, f"scenes[{s}].nodes[{k}]") for k, n in enumerate(nodes)]
    children = {c for node in doc.nodes for c in (node.children or []) if isinstance(c, int)}
    return [(n, f"nodes[{n}]") for n in range(len(doc.nodes)) if n not in children]


def _instances(g: _Gltf) -> list[tuple[int, np.ndarray, str]]:
    """(mesh index, world matrix, node path) of each mesh drawn, depth first, parents first."""
    out, seen = [], set()
    stack = [(n, np.eye(4), ref) for n, ref in reversed(_roots(g))]
    while stack:
        n, parent, ref = stack.pop()
        node = g.item("nodes", n, ref)
        if n in seen:
            raise g.error(f"nodes[{n}] is reached a second time; expected the nodes to form "
                          "trees (one parent each, no cycles)", ref)
        seen.add(n)
        loc = f"nodes[{n}]"
        world = parent @ _local_matrix(g, node, loc)  # parent first: world = P · local
        if node.mesh is not None:
            g.item("meshes", node.mesh, f"{loc}.mesh")
            out.append((node.mesh, world, loc))
        children = node.children or []
        if not isinstance(children, list):
            raise g.error(f"expected an array of node indices, found {children!r}",
                          f"{loc}.children")
        stack.extend((c, world, f"{loc}.children[{k}]")
                     for k, c in reversed(list(enumerate(children))))
    return out


# --------------------------------------------------------------------------- primitives


@dataclass
class _Local:
    """One primitive's vertices in its mesh's space and its counter-clockwise triangles."""

    positions: np.ndarray  # (n, 3) float64
    normals: np.ndarray | None  # (n, 3)
    uvs: np.ndarray | None  # (n, 2), v up
    tangents: np.ndarray | None  # (n, 4): xyz and the handedness w
    triangles: np.ndarray  # (m, 3) int64
    indexed: bool
    material: int | None


@dataclass
class _Piece:
    """One primitive instance, in scene space, ready to be appended to the mesh."""

    positions: np.ndarray
    normals: np.ndarray
    normals_from_file: bool
    uvs: np.ndarray | None
    tangents: np.ndarray | None  # (n, 3)
    signs: np.ndarray | None  # (n,) ±1
    triangles: np.ndarray
    material: int | None


def _mode(g: _Gltf, prim, loc: str) -> int:
    mode = _TRIANGLES if prim.mode is None else prim.mode
    if isinstance(mode, bool) or mode not in range(7):
        raise g.error(f"expected a primitive mode 0..6, found {mode!r}", f"{loc}.mode")
    return mode


def _triangle_bound(g: _Gltf, prim, loc: str) -> int:
    """How many triangles a primitive gives at most (0 for points and lines)."""
    mode = _mode(g, prim, loc)
    if mode < _TRIANGLES:
        return 0
    if prim.indices is not None:
        n = _count(g, prim.indices, f"{loc}.indices")
    else:
        position = getattr(prim.attributes, "POSITION", None)
        n = 0 if position is None else _count(g, position, f"{loc}.attributes.POSITION")
    return n // 3 if mode == _TRIANGLES else max(n - 2, 0)


def _assemble(idx: np.ndarray, mode: int, g: _Gltf, loc: str) -> np.ndarray:
    """Triangles from an index list by mode, counter-clockwise as the file winds them."""
    n = len(idx)
    if mode == _TRIANGLES:
        if n % 3:
            raise g.error(f"TRIANGLES: expected a multiple of 3 vertices, found {n}", loc)
        return idx.reshape(-1, 3)
    if n < 3:
        return np.zeros((0, 3), np.int64)
    if mode == _STRIP:
        # Triangle i is (v_i, v_i+1, v_i+2), its last two swapped when i is odd.
        tri = np.stack([idx[:-2], idx[1:-1], idx[2:]], axis=1)
        tri[1::2, 1:] = tri[1::2, 2:0:-1]
        # Repeated indices join strips; those zero-area triangles are dropped.
        keep = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])
        return tri[keep]
    # Fan: triangle i is (v_i+1, v_i+2, v_0).
    return np.stack([idx[1:-1], idx[2:], np.full(n - 2, idx[0])], axis=1)


def _attribute(g: _Gltf, prim, name: str, loc: str, n: int | None) -> np.ndarray | None:
    """A vertex attribute, None when the primitive lacks it; ``n`` rows like POSITION."""
    index = getattr(prim.attributes, name, None)
    if index is None:
        return None
    aloc = f"{loc}.attributes.{name}"
    values = _accessor(g, index, name, aloc)
    if n is not None and len(values) != n:
        raise g.error(f"{len(values)} elements; expected {n} like POSITION",
                      f"{aloc} (accessors[{index}])")
    return values


def _read_primitive(g: _Gltf, prim, mode: int, loc: str) -> _Local:
    """Decode one triangle primitive (in its mesh's space)."""
    if prim.attributes is None or getattr(prim.attributes, "POSITION", None) is None:
        raise g.error("missing POSITION; expected a POSITION accessor",
                      f"{loc}.attributes")
    positions = _attribute(g, prim, "POSITION", loc, None)
    n = len(positions)
    normals = _attribute(g, prim, "NORMAL", loc, n)
    uvs = _attribute(g, prim, "TEXCOORD_0", loc, n)
    # Tangents without normals are ignored, as the specification says.
    tangents = None if normals is None else _attribute(g, prim, "TANGENT", loc, n)
    if uvs is not None:
        uvs[:, 1] = 1.0 - uvs[:, 1]  # glTF v runs down the image; the mesh's v runs up
    if prim.indices is None:
        idx = np.arange(n, dtype=np.int64)
    else:
        idx = _accessor(g, prim.indices, "indices", f"{loc}.indices")
        if len(idx) and idx.max() >= n:
            bad = int(np.argmax(idx >= n))
            raise g.error(f"index {idx[bad]} (entry {bad}) is out of range; expected 0..{n - 1} "
                          f"for the {n} vertices of POSITION",
                          f"{loc}.indices (accessors[{prim.indices}])")
    if prim.material is not None:
        g.item("materials", prim.material, f"{loc}.material")
    return _Local(positions, normals, uvs, tangents, _assemble(idx, mode, g, loc),
                  prim.indices is not None, prim.material)


def _unit(v: np.ndarray, fallback) -> np.ndarray:
    """Rows scaled to unit length; zero rows become ``fallback``."""
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(length > 0, v / np.where(length > 0, length, 1.0), np.asarray(fallback))


def _weld(piece: _Piece) -> _Piece:
    """Merge vertices whose every attribute is equal (for non-indexed primitives)."""
    cols = [piece.positions, piece.normals]
    if piece.uvs is not None:
        cols.append(piece.uvs)
    if piece.tangents is not None:
        cols += [piece.tangents, piece.signs[:, None]]
    rows = np.ascontiguousarray(np.concatenate(cols, axis=1))
    _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)  # keep the vertices in file order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    keep = first[order]

    def take(a):
        return None if a is None else a[keep]

    return _Piece(piece.positions[keep], piece.normals[keep], piece.normals_from_file,
                  take(piece.uvs), take(piece.tangents), take(piece.signs),
                  rank[inverse.reshape(-1)][piece.triangles], piece.material)


def _flat(positions: np.ndarray, uvs, triangles: np.ndarray, material) -> _Piece:
    """Unshared corners with their face normal: glTF's flat normals (no NORMAL given)."""
    corners = triangles.reshape(-1)
    nrm = face_normals(positions, triangles).astype(np.float64)
    nrm[~nrm.any(axis=1)] = FALLBACK_NORMAL  # zero-area faces
    return _Piece(positions[corners], np.repeat(nrm, 3, axis=0), False,
                  None if uvs is None else uvs[corners], None, None,
                  np.arange(len(corners), dtype=np.int64).reshape(-1, 3), material)


def _place(g: _Gltf, local: _Local, world: np.ndarray, node_loc: str) -> _Piece:
    """A primitive instance in scene space: p' = L p + t, n' ∝ L⁻ᵀ n, t' ∝ L t."""
    lin, shift = world[:3, :3], world[:3, 3]
    det = float(np.linalg.det(lin))
    positions = local.positions @ lin.T + shift
    if not np.isfinite(positions).all():
        raise g.error("positions are not finite after the node transforms; expected finite "
                      "numbers", node_loc)
    triangles = local.triangles
    if det < 0:  # a mirror turns counter-clockwise faces clockwise: swap two corners
        triangles = triangles[:, [0, 2, 1]]
    if local.normals is None:
        return _flat(positions, local.uvs, triangles, local.material)
    inv = np.linalg.pinv(lin)  # the inverse where it exists
    normals = _unit(local.normals @ inv, FALLBACK_NORMAL)  # rows: n' = (L⁻ᵀ n)ᵀ = nᵀ L⁻¹
    tangents = signs = None
    if local.tangents is not None:
        tangents = _unit(local.tangents[:, :3] @ lin.T, (1.0, 0.0, 0.0))
        # bitangent = w (n × t) is the direction of increasing v_mesh; a mirror (det < 0)
        # reverses n × t relative to the mapped bitangent, so the sign flips with it.
        signs = np.where(local.tangents[:, 3] < 0, -1.0, 1.0) * (-1.0 if det < 0 else 1.0)
    piece = _Piece(positions, normals, True, local.uvs, tangents, signs, triangles,
                   local.material)
    return piece if local.indexed else _weld(piece)


# --------------------------------------------------------------------------- materials


def _khr_affine(offset, rotation: float, scale) -> tuple[float, ...]:
    """KHR_texture_transform as the mesh's v-up UV affine (a, b, c, d, e, f).

    In glTF's v-down UV space the extension maps uv to M·uv with M = T(offset)·R·S(scale),
    R = [[cos, sin], [-sin, cos]] (counter-clockwise with v down; the extension's GLSL
    listing has it transposed, KhronosGroup/glTF#1563, and its worked example and the
    sample model agree with this one). With F(u, v) = (u, 1 - v), the mesh's lookup
    is F·M·F: flip to glTF space, transform, flip back.
    """
    c, s = math.cos(rotation), math.sin(rotation)
    m = (np.array([[1, 0, offset[0]], [0, 1, offset[1]], [0, 0, 1]])
         @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
         @ np.diag([scale[0], scale[1], 1.0]))
    f = np.array([[1.0, 0, 0], [0, -1, 1], [0, 0, 1]])  # F = F⁻¹
    a = f @ m @ f
    return tuple(float(x) for x in (a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2]))


def _uv_transform(g: _Gltf, info, loc: str) -> tuple[float, ...]:
    """The UV affine of a textureInfo: its KHR_texture_transform, else the identity."""
    ext = (info.extensions or {}).get("KHR_texture_transform")
    if ext is None:
        return IDENTITY_UV
    eloc = f"{loc}.extensions.KHR_texture_transform"
    if not isinstance(ext, dict):
        raise g.error(f"expected an object, found {_short(repr(ext))}", eloc)
    offset = _floats(g, ext.get("offset"), 2, f"{eloc}.offset", (0.0, 0.0))
    (rotation,) = _floats(g, [ext.get("rotation", 0.0)], 1, f"{eloc}.rotation")
    scale = _floats(g, ext.get("scale"), 2, f"{eloc}.scale", (1.0, 1.0))
    if ext.get("texCoord", 0) != 0:
        g.warn(f"{eloc}.texCoord: TEXCOORD_{ext['texCoord']} is ignored; only TEXCOORD_0 is "
               "read")
    return _khr_affine(offset, rotation, scale)


def _image(g: _Gltf, index: int, loc: str) -> tuple[str | None, bytes | None]:
    """(path as written, None) or (None, embedded bytes) of ``images[index]``."""
    image = g.item("images", index, loc)
    iloc = f"images[{index}]"
    if image.bufferView is not None:
        return None, bytes(g.view(image.bufferView, f"{iloc}.bufferView"))
    if not isinstance(image.uri, str):
        raise g.error(f"expected a 'uri' or a 'bufferView', found {image.uri!r}", iloc)
    if image.uri.startswith("data:"):
        return None, _data_uri(g, image.uri, f"{iloc}.uri")
    name = _file_uri(image.uri)
    if name is None:
        g.warn(f"{iloc}.uri: '{_short(image.uri)}' is not a file; its texture is ignored")
    return name, None


def _texture(g: _Gltf, info, loc: str) -> FileMap | None:
    """The FileMap of a textureInfo (None when it has none, or no image we can read)."""
    if info is None:
        return None
    tex_index = info.index
    texture = g.item("textures", tex_index, f"{loc}.index")
    if (info.texCoord or 0) != 0:
        g.warn(f"{loc}.texCoord: TEXCOORD_{info.texCoord} is not read; TEXCOORD_0 is used")
    uv = _uv_transform(g, info, loc)
    if texture.source is None:
        g.warn(f"textures[{tex_index}] has no source image (an extension's format?); "
               f"{loc} is ignored")
        return None
    path, data = _image(g, texture.source, f"textures[{tex_index}].source")
    if path is None and data is None:
        return None
    wrap = "repeat"
    if texture.sampler is not None:
        sampler = g.item("samplers", texture.sampler, f"textures[{tex_index}].sampler")
        if _CLAMP_TO_EDGE in (sampler.wrapS, sampler.wrapT):
            wrap = "clamp"
    return FileMap(path=path, data=data, uv=uv, wrap=wrap, where=f"{g.label} {loc}")


def _material(g: _Gltf, index: int, name: str) -> FileMaterial:
    """``materials[index]`` as a FileMaterial called ``name``."""
    mat = g.doc.materials[index]
    loc = f"materials[{index}]"
    pbr = mat.pbrMetallicRoughness
    ploc = f"{loc}.pbrMetallicRoughness"
    # glTF's default baseColorFactor is opaque white.
    factor = _floats(g, None if pbr is None else pbr.baseColorFactor, 4,
                     f"{ploc}.baseColorFactor", (1.0, 1.0, 1.0, 1.0))
    normal = mat.normalTexture
    scale = None
    if normal is not None:
        (scale,) = _floats(g, [1.0 if normal.scale is None else normal.scale], 1,
                           f"{loc}.normalTexture.scale")
    # Specular colour and shininess stay None: metallic-roughness has no Blinn-Phong
    # specular term to translate, so the scene's defaults apply.
    return FileMaterial(
        name=name,
        base_color=factor[:3],
        opacity=factor[3],
        diffuse_map=None if pbr is None else _texture(g, pbr.baseColorTexture,
                                                      f"{ploc}.baseColorTexture"),
        normal_map=_texture(g, normal, f"{loc}.normalTexture"),
        normal_scale=scale,
        base_dir=str(g.folder.resolve()),
        where=f"{g.label} {loc}",
    )


def _unique(name: str, taken: set[str]) -> str:
    """``name``, or ``name_1``, ``name_2``, ... when it is taken."""
    out, k = name, 0
    while out in taken:
        k += 1
        out = f"{name}_{k}"
    taken.add(out)
    return out


def _materials(g: _Gltf, used: list[int | None]) -> tuple[tuple[FileMaterial, ...], dict]:
    """The materials the primitives use (glTF order, then "default") and their slots."""
    taken: set[str] = set()
    slots: dict[int | None, int] = {}
    out = []
    for index in sorted({u for u in used if u is not None}):
        name = g.doc.materials[index].name
        if not isinstance(name, str) or not name:
            name = f"material_{index}"
        slots[index] = len(out)
        out.append(_material(g, index, _unique(name, taken)))
    if None in used:
        slots[None] = len(out)
        out.append(FileMaterial(name=_unique("default", taken), where=g.label))
    return tuple(out), slots


# --------------------------------------------------------------------------- the reader


def _pieces(g: _Gltf) -> list[_Piece]:
    """Every triangle primitive instance of the default scene, in scene space."""
    instances = _instances(g)
    bound = 0
    for mesh_index, _, _ in instances:
        mesh = g.doc.meshes[mesh_index]
        for p, prim in enumerate(mesh.primitives or []):
            bound += _triangle_bound(g, prim, f"meshes[{mesh_index}].primitives[{p}]")
    limits.check_triangles(bound, g.src)
    cache: dict[tuple[int, int], _Local] = {}  # a mesh drawn twice is decoded once
    pieces, skipped = [], 0
    for mesh_index, world, node_loc in instances:
        for p, prim in enumerate(g.doc.meshes[mesh_index].primitives or []):
            loc = f"meshes[{mesh_index}].primitives[{p}]"
            mode = _mode(g, prim, loc)
            if mode < _TRIANGLES:
                skipped += 1
                continue
            if (mesh_index, p) not in cache:
                cache[mesh_index, p] = _read_primitive(g, prim, mode, loc)
            pieces.append(_place(g, cache[mesh_index, p], world, node_loc))
    if skipped:
        g.warn(f"skipped {skipped} primitive(s) of points or lines (modes 0-3); only "
               "triangles are read")
    if not sum(len(pc.triangles) for pc in pieces):
        raise g.error("no triangles; expected at least one mesh primitive of mode TRIANGLES, "
                      "TRIANGLE_STRIP or TRIANGLE_FAN reachable from the scene"
                      + (f" (found only {skipped} of points or lines)" if skipped else ""))
    return pieces


def read_gltf(path: str | os.PathLike) -> Mesh:
    """Read a glTF 2.0 file (``.gltf`` or ``.glb``) into one triangle mesh.

    Parameters
    ----------
    path : path-like
        A ``.gltf`` (JSON; buffers in ``.bin`` files beside it, ``data:`` URIs) or a
        ``.glb`` (binary container; buffers in its BIN chunk or as above).

    Returns
    -------
    Mesh
        Every triangle primitive reachable from the default scene, in scene coordinates
        (node transforms applied, +Y up kept). ``uvs`` are TEXCOORD_0 with v flipped
        (v = 0 at the bottom of the image), None when no primitive has them (0 where
        some lack them). Primitives without NORMAL get flat normals (unshared corners);
        ``normals_from_file`` is True when every primitive has NORMAL. Stored tangent
        frames come with it when every primitive has TANGENT (and NORMAL). Materials:
        one :class:`FileMaterial` per glTF material used, then ``"default"`` for
        primitives without one.

    Raises
    ------
    MeshError
        Unreadable or oversized file, not JSON or not a GLB, a version other than 2.x, a
        required extension that is not supported, a reference or accessor out of range,
        an accessor of the wrong type, a missing buffer file, or no triangles. The
        message names the file and the JSON path (``meshes[0].primitives[1].indices``,
        ``accessors[3]``) at fault.
    """
    path = Path(path)
    g = _load(path)
    pieces = _pieces(g)
    materials, slots = _materials(g, [pc.material for pc in pieces])
    starts = np.cumsum([0] + [len(pc.positions) for pc in pieces])
    has_uvs = any(pc.uvs is not None for pc in pieces)
    has_frames = all(pc.tangents is not None for pc in pieces)

    def cat(field, width):
        parts = [getattr(pc, field) for pc in pieces]
        return np.concatenate([np.zeros((len(pc.positions), width)) if a is None else a
                               for pc, a in zip(pieces, parts, strict=True)])

    normals = cat("normals", 3)
    tangents = cat("tangents", 3) if has_frames else None
    signs = np.concatenate([pc.signs for pc in pieces]) if has_frames else None
    return Mesh(
        positions=cat("positions", 3),
        normals=normals,
        uvs=cat("uvs", 2) if has_uvs else None,
        triangles=np.concatenate([pc.triangles + s for pc, s in zip(pieces, starts,
                                                                   strict=False)]),
        triangle_material=np.concatenate(
            [np.full(len(pc.triangles), slots[pc.material]) for pc in pieces]),
        materials=materials,
        name=path.stem,
        source=str(path),
        normals_from_file=all(pc.normals_from_file for pc in pieces),
        tangents=tangents,
        bitangents=None if tangents is None else signs[:, None] * np.cross(normals, tangents),
        tangent_signs=signs,
    )
