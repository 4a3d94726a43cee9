"""Compile a scene description into the renderer's arrays (RenderInputs).

Each stage is cached by the hash of what it depends on, so editing a light
does not reload meshes, re-transform geometry or re-decode textures:

- meshes: by file (path, mtime, size) or primitive spec (in :mod:`.mesh`);
- world-space geometry: by (mesh content hash, transform);
- the merged geometry of all objects: by the tuple of their geometry keys;
- decoded textures: by (path, mtime, size, colour space) (in :mod:`.images`);
- the packed texture atlas: by the tuple of texture keys.
"""

from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass

import numpy as np

from renderer import config as RC
from renderer.crystal import f0_from_ior
from renderer.inputs import Camera as RCamera
from renderer.inputs import (
    RenderInputs,
    Texture8,
    Textures,
    background_row,
    default_material,
    light_row,
    noise_row,
    shadow_settings_row,
    toon_row,
)
from renderer.transforms import model_matrix, uv_affine
from renderer.vertex import transform_normals, transform_points, transform_tangents

from .cache import LRUCache
from .errors import CrystalStudioError, SceneError
from .images import NORMAL8, load_texture
from .mesh import Mesh, load_mesh
from .mesh.tangents import tangent_frames
from .resources import RESOURCES_DIR, resolve
from .scene import Scene
from .textures.environment import STUDIO_PATH, load_environment
from .textures.voronoi import bake_voronoi_map, encode_normal_map

_FIT = {"stretch": RC.FIT_STRETCH, "fit": RC.FIT_FIT, "fill": RC.FIT_FILL, "tile": RC.FIT_TILE}
_WRAP = {"repeat": RC.WRAP_REPEAT, "clamp": RC.WRAP_CLAMP}
#: Material field, renderer slot, colour space, channels kept, MTL field.
_SLOT_FIELDS = (
    ("texture", RC.SLOT_DIFFUSE, "srgb", None, "diffuse_map"),
    ("specular_map", RC.SLOT_SPECULAR, "linear", 1, "specular_map"),  # red channel
    ("normal_map", RC.SLOT_NORMAL, "normal", 3, "normal_map"),
)


_geometry = LRUCache(32)
_merged = LRUCache(8)
_atlas = LRUCache(8)
#: Counts of cache misses per stage, for tests and the studio's log.
stats = {"geometry": 0, "merged": 0, "atlas": 0}


_stats_lock = threading.Lock()


def _count(stage: str) -> None:
    with _stats_lock:
        stats[stage] += 1


def clear_caches() -> None:
    """Forget every compiled stage."""
    for c in (_geometry, _merged, _atlas):
        c.clear()


@dataclass(frozen=True)
class _WorldGeometry:
    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    triangles: np.ndarray
    tangents: np.ndarray  # (V, 4): world tangent and sign; zeros when not needed


def _tangent_mode(obj, mesh: Mesh) -> str | None:
    """The per-vertex tangent mode an object needs: only with a normal map, not per fragment."""
    mtl = mesh.materials[0] if mesh.materials else None
    has_map = obj.material.normal_map is not None or (mtl is not None and mtl.normal_map)
    return obj.tangents if has_map and obj.tangents != "per_fragment" else None


def _world(mesh: Mesh, transform, tangent_mode: str | None) -> tuple[tuple, _WorldGeometry]:
    t = (tuple(transform.translate), tuple(transform.rotate_deg), tuple(transform.scale_xyz))
    key = (mesh.content_hash, t, tangent_mode)

    def build():
        _count("geometry")
        m = model_matrix(*t)
        src = mesh
        if tangent_mode is not None:
            # MikkTSpace may split vertices: the frames' mesh replaces the input.
            frames = tangent_frames(mesh, tangent_mode)
            src = frames.mesh
            tangents = transform_tangents(frames.tangents, frames.signs, m)
        else:
            tangents = np.zeros((len(src.positions), 4), np.float32)
        n = len(src.positions)
        uvs = src.uvs if src.uvs is not None else np.zeros((n, 2), np.float32)
        return _WorldGeometry(
            transform_points(src.positions, m),
            transform_normals(src.normals, m),
            np.ascontiguousarray(uvs, np.float32),
            src.triangles,
            tangents,
        )

    return key, _geometry.get(key, build)


def _merge(parts: list[tuple[int, tuple, _WorldGeometry]]):
    """Concatenate (object index, key, geometry) parts; triangles keep their object index."""
    key = tuple((i, k) for i, k, _ in parts)

    def build():
        _count("merged")
        if not parts:
            z3, z2 = np.zeros((0, 3), np.float32), np.zeros((0, 2), np.float32)
            z4 = np.zeros((0, 4), np.float32)
            return z3, z3, z2, np.zeros((0, 3), np.int32), np.zeros(0, np.int32), z4
        geo = [g for _, _, g in parts]
        offsets = np.cumsum([0] + [len(g.positions) for g in geo[:-1]])
        tris = [g.triangles + o for g, o in zip(geo, offsets, strict=True)]
        return (
            np.concatenate([g.positions for g in geo]),
            np.concatenate([g.normals for g in geo]),
            np.concatenate([g.uvs for g in geo]),
            np.concatenate(tris).astype(np.int32),
            np.concatenate([np.full(len(g.triangles), i, np.int32) for i, _, g in parts]),
            np.concatenate([g.tangents for g in geo]),
        )

    return _merged.get(key, build)


class _TextureTable:
    """Collects the textures a scene uses and gives each an index in the atlas."""

    def __init__(self):
        self.keys: list[tuple] = []
        self.arrays: list[np.ndarray] = []

    def add(self, path, colorspace: str, channels: int | None = None) -> int:
        """Index of ``path`` in the atlas; ``channels=1`` keeps only the first channel."""
        tex = load_texture(path, colorspace)
        arr = tex.texels if isinstance(tex, Texture8) else tex
        if channels is not None and arr.shape[2] > channels:
            arr = np.ascontiguousarray(arr[:, :, :channels])
            tex = Texture8(arr, tex.lut) if isinstance(tex, Texture8) else arr
        st = os.stat(path)
        key = (str(path), st.st_mtime_ns, st.st_size, colorspace, arr.shape)
        if key in self.keys:
            return self.keys.index(key)
        self.keys.append(key)
        self.arrays.append(tex)
        return len(self.keys) - 1

    def add_generated(self, key: tuple, make) -> int:
        """Index of a generated texture (``make()`` builds it once per key)."""
        if key in self.keys:
            return self.keys.index(key)
        self.keys.append(key)
        self.arrays.append(make())
        return len(self.keys) - 1

    def pack(self) -> Textures:
        def build():
            _count("atlas")
            return Textures.pack(self.arrays)

        return _atlas.get(tuple(self.keys), build)


def _at(err: CrystalStudioError, scene: Scene, json_path: str) -> CrystalStudioError:
    """Re-raise a file error as coming from the scene entry that referenced the file."""
    detail = f"{err.source}: {err.message}" if err.source else err.message
    return type(err)(detail, source=scene.source, location=json_path)


def _material_rows(obj, mesh: Mesh, scene: Scene, table: _TextureTable, where: str):
    mat = obj.material
    row, slots = default_material(
        mat.base_color, mat.ambient, mat.diffuse, mat.specular, mat.shininess
    )
    row[RC.MAT_NORMAL_STRENGTH] = mat.normal_strength
    row[RC.MAT_NORMAL_GREEN] = 1.0 if mat.normal_map_convention == "opengl" else -1.0
    row[RC.MAT_TANGENT_MODE] = (
        RC.TANGENT_FRAGMENT if obj.tangents == "per_fragment" else RC.TANGENT_VERTEX
    )
    cr, fa = mat.crystal, mat.facets
    row[RC.MAT_CRYSTAL] = cr.enabled
    row[RC.MAT_F0] = f0_from_ior(cr.ior)
    row[RC.MAT_REFLECT] = cr.reflection
    row[RC.MAT_SPARKLE] = cr.sparkle
    row[RC.MAT_SPARKLE_EXP] = cr.sparkle_sharpness
    row[RC.MAT_TINT_R : RC.MAT_TINT_B + 1] = cr.tint
    row[RC.MAT_TRANSPARENCY] = cr.transparency
    row[RC.MAT_REFRACTION] = cr.refraction
    row[RC.MAT_FACETS] = fa.enabled
    row[RC.MAT_INV_CELL] = 1.0 / fa.cell_size
    row[RC.MAT_TAN_TILT] = math.tan(math.radians(fa.tilt_deg))
    row[RC.MAT_FACET_SEED] = fa.seed
    row[RC.MAT_BEVEL] = fa.bevel
    row[RC.MAT_EDGE_DARK] = fa.edge_darkening
    row[RC.MAT_NOISE] = mat.noise.enabled
    mtl = mesh.materials[0] if mesh.materials else None
    for field, slot, space, channels, mtl_field in _SLOT_FIELDS:
        ref = getattr(mat, field)
        if ref is not None and ref.voronoi is not None:
            # A generated facet map: kept as its 8-bit encoding, decoded like a PNG of it.
            params = ref.voronoi
            slots[slot, 0] = table.add_generated(
                ("voronoi", params.cache_key()),
                lambda p=params: Texture8(encode_normal_map(bake_voronoi_map(p)), NORMAL8),
            )
            slots[slot, 1:7] = uv_affine(ref.scale, ref.offset, ref.rotation_deg)
            slots[slot, 7] = _WRAP[ref.wrap]
            continue
        if ref is not None:
            path, extra = ref, ()  # a path and/or a backup URL
            affine, wrap = uv_affine(ref.scale, ref.offset, ref.rotation_deg), _WRAP[ref.wrap]
        elif mtl is not None and getattr(mtl, mtl_field):
            # The OBJ's MTL names the map and the scene does not: use the MTL's.
            path, extra = getattr(mtl, mtl_field), (mtl.base_dir,) if mtl.base_dir else ()
            affine, wrap = uv_affine(), RC.WRAP_REPEAT
        else:
            continue
        try:
            resolved = resolve(path, scene.base_dir, what="texture", extra_dirs=extra)
            index = table.add(resolved, space, channels)
        except CrystalStudioError as e:
            raise _at(e, scene, f"{where}.material.{field}") from None
        slots[slot, 0] = index
        slots[slot, 1:7] = affine
        slots[slot, 7] = wrap
    return row, slots


def _noise_rows(scene: Scene) -> np.ndarray:
    """One noise-material row per object (zeros where its noise is off or it is hidden)."""
    rows = np.zeros((max(len(scene.objects), 1), RC.NOISE_STRIDE), np.float32)
    for i, obj in enumerate(scene.objects):
        nz = obj.material.noise
        if not (obj.visible and nz.enabled):
            continue
        rows[i] = noise_row(
            RC.NOISE_KINDS[nz.pattern],
            RC.SPACE_UV if nz.space == "uv" else RC.SPACE_OBJECT,
            nz.scale, nz.octaves, nz.persistence, nz.lacunarity, nz.seed,
            nz.color_a, nz.color_b, nz.color_c, nz.frequency, nz.warp, nz.sharpness,
            nz.color_amount, nz.specular_variation, nz.bump, _pattern_xf(obj),
        )  # fmt: skip
    return rows


def _pattern_xf(obj) -> np.ndarray:
    """World → pattern map of an object's noise: q = S (R (A p + t) + o), 12 numbers."""
    nz, tr = obj.material.noise, obj.transform
    world_to_obj = np.linalg.inv(
        model_matrix(tuple(tr.translate), tuple(tr.rotate_deg), tuple(tr.scale_xyz))
    )
    turn = model_matrix(tuple(nz.offset), tuple(nz.rotate_deg), (1.0, 1.0, 1.0))
    return (nz.scale * (turn @ world_to_obj))[:3].reshape(12)


def _lights(scene: Scene) -> np.ndarray:
    rows = []
    for light in scene.lights:
        if light.kind == "ambient":
            rows.append(light_row(RC.LIGHT_AMBIENT, light.color, light.intensity))
        elif light.kind == "directional":
            rows.append(
                light_row(
                    RC.LIGHT_DIRECTIONAL,
                    light.color,
                    light.intensity,
                    light.direction,
                    shadows=light.shadows,
                )
            )
        else:
            rows.append(
                light_row(
                    RC.LIGHT_POINT,
                    light.color,
                    light.intensity,
                    light.position,
                    1.0 if light.falloff == "inverse_square" else 0.0,
                    shadows=light.shadows,
                )
            )
    return np.array(rows, np.float32).reshape(-1, RC.LIGHT_STRIDE)


def _shadow_settings(scene: Scene) -> np.ndarray:
    m = scene.shading.shadow_map
    return shadow_settings_row(
        m.resolution, m.pcf, m.bias, m.slope_bias, m.normal_offset, m.poisson_radius
    )


def _background(scene: Scene, table: _TextureTable) -> np.ndarray:
    bg = scene.image.background
    if bg.mode == "image":
        try:
            path = resolve(bg.image, scene.base_dir, what="background image")
            index = table.add(path, "srgb")
        except CrystalStudioError as e:
            raise _at(e, scene, "image.background.image") from None
        return background_row(RC.BG_IMAGE, bg.color, tex_index=index, fit=_FIT[bg.image.fit])
    mode = RC.BG_GRADIENT if bg.mode == "gradient" else RC.BG_COLOR
    return background_row(mode, bg.color, bg.gradient.top, bg.gradient.bottom)


def _environment(scene: Scene, table: _TextureTable) -> np.ndarray:
    """The environment row; the texture is loaded only when some material is a crystal."""
    env = scene.environment
    wanted = scene.shading.crystal and any(
        o.visible and o.material.crystal.enabled for o in scene.objects
    )
    if not wanted:
        return np.float32([-1, 0, 1, 0])
    try:
        if env.image is None:
            path = STUDIO_PATH
        else:
            path = resolve(env.image, scene.base_dir, what="environment image")
        st = os.stat(path)
        index = table.add_generated(
            ("environment", str(path), st.st_mtime_ns, st.st_size),
            lambda: load_environment(path),
        )
    except CrystalStudioError as e:
        raise _at(e, scene, "environment.image") from None
    t = math.radians(env.rotation_deg)
    return np.float32([index, env.intensity, math.cos(t), math.sin(t)])


def toon_texture_path(texture: str, base_dir=None):
    """A bundled toon texture's file (``resources/toon/NAME.png``) or a resolved image path."""
    from .scene.toon import BUNDLED_TOON_TEXTURES

    if texture in BUNDLED_TOON_TEXTURES:
        return RESOURCES_DIR / "toon" / f"{texture}.png"
    return resolve(texture, base_dir, what="toon texture")


def _depth_range(scene: Scene, positions: np.ndarray) -> tuple[float, float]:
    # Eye depth (along the camera's forward axis) of the nearest and farthest vertex.
    cam = scene.camera
    eye = np.asarray(cam.position, np.float64)
    fwd = np.asarray(cam.target, np.float64) - eye
    fwd /= np.linalg.norm(fwd)
    d = (positions.astype(np.float64) - eye) @ fwd if len(positions) else np.ones(1)
    near = max(float(d.min()), cam.near)
    return near, max(float(d.max()), near * 1.0001)


def _toon_style(scene: Scene, table, positions: np.ndarray) -> np.ndarray:
    s = scene.shading
    if not (s.toon or s.xtoon):
        return toon_row()
    thr, tones = s.toon_style.resolved()
    x, o, t = s.xtoon_style, s.outlines, s.toon_style
    tex = -1
    if s.xtoon:
        try:
            tex = table.add(toon_texture_path(x.texture, scene.base_dir), "srgb")
        except CrystalStudioError as e:
            raise _at(e, scene, "shading.xtoon_style.texture") from None
    zmin, zmax = _depth_range(scene, positions)
    zmin = x.z_min if x.z_min is not None else zmin
    r = x.r if x.r is not None else max(zmax / zmin, 1.0001)
    return toon_row(
        RC.TOON_MODE_XTOON if s.xtoon else RC.TOON_MODE_TOON,
        thr,
        tones,
        t.specular,
        t.specular_threshold,
        t.specular_tone,
        tex,
        RC.XTOON_DETAILS[x.detail],
        zmin,
        r,
        x.orientation_r,
        x.highlight_s,
        o.enabled,
        o.width,
        o.depth_threshold,
        o.crease_angle_deg,
        o.color,
    )


def _object_xf(scene: Scene) -> np.ndarray:
    """Per object, the world → object affine map (rows of [A | t]) for solid facets."""
    rows = []
    for obj in scene.objects:
        tr = obj.transform
        m = model_matrix(tuple(tr.translate), tuple(tr.rotate_deg), tuple(tr.scale_xyz))
        rows.append(np.linalg.inv(m)[:3].reshape(12))
    return np.array(rows, np.float32).reshape(-1, 12)


def _camera(scene: Scene) -> RCamera:
    c = scene.camera
    return RCamera(
        tuple(c.position),
        tuple(c.target),
        tuple(c.up),
        float(c.fov_y_deg),
        float(c.near),
        float(c.far),
        c.projection == "orthographic",
        float(c.ortho_height),
    )


def _flags(scene: Scene) -> np.ndarray:
    s = scene.shading
    f = np.zeros(RC.N_FLAGS, np.int32)
    f[RC.FLAG_TEXTURE] = s.texture_mapping
    f[RC.FLAG_SPECULAR_MAP] = s.specular_mapping
    f[RC.FLAG_NORMAL_MAP] = s.normal_mapping
    f[RC.FLAG_SHADOWS] = s.shadows
    f[RC.FLAG_CULL_BACK] = s.backface_culling
    f[RC.FLAG_CRYSTAL] = s.crystal
    f[RC.FLAG_SOLID_FACETS] = s.solid_facets
    f[RC.FLAG_NOISE] = s.noise
    return f


def compile_scene(scene: Scene) -> RenderInputs:
    """Turn a validated :class:`~crystal_studio.scene.Scene` into RenderInputs.

    Raises
    ------
    CrystalStudioError
        A mesh or texture that cannot be found or read; the message names the
        JSON path of the entry (``objects[0].mesh``) and the file.
    """
    if not isinstance(scene, Scene):
        raise SceneError(f"expected a Scene, found {type(scene).__name__}")
    table = _TextureTable()
    parts, mats, slots = [], [], []
    for i, obj in enumerate(scene.objects):
        if not obj.visible:  # keeps its material row, so object ids stay indices into objects
            row, slot = default_material()
            mats.append(row)
            slots.append(slot)
            continue
        where = f"objects[{i}]"
        spec = obj.mesh.model_dump(mode="json")
        try:
            mesh = load_mesh(spec, scene.base_dir)
        except CrystalStudioError as e:
            raise _at(e, scene, f"{where}.mesh") from None
        key, geometry = _world(mesh, obj.transform, _tangent_mode(obj, mesh))
        if not np.isfinite(geometry.positions).all():
            raise SceneError("the transform puts vertices beyond float32 range; expected "
                             "coordinates below about 1e38", source=scene.source,
                             location=f"{where}.transform")
        parts.append((i, key, geometry))
        row, slot = _material_rows(obj, mesh, scene, table, where)
        mats.append(row)
        slots.append(slot)
    positions, normals, uvs, triangles, tri_object, tangents = _merge(parts)
    if not mats:  # no objects: one unused material keeps the arrays well-formed
        row, slot = default_material()
        mats, slots = [row], [slot]
    background = _background(scene, table)
    environment = _environment(scene, table)
    toon = _toon_style(scene, table, positions)  # before the table is packed
    aa = scene.shading.antialiasing
    return RenderInputs(
        positions=positions,
        normals=normals,
        uvs=uvs,
        triangles=triangles,
        tri_object=tri_object,
        materials=np.array(mats),
        slots=np.array(slots),
        lights=_lights(scene),
        background=background,
        flags=_flags(scene),
        camera=_camera(scene),
        textures=table.pack(),
        aa_filter=RC.FILTERS[aa.filter],
        seed=int(aa.seed),
        tangents=tangents,
        object_xf=_object_xf(scene) if scene.objects else None,
        environment=environment,
        shadow_settings=_shadow_settings(scene),
        toon_style=toon,
        noise=_noise_rows(scene),
    )
