"""What the studio's 3D viewport draws of a scene, and how its camera moves.

Plain arrays and vector maths, without Qt or VTK: the preview computes
:class:`ObjectArrays` in a worker thread (mesh load, world transform, material parts
with their colour textures, tangent-frame glyphs, seams, mirrored triangles) and the
GUI thread only turns them into VTK actors. The camera helpers (turntable orbit,
zoom to a point, framing a sphere) and the light direction ↔ azimuth / elevation
conversions are the maths behind the viewport's navigation and the Lights dock.

Conventions
-----------
The world's up is +Y (the environment turns about it, the default camera looks down
-Z from +Z). A light's *direction* is the way its light travels; the azimuth and
elevation name where it comes *from*: azimuth 0° is the front (+Z, the default
camera's side), 90° the right (+X); elevation 90° is straight above.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from . import glyphs as G
from .cache import LRUCache
from .errors import CrystalStudioError
from .materials import ObjectMaterial, object_materials
from .mesh import Mesh, load_mesh

#: The world's up direction.
WORLD_UP = (0.0, 1.0, 0.0)
#: The steepest a turntable orbit looks up or down (degrees from the horizon).
ELEVATION_LIMIT_DEG = 89.0
#: Colour textures are shown at most this many texels on a side (every n-th texel).
MAX_TEXTURE_SIZE = 2048
#: VTK's largest specular power; the preview's lights are Phong (a Blinn-Phong
#: exponent s looks like a Phong exponent of about s / 4).
MAX_SPECULAR_POWER = 128.0
#: The ambient term of a textured surface in the preview.
TEXTURE_AMBIENT = 0.25

# --- colours -------------------------------------------------------------------------------


def srgb(c: float) -> float:
    """A linear value as sRGB (clipped to 0..1)."""
    c = min(max(float(c), 0.0), 1.0)
    return 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055


def display_colour(rgb: Sequence[float]) -> tuple[float, float, float]:
    """The colour an untextured surface is drawn with: its linear base colour, a little
    lighter (gamma 2.2, × 1.2 + 0.05) so its shape reads under the preview's lights."""
    return tuple(min(1.0, max(0.0, float(c)) ** (1 / 2.2) * 1.2 + 0.05) for c in rgb)


def texture_tint(rgb: Sequence[float]) -> tuple[float, float, float]:
    """The colour a textured surface is drawn with: the base colour in sRGB, which
    VTK multiplies with the (sRGB) texture, as the renderer multiplies them in linear
    light."""
    return tuple(srgb(c) for c in rgb)


def specular_power(shininess: float) -> float:
    """The VTK (Phong) specular power closest to a Blinn-Phong ``shininess``."""
    return float(min(MAX_SPECULAR_POWER, max(1.0, shininess / 4.0)))


# --- light directions ------------------------------------------------------------------------


def angles_from_direction(direction: Sequence[float]) -> tuple[float, float]:
    """(azimuth°, elevation°) a light travelling along ``direction`` comes from.

    Azimuth in (-180, 180], 0 = from +Z, 90 = from +X; elevation in [-90, 90].
    A zero vector gives (0, 0).
    """
    d = np.asarray(direction, np.float64)
    n = float(np.linalg.norm(d))
    if not n > 0 or not math.isfinite(n):
        return 0.0, 0.0
    fx, fy, fz = -d / n
    elevation = math.degrees(math.asin(min(1.0, max(-1.0, fy))))
    azimuth = math.degrees(math.atan2(fx, fz)) if math.hypot(fx, fz) > 1e-12 else 0.0
    if azimuth <= -180.0:
        azimuth += 360.0
    return azimuth, elevation


def direction_from_angles(azimuth_deg: float, elevation_deg: float,
                          length: float = 1.0) -> tuple[float, float, float]:
    """The direction (of ``length``) of a light coming from azimuth / elevation; the
    inverse of :func:`angles_from_direction`."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    f = (math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az))
    return tuple(-length * c for c in f)


def environment_azimuth(direction_from: Sequence[float]) -> float:
    """The azimuth° of a world direction as the environment image measures it (column
    u = 1/2 + φ / 360°, φ from -Z toward +X)."""
    x, _y, z = direction_from
    return math.degrees(math.atan2(x, -z))


# --- camera maths ----------------------------------------------------------------------------


def _vec(v) -> np.ndarray:
    return np.asarray(v, np.float64).reshape(3)


def turntable(position, focal, d_azimuth_deg: float, d_elevation_deg: float,
              limit_deg: float = ELEVATION_LIMIT_DEG) -> np.ndarray:
    """The camera position after a turntable orbit about ``focal``: turned about the
    world's up axis (+Y) by ``d_azimuth_deg`` and raised by ``d_elevation_deg`` (kept
    within ±``limit_deg`` of the horizon); the distance stays. With the view up kept at
    +Y the horizon stays level."""
    p, f = _vec(position), _vec(focal)
    v = p - f
    r = float(np.linalg.norm(v))
    if not r > 0:
        return p
    az = math.atan2(v[0], v[2]) + math.radians(d_azimuth_deg)
    el = math.asin(min(1.0, max(-1.0, v[1] / r)))
    lim = math.radians(limit_deg)
    el = min(lim, max(-lim, el + math.radians(d_elevation_deg)))
    return f + r * np.array([math.cos(el) * math.sin(az), math.sin(el),
                             math.cos(el) * math.cos(az)])


def zoom_towards(position, focal, point, factor: float) -> tuple[np.ndarray, np.ndarray]:
    """Camera position and focal point after zooming by ``factor`` (> 1: in) towards
    ``point``: both scale about it, so ``point`` stays where it is on screen (zoom to the
    cursor)."""
    p, f, w = _vec(position), _vec(focal), _vec(point)
    s = 1.0 / float(factor)
    return w + (p - w) * s, w + (f - w) * s


def fit_distance(radius: float, fov_y_deg: float, aspect: float, margin: float = 1.08) -> float:
    """How far from a sphere's centre a perspective camera with vertical field of view
    ``fov_y_deg`` and ``aspect`` (width / height) must be to see all of it, with
    ``margin`` to spare: the narrower of the two fields of view decides."""
    half_v = math.radians(min(max(fov_y_deg, 1e-3), 179.0)) / 2
    half_h = math.atan(math.tan(half_v) * max(aspect, 1e-6))
    half = min(half_v, half_h)
    return max(float(radius), 1e-9) * float(margin) / math.sin(half)


def fit_parallel_scale(radius: float, aspect: float, margin: float = 1.08) -> float:
    """The parallel scale (half the view height) that shows a sphere in an orthographic
    view of ``aspect`` (width / height)."""
    return max(float(radius), 1e-9) * float(margin) * max(1.0, 1.0 / max(aspect, 1e-6))


def bounding_sphere(lo, hi) -> tuple[np.ndarray, float]:
    """Centre and radius of the sphere around the box ``lo``..``hi``."""
    lo, hi = _vec(lo), _vec(hi)
    return (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2


def union_bounds(boxes) -> tuple[np.ndarray, np.ndarray] | None:
    """The box around (lo, hi) boxes (None for none)."""
    boxes = [(np.asarray(lo, np.float64), np.asarray(hi, np.float64)) for lo, hi in boxes]
    if not boxes:
        return None
    return (np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0))


def light_arrow(direction, radius: float, centre=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, ...]:
    """Where the preview draws a directional light: (start, unit direction, length), an
    arrow pointing the way the light travels, outside a sphere of ``radius`` about
    ``centre``."""
    d = _vec(direction)
    n = float(np.linalg.norm(d))
    d = d / n if n > 0 else np.array([0.0, -1.0, 0.0])
    return _vec(centre) - d * (radius * 1.45), d, radius * 0.45


def enclosing_sphere(centre, radius: float, points=()) -> tuple[np.ndarray, float]:
    """The sphere about ``centre`` holding the sphere of ``radius`` and ``points``."""
    c = _vec(centre)
    pts = np.asarray(list(points), np.float64).reshape(-1, 3)
    far = float(np.max(np.linalg.norm(pts - c, axis=1))) if len(pts) else 0.0
    return c, max(float(radius), far)


# --- what the preview draws of an object ------------------------------------------------------


@dataclass(frozen=True)
class PreviewOptions:
    """The preview's toolbar switches that change what an object's layer holds."""

    style: str = "shaded"  # "shaded", "wireframe" or "shaded + edges"
    tangents: bool = True
    bitangents: bool = True
    normals: bool = True
    length: float = 0.08
    max_glyphs: int = 800
    placement: str = "centroids"
    seams: bool = True
    flips: bool = True


@dataclass(frozen=True)
class PartLook:
    """How one material's triangles look in the preview.

    ``colour`` is the display RGB (0..1) VTK draws with: with a ``texture`` the tint
    that multiplies it, else the lightened base colour. ``texture`` is (H, W, 3) uint8
    sRGB, row 0 the top of the image; ``texture_key`` what it came from. ``note`` says
    why a texture the material names is not shown.
    """

    name: str
    colour: tuple[float, float, float]
    diffuse: float
    specular: float
    specular_power: float
    texture: np.ndarray | None = field(default=None, compare=False, repr=False)
    #: ``texture`` as VTK image data holds it: (H·W, 3), the bottom row first.
    texture_rows: np.ndarray | None = field(default=None, compare=False, repr=False)
    texture_key: str | None = None
    uv: tuple[float, ...] | None = None
    repeat: bool = True
    note: str | None = None

    @property
    def ambient(self) -> float:
        """VTK's ambient term: a textured surface keeps its texture readable away from
        the preview's key light (an untextured colour is lightened instead)."""
        return TEXTURE_AMBIENT if self.texture is not None else 0.0

    def surface_key(self) -> tuple:
        """What a change of needs new VTK data (not just new actor properties)."""
        return (self.texture_key, self.uv, self.repeat)

    def props_key(self) -> tuple:
        return (self.colour, self.diffuse, self.specular, self.specular_power, self.ambient)


@dataclass(frozen=True)
class Part:
    """The triangles of one of an object's materials, ready for VTK: ``triangles`` (K, 3)
    int64 index the object's points, ``tcoords`` are the (N, 2) texture coordinates of
    every point (None without a texture)."""

    material: int
    triangles: np.ndarray = field(repr=False)
    tcoords: np.ndarray | None = field(default=None, repr=False)
    look: PartLook | None = None


@dataclass(frozen=True)
class ObjectArrays:
    """Everything the preview draws of one object, in world space.

    ``triangles`` (M, 3) int64 index ``points``; ``glyphs`` is (all frames in object
    space, the drawn indices, world (o, T, B, N)); ``glyph_lines`` maps "t" / "b" / "n"
    to (points, pairs) of the drawn segments; ``seams`` is (points, pairs); ``flips``
    the mirrored triangles and ``flip_triangles`` their corners. ``error`` is set (and
    nothing else) when the mesh cannot be read.
    """

    index: int
    name: str
    key: tuple = field(repr=False)
    points: np.ndarray | None = field(default=None, repr=False)
    normals: np.ndarray | None = field(default=None, repr=False)
    triangles: np.ndarray | None = field(default=None, repr=False)
    parts: tuple[Part, ...] = ()
    lo: np.ndarray | None = None
    hi: np.ndarray | None = None
    glyphs: tuple | None = field(default=None, repr=False)
    glyph_lines: dict = field(default_factory=dict, repr=False)
    seams: tuple | None = field(default=None, repr=False)
    flips: np.ndarray | None = field(default=None, repr=False)
    flip_triangles: np.ndarray | None = field(default=None, repr=False)
    described: str = ""
    short: str = ""
    tangent_mode: str = ""
    notes: tuple[str, ...] = ()
    error: str | None = None

    @property
    def centre(self) -> np.ndarray:
        return bounding_sphere(self.lo, self.hi)[0]

    @property
    def radius(self) -> float:
        return bounding_sphere(self.lo, self.hi)[1]

    def surface_key(self) -> tuple:
        return tuple(p.look.surface_key() for p in self.parts)


def _cells(triangles: np.ndarray) -> np.ndarray:
    """(M, 3) triangles as C-contiguous int64 (what VTK's cell arrays wrap without a copy)."""
    return np.ascontiguousarray(np.asarray(triangles).reshape(-1, 3), dtype=np.int64)


def apply_uv(uvs: np.ndarray, affine: Sequence[float]) -> np.ndarray:
    """UVs through a :func:`renderer.transforms.uv_affine` (u' = a u + b v + c,
    v' = d u + e v + f), as float32."""
    a, b, c, d, e, f = (float(x) for x in affine)
    u, v = uvs[:, 0].astype(np.float64), uvs[:, 1].astype(np.float64)
    return np.stack([a * u + b * v + c, d * u + e * v + f], axis=1).astype(np.float32)


def display_texels(tex) -> np.ndarray:
    """A loaded texture (:class:`renderer.inputs.Texture8` of sRGB bytes, or linear float)
    as (H, W, 3) uint8 sRGB for display, at most :data:`MAX_TEXTURE_SIZE` on a side."""
    from renderer.color import to_srgb8

    if hasattr(tex, "texels"):
        arr = np.asarray(tex.texels)
    else:
        arr = np.asarray(tex)
    step = max(1, math.ceil(max(arr.shape[:2]) / MAX_TEXTURE_SIZE))
    if step > 1:
        arr = arr[::step, ::step]
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.shape[2] < 3:
        arr = np.repeat(arr[:, :, :1], 3, axis=2)
    arr = arr[:, :, :3]
    if arr.dtype != np.uint8:
        arr = to_srgb8(np.clip(arr.astype(np.float32), 0.0, 1.0))
    return np.ascontiguousarray(arr)


def _texels(tex) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) image, row 0 the top, and the same texels as VTK rows (the image is a
    view of those: one copy in memory)."""
    img = display_texels(tex)
    h, w = img.shape[:2]
    rows = np.ascontiguousarray(img[::-1]).reshape(-1, 3)
    return rows.reshape(h, w, 3)[::-1], rows


class PreviewCache:
    """What the preview's worker keeps between jobs: frames, glyphs, seams and textures
    by what they depend on, and the last arrays of each object. One thread uses it."""

    def __init__(self):
        self.frames: LRUCache = LRUCache(16)
        self.seams: LRUCache = LRUCache(16)
        self.textures: LRUCache = LRUCache(6)
        self.objects: dict[int, ObjectArrays] = {}


def _texture_source(om: ObjectMaterial, base_dir):
    """(key, loader, uv affine, repeat, note) of the colour texture of one material, or
    None when it has none. Only local files: a map that must be downloaded first is
    shown once the render has fetched it."""
    from renderer.transforms import uv_affine

    from .images import load_texture, load_texture_data
    from .mesh.maps import find_map
    from .resources import cached_path, local_candidates, resolve

    ref = om.material.texture
    if ref is not None:
        if ref.voronoi is not None:
            return None
        path = None
        if ref.url is None:
            try:
                path = resolve(ref, base_dir, what="texture")
            except CrystalStudioError as exc:
                return (None, None, None, True, f"texture: {exc}")
        else:
            for c in ([] if ref.path is None else local_candidates(ref.path, base_dir)):
                if c.is_file():
                    path = c.resolve()
                    break
            if path is None:
                c = cached_path(ref.url, "")
                path = c if c.is_file() else None
            if path is None:
                return (None, None, None, True, "texture not downloaded yet (the render "
                        "fetches it; Re-render refreshes the preview)")
        uv = tuple(float(x) for x in uv_affine(ref.scale, ref.offset, ref.rotation_deg))
        st = path.stat()
        return (f"file:{path}:{st.st_mtime_ns}:{st.st_size}",
                lambda p=path: load_texture(p, "srgb"), uv, ref.wrap == "repeat", None)
    fmap = om.file_map("texture")
    if fmap is None:
        return None
    uv = tuple(float(x) for x in fmap.uv)
    if fmap.data is not None:
        return (fmap.key, lambda: load_texture_data(fmap.data, fmap.where, "srgb"), uv,
                fmap.wrap == "repeat", None)
    path, tried = find_map(fmap, om.file)
    if path is None:
        return (None, None, None, True, f"{fmap.where}: texture '{fmap.path}' not found")
    st = path.stat()
    return (f"file:{path}:{st.st_mtime_ns}:{st.st_size}",
            lambda p=path: load_texture(p, "srgb"), uv, fmap.wrap == "repeat", None)


def part_looks(obj, mesh: Mesh, base_dir, cache: PreviewCache | None = None) -> list[PartLook]:
    """The look of each of an object's materials, in ``triangle_material`` order."""
    cache = cache or PreviewCache()
    out = []
    for om in object_materials(obj, mesh):
        mat = om.material
        texture = rows = key = uv = note = None
        repeat = True
        src = _texture_source(om, base_dir) if mesh.uvs is not None else None
        if src is not None:
            key, load, uv, repeat, note = src
            if key is not None:
                try:
                    texture, rows = cache.textures.get(key, lambda load=load: _texels(load()))
                except CrystalStudioError as exc:
                    key, uv, note = None, None, f"texture: {exc}"
        elif mesh.uvs is None and (mat.texture is not None or om.file_map("texture")):
            note = "the mesh has no UVs: its texture is not shown"
        colour = texture_tint(mat.base_color) if texture is not None else display_colour(
            mat.base_color)
        out.append(PartLook(om.name, colour, float(mat.diffuse), float(mat.specular),
                            specular_power(mat.shininess), texture, rows,
                            key if texture is not None else None,
                            uv if texture is not None else None, bool(repeat), note))
    return out


def object_key(obj, base_dir, options: PreviewOptions) -> tuple:
    """What an object's preview arrays are computed from (its material included)."""
    return (obj.model_dump_json(), str(base_dir), options)


def geometry_key(obj, base_dir, options: PreviewOptions) -> tuple:
    """What an object's geometry, glyphs and seams are computed from (not its material)."""
    return (obj.mesh.model_dump_json(), obj.transform.model_dump_json(), obj.tangents,
            str(base_dir), options)


def object_arrays(index: int, obj, base_dir, options: PreviewOptions,
                  cache: PreviewCache | None = None) -> ObjectArrays:
    """Everything the preview draws of scene object ``index`` (runs off the GUI thread).

    Reuses the cached arrays of the object when only its material changed.
    """
    from renderer.transforms import model_matrix, normal_matrix

    cache = cache or PreviewCache()
    key = (object_key(obj, base_dir, options), geometry_key(obj, base_dir, options))
    old = cache.objects.get(index)
    if old is not None and old.key == key:
        return old
    try:
        mesh = load_mesh(obj.mesh.model_dump(mode="json"), base_dir)
    except CrystalStudioError as exc:
        return ObjectArrays(index, obj.name, key, error=str(exc))
    looks = part_looks(obj, mesh, base_dir, cache)
    if old is not None and old.error is None and old.key[1] == key[1]:
        geo = old  # the same geometry: new looks only
        parts = tuple(Part(p.material, p.triangles, _tcoords(mesh, looks[p.material], p.tcoords,
                                                         old.parts, k), looks[p.material])
                      for k, p in enumerate(old.parts))
        out = _replace(geo, key=key, parts=parts, notes=_notes(looks))
        cache.objects[index] = out
        return out

    t = obj.transform
    m = model_matrix(t.translate, t.rotate_deg, t.scale_xyz)
    nm = normal_matrix(m)
    p = (mesh.positions.astype(np.float64) @ m[:3, :3].T + m[:3, 3]).astype(np.float32)
    n = mesh.normals.astype(np.float64) @ np.asarray(nm, np.float64)[:3, :3].T
    n = (n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)).astype(np.float32)
    tri = mesh.triangles
    lo, hi = (p.min(axis=0), p.max(axis=0)) if len(p) else (np.zeros(3), np.zeros(3))
    parts = []
    which = mesh.triangle_material if len(looks) > 1 else np.zeros(len(tri), np.int32)
    for k in np.unique(which) if len(tri) else []:
        k = int(k)
        sel = tri[which == k] if len(looks) > 1 else tri
        look = looks[min(k, len(looks) - 1)]
        parts.append(Part(k, _cells(sel), _tcoords(mesh, look), look))

    frames, g = cache.frames.get(
        (mesh.content_hash, obj.tangents, options.placement),
        lambda: (G.frames_of(mesh, obj.tangents), G.glyphs(mesh, obj.tangents,
                                                           options.placement)))
    glyph_data, lines = None, {}
    want = (options.tangents, options.bitangents, options.normals)
    if any(want) and len(g):
        idx = G.sample(len(g), options.max_glyphs)
        start, tw, bw, nw = G.to_world(G.subset(g, idx), m, nm)
        glyph_data = (g, idx, (start, tw, bw, nw))
        for on, tag, v in zip(want, "tbn", (tw, bw, nw), strict=True):
            if on:
                lines[tag] = G.segments(start, start + options.length * v)
    seams = None
    if mesh.uvs is not None and options.seams:
        edges = cache.seams.get(mesh.content_hash, lambda: G.uv_seam_edges(mesh))
        if len(edges):
            seams = G.segments(p[edges[:, 0]], p[edges[:, 1]])
    flips = flip_tri = None
    if mesh.uvs is not None and options.flips:
        flips = G.flipped_triangles(frames)
        flip_tri = _cells(tri[flips]) if len(flips) else None
    out = ObjectArrays(index, obj.name, key, p, n, _cells(tri), tuple(parts), lo, hi,
                       glyph_data, lines, seams, flips, flip_tri, g.describe(), g.short(),
                       obj.tangents, _notes(looks))
    cache.objects[index] = out
    return out


def _tcoords(mesh: Mesh, look: PartLook, old=None, old_parts=(), k: int = 0):
    if look.texture is None or mesh.uvs is None:
        return None
    if old is not None and old_parts[k].look.uv == look.uv:
        return old
    return apply_uv(mesh.uvs, look.uv)


def _notes(looks) -> tuple[str, ...]:
    return tuple(dict.fromkeys(lk.note for lk in looks if lk.note))


def _replace(arrays: ObjectArrays, **kw) -> ObjectArrays:
    from dataclasses import replace

    return replace(arrays, **kw)


def scene_arrays(scene, options: PreviewOptions,
                 cache: PreviewCache | None = None) -> dict[int, ObjectArrays]:
    """:func:`object_arrays` of every visible object of ``scene`` (index → arrays)."""
    cache = cache or PreviewCache()
    out = {}
    for i, obj in enumerate(scene.objects):
        if obj.visible:
            out[i] = object_arrays(i, obj, scene.base_dir, options, cache)
    for i in set(cache.objects) - set(out):
        del cache.objects[i]
    return out


# --- the environment -------------------------------------------------------------------------


def environment_thumbnail(image, base_dir=None, width: int = 256) -> np.ndarray:
    """The scene's environment as a small (width/2, width, 3) uint8 sRGB lat-long image
    (the bundled studio when ``image`` is None); an HDR is tone-mapped (x / (1 + x)) so
    its bright spots show. Raises a CrystalStudioError for a file that cannot be used."""
    from .resources import resolve
    from .textures.environment import STUDIO_PATH, load_environment

    path = STUDIO_PATH if image is None else resolve(image, base_dir,
                                                     what="environment image")
    tex = load_environment(path)
    from renderer.color import to_srgb8

    ldr = hasattr(tex, "texels")
    arr = np.asarray(tex.texels if ldr else tex)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    h, w = arr.shape[:2]
    ys = np.minimum((np.arange(width // 2) + 0.5) * h / (width // 2), h - 1).astype(int)
    xs = np.minimum((np.arange(width) + 0.5) * w / width, w - 1).astype(int)
    small = arr[ys][:, xs]
    small = np.repeat(small[:, :, :1], 3, axis=2) if small.shape[2] < 3 else small[:, :, :3]
    if ldr:  # sRGB bytes: shown as they are
        return np.ascontiguousarray(small.astype(np.uint8))
    lin = np.maximum(small.astype(np.float32), 0.0)
    return np.ascontiguousarray(to_srgb8(np.clip(lin / (1.0 + lin), 0.0, 1.0)))
