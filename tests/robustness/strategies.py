"""Hypothesis strategies for hostile files: grammar-based text and mutations of real files.

The grammar strategies produce mostly well-formed statements with hostile values (NaN,
1e39, index 0, negative and out-of-range indices, odd white space, CR line ends,
continuations, junk tokens); :func:`mutated` applies byte-level edits (delete, duplicate,
insert, flip, truncate, splice) to a seed file drawn from real ones. For the bounded JSON
reader and the scene ranges, :func:`hostile_json_text` splices long integers, numbers
beyond a double and deep nesting into a real document's text, and
:func:`huge_number_mutation` replaces its numbers with finite but absurd ones.
"""

from __future__ import annotations

import copy
import json
import os

from hypothesis import settings
from hypothesis import strategies as st

#: Examples per fuzzer: small by default (CI), ``CRYSTAL_STUDIO_FUZZ_EXAMPLES`` for long runs.
FUZZ_EXAMPLES = int(os.environ.get("CRYSTAL_STUDIO_FUZZ_EXAMPLES", "150"))


def fuzz_settings(scale: float = 1.0, **kw):
    """Settings of a fuzzer: ``scale`` × FUZZ_EXAMPLES examples, no deadline flakes."""
    from hypothesis import HealthCheck

    return settings(
        max_examples=max(10, int(FUZZ_EXAMPLES * scale)),
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                               HealthCheck.function_scoped_fixture],
        derandomize=os.environ.get("CRYSTAL_STUDIO_FUZZ_RANDOM") != "1",
        database=None,
        **kw,
    )


# --- numbers and tokens ---------------------------------------------------------------

_HOSTILE_NUMBER = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64).map(repr),
    st.integers(-(10**12), 10**12).map(str),
    st.sampled_from(["nan", "inf", "-inf", "1e39", "-1e39", "1e-45", "0x10", "1_0", "1e",
                     ".", "-", "+1", "1.5.2", "١", "", "NaN", "Infinity", "3.4028235e38"]),
)
_PLAIN_NUMBER = st.one_of(
    st.integers(-3, 3).map(str),
    st.floats(-10, 10, allow_nan=False).map(lambda x: f"{x:.4g}"),
)
#: Mostly plain coordinates, one in eight hostile.
_NUMBER_TEXT = st.integers(0, 7).flatmap(lambda k: _HOSTILE_NUMBER if k == 0 else _PLAIN_NUMBER)
_JUNK = st.text(alphabet=st.characters(codec="utf-8", exclude_categories=["Cs"]),
                max_size=8)
_INDEX = st.integers(0, 9).flatmap(
    lambda k: st.sampled_from([0, 2**31, -(2**31), 10**20, 13, -7]) if k == 0
    else st.integers(-3, -1) if k == 1 else st.integers(1, 5))


@st.composite
def _corner(draw) -> str:
    v = draw(_INDEX)
    form = draw(st.sampled_from(["v"] * 6 + ["v/t"] * 3 + ["v//n"] * 2 + ["v/t/n"] * 3
                                + ["v/", "/t", "v/t/", "junk"]))
    t, n = draw(_INDEX), draw(_INDEX)
    if form == "junk":
        return draw(_JUNK) or "x"
    return form.replace("v", str(v)).replace("t", str(t)).replace("n", str(n))


@st.composite
def _obj_line(draw) -> str:
    kind = draw(st.sampled_from(
        ["v"] * 8 + ["vt"] * 3 + ["vn"] * 3 + ["f"] * 8 + ["usemtl", "mtllib", "o", "g", "s",
                                                          "#", "", "junk", "vp", "l", "unknown"]))
    if kind in ("v", "vt", "vn", "vp"):
        usual = {"v": 3, "vt": 2, "vn": 3, "vp": 2}[kind]
        n = draw(st.sampled_from([usual] * 6 + [0, 1, 2, 4, 5]))
        return " ".join([kind, *draw(st.lists(_NUMBER_TEXT, min_size=n, max_size=n))])
    if kind in ("f", "l"):
        n = draw(st.sampled_from([3] * 5 + [4] * 3 + [5, 6, 7, 0, 1, 2]))
        return " ".join([kind, *draw(st.lists(_corner(), min_size=n, max_size=n))])
    if kind in ("usemtl", "mtllib", "o", "g", "s", "unknown"):
        return " ".join([kind, *draw(st.lists(_JUNK, max_size=3))])
    if kind == "#":
        return "# " + draw(_JUNK)
    if kind == "junk":
        return draw(_JUNK)
    return ""


@st.composite
def _good_obj_line(draw) -> str:
    kind = draw(st.sampled_from(["v", "v", "vt", "vn", "f", "f", "f", "g", "#"]))
    if kind == "v":
        return "v " + " ".join(draw(st.lists(_PLAIN_NUMBER, min_size=3, max_size=3)))
    if kind == "vt":
        return "vt " + " ".join(draw(st.lists(_PLAIN_NUMBER, min_size=2, max_size=2)))
    if kind == "vn":
        return "vn " + " ".join(draw(st.lists(_PLAIN_NUMBER, min_size=3, max_size=3)))
    if kind == "f":
        form = draw(st.sampled_from(["{v}", "{v}/{v}", "{v}//{v}", "{v}/{v}/{v}"]))
        n = draw(st.integers(3, 6))
        idx = st.one_of(st.integers(1, 3), st.integers(-3, -1))
        return "f " + " ".join(form.format(v=draw(idx)) for _ in range(n))
    if kind == "g":
        return "g part"
    return "# comment"


@st.composite
def obj_text(draw) -> bytes:
    """An OBJ file of mostly plausible statements, a few of them hostile."""
    # Valid geometry first, so faces have something to index (1..3, -3..-1).
    head = ["v 0 0 0", "v 1 0 0", "v 0 1 0", "vt 0 0", "vt 1 0", "vt 0 1", "vn 0 0 1",
            "vn 0 1 0", "vn 1 0 0"] if draw(st.integers(0, 7)) else []
    line = st.integers(0, 15).flatmap(lambda k: _obj_line() if k == 0 else _good_obj_line())
    lines = head + draw(st.lists(line, min_size=1, max_size=30))
    eol = draw(st.sampled_from(["\n"] * 5 + ["\r\n", "\r", "\\\n"]))
    indent = draw(st.sampled_from([""] * 5 + [" ", "\t", "  "]))
    text = eol.join(indent + ln if i % 3 == 0 else ln for i, ln in enumerate(lines))
    return text.encode("utf-8")


_MTL_KEYS = ["newmtl", "Kd", "Ks", "Ns", "map_Kd", "map_Ks", "map_Bump", "bump", "norm", "d",
             "illum", "Ka", "#", "junk"]
_MAP_OPTS = ["-bm", "-o", "-s", "-t", "-clamp", "-mm", "-imfchan", "-type", "-boost"]


@st.composite
def mtl_text(draw) -> bytes:
    """An MTL file: statements with hostile numbers, map options and names."""
    lines = []
    for _ in range(draw(st.integers(0, 20))):
        key = draw(st.sampled_from(_MTL_KEYS))
        if key.startswith(("map_", "bump", "norm")):
            args = draw(st.lists(st.one_of(st.sampled_from(_MAP_OPTS), _NUMBER_TEXT, _JUNK),
                                 max_size=6))
        elif key in ("Kd", "Ks", "Ka", "Ns", "d", "illum"):
            args = draw(st.lists(_NUMBER_TEXT, max_size=4))
        else:
            args = draw(st.lists(_JUNK, max_size=3))
        lines.append(" ".join([key, *args]))
    return "\n".join(lines).encode("utf-8", "surrogatepass")


# --- JSON ------------------------------------------------------------------------------

_JSON_LEAF = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70),
    st.floats(allow_nan=False, allow_infinity=False), _JUNK,
    st.sampled_from([0, 1, -1, 0.5, 1e308, -1e308, 2**31, 800, 16385, "", "uv_sphere",
                     "directional", "mikktspace", "image", "https://127.0.0.1:1/a.png",
                     "file:///etc/passwd", "../../../etc/passwd", [0, 0, 0], [1, 2]]),
)
json_values = st.recursive(
    _JSON_LEAF,
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(_JUNK, inner, max_size=4)),
    max_leaves=20,
)


def json_paths(doc, prefix=()):
    """Every path (tuple of keys / indices) into a JSON document, the root included."""
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from json_paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from json_paths(v, (*prefix, i))


def _fresh(draw):
    # Drawn values may be shared objects (sampled lists): never mutate them in place.
    return copy.deepcopy(draw(json_values))


@st.composite
def json_mutation(draw, seed_doc):
    """``seed_doc`` (deep-copied) with 1-3 values replaced, keys deleted or added."""
    doc = json.loads(json.dumps(seed_doc))
    for _ in range(draw(st.integers(1, 3))):
        paths = list(json_paths(doc))
        path = draw(st.sampled_from(paths))
        op = draw(st.sampled_from(["replace", "replace", "delete", "add", "wrap"]))
        if not path:
            if op == "replace":
                doc = _fresh(draw)
            continue
        parent = doc
        for part in path[:-1]:
            parent = parent[part]
        key = path[-1]
        if op == "replace":
            parent[key] = _fresh(draw)
        elif op == "delete":
            del parent[key]
        elif op == "wrap":
            parent[key] = [parent[key]] if draw(st.booleans()) else {"value": parent[key]}
        elif isinstance(parent[key], dict):
            parent[key][draw(_JUNK)] = _fresh(draw)
        elif isinstance(parent[key], list):
            parent[key].append(_fresh(draw))
    return doc


# --- bounded input: huge numbers, deep nesting, long integers ---------------------------

#: Finite numbers outside every scene range (and the edges of the double), either sign.
huge_numbers = st.one_of(
    st.floats(min_value=1e6, max_value=1.7976931348623157e308).flatmap(
        lambda x: st.sampled_from([x, -x])),
    st.sampled_from([1e308, -1e308, 1.7976931348623157e308, 5e-324, -5e-324, 1e-300,
                     1e6 + 1, -1e6 - 1, 1e7 + 1, 1e4 + 1, 1e3 + 1, 2.0**63, 10**20, 10**300,
                     -(10**299), 2**64]),
)

#: Nesting around a value: often just past the limit (64), sometimes far past it.
_DEPTHS = st.one_of(st.integers(60, 70), st.sampled_from([200, 1000, 5000, 100_000]))


@st.composite
def deep_json(draw) -> str:
    """``[[[...]]]``, ``{"a": {"a": ...}}`` or a mix, a few levels to 100 000 deep."""
    depth = draw(_DEPTHS)
    form = draw(st.sampled_from(["list", "object", "mixed"]))
    inner = draw(st.sampled_from(["", "0", '"x"', "[]", "{}"]))
    if form == "list":
        return "[" * depth + inner + "]" * depth
    if form == "object":
        return '{"a": ' * depth + (inner or "0") + "}" * depth
    pairs = [("[", "]") if i % 2 else ('{"a": ', "}") for i in range(depth)]
    return "".join(o for o, _ in pairs) + (inner or "0") + "".join(c for _, c in pairs[::-1])


#: Number tokens that are too long or beyond a double: 5000-digit integers and the like.
long_number_text = st.one_of(
    st.integers(290, 6000).map(lambda n: "9" * n),
    st.integers(290, 6000).map(lambda n: "-" + "1" * n),
    st.integers(300, 1000).map(lambda n: "1" * n + ".5"),
    st.integers(300, 5000).map(lambda n: "0." + "0" * n + "1"),
    st.sampled_from(["1e400", "-1e999", "1.8e308", "2E+308", "1e-400", "1e00000000400",
                     "9" * 300 + "e10", "1" * 4301, "1" * 4300]),
)

_HOSTILE_TOKEN = st.one_of(
    long_number_text,
    deep_json(),
    huge_numbers.map(lambda x: json.dumps(x)),
)


@st.composite
def hostile_json_text(draw, seed_doc) -> bytes:
    """``seed_doc`` as JSON text with 1-2 values replaced by hostile tokens (text, not
    values: a 5000-digit integer or a 100 000-level nesting cannot go through json.dumps)."""
    doc = json.loads(json.dumps(seed_doc))
    tokens = []
    for k in range(draw(st.integers(1, 2))):
        paths = list(json_paths(doc))
        path = draw(st.sampled_from(paths))
        marker = f"\x00hostile{k}\x00"
        if not path:
            doc = marker
        else:
            parent = doc
            for part in path[:-1]:
                parent = parent[part]
            parent[path[-1]] = marker
        tokens.append((json.dumps(marker), draw(_HOSTILE_TOKEN)))
    text = json.dumps(doc, indent=draw(st.sampled_from([None, 1])))
    for marker, token in tokens:
        text = text.replace(marker, token)
    return text.encode()


def _number_paths(doc, prefix=()):
    for path in json_paths(doc, prefix):
        node = doc
        for part in path:
            node = node[part]
        if isinstance(node, (int, float)) and not isinstance(node, bool):
            yield path


@st.composite
def huge_number_mutation(draw, seed_doc):
    """``seed_doc`` (deep-copied) with 1-3 of its numbers replaced by :data:`huge_numbers`."""
    doc = json.loads(json.dumps(seed_doc))
    paths = list(_number_paths(doc))
    if not paths:
        return doc
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(paths))
        parent = doc
        for part in path[:-1]:
            parent = parent[part]
        parent[path[-1]] = draw(huge_numbers)
    return doc


# --- byte mutations ----------------------------------------------------------------------

@st.composite
def mutated(draw, seeds: list[bytes]) -> bytes:
    """A seed file with 1-4 byte-level edits."""
    data = bytearray(draw(st.sampled_from(seeds)))
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["delete", "dup", "insert", "flip", "truncate", "digit",
                                   "newline"]))
        n = len(data)
        i = draw(st.integers(0, max(0, n - 1)))
        j = min(n, i + draw(st.integers(1, 64)))
        if op == "delete":
            del data[i:j]
        elif op == "dup":
            data[i:i] = data[i:j]
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=16))
        elif op == "flip" and n:
            data[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "truncate":
            del data[i:]
        elif op == "digit" and n:
            data[i] = ord(draw(st.sampled_from("0123456789-.e/ \n#nanif")))
        elif op == "newline":
            data[i:i] = draw(st.sampled_from([b"\n", b"\r", b"\r\n", b"\\\n", b"\x00"]))
    return bytes(data)
