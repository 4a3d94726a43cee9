"""Fuzz every reader: any input loads or raises a CrystalStudioError, nothing else.

Inputs are grammar-generated (see :mod:`.strategies`) or byte / JSON mutations of real
files (the bundled presets, the OBJ test meshes, a mesh JSON written by our writer, a
typical MTL, PLY and STL). Each run is deterministic (derandomized) and sized by
``CRYSTAL_STUDIO_FUZZ_EXAMPLES`` (default 150 per fuzzer; ``=5000`` for a long run,
``CRYSTAL_STUDIO_FUZZ_RANDOM=1`` for fresh random inputs). A hang would show as a test
that never ends; each example is small, so each parse takes milliseconds.
"""

from __future__ import annotations

import io
import json
import math
import struct
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from crystal_studio.errors import CrystalStudioError, ImageError, MeshError, SceneError

from .strategies import (
    fuzz_settings,
    hostile_json_text,
    huge_number_mutation,
    json_mutation,
    json_values,
    mtl_text,
    mutated,
    obj_text,
)

ROOT = Path(__file__).resolve().parents[2]
OBJ_SEEDS = [p.read_bytes() for p in sorted((ROOT / "tests/data/mikktspace").glob("*.obj"))
             if p.stat().st_size < 30_000]
PRESETS = {p.stem: json.loads(p.read_text()) for p in sorted((ROOT / "presets").glob("*.json"))}
PRESET_BYTES = [p.read_bytes() for p in sorted((ROOT / "presets").glob("*.json"))]
MTL_SEED = (b"# exported\nnewmtl gem\nKa 0.1 0.1 0.1\nKd 0.8 0.2 0.3\nKs 1 1 1\nNs 96\n"
            b"map_Kd -o 0.5 0.5 -s 2 2 diffuse.png\nmap_Bump -bm 0.7 normal map.png\n"
            b"norm nm.tga\nmap_Ks spec.png\nnewmtl second one\nKd 0.5\nd 0.5\nillum 2\n")

#: What each fuzzer saw, for the report: inputs run, loaded, rejected with our error.
COUNTS: Counter = Counter()


def _outcome(kind: str, fn) -> object:
    """Run ``fn``; a CrystalStudioError is fine, anything else fails the test."""
    COUNTS[f"{kind}:run"] += 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SceneWarnings (unknown keys ...) are expected
        try:
            result = fn()
        except CrystalStudioError as exc:
            COUNTS[f"{kind}:rejected"] += 1
            assert "\n" not in str(exc)  # one line, as the CLI prints it
            return exc
    COUNTS[f"{kind}:loaded"] += 1
    return result


def _check_mesh(mesh) -> None:
    assert np.isfinite(mesh.positions).all()
    assert np.isfinite(mesh.normals).all()
    if mesh.uvs is not None:
        assert np.isfinite(mesh.uvs).all()
    if mesh.triangle_count:
        assert 0 <= mesh.triangles.min() and mesh.triangles.max() < mesh.vertex_count


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def _write(folder: Path, name: str, data: bytes) -> Path:
    p = folder / name
    p.write_bytes(data)
    return p


# --- OBJ -------------------------------------------------------------------------------


@fuzz_settings(2.0)
@given(st.one_of(obj_text(), mutated(OBJ_SEEDS)))
def test_obj_reader(folder, data):
    from crystal_studio.mesh.obj import read_obj

    path = _write(folder, "fuzz.obj", data)
    mesh = _outcome("obj", lambda: read_obj(path))
    if not isinstance(mesh, CrystalStudioError):
        _check_mesh(mesh)
    else:
        assert isinstance(mesh, MeshError)


@fuzz_settings(1.0)
@given(obj_text())
def test_obj_fast_and_slow_parsers_agree(folder, data):
    """The vectorised parser and the per-line one accept the same files, with one mesh."""
    from crystal_studio.mesh.obj import read_obj

    path = _write(folder, "agree.obj", data)
    fast = _outcome("obj-fast-vs-slow", lambda: read_obj(path, fast=True))
    slow = _outcome("obj-fast-vs-slow", lambda: read_obj(path, fast=False))
    assert isinstance(fast, CrystalStudioError) == isinstance(slow, CrystalStudioError)
    if not isinstance(fast, CrystalStudioError):
        assert fast.content_hash == slow.content_hash


# --- MTL -------------------------------------------------------------------------------


@fuzz_settings(1.0)
@given(st.one_of(mtl_text(), mutated([MTL_SEED])))
def test_mtl_reader(folder, data):
    from crystal_studio.mesh.mtl import read_mtl

    path = _write(folder, "fuzz.mtl", data)
    mats = _outcome("mtl", lambda: read_mtl(path))
    if not isinstance(mats, CrystalStudioError):
        for m in mats:
            assert m.name


@fuzz_settings(0.5)
@given(mtl_text(), obj_text())
def test_obj_with_fuzzed_mtllib(folder, mtl, obj):
    from crystal_studio.mesh.obj import read_obj

    sub = folder / "withmtl"
    sub.mkdir(exist_ok=True)
    _write(sub, "lib.mtl", mtl)
    path = _write(sub, "m.obj", b"mtllib lib.mtl\nusemtl gem\n" + obj)
    _outcome("obj+mtl", lambda: read_obj(path))


# --- mesh JSON -------------------------------------------------------------------------


def _mesh_json_seed() -> tuple[bytes, dict]:
    from crystal_studio.mesh import make_primitive
    from crystal_studio.mesh.meshjson import mesh_json_text
    from crystal_studio.mesh.tangents import tangent_frames

    mesh = make_primitive({"primitive": "icosphere", "subdivisions": 1})
    text = mesh_json_text(mesh, tangent_frames(mesh, "seed"))
    return text.encode(), json.loads(text)


MJ_BYTES, MJ_DOC = _mesh_json_seed()


@fuzz_settings(1.5)
@given(st.one_of(
    mutated([MJ_BYTES]),
    json_mutation(MJ_DOC).map(lambda d: json.dumps(d).encode()),
    json_values.map(lambda d: json.dumps(d).encode()),
    st.binary(max_size=64),
))
def test_mesh_json_reader(folder, data):
    from crystal_studio.mesh.meshjson import read_mesh_json

    path = _write(folder, "fuzz.json", data)
    mesh = _outcome("mesh-json", lambda: read_mesh_json(path))
    if not isinstance(mesh, CrystalStudioError):
        _check_mesh(mesh)


# --- PLY and STL (the other mesh readers) ----------------------------------------------


def _ply_seeds() -> list[bytes]:
    head = (b"ply\nformat %s 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            b"property float z\nproperty float s\nproperty float t\nelement face 1\n"
            b"property list uchar int vertex_indices\nend_header\n")
    ascii_ = head % b"ascii" + b"0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n"
    binary = head % b"binary_little_endian" + struct.pack(
        "<15f", 0, 0, 0, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1) + struct.pack("<B3i", 3, 0, 1, 2)
    return [ascii_, binary]


def _stl_seeds() -> list[bytes]:
    tri = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0)
    binary = b"\0" * 80 + struct.pack("<I", 2) + tri * 2
    ascii_ = (b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
              b"vertex 0 1 0\nendloop\nendfacet\nendsolid t\n")
    return [binary, ascii_]


@fuzz_settings(0.7)
@given(st.one_of(st.sampled_from(_ply_seeds()), mutated(_ply_seeds())))
def test_ply_reader(folder, data):
    from crystal_studio.mesh.ply import read_ply

    path = _write(folder, "fuzz.ply", data)
    mesh = _outcome("ply", lambda: read_ply(path))
    if not isinstance(mesh, CrystalStudioError):
        _check_mesh(mesh)


@fuzz_settings(0.7)
@given(st.one_of(st.sampled_from(_stl_seeds()), mutated(_stl_seeds())))
def test_stl_reader(folder, data):
    from crystal_studio.mesh.stl import read_stl

    path = _write(folder, "fuzz.stl", data)
    mesh = _outcome("stl", lambda: read_stl(path))
    if not isinstance(mesh, CrystalStudioError):
        _check_mesh(mesh)


# --- scenes ----------------------------------------------------------------------------


@fuzz_settings(2.0)
@given(st.one_of(st.sampled_from(sorted(PRESETS)).flatmap(
    lambda name: json_mutation(PRESETS[name])), json_values))
def test_scene_reader_on_mutated_presets(data):
    """A mutated preset loads (and then round-trips unchanged) or is one SceneError."""
    from crystal_studio.scene import load_scene

    scene = _outcome("scene", lambda: load_scene(data))
    if isinstance(scene, CrystalStudioError):
        assert isinstance(scene, SceneError)
        return
    again = load_scene(scene.model_dump(mode="json"))
    assert again == scene


@fuzz_settings(1.0)
@given(mutated(PRESET_BYTES))
def test_scene_reader_on_mutated_files(folder, data):
    from crystal_studio.scene import load_scene

    path = _write(folder, "fuzz-scene.json", data)
    _outcome("scene-file", lambda: load_scene(path))


@fuzz_settings(0.3)
@given(st.sampled_from(sorted(PRESETS)).flatmap(lambda name: json_mutation(PRESETS[name])))
def test_mutated_presets_compile_or_raise_our_error(data):
    """Past validation, compiling (meshes, maps, environment) also raises only our errors."""
    from crystal_studio.compile import compile_scene
    from crystal_studio.scene import load_scene

    scene = _outcome("scene-compile", lambda: load_scene(data, base_dir=ROOT / "presets"))
    if not isinstance(scene, CrystalStudioError):
        _outcome("scene-compile", lambda: compile_scene(scene))


# --- bounded input: long integers, deep nesting, huge numbers --------------------------


def _bounded_scene(scene) -> None:
    """Every number the scene model holds is finite and bounded; a primitive's own
    parameters (which the model keeps as given) are bounded by the mesh builder."""
    from crystal_studio.mesh import load_mesh

    data = scene.model_dump()
    for obj in data.get("objects", []):
        mesh = obj.get("mesh") or {}
        if "primitive" in mesh:
            built = _outcome("primitive", lambda m=dict(mesh): load_mesh(m))
            if isinstance(built, CrystalStudioError):
                assert isinstance(built, MeshError) and len(str(built)) < 400, str(built)
            obj["mesh"] = {}
    assert all(math.isfinite(x) and abs(x) <= 1e7 for x in _floats_in(data))


def _floats_in(value):
    if isinstance(value, float):
        yield value
    elif isinstance(value, dict):
        for v in value.values():
            yield from _floats_in(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _floats_in(v)


def _bounded_error(exc: CrystalStudioError, path: Path) -> None:
    """A hostile JSON input's error names the file, and the line when the JSON is at fault."""
    assert str(exc).startswith(f"{path}: ")
    if exc.message.startswith("invalid JSON"):
        assert isinstance(exc.location, int) and "(column " in exc.message, str(exc)


@fuzz_settings(0.6)
@given(st.sampled_from(sorted(PRESETS)).flatmap(lambda name: hostile_json_text(PRESETS[name])))
def test_scene_reader_on_hostile_json(folder, data):
    """Long integers, deep nesting, numbers beyond a double: one SceneError with its line."""
    from crystal_studio.scene import load_scene

    path = _write(folder, "hostile-scene.json", data)
    scene = _outcome("scene-hostile", lambda: load_scene(path))
    if isinstance(scene, CrystalStudioError):
        assert isinstance(scene, SceneError)
        _bounded_error(scene, path)
        return
    _bounded_scene(scene)


@fuzz_settings(0.7)
@given(st.sampled_from(sorted(PRESETS)).flatmap(lambda name: huge_number_mutation(PRESETS[name])))
def test_scene_model_on_huge_numbers(data):
    """Finite but absurd numbers: a SceneError naming the JSON path, or a scene whose every
    number is within the model's ranges (no float above 1e7 in magnitude)."""
    from crystal_studio.scene import load_scene

    scene = _outcome("scene-huge", lambda: load_scene(data))
    if isinstance(scene, CrystalStudioError):
        assert isinstance(scene, SceneError)
        assert isinstance(scene.location, str) and scene.location, str(scene)
        return
    _bounded_scene(scene)


@fuzz_settings(0.4)
@given(hostile_json_text(MJ_DOC))
def test_mesh_json_reader_on_hostile_json(folder, data):
    from crystal_studio.mesh.meshjson import read_mesh_json

    path = _write(folder, "hostile-mesh.json", data)
    mesh = _outcome("mesh-json-hostile", lambda: read_mesh_json(path))
    if isinstance(mesh, CrystalStudioError):
        assert isinstance(mesh, MeshError)
        _bounded_error(mesh, path)
    else:
        _check_mesh(mesh)


SPEC_SEED = {"scene": "crystal-sphere", "width": 32, "height": 32,
             "turntable": {"frames": 4, "axis": [0, 1, 0], "degrees": 90.0}}


@fuzz_settings(0.3)
@given(hostile_json_text(SPEC_SEED))
def test_batch_spec_reader_on_hostile_json(folder, data):
    from crystal_studio.batch.spec import load_spec

    path = _write(folder, "hostile-spec.json", data)
    spec = _outcome("batch-spec-hostile", lambda: load_spec(path))
    if isinstance(spec, CrystalStudioError):
        assert str(spec).startswith(f"{path}: ")


# --- glTF 2.0 ----------------------------------------------------------------------------

GLTF_DIR = ROOT / "tests/data/blender"
GLB_SEEDS = [p.read_bytes() for p in (ROOT / "tests/data/trimesh/textured_box.glb",
                                        GLTF_DIR / "baked_lowpoly.glb")]
GLTF_SEED = json.loads((GLTF_DIR / "texture_transform.gltf").read_text(encoding="utf-8"))


def _split(glb: bytes) -> tuple[dict, bytes]:
    size = struct.unpack("<I", glb[12:16])[0]
    doc = json.loads(glb[20:20 + size])
    rest = glb[20 + size:]
    return doc, rest


def _glb(doc_bytes: bytes, rest: bytes) -> bytes:
    doc_bytes += b" " * (-len(doc_bytes) % 4)
    body = struct.pack("<II", len(doc_bytes), 0x4E4F534A) + doc_bytes + rest
    return b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body


GLB_DOCS = [_split(b) for b in GLB_SEEDS]


def _check_gltf(path: Path) -> None:
    """Read a glTF / GLB: a mesh whose embedded textures decode or raise ImageError."""
    from crystal_studio.images import load_texture_data
    from crystal_studio.mesh.gltf import read_gltf

    mesh = _outcome("gltf", lambda: read_gltf(path))
    if isinstance(mesh, CrystalStudioError):
        assert isinstance(mesh, MeshError), repr(mesh)
        return
    _check_mesh(mesh)
    for material in mesh.materials:
        for fmap in (material.diffuse_map, material.specular_map, material.normal_map):
            if fmap is not None:
                assert all(math.isfinite(x) for x in fmap.uv)
            if fmap is not None and fmap.data is not None:
                out = _outcome("gltf-texture", lambda m=fmap: load_texture_data(m.data, "fuzz"))
                assert not isinstance(out, CrystalStudioError) or isinstance(out, ImageError)


@fuzz_settings(1.0)
@given(mutated(GLB_SEEDS))
def test_glb_reader_on_mutated_bytes(folder, data):
    _check_gltf(_write(folder, "fuzz.glb", data))


@fuzz_settings(1.0)
@given(st.sampled_from(range(len(GLB_DOCS))).flatmap(
    lambda i: st.tuples(st.one_of(json_mutation(GLB_DOCS[i][0]).map(
                                      lambda d: json.dumps(d).encode()),
                                  hostile_json_text(GLB_DOCS[i][0]),
                                  huge_number_mutation(GLB_DOCS[i][0]).map(
                                      lambda d: json.dumps(d).encode())),
                        st.just(GLB_DOCS[i][1]))))
def test_glb_reader_on_mutated_json_chunks(folder, case):
    _check_gltf(_write(folder, "fuzz.glb", _glb(*case)))


@fuzz_settings(1.0)
@given(st.one_of(json_mutation(GLTF_SEED).map(lambda d: json.dumps(d).encode()),
                 hostile_json_text(GLTF_SEED),
                 mutated([json.dumps(GLTF_SEED).encode()])))
def test_gltf_reader_on_mutated_json(folder, data):
    # The seed's buffer and textures sit beside it, as the exporter wrote them.
    for name in ("texture_transform.bin", "quadrants.png"):
        if not (folder / name).exists():
            (folder / name).write_bytes((GLTF_DIR / name).read_bytes())
    _check_gltf(_write(folder, "fuzz.gltf", data))


# --- images ----------------------------------------------------------------------------


def _image_seeds() -> list[tuple[str, bytes]]:
    from PIL import Image

    rng = np.random.default_rng(0)
    rgb = Image.fromarray(rng.integers(0, 255, (8, 8, 3), dtype=np.uint8))

    def enc(im, fmt, **kw):
        b = io.BytesIO()
        im.save(b, format=fmt, **kw)
        return b.getvalue()

    seeds = [
        ("png", enc(rgb, "PNG")), ("png", enc(rgb.convert("P"), "PNG")),
        ("png", enc(rgb.convert("L"), "PNG")), ("png", enc(rgb.convert("RGBA"), "PNG")),
        ("png", enc(rgb.convert("LA"), "PNG")), ("png", enc(rgb.convert("1"), "PNG")),
        ("png", enc(Image.fromarray(rng.integers(0, 65535, (8, 8), dtype=np.uint16)), "PNG")),
        ("tga", enc(rgb, "TGA")), ("tga", enc(rgb, "TGA", compression="tga_rle")),
        ("jpg", enc(rgb, "JPEG")), ("jpg", enc(rgb.convert("CMYK"), "JPEG")),
        ("tif", enc(rgb, "TIFF")),
        ("tif", enc(Image.fromarray(rng.random((8, 8), dtype=np.float32)), "TIFF")),
        ("bmp", enc(rgb, "BMP")), ("gif", enc(rgb.convert("P"), "GIF")),
    ]
    buf = io.BytesIO()
    a = rng.random((4, 8, 3)).astype(np.float32)
    buf.write(b"PF\n8 4\n-1.0\n" + a[::-1].tobytes())
    seeds.append(("pfm", buf.getvalue()))
    return seeds


IMAGE_SEEDS = _image_seeds()


@fuzz_settings(1.5)
@given(st.sampled_from(range(len(IMAGE_SEEDS))).flatmap(
    lambda i: st.tuples(st.just(IMAGE_SEEDS[i][0]),
                        st.one_of(st.just(IMAGE_SEEDS[i][1]),
                                  mutated([IMAGE_SEEDS[i][1]])))))
def test_image_readers(folder, case):
    from crystal_studio.images import load_image, load_texture
    from crystal_studio.textures.environment import load_environment

    suffix, data = case
    COUNTS["image:files"] += 1
    path = _write(folder, f"fuzz{COUNTS['image:files']}.{suffix}", data)
    try:
        for fn in (lambda: load_image(path, "srgb"), lambda: load_image(path, "linear"),
                   lambda: load_image(path, "normal"), lambda: load_texture(path, "srgb"),
                   lambda: load_environment(path)):
            out = _outcome("image", fn)
            if isinstance(out, CrystalStudioError):
                assert isinstance(out, ImageError)
                continue
            arr = getattr(out, "texels", out)
            if arr.dtype != np.uint8:
                assert np.isfinite(arr).all()
    finally:
        path.unlink()


def test_report_counts(capsys):
    """Print what the fuzzers ran (run last in this module; see the module docstring)."""
    with capsys.disabled():
        if COUNTS:
            kinds = sorted({k.split(":")[0] for k in COUNTS})
            rows = [f"{k}: {COUNTS[k + ':run']} run, {COUNTS[k + ':loaded']} loaded, "
                    f"{COUNTS[k + ':rejected']} rejected" for k in kinds if k != "image"]
            rows.append(f"image: {COUNTS['image:files']} files, {COUNTS['image:run']} loads, "
                        f"{COUNTS['image:loaded']} loaded, {COUNTS['image:rejected']} rejected")
            print("\nfuzz counts: " + "; ".join(rows))
