"""RenderInputs: the plain arrays and flags the core runs on.

The domain layer compiles a scene description into this; the renderer never
sees the description. Everything is C-contiguous float32 / int32 except the
camera, which is a handful of float64 numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import config as C
from .transforms import look_at, orthographic, perspective


@dataclass(frozen=True)
class Camera:
    """A camera in world space; the projection is built per render from the aspect.

    Parameters
    ----------
    position, target, up : array_like, shape (3,)
    fov_y_deg : float
        Vertical field of view (perspective).
    near, far : float
        Clip distances along the forward axis.
    orthographic : bool
        Orthographic instead of perspective.
    ortho_height : float
        World-units height of the orthographic view.
    """

    position: tuple = (0.0, 0.0, 4.0)
    target: tuple = (0.0, 0.0, 0.0)
    up: tuple = (0.0, 1.0, 0.0)
    fov_y_deg: float = 40.0
    near: float = 0.1
    far: float = 100.0
    orthographic: bool = False
    ortho_height: float = 2.0

    def view(self) -> np.ndarray:
        """World-to-view matrix."""
        return look_at(self.position, self.target, self.up)

    def projection(self, aspect: float) -> np.ndarray:
        """View-to-clip matrix for an image of the given width / height."""
        if self.orthographic:
            return orthographic(self.ortho_height, aspect, self.near, self.far)
        return perspective(self.fov_y_deg, aspect, self.near, self.far)


def _f32(a, shape_tail, name):
    a = np.ascontiguousarray(a, dtype=np.float32)
    if a.ndim != len(shape_tail) + 1 or a.shape[1:] != shape_tail:
        raise ValueError(
            f"{name} must have shape (n, {', '.join(map(str, shape_tail))}), got {a.shape}"
        )
    return a


#: The table of a linear 8-bit channel, byte / 255 (alpha, specular and data maps).
LINEAR8 = (np.arange(256) / np.float32(255.0)).astype(np.float32)


@dataclass(frozen=True)
class Texture8:
    """An 8-bit image and the table that decodes its bytes: value = lut[byte].

    Kept as bytes, a texture takes a quarter of the memory of float32 texels,
    so more of it stays in cache while the shading pass samples it. A fourth
    (alpha) channel always decodes linearly, byte / 255.
    """

    texels: np.ndarray  # (H, W, C) uint8, C in 1..4
    lut: np.ndarray  # (256,) float32


@dataclass(frozen=True)
class Textures:
    """All textures packed in two flat arrays: float32 texels and 8-bit ones.

    ``meta[i] = [offset, width, height, channels, kind, lut]`` (int64); texel
    (x, y, c) of texture i is at ``offset + (y * width + x) * channels + c`` of
    ``data`` (kind TEX_F32) or of ``data8`` (kind TEX_U8, decoded through
    ``luts[lut]``; alpha through ``luts[0]``, the linear table byte / 255); row 0 = top.
    """

    data: np.ndarray = field(default_factory=lambda: np.zeros(1, np.float32))
    meta: np.ndarray = field(default_factory=lambda: np.zeros((0, 6), np.int64))
    data8: np.ndarray = field(default_factory=lambda: np.zeros(1, np.uint8))
    luts: np.ndarray = field(default_factory=lambda: LINEAR8[None].copy())

    @property
    def texels(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(data, data8, luts)``: what the kernels take beside ``meta``."""
        return self.data, self.data8, self.luts

    @staticmethod
    def pack(images: list) -> Textures:
        """Pack images: H×W×C float arrays or :class:`Texture8` (C in 1..4)."""
        meta = np.zeros((len(images), 6), np.int64)
        parts, parts8, luts = [], [], [LINEAR8]
        off = off8 = 0
        for i, im in enumerate(images):
            if isinstance(im, Texture8):
                t = np.asarray(im.texels, np.uint8)
                t = t[:, :, None] if t.ndim == 2 else t
                lut = np.ascontiguousarray(im.lut, np.float32).reshape(256)
                for k, known in enumerate(luts):  # share identical tables
                    if np.array_equal(known, lut):
                        li = k
                        break
                else:
                    li = len(luts)
                    luts.append(lut)
                h, w, c = t.shape
                meta[i] = (off8, w, h, c, C.TEX_U8, li)
                parts8.append(t.reshape(-1))
                off8 += t.size
                continue
            im = np.asarray(im, dtype=np.float32)
            if im.ndim == 2:
                im = im[:, :, None]
            h, w, c = im.shape
            meta[i] = (off, w, h, c, C.TEX_F32, 0)
            parts.append(im.reshape(-1))
            off += im.size
        return Textures(
            np.ascontiguousarray(np.concatenate(parts) if parts else np.zeros(1), np.float32),
            meta,
            np.ascontiguousarray(np.concatenate(parts8) if parts8 else np.zeros(1), np.uint8),
            np.array(luts, np.float32),
        )


@dataclass(frozen=True)
class RenderInputs:
    """Everything one render needs, as arrays.

    Geometry is in world space and merged over objects: ``triangles`` index the
    global vertex arrays and ``tri_object`` gives each triangle's object (and
    material) index. Rows of ``materials``, ``slots``, ``lights`` and
    ``background`` follow the layouts in :mod:`renderer.config`.
    """

    positions: np.ndarray  # (V, 3) float32 world
    normals: np.ndarray  # (V, 3) float32 world, unit
    uvs: np.ndarray  # (V, 2) float32 (zeros where a mesh has none)
    triangles: np.ndarray  # (T, 3) int32
    tri_object: np.ndarray  # (T,) int32
    materials: np.ndarray  # (n_obj, MAT_STRIDE) float32
    slots: np.ndarray  # (n_obj, N_SLOTS, SLOT_STRIDE) float32
    lights: np.ndarray  # (L, LIGHT_STRIDE) float32
    background: np.ndarray  # (BG_STRIDE,) float32
    flags: np.ndarray  # (N_FLAGS,) int32
    camera: Camera = field(default_factory=Camera)
    textures: Textures = field(default_factory=Textures)
    aa_filter: int = C.FILTER_TENT
    seed: int = 0
    #: (V, 4) float32 world-space unit tangent and handedness sign (±1) per vertex,
    #: for normal mapping; None = zeros (the frame then comes from the normal).
    tangents: np.ndarray | None = None
    #: (n_obj, 12) float32: each object's world → object affine map, rows of [A | t]
    #: (solid facets live in object space); None = identity.
    object_xf: np.ndarray | None = None
    #: (ENV_STRIDE,) float32 environment row; None = no environment.
    environment: np.ndarray | None = None
    #: (SHADOW_SETTINGS,) float32 shadow-map settings (see renderer.config); None = defaults.
    shadow_settings: np.ndarray | None = None
    #: (TOON_STRIDE,) float32 toon / X-Toon / outline row (see renderer.toon); None = off.
    toon_style: np.ndarray | None = None
    #: (n_obj, NOISE_STRIDE) float32 noise-material rows (see renderer.procedural); used
    #: where a material's MAT_NOISE is set; None = zeros.
    noise: np.ndarray | None = None

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "positions", _f32(self.positions, (3,), "positions"))
        set_(self, "normals", _f32(self.normals, (3,), "normals"))
        set_(self, "uvs", _f32(self.uvs, (2,), "uvs"))
        tris = np.ascontiguousarray(self.triangles, dtype=np.int32).reshape(-1, 3)
        set_(self, "triangles", tris)
        set_(self, "tri_object", np.ascontiguousarray(self.tri_object, dtype=np.int32).reshape(-1))
        set_(self, "materials", _f32(self.materials, (C.MAT_STRIDE,), "materials"))
        set_(
            self,
            "slots",
            np.ascontiguousarray(self.slots, dtype=np.float32).reshape(
                -1, C.N_SLOTS, C.SLOT_STRIDE
            ),
        )
        set_(self, "lights", _f32(self.lights, (C.LIGHT_STRIDE,), "lights"))
        set_(
            self,
            "background",
            np.ascontiguousarray(self.background, np.float32).reshape(C.BG_STRIDE),
        )
        set_(self, "flags", np.ascontiguousarray(self.flags, np.int32).reshape(C.N_FLAGS))
        n_v, n_t = len(self.positions), len(tris)
        tan = np.zeros((n_v, 4), np.float32) if self.tangents is None else self.tangents
        set_(self, "tangents", _f32(tan, (4,), "tangents"))
        if len(self.tangents) != n_v:
            raise ValueError("tangents must have one row per vertex")
        n_obj = len(self.materials)
        xf = self.object_xf
        if xf is None:
            xf = np.tile(np.float32([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0]), (n_obj, 1))
        set_(self, "object_xf", _f32(xf, (12,), "object_xf"))
        if len(self.object_xf) != n_obj:
            raise ValueError("object_xf must have one row per material")
        nz = np.zeros((n_obj, C.NOISE_STRIDE), np.float32) if self.noise is None else self.noise
        set_(self, "noise", _f32(nz, (C.NOISE_STRIDE,), "noise"))
        if len(self.noise) != n_obj:
            raise ValueError("noise must have one row per material")
        env = self.environment
        env = np.float32([-1, 0, 1, 0]) if env is None else env
        set_(self, "environment", np.ascontiguousarray(env, np.float32).reshape(C.ENV_STRIDE))
        ts = toon_row() if self.toon_style is None else self.toon_style
        set_(self, "toon_style", np.ascontiguousarray(ts, np.float32).reshape(C.TOON_STRIDE))
        ss = shadow_settings_row() if self.shadow_settings is None else self.shadow_settings
        set_(
            self,
            "shadow_settings",
            np.ascontiguousarray(ss, np.float32).reshape(C.SHADOW_SETTINGS),
        )
        if len(self.normals) != n_v or len(self.uvs) != n_v:
            raise ValueError("positions, normals and uvs must have the same length")
        if len(self.tri_object) != n_t:
            raise ValueError("tri_object must have one entry per triangle")
        if n_t and (tris.min() < 0 or tris.max() >= n_v):
            raise ValueError("triangle indices out of range")
        if n_t and (self.tri_object.min() < 0 or self.tri_object.max() >= len(self.materials)):
            raise ValueError("tri_object indices out of range of materials")
        if len(self.slots) != len(self.materials):
            raise ValueError("slots must have one row per material")


def shadow_settings_row(
    resolution=2048, pcf="3x3", bias=1.0, slope_bias=1.5, normal_offset=1.0, poisson_radius=2.0
) -> np.ndarray:
    """The shadow-map settings row (biases, offset and radius in texels)."""
    return np.float32(
        [resolution, C.PCF_KINDS[pcf], bias, slope_bias, normal_offset, poisson_radius]
    )


def toon_row(
    mode=C.TOON_MODE_OFF,
    thresholds=(0.25, 0.65),
    tones=(0.15, 0.55, 1.0),
    specular=False,
    specular_threshold=0.5,
    specular_tone=1.0,
    texture=-1,
    detail=C.XTOON_ORIENTATION,
    zmin=1.0,
    r=2.0,
    orientation_r=1.0,
    highlight_s=20.0,
    outline=False,
    outline_width=2.0,
    outline_depth=0.08,
    outline_angle=50.0,
    outline_color=(0.02, 0.02, 0.03),
) -> np.ndarray:
    """The toon style row: ``len(tones)`` bands split at ``thresholds`` (see renderer.toon)."""
    if len(tones) != len(thresholds) + 1 or not 1 <= len(tones) <= C.TOON_MAX_BANDS:
        raise ValueError("need one more tone than thresholds, at most 8 tones")
    row = np.zeros(C.TOON_STRIDE, np.float32)
    row[C.TOON_MODE] = mode
    row[C.TOON_BANDS] = len(tones)
    row[C.TOON_THRESHOLDS : C.TOON_THRESHOLDS + len(thresholds)] = thresholds
    row[C.TOON_TONES : C.TOON_TONES + len(tones)] = tones
    row[C.TOON_SPEC] = 1.0 if specular else 0.0
    row[C.TOON_SPEC_THRESHOLD] = specular_threshold
    row[C.TOON_SPEC_TONE] = specular_tone
    row[C.XTOON_TEXTURE] = texture
    row[C.XTOON_DETAIL] = detail
    row[C.XTOON_ZMIN] = zmin
    row[C.XTOON_LOG_R] = np.log(max(r, 1.0 + 1e-6))
    row[C.XTOON_ORIENT_R] = orientation_r
    row[C.XTOON_HIGHLIGHT_S] = highlight_s
    row[C.OUTLINE_ON] = 1.0 if outline else 0.0
    row[C.OUTLINE_WIDTH] = outline_width
    row[C.OUTLINE_DEPTH] = outline_depth
    row[C.OUTLINE_ANGLE] = outline_angle
    row[C.OUTLINE_COLOR : C.OUTLINE_COLOR + 3] = outline_color
    return row


def default_material(
    base_color=(0.8, 0.8, 0.8), ambient=1.0, diffuse=0.8, specular=0.5, shininess=32.0
) -> tuple[np.ndarray, np.ndarray]:
    """One material row and its (empty) texture slots, for tests and tools."""
    m = np.zeros(C.MAT_STRIDE, np.float32)
    m[C.MAT_BASE_R : C.MAT_BASE_B + 1] = base_color
    m[C.MAT_AMBIENT], m[C.MAT_DIFFUSE] = ambient, diffuse
    m[C.MAT_SPECULAR], m[C.MAT_SHININESS] = specular, shininess
    m[C.MAT_NORMAL_STRENGTH], m[C.MAT_NORMAL_GREEN] = 1.0, 1.0
    s = np.zeros((C.N_SLOTS, C.SLOT_STRIDE), np.float32)
    s[:, 0] = -1.0  # no texture
    s[:, 1], s[:, 5] = 1.0, 1.0  # identity UV transform
    return m, s


def light_row(
    kind: int, color=(1, 1, 1), intensity=1.0, vector=(0, 0, 0), falloff=1.0, shadows=False
) -> np.ndarray:
    """One light row; ``vector`` is the travel direction or the position."""
    row = np.zeros(C.LIGHT_STRIDE, np.float32)
    row[C.LIGHT_SHADOWS] = 1.0 if shadows else 0.0
    row[C.LIGHT_MAP] = -1.0
    row[0] = kind
    row[1:4] = np.asarray(color, np.float32) * np.float32(intensity)
    v = np.asarray(vector, np.float64)
    if kind == C.LIGHT_DIRECTIONAL:
        v = v / np.linalg.norm(v)
    row[4:7] = v
    row[7] = falloff
    return row


def background_row(
    mode=C.BG_COLOR, color=(0, 0, 0), top=(0, 0, 0), bottom=(0, 0, 0), tex_index=-1, fit=C.FIT_FILL
) -> np.ndarray:
    """The background row."""
    row = np.zeros(C.BG_STRIDE, np.float32)
    row[0] = mode
    row[1:4], row[4:7], row[7:10] = color, top, bottom
    row[10], row[11] = tex_index, fit
    return row


def noise_row(
    kind=C.NOISE_MARBLE,
    space=C.SPACE_OBJECT,
    scale=2.0,
    octaves=4,
    persistence=0.5,
    lacunarity=2.0,
    base=0,
    color_a=(0.9, 0.9, 0.88),
    color_b=(0.75, 0.74, 0.72),
    color_c=(0.25, 0.25, 0.3),
    frequency=1.0,
    warp=2.0,
    sharpness=4.0,
    color_amount=1.0,
    specular_variation=0.0,
    bump=0.0,
    xf=None,
) -> np.ndarray:
    """One noise-material row (see :mod:`renderer.procedural` for what each value does).

    ``xf`` is the world → pattern affine map (12 numbers, rows of [M | m]) of object
    space; None = ``scale`` times the identity.
    """
    row = np.zeros(C.NOISE_STRIDE, np.float32)
    row[C.NOISE_KIND], row[C.NOISE_SPACE], row[C.NOISE_SCALE] = kind, space, scale
    row[C.NOISE_OCTAVES], row[C.NOISE_PERSISTENCE] = octaves, persistence
    row[C.NOISE_LACUNARITY], row[C.NOISE_BASE] = lacunarity, base
    row[C.NOISE_COLOR_A : C.NOISE_COLOR_A + 3] = color_a
    row[C.NOISE_COLOR_B : C.NOISE_COLOR_B + 3] = color_b
    row[C.NOISE_COLOR_C : C.NOISE_COLOR_C + 3] = color_c
    row[C.NOISE_FREQUENCY], row[C.NOISE_WARP], row[C.NOISE_SHARPNESS] = frequency, warp, sharpness
    row[C.NOISE_COLOR_AMOUNT], row[C.NOISE_SPEC_VAR] = color_amount, specular_variation
    row[C.NOISE_BUMP] = bump
    if xf is None:
        xf = np.float32(scale) * np.float32([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0])
    row[C.NOISE_XF : C.NOISE_XF + 12] = np.asarray(xf, np.float32).reshape(12)
    return row


def default_flags(**on) -> np.ndarray:
    """Flag array with texture and specular mapping on unless overridden."""
    f = np.zeros(C.N_FLAGS, np.int32)
    f[C.FLAG_TEXTURE] = on.get("texture", 1)
    f[C.FLAG_SPECULAR_MAP] = on.get("specular_map", 1)
    f[C.FLAG_NORMAL_MAP] = on.get("normal_map", 1)
    f[C.FLAG_SHADOWS] = on.get("shadows", 1)
    f[C.FLAG_CULL_BACK] = on.get("cull_back", 0)
    f[C.FLAG_NOISE] = on.get("noise", 1)
    return f
