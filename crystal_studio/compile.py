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

import json
import math
import os
import threading
import warnings
from dataclasses import dataclass

import numpy as np

from renderer import config as RC
from renderer import layout as L
from renderer.crystal import f0_from_ior
from renderer.inputs import Camera as RCamera
from renderer.inputs import RenderInputs, Texture8, Textures, default_material
from renderer.transforms import model_matrix, uv_affine
from renderer.vertex import transform_normals, transform_points, transform_tangents

from .budget import check_scene
from .cache import LRUCache
from .errors import CrystalStudioError, SceneError, SceneWarning
from .images import NORMAL8, height_to_normal, is_height_map, load_texture, load_texture_data
from .materials import ObjectMaterial, object_materials, scene_materials
from .mesh import FileMap, FileMaterial, Mesh, load_mesh
from .mesh.maps import find_map
from .mesh.tangents import tangent_frames
from .resources import RESOURCES_DIR, resolve
from .scene import Scene
from .textures.environment import STUDIO_PATH, load_environment
from .textures.voronoi import bake_voronoi_map, encode_normal_map

#: Material field, renderer slot, colour space, channels kept.
_SLOT_FIELDS = (
    ("texture", L.SLOT_DIFFUSE, "srgb", None),
    ("specular_map", L.SLOT_SPECULAR, "linear", 1),  # red channel
    ("normal_map", L.SLOT_NORMAL, "normal", 3),
)


#: The world → object map of no transform.
_IDENTITY_XF = np.float32([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0])
#: The NOISE row of a material without noise.
_NO_NOISE = np.zeros(L.NOISE_STRIDE, np.float32)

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
    tri_material: np.ndarray  # (T,) int32: index into the mesh's materials


def tangent_mode(obj, mesh: Mesh) -> str:
    """The tangent frames an object uses: ``auto`` is the file's (glTF TANGENT, mesh JSON)
    when the mesh stores them, else MikkTSpace; ``file`` without stored frames warns and
    uses MikkTSpace."""
    mode = obj.tangents
    if mode == "auto":
        return "file" if mesh.has_tangents else "mikktspace"
    if mode == "file" and not mesh.has_tangents:
        warnings.warn(f"{mesh.source or mesh.name}: tangents 'file' asked for, but the file "
                      "stores no tangents; using MikkTSpace", SceneWarning, stacklevel=3)
        return "mikktspace"
    return mode


def _tangent_mode(obj, mesh: Mesh, mats: list[ObjectMaterial]) -> str | None:
    """The per-vertex tangent mode an object needs: only with a normal map, not per fragment."""
    has_map = any(om.material.normal_map is not None or om.file_map("normal_map") is not None
                  for om in mats)
    mode = tangent_mode(obj, mesh)
    return mode if has_map and mode != "per_fragment" else None


def _world(mesh: Mesh, transform, tangent_mode: str | None) -> tuple[tuple, _WorldGeometry]:
    t = (tuple(transform.translate), tuple(transform.rotate_deg), tuple(transform.scale_xyz))
    key = (mesh.content_hash, t, tangent_mode)

    def build():
        _count("geometry")
        m = model_matrix(*t)
        src = mesh
        if tangent_mode is not None:
            # MikkTSpace may split vertices: the frames' mesh replaces the input.
            frames = tangent_frames(mesh, "mikktspace" if tangent_mode == "file" else
                                    tangent_mode, use_stored=tangent_mode == "file")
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
            src.triangle_material,
        )

    return key, _geometry.get(key, build)


def _merge(parts: list[tuple[int, tuple, _WorldGeometry]]):
    """Concatenate (first material row, key, geometry) parts; each triangle's material
    row is its part's first row plus its index into the mesh's materials."""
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
            np.concatenate([g.tri_material + first for first, _, g in parts]).astype(np.int32),
            np.concatenate([g.tangents for g in geo]),
        )

    return _merged.get(key, build)


def _channels(tex, channels: int | None):
    """A texture with only its first ``channels`` channels (all with None)."""
    arr = tex.texels if isinstance(tex, Texture8) else tex
    if channels is None or arr.shape[2] <= channels:
        return tex
    arr = np.ascontiguousarray(arr[:, :, :channels])
    return Texture8(arr, tex.lut) if isinstance(tex, Texture8) else arr


def _bump_texture(fmap: FileMap, path) -> Texture8:
    """A bump map as a normal map: a grey image holds heights (turned into normals), a
    coloured one is a normal map already (as Blender and most exporters write them)."""
    if path is not None:
        raw = load_texture(path, "linear")
    else:
        raw = load_texture_data(fmap.data, fmap.where, "linear")
    texels = raw.texels if isinstance(raw, Texture8) else raw
    if not is_height_map(texels if isinstance(raw, Texture8) else np.round(texels * 255)):
        tex = load_texture(path, "normal") if path is not None else load_texture_data(
            fmap.data, fmap.where, "normal")
        return _channels(tex, 3)
    grey = texels[:, :, 0].astype(np.float32)
    if isinstance(raw, Texture8):
        grey = grey / 255.0
    return Texture8(encode_normal_map(height_to_normal(grey)), NORMAL8)


class _TextureTable:
    """Collects the textures a scene uses and gives each an index in the atlas."""

    def __init__(self):
        self.keys: list[tuple] = []
        self.arrays: list[np.ndarray] = []

    def add(self, path, colorspace: str, channels: int | None = None) -> int:
        """Index of ``path`` in the atlas; ``channels=1`` keeps only the first channel."""
        tex = _channels(load_texture(path, colorspace), channels)
        arr = tex.texels if isinstance(tex, Texture8) else tex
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

    def add_file_map(self, fmap: FileMap, fm: FileMaterial, colorspace: str,
                     channels: int | None, bump: bool) -> int:
        """Index of a texture a mesh file names (a path it resolves, or embedded bytes); -1
        with one warning when it cannot be found or read (the surface renders without it).
        ``bump``: a bump map, converted to a normal map when it holds heights."""
        path = None
        if fmap.data is None:
            path, tried = find_map(fmap, fm)
            if path is None:
                shown = ", ".join(map(str, tried)) or "no folder"
                warnings.warn(f"{fmap.where}: texture '{fmap.path}' not found (tried {shown}); "
                              f"material '{fm.name}' renders without it", SceneWarning,
                              stacklevel=4)
                return -1
        try:
            if bump:
                st = None if path is None else os.stat(path)
                key = ("bump", fmap.key if path is None else str(path),
                       None if st is None else (st.st_mtime_ns, st.st_size))
                return self.add_generated(key, lambda: _bump_texture(fmap, path))
            if path is not None:
                return self.add(path, colorspace, channels)
            key = ("embedded", fmap.key, colorspace, channels)
            return self.add_generated(key, lambda: _channels(
                load_texture_data(fmap.data, fmap.where, colorspace), channels))
        except CrystalStudioError as e:
            warnings.warn(f"{fmap.where}: texture '{fmap.path or 'embedded image'}' cannot be "
                          f"used ({e}); material '{fm.name}' renders without it",
                          SceneWarning, stacklevel=4)
            return -1

    def pack(self) -> Textures:
        def build():
            _count("atlas")
            return Textures.pack(self.arrays)

        return _atlas.get(tuple(self.keys), build)


def _at(err: CrystalStudioError, scene: Scene, json_path: str) -> CrystalStudioError:
    """Re-raise a file error as coming from the scene entry that referenced the file."""
    detail = f"{err.source}: {err.message}" if err.source else err.message
    return type(err)(detail, source=scene.source, location=json_path)


def material_row(mat, tangents: str = "mikktspace") -> np.ndarray:
    """A scene material's MATERIAL row (every field by name; see renderer.layout)."""
    cr, fa = mat.crystal, mat.facets
    return L.MATERIAL.pack(
        base_color=mat.base_color, ambient=mat.ambient, diffuse=mat.diffuse,
        specular=mat.specular, shininess=mat.shininess, normal_strength=mat.normal_strength,
        normal_green=mat.normal_map_convention,
        tangent_mode="fragment" if tangents == "per_fragment" else "vertex",
        crystal=cr.enabled, f0=f0_from_ior(cr.ior), reflection=cr.reflection,
        sparkle=cr.sparkle, sparkle_sharpness=cr.sparkle_sharpness, tint=cr.tint,
        transparency=cr.transparency, refraction=cr.refraction,
        facets=fa.enabled, inv_cell=1.0 / fa.cell_size,
        tan_tilt=math.tan(math.radians(fa.tilt_deg)), facet_seed=fa.seed, bevel=fa.bevel,
        edge_darkening=fa.edge_darkening, noise=mat.noise.enabled,
    )  # fmt: skip


def slot_row(texture: int = -1, ref=None) -> np.ndarray:
    """A SLOT row: texture index and a map's UV transform and wrap (identity, repeat
    without ``ref``)."""
    if ref is None:
        return L.SLOT.pack(texture=texture, uv=uv_affine(), wrap="repeat")
    return L.SLOT.pack(texture=texture, uv=uv_affine(ref.scale, ref.offset, ref.rotation_deg),
                       wrap=ref.wrap)


def file_slot_row(texture: int, fmap: FileMap) -> np.ndarray:
    """A SLOT row for a texture a mesh file names: its own UV transform and wrap."""
    return L.SLOT.pack(texture=texture, uv=fmap.uv, wrap=fmap.wrap)


def _field_path(obj, om: ObjectMaterial, where: str, field: str) -> str:
    """The JSON path a scene map comes from: the per-name patch if it sets it."""
    if om.name and field in obj.material_patch(om.name):
        return f"{where}.materials[{json.dumps(om.name, ensure_ascii=False)}].{field}"
    return f"{where}.material.{field}"


def _material_rows(obj, om: ObjectMaterial, scene: Scene, table: _TextureTable, where: str,
                   tangents: str):
    """The MATERIAL row and SLOT rows of one of an object's materials."""
    mat = om.material
    row = material_row(mat, tangents)
    slots = np.stack([slot_row() for _ in range(L.N_SLOTS)])
    for field, slot, space, channels in _SLOT_FIELDS:
        ref = getattr(mat, field)
        if ref is not None and ref.voronoi is not None:
            # A generated facet map: kept as its 8-bit encoding, decoded like a PNG of it.
            params = ref.voronoi
            index = table.add_generated(
                ("voronoi", params.cache_key()),
                lambda p=params: Texture8(encode_normal_map(bake_voronoi_map(p)), NORMAL8),
            )
            slots[slot] = slot_row(index, ref)
        elif ref is not None:  # a path and/or a backup URL: an error when it fails
            try:
                resolved = resolve(ref, scene.base_dir, what="texture")
                index = table.add(resolved, space, channels)
            except CrystalStudioError as e:
                raise _at(e, scene, _field_path(obj, om, where, field)) from None
            slots[slot] = slot_row(index, ref)
        elif (fmap := om.file_map(field)) is not None:
            # The mesh file names the map and the scene does not: a warning if it fails.
            bump = field == "normal_map" and om.file.bump
            index = table.add_file_map(fmap, om.file, space, channels, bump)
            if index >= 0:
                slots[slot] = file_slot_row(index, fmap)
    return row, slots


def noise_row(nz, xf) -> np.ndarray:
    """A scene noise material's NOISE row; ``xf`` its world → pattern map (12 numbers)."""
    return L.NOISE.pack(
        kind=nz.pattern, space=nz.space, scale=nz.scale, octaves=nz.octaves,
        persistence=nz.persistence, lacunarity=nz.lacunarity, base=nz.seed,
        color_a=nz.color_a, color_b=nz.color_b, color_c=nz.color_c, frequency=nz.frequency,
        warp=nz.warp, sharpness=nz.sharpness, color_amount=nz.color_amount,
        specular_variation=nz.specular_variation, bump=nz.bump, xf=xf,
    )  # fmt: skip


def _noise(obj, mat) -> np.ndarray:
    """The NOISE row of one of an object's materials (zeros where its noise is off)."""
    nz = mat.noise
    return noise_row(nz, _pattern_xf(obj, nz)) if nz.enabled else _NO_NOISE


def _pattern_xf(obj, nz) -> np.ndarray:
    """World → pattern map of an object's noise: q = S (R (A p + t) + o), 12 numbers."""
    tr = obj.transform
    world_to_obj = np.linalg.inv(
        model_matrix(tuple(tr.translate), tuple(tr.rotate_deg), tuple(tr.scale_xyz))
    )
    turn = model_matrix(tuple(nz.offset), tuple(nz.rotate_deg), (1.0, 1.0, 1.0))
    return (nz.scale * (turn @ world_to_obj))[:3].reshape(12)


def light_row(light) -> np.ndarray:
    """A scene light's LIGHT row: rgb = colour × intensity, the unit direction it travels
    or its position."""
    rgb = np.asarray(light.color, np.float64) * light.intensity
    if light.kind == "ambient":
        vector, falloff, shadows = (0.0, 0.0, 0.0), False, False
    elif light.kind == "directional":
        d = np.asarray(light.direction, np.float64)
        vector, falloff, shadows = d / np.linalg.norm(d), False, light.shadows
    else:
        vector, falloff = light.position, light.falloff == "inverse_square"
        shadows = light.shadows
    return L.LIGHT.pack(kind=light.kind, rgb=rgb, vector=vector, falloff=falloff,
                        shadows=shadows, map=-1)


def _lights(scene: Scene) -> np.ndarray:
    rows = [light_row(light) for light in scene.lights]
    return np.array(rows, np.float32).reshape(-1, L.LIGHT_STRIDE)


def shadow_settings_row(m) -> np.ndarray:
    """The SHADOW row of a scene's shadow-map settings."""
    return L.SHADOW.pack(resolution=m.resolution, pcf=m.pcf, bias=m.bias,
                         slope_bias=m.slope_bias, normal_offset=m.normal_offset,
                         poisson_radius=m.poisson_radius)


def background_row(bg, texture: int = -1) -> np.ndarray:
    """The BACKGROUND row of a scene's background (``texture``: its image's index)."""
    fit = bg.image.fit if bg.mode == "image" else "fill"
    return L.BACKGROUND.pack(mode=bg.mode, color=bg.color, top=bg.gradient.top,
                             bottom=bg.gradient.bottom, texture=texture, fit=fit)


def _background(scene: Scene, table: _TextureTable) -> np.ndarray:
    bg = scene.image.background
    if bg.mode == "image":
        try:
            path = resolve(bg.image, scene.base_dir, what="background image")
            index = table.add(path, "srgb")
        except CrystalStudioError as e:
            raise _at(e, scene, "image.background.image") from None
        return background_row(bg, index)
    return background_row(bg)


def environment_row(env, texture: int = -1) -> np.ndarray:
    """The ENVIRONMENT row (``texture`` -1: no environment)."""
    t = math.radians(env.rotation_deg)
    return L.ENVIRONMENT.pack(texture=texture, intensity=env.intensity, cos=math.cos(t),
                              sin=math.sin(t))


def _environment(scene: Scene, table: _TextureTable, crystal: bool) -> np.ndarray:
    """The environment row; the texture is loaded only when some material is a crystal."""
    env = scene.environment
    wanted = scene.shading.crystal and crystal
    if not wanted:
        return environment_row(env)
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
    return environment_row(env, index)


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


def toon_row(shading, texture: int = -1, zmin: float = 1.0, r: float = 2.0) -> np.ndarray:
    """The TOON row of a scene's shading: mode, bands, X-Toon (``texture`` its toon
    texture's index, the depth detail's z_min and r) and outlines."""
    s = shading
    thr, tones = s.toon_style.resolved()
    x, o, t = s.xtoon_style, s.outlines, s.toon_style
    return L.TOON.pack(
        mode="xtoon" if s.xtoon else ("toon" if s.toon else "off"), bands=len(tones),
        thresholds=thr, tones=tones, specular=t.specular,
        specular_threshold=t.specular_threshold, specular_tone=t.specular_tone,
        xtoon_texture=texture, detail=x.detail, zmin=zmin, log_r=math.log(max(r, 1.0 + 1e-6)),
        orientation_r=x.orientation_r, highlight_s=x.highlight_s, outline=o.enabled,
        outline_width=o.width, outline_depth=o.depth_threshold,
        outline_angle=o.crease_angle_deg, outline_color=o.color,
    )  # fmt: skip


def _toon_style(scene: Scene, table, positions: np.ndarray) -> np.ndarray:
    s = scene.shading
    if not (s.toon or s.xtoon):
        return toon_row(s)
    x = s.xtoon_style
    tex = -1
    if s.xtoon:
        try:
            tex = table.add(toon_texture_path(x.texture, scene.base_dir), "srgb")
        except CrystalStudioError as e:
            raise _at(e, scene, "shading.xtoon_style.texture") from None
    zmin, zmax = _depth_range(scene, positions)
    zmin = x.z_min if x.z_min is not None else zmin
    r = x.r if x.r is not None else max(zmax / zmin, 1.0001)
    return toon_row(s, tex, zmin, r)


def _object_xf(obj) -> np.ndarray:
    """An object's world → object affine map (rows of [A | t]) for solid facets."""
    tr = obj.transform
    m = model_matrix(tuple(tr.translate), tuple(tr.rotate_deg), tuple(tr.scale_xyz))
    return np.linalg.inv(m)[:3].reshape(12).astype(np.float32)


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


def flags_row(shading) -> np.ndarray:
    """The FLAGS row of a scene's shading switches."""
    s = shading
    return L.FLAGS.pack(texture=s.texture_mapping, specular_map=s.specular_mapping,
                        normal_map=s.normal_mapping, shadows=s.shadows,
                        cull_back=s.backface_culling, crystal=s.crystal,
                        solid_facets=s.solid_facets, noise=s.noise)


def kernel_groups(scene: Scene, aovs: bool = False) -> list[str]:
    """The renderer's kernel groups (renderer.warm.GROUPS) a render of ``scene`` needs,
    in the order it needs them: known before the scene is compiled, so that a cold cache
    can compile them in other processes meanwhile (``aovs``: the normal, shadow or object
    id AOVs are read)."""
    s = scene.shading
    shown = [o for o in scene.objects if o.visible]
    mats = [m for o in shown for m in scene_materials(o)]
    refs = [getattr(m, f) for m in mats for f, *_ in _SLOT_FIELDS]
    out = ["voronoi"] if any(r is not None and r.voronoi is not None for r in refs) else []
    out.append("frame")
    if s.shadows and shown and any(getattr(light, "shadows", False) for light in scene.lights):
        out.append("shadows")
    if s.noise and any(m.noise.enabled for m in mats):
        out.append("noise")
    out.append("shade")
    if s.toon or s.xtoon:
        out.append("toon")
    if s.crystal and any(m.crystal.enabled for m in mats):
        out.append("crystal")
    return out + (["aovs"] if aovs else [])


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
    check_scene(scene)  # the render limits: objects, shadow-map memory (crystal_studio.budget)
    table = _TextureTable()
    parts, mats, slots, noise, xf, owner = [], [], [], [], [], []
    crystal = False
    for i, obj in enumerate(scene.objects):
        if not obj.visible:
            continue
        where = f"objects[{i}]"
        spec = obj.mesh.model_dump(mode="json")
        try:
            mesh = load_mesh(spec, scene.base_dir)
        except CrystalStudioError as e:
            raise _at(e, scene, f"{where}.mesh") from None
        oms = object_materials(obj, mesh)
        key, geometry = _world(mesh, obj.transform, _tangent_mode(obj, mesh, oms))
        if not np.isfinite(geometry.positions).all():
            raise SceneError("the transform puts vertices beyond float32 range; expected "
                             "coordinates below about 1e38", source=scene.source,
                             location=f"{where}.transform")
        parts.append((len(mats), key, geometry))
        object_xf = _object_xf(obj)
        for om in oms:
            row, slot = _material_rows(obj, om, scene, table, where, obj.tangents)
            mats.append(row)
            slots.append(slot)
            noise.append(_noise(obj, om.material))
            xf.append(object_xf)
            owner.append(i)
            crystal = crystal or om.material.crystal.enabled
    positions, normals, uvs, triangles, tri_material, tangents = _merge(parts)
    if not mats:  # no objects: one unused material keeps the arrays well-formed
        row, slot = default_material()
        mats, slots, noise, xf, owner = [row], [slot], [_NO_NOISE], [_IDENTITY_XF], [0]
    background = _background(scene, table)
    environment = _environment(scene, table, crystal)
    toon = _toon_style(scene, table, positions)  # before the table is packed
    aa = scene.shading.antialiasing
    return RenderInputs(
        positions=positions,
        normals=normals,
        uvs=uvs,
        triangles=triangles,
        tri_material=tri_material,
        materials=np.array(mats),
        slots=np.array(slots),
        material_object=np.array(owner, np.int32),
        lights=_lights(scene),
        background=background,
        flags=flags_row(scene.shading),
        camera=_camera(scene),
        textures=table.pack(),
        aa_filter=RC.FILTERS[aa.filter],
        seed=int(aa.seed),
        tangents=tangents,
        object_xf=np.array(xf, np.float32),
        environment=environment,
        shadow_settings=shadow_settings_row(scene.shading.shadow_map),
        toon_style=toon,
        noise=np.array(noise, np.float32),
    )
