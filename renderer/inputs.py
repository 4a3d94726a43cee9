"""RenderInputs: the plain arrays and flags the core runs on.

The domain layer compiles a scene description into this; the renderer never
sees the description. Everything is C-contiguous float32 / int32 except the
camera, which is a handful of float64 numbers.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from . import config as C
from . import layout as L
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
        """World-to-view matrix (a fresh copy; the camera computes it once)."""
        return _view_matrix(tuple(self.position), tuple(self.target), tuple(self.up)).copy()

    def projection(self, aspect: float) -> np.ndarray:
        """View-to-clip matrix for an image of the given width / height."""
        if self.orthographic:
            return orthographic(self.ortho_height, aspect, self.near, self.far)
        return perspective(self.fov_y_deg, aspect, self.near, self.far)


@functools.lru_cache(maxsize=64)
def _view_matrix(position, target, up) -> np.ndarray:
    # Every pass and stage of a render asks for its camera's view: computed once.
    return look_at(position, target, up)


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


class Textures(NamedTuple):
    """All textures packed in flat arrays: float32 texels and 8-bit ones (a kernel bundle).

    ``meta[i]`` is texture i's :data:`renderer.layout.TEXTURE` row (int64): texel
    (x, y, c) is at ``offset + (y * width + x) * channels + c`` of ``data`` (storage
    TEX_F32) or of ``data8`` (TEX_U8, decoded through ``luts[lut]``; alpha through
    ``luts[0]``, the linear table byte / 255); row 0 = top.
    """

    data: np.ndarray = np.zeros(1, np.float32)
    meta: np.ndarray = np.zeros((0, L.TEX_STRIDE), np.int64)
    data8: np.ndarray = np.zeros(1, np.uint8)
    luts: np.ndarray = LINEAR8[None].copy()

    @staticmethod
    def pack(images: list) -> Textures:
        """Pack images: H×W×C float arrays or :class:`Texture8` (C in 1..4)."""
        meta = np.zeros((len(images), L.TEX_STRIDE), np.int64)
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
                meta[i] = L.TEXTURE.pack(offset=off8, width=w, height=h, channels=c,
                                         storage="u8", lut=li)
                parts8.append(t.reshape(-1))
                off8 += t.size
                continue
            im = np.asarray(im, dtype=np.float32)
            if im.ndim == 2:
                im = im[:, :, None]
            h, w, c = im.shape
            meta[i] = L.TEXTURE.pack(offset=off, width=w, height=h, channels=c, storage="f32",
                                     lut=0)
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
    global vertex arrays and ``tri_material`` gives each triangle's material row
    (an object with several materials, one per face, has several rows), and
    ``material_object`` each row's object. Rows of ``materials``, ``slots``, ``lights``,
    ``background``, ``flags`` and the others follow the layouts of :mod:`renderer.layout`.
    """

    positions: np.ndarray  # (V, 3) float32 world
    normals: np.ndarray  # (V, 3) float32 world, unit
    uvs: np.ndarray  # (V, 2) float32 (zeros where a mesh has none)
    triangles: np.ndarray  # (T, 3) int32
    tri_material: np.ndarray  # (T,) int32: the triangle's material row
    materials: np.ndarray  # (n_mat, L.MAT_STRIDE) float32
    slots: np.ndarray  # (n_mat, N_SLOTS, SLOT_STRIDE) float32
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
    #: (n_mat, 12) float32: per material row, its object's world → object affine map,
    #: rows of [A | t] (solid facets live in object space); None = identity.
    object_xf: np.ndarray | None = None
    #: (ENV_STRIDE,) float32 environment row; None = no environment.
    environment: np.ndarray | None = None
    #: (SHADOW_SETTINGS,) float32 shadow-map settings (see renderer.config); None = defaults.
    shadow_settings: np.ndarray | None = None
    #: (TOON_STRIDE,) float32 toon / X-Toon / outline row (see renderer.toon); None = off.
    toon_style: np.ndarray | None = None
    #: (n_mat, NOISE_STRIDE) float32 noise-material rows (see renderer.procedural); used
    #: where a material's MAT_NOISE is set; None = zeros.
    noise: np.ndarray | None = None
    #: (n_mat,) int32: the object of each material row (the ``object_id`` AOV);
    #: None = row i is object i.
    material_object: np.ndarray | None = None

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "positions", _f32(self.positions, (3,), "positions"))
        set_(self, "normals", _f32(self.normals, (3,), "normals"))
        set_(self, "uvs", _f32(self.uvs, (2,), "uvs"))
        tris = np.ascontiguousarray(self.triangles, dtype=np.int32).reshape(-1, 3)
        set_(self, "triangles", tris)
        set_(self, "tri_material",
             np.ascontiguousarray(self.tri_material, dtype=np.int32).reshape(-1))
        set_(self, "materials", _f32(self.materials, (L.MAT_STRIDE,), "materials"))
        set_(
            self,
            "slots",
            np.ascontiguousarray(self.slots, dtype=np.float32).reshape(
                -1, L.N_SLOTS, L.SLOT_STRIDE
            ),
        )
        set_(self, "lights", _f32(self.lights, (L.LIGHT_STRIDE,), "lights"))
        set_(
            self,
            "background",
            np.ascontiguousarray(self.background, np.float32).reshape(L.BG_STRIDE),
        )
        set_(self, "flags", np.ascontiguousarray(self.flags, np.int32).reshape(L.N_FLAGS))
        n_v, n_t = len(self.positions), len(tris)
        tan = np.zeros((n_v, 4), np.float32) if self.tangents is None else self.tangents
        set_(self, "tangents", _f32(tan, (4,), "tangents"))
        if len(self.tangents) != n_v:
            raise ValueError("tangents must have one row per vertex")
        n_obj = len(self.materials)
        mo = np.arange(n_obj) if self.material_object is None else self.material_object
        set_(self, "material_object", np.ascontiguousarray(mo, np.int32).reshape(-1))
        if len(self.material_object) != n_obj:
            raise ValueError("material_object must have one entry per material")
        xf = self.object_xf
        if xf is None:
            xf = np.tile(np.float32([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0]), (n_obj, 1))
        set_(self, "object_xf", _f32(xf, (12,), "object_xf"))
        if len(self.object_xf) != n_obj:
            raise ValueError("object_xf must have one row per material")
        nz = np.zeros((n_obj, L.NOISE_STRIDE), np.float32) if self.noise is None else self.noise
        set_(self, "noise", _f32(nz, (L.NOISE_STRIDE,), "noise"))
        if len(self.noise) != n_obj:
            raise ValueError("noise must have one row per material")
        env = self.environment
        env = L.ENVIRONMENT.defaults(intensity=0.0) if env is None else env
        set_(self, "environment", np.ascontiguousarray(env, np.float32).reshape(L.ENV_STRIDE))
        ts = L.TOON.defaults() if self.toon_style is None else self.toon_style
        set_(self, "toon_style", np.ascontiguousarray(ts, np.float32).reshape(L.TOON_STRIDE))
        ss = L.SHADOW.defaults() if self.shadow_settings is None else self.shadow_settings
        set_(
            self,
            "shadow_settings",
            np.ascontiguousarray(ss, np.float32).reshape(L.SHADOW_STRIDE),
        )
        if len(self.normals) != n_v or len(self.uvs) != n_v:
            raise ValueError("positions, normals and uvs must have the same length")
        if len(self.tri_material) != n_t:
            raise ValueError("tri_material must have one entry per triangle")
        if n_t and (tris.min() < 0 or tris.max() >= n_v):
            raise ValueError("triangle indices out of range")
        if n_t and (self.tri_material.min() < 0 or self.tri_material.max() >= len(self.materials)):
            raise ValueError("tri_material indices out of range of materials")
        if len(self.slots) != len(self.materials):
            raise ValueError("slots must have one row per material")


# Rows for tools and tests: each fills a layout's declared defaults with the given values
# (the domain's compile step packs every field itself; see renderer.layout).


def toon_row(*, thresholds=(1 / 3, 2 / 3), tones=(0.12, 0.56, 1.0), r=2.0, **fields) -> np.ndarray:
    """The toon style row: ``len(tones)`` bands split at ``thresholds`` (see renderer.toon);
    ``r`` is the depth detail's ratio (the row keeps log r); other fields by name."""
    if len(tones) != len(thresholds) + 1 or not 1 <= len(tones) <= L.TOON_MAX_BANDS:
        raise ValueError("need one more tone than thresholds, at most 8 tones")
    return L.TOON.defaults(bands=len(tones), thresholds=thresholds, tones=tones,
                           log_r=float(np.log(max(r, 1.0 + 1e-6))), **fields)


def default_material(**fields) -> tuple[np.ndarray, np.ndarray]:
    """One material row (the declared defaults, ``fields`` by name) and its empty slots."""
    return L.MATERIAL.defaults(**fields), np.tile(L.SLOT.defaults(), (L.N_SLOTS, 1))


def light_row(
    kind: int, color=(1, 1, 1), intensity=1.0, vector=(0, 0, 0), falloff=1.0, shadows=False
) -> np.ndarray:
    """One light row; ``vector`` is the travel direction (normalised here) or the position."""
    v = np.asarray(vector, np.float64)
    if kind == L.LIGHT_DIRECTIONAL:
        v = v / np.linalg.norm(v)
    rgb = np.asarray(color, np.float32) * np.float32(intensity)
    return L.LIGHT.pack(kind=kind, rgb=rgb, vector=v, falloff=bool(falloff), shadows=shadows,
                        map=-1)


def background_row(
    mode=L.BG_MODE_COLOR, color=(0, 0, 0), top=(0, 0, 0), bottom=(0, 0, 0), tex_index=-1,
    fit=L.FIT_FILL,
) -> np.ndarray:
    """The background row."""
    return L.BACKGROUND.pack(mode=mode, color=color, top=top, bottom=bottom, texture=tex_index,
                             fit=fit)


def noise_row(kind=L.NOISE_MARBLE, **fields) -> np.ndarray:
    """One noise-material row (see :mod:`renderer.procedural` for what each value does).

    ``xf``, the world → pattern affine map (12 numbers, rows of [M | m]) of object
    space, defaults to ``scale`` times the identity.
    """
    if "xf" not in fields:
        scale = fields.get("scale", L.NOISE.defaults()[L.NOISE_SCALE])
        fields["xf"] = float(scale) * np.float64([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0])
    return L.NOISE.defaults(kind=kind, **fields)


def default_flags(**on) -> np.ndarray:
    """The flag row: the declared defaults (every feature on but culling), ``on`` by name."""
    return L.FLAGS.defaults(**on)
