"""The packed rows the kernels read, each declared once: names, widths, types, defaults.

A row is a float32 (or int32) vector; a :class:`Layout` lists its fields in order and
from that list come

- the offsets the kernels index with, as module constants ``PREFIX_FIELD`` (plain ints,
  so Numba folds them into the code as compile-time constants), and ``PREFIX_STRIDE``;
- the codes of enumerated fields, ``CODEPREFIX_NAME`` (``NOISE_MARBLE``, ``PCF_3X3``);
- a keyword-only packer, :meth:`Layout.pack`, that takes every field by name and
  rejects a missing or unknown one, and :meth:`Layout.defaults` for tools and tests.

Adding a parameter is one :class:`Field` here, its use in a kernel, and its value in
the domain's compile step (which the packer then insists on). ``python -m
renderer.layout`` prints every layout.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np


class Codes(Mapping):
    """Names of an enumerated field and their codes; constants ``PREFIX_NAME``."""

    def __init__(self, prefix: str, **codes: int):
        self.prefix = prefix
        self._codes = dict(codes)

    def __getitem__(self, name: str) -> int:
        return self._codes[name]

    def __iter__(self):
        return iter(self._codes)

    def __len__(self) -> int:
        return len(self._codes)

    def constants(self) -> dict[str, int]:
        return {f"{self.prefix}_{n.upper()}": c for n, c in self._codes.items()}


@dataclass(frozen=True)
class Field:
    """One named entry of a row.

    ``kind``: "float", "int" (whole numbers, stored exactly), "flag" (True = 1),
    "enum" (a name of ``codes`` or its code) or "vector" (``width`` floats; ``ragged``
    vectors take up to ``width`` values, the rest 0).
    """

    name: str
    default: object
    kind: str = "float"
    width: int = 1
    codes: Codes | None = None
    ragged: bool = False
    doc: str = ""

    def encode(self, value, where: str) -> np.ndarray:
        """The field's stored values, checked against its kind."""
        if self.kind == "enum":
            if isinstance(value, str):
                if value not in self.codes:
                    raise ValueError(f"{where}: expected one of {sorted(self.codes)}, "
                                     f"found {value!r}")
                value = self.codes[value]
            elif int(value) not in self.codes.values():
                raise ValueError(f"{where}: expected a code in {sorted(self.codes.values())}, "
                                 f"found {value!r}")
            return np.array([value], np.float64)
        if self.kind == "flag":
            return np.array([1.0 if value else 0.0])
        if self.kind == "int":
            if int(value) != value:
                raise ValueError(f"{where}: expected a whole number, found {value!r}")
            return np.array([int(value)], np.float64)
        v = np.asarray(value, np.float64).reshape(-1)
        n = len(v)
        if n != self.width and not (self.ragged and n <= self.width):
            want = f"at most {self.width}" if self.ragged else f"{self.width}"
            raise ValueError(f"{where}: expected {want} value(s), found {n}")
        return np.concatenate([v, np.zeros(self.width - n)])


@dataclass
class Layout:
    """A packed row: its fields in order, their offsets and the stride.

    Parameters
    ----------
    prefix : str
        Constant prefix (``MAT`` gives ``MAT_SHININESS``, ``MAT_STRIDE``).
    fields : sequence of Field
    stride : int, optional
        Row length; at least the fields' total (padding keeps rows aligned).
    dtype : numpy dtype
        float32, or int32 for rows of flags.
    """

    prefix: str
    fields: Sequence[Field]
    stride: int | None = None
    dtype: type = np.float32
    offsets: dict[str, int] = field(init=False)

    def __post_init__(self):
        self.offsets, at = {}, 0
        for f in self.fields:
            if f.name in self.offsets:
                raise ValueError(f"{self.prefix}: field {f.name!r} declared twice")
            self.offsets[f.name] = at
            at += f.width
        self.size = at
        self.stride = at if self.stride is None else self.stride
        if self.stride < at:
            raise ValueError(f"{self.prefix}: stride {self.stride} < {at} values")
        self._by_name = {f.name: f for f in self.fields}

    def pack(self, **values) -> np.ndarray:
        """One row from every field by name: a missing or unknown name is an error."""
        missing = [f.name for f in self.fields if f.name not in values]
        if missing:
            raise TypeError(f"{self.prefix} row: missing {', '.join(missing)}")
        return self._fill(values)

    def defaults(self, **values) -> np.ndarray:
        """One row of the declared defaults, with the given fields replaced."""
        return self._fill({f.name: f.default for f in self.fields} | values)

    def _fill(self, values: dict) -> np.ndarray:
        unknown = [k for k in values if k not in self._by_name]
        if unknown:
            raise TypeError(f"{self.prefix} row: unknown {', '.join(unknown)}; "
                            f"expected {', '.join(self.offsets)}")
        row = np.zeros(self.stride, np.float64)
        for name, value in values.items():
            f = self._by_name[name]
            o = self.offsets[name]
            row[o : o + f.width] = f.encode(value, f"{self.prefix} row: {name}")
        return row.astype(self.dtype)

    def unpack(self, row) -> dict:
        """The fields of a row by name (vectors as tuples, enums as codes)."""
        row = np.asarray(row)
        out = {}
        for f in self.fields:
            o = self.offsets[f.name]
            v = row[o : o + f.width]
            out[f.name] = tuple(float(x) for x in v) if f.width > 1 else float(v[0])
        return out

    def constants(self) -> dict[str, int]:
        """``PREFIX_FIELD`` → offset, ``PREFIX_STRIDE``, and the enumerated fields' codes."""
        out = {f"{self.prefix}_{f.name.upper()}": self.offsets[f.name] for f in self.fields}
        out[f"{self.prefix}_STRIDE"] = self.stride
        for f in self.fields:
            if f.codes is not None:
                out.update(f.codes.constants())
        return out

    def describe(self) -> str:
        lines = [f"{self.prefix} ({self.stride} × {np.dtype(self.dtype).name})"]
        for f in self.fields:
            o = self.offsets[f.name]
            span = f"{o}" if f.width == 1 else f"{o}…{o + f.width - 1}"
            codes = f" {dict(f.codes)}" if f.codes else ""
            lines.append(f"  {span:>7s}  {f.name:22s} {f.kind:6s} = {f.default!r}{codes}")
        return "\n".join(lines)


def _vec(name, default, width=3, doc="", ragged=False):
    return Field(name, tuple(float(x) for x in default), "vector", width, ragged=ragged, doc=doc)


# ---------------------------------------------------------------- codes shared by rows
WRAPS = Codes("WRAP", repeat=0, clamp=1)
TANGENTS = Codes("TANGENT", vertex=0, fragment=1)
GREENS = Codes("GREEN", opengl=1, directx=-1)
NOISE_KINDS = Codes("NOISE", none=0, marble=1, wood=2, grass=3, granite=4)
SPACES = Codes("SPACE", object=0, uv=1)
LIGHT_KINDS = Codes("LIGHT", ambient=0, directional=1, point=2)
PCF_KINDS = Codes("PCF", off=0, **{"3x3": 1, "5x5": 2}, poisson=3)
BG_MODES = Codes("BG_MODE", color=0, gradient=1, image=2)
FITS = Codes("FIT", stretch=0, fit=1, fill=2, tile=3)
TOON_MODES = Codes("TOON_MODE", off=0, toon=1, xtoon=2)
XTOON_DETAILS = Codes("XTOON", depth=0, orientation=1, highlight=2)

# ---------------------------------------------------------------- scene-wide switches
FLAGS = Layout("FLAG", [
    Field("texture", True, "flag", doc="colour textures"),
    Field("specular_map", True, "flag"),
    Field("normal_map", True, "flag"),
    Field("shadows", True, "flag"),
    Field("cull_back", False, "flag"),
    Field("crystal", True, "flag"),
    Field("solid_facets", True, "flag"),
    Field("noise", True, "flag"),
], dtype=np.int32)

# ---------------------------------------------------------------- materials
#: One row per material an object's faces use. Derived values (F0, 1 / cell size, tan
#: tilt) are stored, not the scene's own numbers: the kernels read them as they are.
MATERIAL = Layout("MAT", [
    _vec("base_color", (0.8, 0.8, 0.8)),
    Field("ambient", 1.0),
    Field("diffuse", 0.8),
    Field("specular", 0.5),
    Field("shininess", 32.0),
    Field("normal_strength", 1.0),
    Field("normal_green", "opengl", "enum", codes=GREENS, doc="+1 OpenGL, -1 DirectX"),
    Field("tangent_mode", "vertex", "enum", codes=TANGENTS,
          doc="normal map frame: the vertex tangents, or per pixel from the triangle"),
    # Crystal (renderer.crystal).
    Field("crystal", False, "flag"),
    Field("f0", ((1.55 - 1.0) / (1.55 + 1.0)) ** 2, doc="Fresnel F0 = ((ior-1)/(ior+1))²"),
    Field("reflection", 1.0),
    Field("sparkle", 1.0),
    Field("sparkle_sharpness", 2000.0),
    _vec("tint", (1.0, 1.0, 1.0)),
    Field("transparency", 0.6),
    Field("refraction", 0.3),
    # Solid facets (renderer.facets).
    Field("facets", False, "flag"),
    Field("inv_cell", 1.0 / 0.3, doc="1 / cell size"),
    Field("tan_tilt", math.tan(math.radians(16.0))),
    Field("facet_seed", 0, "int"),
    Field("bevel", 0.08),
    Field("edge_darkening", 0.35),
    # Noise materials (renderer.procedural): the object's NOISE row is used.
    Field("noise", False, "flag"),
], stride=32)

#: A material's texture slot: the texture's index (-1 = none), the UV transform
#: (u', v') = (a u + b v + c, d u + e v + f) and the wrap mode.
SLOT = Layout("SLOT", [
    Field("texture", -1, "int"),
    _vec("uv", (1.0, 0.0, 0.0, 0.0, 1.0, 0.0), 6, doc="a, b, c, d, e, f"),
    Field("wrap", "repeat", "enum", codes=WRAPS),
])
#: The slots of a material, in this order.
SLOT_DIFFUSE, SLOT_SPECULAR, SLOT_NORMAL = 0, 1, 2
N_SLOTS = 3

#: Noise materials (renderer.procedural), one per material row.
NOISE = Layout("NOISE", [
    Field("kind", "marble", "enum", codes=NOISE_KINDS),
    Field("space", "object", "enum", codes=SPACES),
    Field("scale", 2.0),
    Field("octaves", 4, "int"),
    Field("persistence", 0.5),
    Field("lacunarity", 2.0),
    Field("base", 0, "int", doc="permutation offset (the seed)"),
    _vec("color_a", (0.92, 0.91, 0.88)),
    _vec("color_b", (0.78, 0.76, 0.74)),
    _vec("color_c", (0.18, 0.18, 0.22)),
    Field("frequency", 1.0),
    Field("warp", 2.0),
    Field("sharpness", 4.0),
    Field("color_amount", 1.0),
    Field("specular_variation", 0.0),
    Field("bump", 0.0),
    _vec("xf", 2.0 * np.float64([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0]), 12,
         doc="world → pattern affine map, rows of [M | m]"),
])

# ---------------------------------------------------------------- lights and shadows
#: rgb = colour × intensity; vector = the way a directional light travels (unit) or a
#: point light's position; map = its first shadow map (-1 = none; renderer.shadow fills
#: it in per render).
LIGHT = Layout("LIGHT", [
    Field("kind", "directional", "enum", codes=LIGHT_KINDS),
    _vec("rgb", (1.0, 1.0, 1.0)),
    _vec("vector", -np.ones(3) / np.sqrt(3.0)),
    Field("falloff", False, "flag", doc="inverse square (point lights)"),
    Field("shadows", False, "flag"),
    Field("map", -1, "int"),
], stride=12)

#: Shadow-map settings of a scene; biases and offsets in texels of the map.
SHADOW = Layout("SHADOW", [
    Field("resolution", 2048, "int"),
    Field("pcf", "3x3", "enum", codes=PCF_KINDS),
    Field("bias", 1.0),
    Field("slope_bias", 1.5),
    Field("normal_offset", 1.0),
    Field("poisson_radius", 2.0),
])

#: One shadow map: M = P V (row-major), the eye depth row -V[2], its size and filter,
#: the texel size (world; a cube face's per unit of eye depth), the settings' biases,
#: and for a point light's cube face (six consecutive maps +X -X +Y -Y +Z -Z) its
#: position.
SHADOW_MAP = Layout("SMAP", [
    _vec("clip", np.eye(4).reshape(16), 16),
    _vec("depth_row", (0.0, 0.0, -1.0, 0.0), 4),
    Field("size", 1, "int"),
    Field("texel", 1.0),
    *SHADOW.fields[1:],  # the settings' filter, biases and offsets, as declared there
    Field("cube", False, "flag"),
    _vec("light", (0.0, 0.0, 0.0)),
], stride=32)

# ---------------------------------------------------------------- image
BACKGROUND = Layout("BG", [
    Field("mode", "color", "enum", codes=BG_MODES),
    _vec("color", (0.02, 0.02, 0.03)),
    _vec("top", (0.1, 0.1, 0.14)),
    _vec("bottom", (0.01, 0.01, 0.015)),
    Field("texture", -1, "int"),
    Field("fit", "fill", "enum", codes=FITS),
])

#: The environment crystals reflect: θ is its turn about +Y.
ENVIRONMENT = Layout("ENV", [
    Field("texture", -1, "int"),
    Field("intensity", 1.0),
    Field("cos", 1.0, doc="cos θ"),
    Field("sin", 0.0, doc="sin θ"),
])

#: Toon bands, X-Toon and outlines (renderer.toon); scene-wide.
TOON_MAX_BANDS = 8
TOON = Layout("TOON", [
    Field("mode", "off", "enum", codes=TOON_MODES),
    Field("bands", 3, "int"),
    _vec("thresholds", (1 / 3, 2 / 3), TOON_MAX_BANDS - 1, ragged=True),
    _vec("tones", (0.12, 0.56, 1.0), TOON_MAX_BANDS, ragged=True),
    Field("specular", True, "flag"),
    Field("specular_threshold", 0.5),
    Field("specular_tone", 1.0),
    Field("xtoon_texture", -1, "int"),
    Field("detail", "depth", "enum", codes=XTOON_DETAILS),
    Field("zmin", 1.0, doc="depth detail: z_min"),
    Field("log_r", math.log(2.0), doc="depth detail: log r"),
    Field("orientation_r", 2.0),
    Field("highlight_s", 20.0),
    Field("outline", True, "flag"),
    Field("outline_width", 2.0, doc="pixels at full resolution"),
    Field("outline_depth", 0.08, doc="relative depth jump"),
    Field("outline_angle", 50.0, doc="degrees between normals"),
    _vec("outline_color", (0.02, 0.02, 0.03)),
])

# ---------------------------------------------------------------- textures
#: Where texture i lies in the packed texels (renderer.inputs.Textures): texel (x, y, c)
#: is at offset + (y · width + x) · channels + c of ``data`` (float32) or ``data8``
#: (bytes decoded through ``luts[lut]``); row 0 is the image's top.
TEXTURE = Layout("TEX", [
    Field("offset", 0, "int"),
    Field("width", 1, "int"),
    Field("height", 1, "int"),
    Field("channels", 1, "int"),
    Field("storage", "f32", "enum", codes=Codes("TEX", f32=0, u8=1)),
    Field("lut", 0, "int"),
], dtype=np.int64)

# ---------------------------------------------------------------- per-sample buffers
#: What the shading pass leaves per sample for the crystal and toon passes: the final
#: shading normal (after normal map, facets and bump) and the unit view vector.
SURFACE = Layout("SURF", [
    _vec("normal", (0.0, 0.0, 1.0)),
    _vec("view", (0.0, 0.0, 1.0)),
])
#: What the noise pass leaves per sample: albedo, specular factor and the bump's
#: world-space gradient G.
NOISE_SAMPLE = Layout("NZ", [
    _vec("albedo", (0.8, 0.8, 0.8)),
    Field("spec", 1.0),
    _vec("grad", (0.0, 0.0, 0.0)),
])

#: Every layout, for the listing and the tests.
LAYOUTS = (FLAGS, MATERIAL, SLOT, NOISE, LIGHT, SHADOW, SHADOW_MAP, BACKGROUND, ENVIRONMENT,
           TOON, TEXTURE, SURFACE, NOISE_SAMPLE)

for _layout in LAYOUTS:
    for _name, _value in _layout.constants().items():
        if globals().get(_name, _value) != _value:
            raise RuntimeError(f"layout constant {_name} defined twice")
        globals()[_name] = _value
N_FLAGS = FLAGS.stride

if __name__ == "__main__":
    print("\n\n".join(layout.describe() for layout in LAYOUTS))
