"""Hostile files, case by case: images, meshes and scenes that must fail cleanly (or load).

Each load either succeeds with sane arrays or raises our error type with a one-line
message naming the file (and the line or JSON path) and what was expected.
"""

from __future__ import annotations

import json
import struct
import time
import tracemalloc
import warnings
import zlib

import numpy as np
import pytest

from crystal_studio.errors import ImageError, MeshError, SceneError, SceneWarning


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(
        ">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png(width: int, height: int, depth: int, color: int, rows: bytes | None = None,
        extra: tuple[tuple[bytes, bytes], ...] = ()) -> bytes:
    """A PNG written by hand (any bit depth / colour type, even a lying header)."""
    ihdr = struct.pack(">IIBBBBB", width, height, depth, color, 0, 0, 0)
    body = b"".join(_chunk(k, v) for k, v in extra)
    idat = zlib.compress(rows if rows is not None else b"\0" * 16)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + body + _chunk(b"IDAT", idat)
            + _chunk(b"IEND", b""))


def _rows(arr: np.ndarray, dtype: str) -> bytes:
    """PNG scanlines (filter byte 0) of an H×W(×C) array in big-endian ``dtype``."""
    a = np.ascontiguousarray(arr.astype(dtype))
    h = a.shape[0]
    return b"".join(b"\0" + a[i].tobytes() for i in range(h))


def _one_line(exc) -> str:
    assert "\n" not in str(exc)
    return str(exc)


# --- images ----------------------------------------------------------------------------


def test_corrupt_and_truncated_images(tmp_path):
    from crystal_studio.images import load_image

    good = png(4, 4, 8, 2, _rows(np.full((4, 12), 200), ">u1"))
    cases = {
        "noise.png": bytes(range(256)) * 4,
        "empty.png": b"",
        "truncated.png": good[: len(good) // 2],
        "header-only.png": good[:33],
        "bad-crc.png": good[:29] + b"\0\0\0\0" + good[33:],
        "text.png": b"hello, not an image\n",
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(ImageError) as e:
            load_image(tmp_path / name)
        assert name in _one_line(e.value)


def test_decompression_bomb_is_refused_before_decoding(tmp_path):
    from crystal_studio.images import load_image

    path = tmp_path / "bomb.png"
    path.write_bytes(png(100_000, 100_000, 8, 2))  # 10^10 pixels claimed, 100 bytes on disk
    tracemalloc.start()
    t0 = time.monotonic()
    try:
        with pytest.raises(ImageError) as e:
            load_image(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert time.monotonic() - t0 < 2.0 and peak < 50 * 2**20
    assert "too large" in _one_line(e.value)


def test_image_just_over_our_pixel_limit(tmp_path, monkeypatch):
    from crystal_studio import images

    monkeypatch.setattr(images, "MAX_PIXELS", 15)
    path = tmp_path / "big.png"
    path.write_bytes(png(4, 4, 8, 0, _rows(np.zeros((4, 4)), ">u1")))
    with pytest.raises(ImageError, match="4×4; expected at most 15 pixels"):
        images.load_image(path)


def test_sixteen_bit_grey_and_rgb(tmp_path):
    from crystal_studio.images import load_image

    grey = np.array([[0, 65535, 32768, 1000]], dtype=np.uint16)
    (tmp_path / "g16.png").write_bytes(png(4, 1, 16, 0, _rows(grey, ">u2")))
    a = load_image(tmp_path / "g16.png", "linear")
    assert a.shape == (1, 4, 1) and a.dtype == np.float32
    np.testing.assert_allclose(a[0, :, 0], grey[0] / 65535.0, atol=1e-6)
    rgb = np.array([[[0, 65535, 30000], [65535, 0, 12345]]], dtype=np.uint16)
    (tmp_path / "c16.png").write_bytes(png(2, 1, 16, 2, _rows(rgb.reshape(1, 6), ">u2")))
    c = load_image(tmp_path / "c16.png", "linear")
    assert c.shape == (1, 2, 3) and np.isfinite(c).all()
    np.testing.assert_allclose(c[0], rgb[0] / 65535.0, atol=1 / 255)  # at least 8 bits kept


def test_palette_with_and_without_transparency(tmp_path):
    from crystal_studio.images import load_image

    plte = bytes([255, 0, 0, 0, 255, 0, 0, 0, 255])
    idx = np.array([[0, 1, 2, 1]], dtype=np.uint8)
    (tmp_path / "p.png").write_bytes(png(4, 1, 8, 3, _rows(idx, ">u1"),
                                         extra=((b"PLTE", plte),)))
    p = load_image(tmp_path / "p.png", "linear")
    assert p.shape == (1, 4, 3)
    np.testing.assert_array_equal(p[0, 0], [1, 0, 0])
    np.testing.assert_array_equal(p[0, 2], [0, 0, 1])
    (tmp_path / "pt.png").write_bytes(png(4, 1, 8, 3, _rows(idx, ">u1"), extra=(
        (b"PLTE", plte), (b"tRNS", bytes([0, 128, 255])))))
    pt = load_image(tmp_path / "pt.png", "srgb")
    assert pt.shape == (1, 4, 4)
    np.testing.assert_allclose(pt[0, :, 3], [0, 128 / 255, 1, 128 / 255], atol=1e-6)
    # A palette index beyond the palette does not crash.
    bad = np.array([[0, 9, 200, 1]], dtype=np.uint8)
    (tmp_path / "pbad.png").write_bytes(png(4, 1, 8, 3, _rows(bad, ">u1"),
                                            extra=((b"PLTE", plte),)))
    try:
        out = load_image(tmp_path / "pbad.png")
        assert np.isfinite(out).all()
    except ImageError:
        pass


def test_grey_and_alpha(tmp_path):
    from crystal_studio.images import load_image

    grey = np.array([[0, 128, 255]], dtype=np.uint8)
    (tmp_path / "g.png").write_bytes(png(3, 1, 8, 0, _rows(grey, ">u1")))
    g = load_image(tmp_path / "g.png", "linear")
    assert g.shape == (1, 3, 1)
    np.testing.assert_allclose(g[0, :, 0], grey[0] / 255, atol=1e-6)
    with pytest.raises(ImageError, match="expected an RGB image"):
        load_image(tmp_path / "g.png", "normal")  # a grey normal map is refused
    rgba = np.array([[[255, 0, 0, 128], [0, 0, 0, 0]]], dtype=np.uint8)
    (tmp_path / "a.png").write_bytes(png(2, 1, 8, 6, _rows(rgba.reshape(1, 8), ">u1")))
    a = load_image(tmp_path / "a.png", "srgb")
    assert a.shape == (1, 2, 4)
    assert a[0, 0, 3] == pytest.approx(128 / 255)  # alpha is not sRGB-decoded
    assert a[0, 0, 0] == pytest.approx(1.0)
    la = np.array([[[255, 64], [0, 255]]], dtype=np.uint8)
    (tmp_path / "la.png").write_bytes(png(2, 1, 8, 4, _rows(la.reshape(1, 4), ">u1")))
    b = load_image(tmp_path / "la.png", "srgb")
    assert b.shape[2] == 4 and b[0, 0, 3] == pytest.approx(64 / 255)


def test_float_image_with_nan_is_refused(tmp_path):
    from PIL import Image

    from crystal_studio.images import load_image

    a = np.ones((2, 2), np.float32)
    a[1, 1] = np.nan
    Image.fromarray(a).save(tmp_path / "nan.tif")
    with pytest.raises(ImageError, match="NaN or infinite"):
        load_image(tmp_path / "nan.tif", "linear")


@pytest.mark.parametrize("data, message", [
    (b"PF\n4 4\n-1.0\n" + b"\0" * 10, "truncated PFM"),
    (b"PF\n100000 100000\n-1.0\n", "expected at most"),
    (b"PF\nfour 4\n-1.0\n" + b"\0" * 200, "not a PFM file"),
    (b"PF\n4 4\n0\n" + b"\0" * 200, "non-zero"),
    (b"PF\n0 4\n-1\n", "at least 1×1"),
    (b"P6\n4 4\n255\n", "not a PFM file"),
])
def test_hostile_pfm_environment(tmp_path, data, message):
    from crystal_studio.textures.environment import load_environment

    path = tmp_path / "env.pfm"
    path.write_bytes(data)
    with pytest.raises(ImageError, match=message):
        load_environment(path)


# --- meshes ----------------------------------------------------------------------------


@pytest.mark.parametrize("coord", ["nan", "inf", "-inf", "1e39"])
def test_obj_non_finite_coordinates_name_the_line(tmp_path, coord):
    from crystal_studio.mesh import read_obj

    path = tmp_path / "m.obj"
    path.write_text(f"v 0 0 0\nv 1 0 0\nv 0 {coord} 0\nf 1 2 3\n")
    with pytest.raises(MeshError) as e:
        read_obj(path)
    msg = _one_line(e.value)
    assert "m.obj: line 3: 'v'" in msg


@pytest.mark.parametrize("value", ["NaN", "Infinity", "-Infinity", "1e39"])
def test_mesh_json_non_finite(tmp_path, value):
    from crystal_studio.mesh.meshjson import read_mesh_json

    path = tmp_path / "m.json"
    path.write_text('{"format": "crystal-studio-mesh", "version": 1, "positions": '
                    f'[[0, 0, 0], [1, 0, 0], [0, {value}, 0]], "triangles": [[0, 1, 2]]}}')
    with pytest.raises(MeshError, match=r"positions\[2\]: expected finite float32"):
        read_mesh_json(path)


def test_zero_triangles_everywhere(tmp_path):
    from crystal_studio.mesh import load_mesh

    files = {
        "v.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\n",
        "empty.obj": "",
        "m.json": json.dumps({"format": "crystal-studio-mesh", "version": 1,
                              "positions": [], "triangles": []}),
        "e.stl": "solid x\nendsolid x\n",
        "e.ply": "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                 "property float z\nelement face 0\nproperty list uchar int vertex_indices\n"
                 "end_header\n",
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(MeshError) as e:
            load_mesh(tmp_path / name)
        msg = _one_line(e.value)
        words = ("no faces", "no triangles", "empty", "no vertices")
        assert name in msg and any(w in msg for w in words)


def test_all_degenerate_mesh_loads_and_renders(tmp_path):
    import crystal_studio as cs

    path = tmp_path / "degen.obj"
    # Collinear points and repeated corners: every triangle has zero area.
    path.write_text("v 0 0 0\nv 1 1 1\nv 2 2 2\nf 1 2 3\nf 1 1 1\nf 2 2 3\nf 3 2 1\n")
    mesh = cs.load_mesh(path)
    assert mesh.triangle_count == 4 and np.isfinite(mesh.normals).all()
    scene = cs.load_scene({"objects": [{"mesh": {"path": str(path)},
                                        "material": {"crystal": {"enabled": True}}}]})
    frame = cs.render(scene, width=8, height=8, samples=1)
    assert np.isfinite(frame.rgb).all()


def test_ten_million_triangle_obj_is_refused_within_a_memory_bound(tmp_path):
    from crystal_studio.mesh import limits, load_mesh

    path = tmp_path / "huge.obj"
    with open(path, "wb") as fh:
        fh.write(b"v 0 0 0\nv 1 0 0\nv 0 1 0\n")
        block = b"f 1 2 3\n" * 100_000
        for _ in range(100):  # 10 M faces, 80 MB
            fh.write(block)
    size = path.stat().st_size
    tracemalloc.start()
    t0 = time.monotonic()
    try:
        with pytest.raises(MeshError) as e:
            load_mesh(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    msg = _one_line(e.value)
    assert "10000000 triangles" in msg and str(limits.MAX_TRIANGLES) in msg
    assert peak < 3 * size  # the file and its newline-normalised copy, no parse
    assert time.monotonic() - t0 < 10


def test_ten_million_triangle_binary_stl_is_refused_from_its_header(tmp_path):
    from crystal_studio.mesh import load_mesh

    path = tmp_path / "huge.stl"
    count = 10_000_000
    with open(path, "wb") as fh:
        fh.write(b"\0" * 80 + struct.pack("<I", count))
        fh.truncate(84 + 50 * count)  # sparse: 500 MB that take no disk and are never read
    tracemalloc.start()
    try:
        with pytest.raises(MeshError, match="at most"):
            load_mesh(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 10 * 2**20


def test_binary_ply_claiming_ten_million_faces_is_truncated_not_read(tmp_path):
    from crystal_studio.mesh import load_mesh

    path = tmp_path / "huge.ply"
    path.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
                     b"property float x\nproperty float y\nproperty float z\n"
                     b"element face 10000000\nproperty list uchar int vertex_indices\n"
                     b"end_header\n" + b"\0" * 36 + struct.pack("<B3i", 3, 0, 1, 2))
    with pytest.raises(MeshError, match="truncated|at most"):
        load_mesh(path)


def test_triangle_limit_applies_to_every_reader(tmp_path, monkeypatch):
    from crystal_studio.mesh import limits, load_mesh, make_primitive
    from crystal_studio.mesh.meshjson import save_mesh_json

    mesh = make_primitive({"primitive": "icosphere", "subdivisions": 2})  # 320 triangles
    save_mesh_json(tmp_path / "m.json", mesh)
    (tmp_path / "q.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n" + "f 1 2 3 4\n" * 200)
    monkeypatch.setattr(limits, "MAX_TRIANGLES", 300)
    with pytest.raises(MeshError, match="320 triangles; at most 300"):
        load_mesh(tmp_path / "m.json")
    with pytest.raises(MeshError, match="400 triangles; at most 300"):  # quads: 2 each
        load_mesh(tmp_path / "q.obj")


def test_file_size_limit(tmp_path, monkeypatch):
    from crystal_studio.mesh import limits, load_mesh

    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n" + "#" * 5000)
    monkeypatch.setattr(limits, "MAX_FILE_BYTES", 1000)
    with pytest.raises(MeshError, match="MiB are refused"):
        load_mesh(tmp_path / "m.obj")


# --- scenes ----------------------------------------------------------------------------


def test_unknown_keys_warn_with_their_path_and_load():
    from crystal_studio.scene import load_scene

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = load_scene({"camera": {"fov_y_deg": 30, "zoom": 2},
                            "objects": [{"materail": {}}], "colour": 1}, name_hint="s.json")
    texts = [str(w.message) for w in caught if issubclass(w.category, SceneWarning)]
    assert any("camera.zoom" in t and "unknown key 'zoom'" in t for t in texts)
    assert any("objects[0].materail" in t for t in texts)
    assert any("'colour'" in t for t in texts)
    assert all(t.startswith("s.json: ") for t in texts)
    assert scene.camera.fov_y_deg == 30


@pytest.mark.parametrize("data, path, message", [
    ({"camera": {"fov_y_deg": 200}}, "camera.fov_y_deg", "(allowed range 1…179)"),
    ({"image": {"width": 0}}, "image.width", "(allowed range 1…16384)"),
    ({"objects": [{"material": {"shininess": 0}}]}, "objects[0].material.shininess",
     "(allowed range 1…10000)"),
    ({"objects": [{"material": {"normal_strength": 3}}]}, "objects[0].material.normal_strength",
     "(allowed range -2…2)"),
    ({"objects": [{"material": {"crystal": {"ior": 0.5}}}]}, "objects[0].material.crystal.ior",
     "(allowed range 1…3)"),
    ({"objects": [{"material": {"normal_map": {"voronoi": {"cells": 10_000}}}}]},
     "objects[0].material.normal_map.voronoi.cells", "(allowed range 1…512)"),
    ({"lights": [{"kind": "ambient", "intensity": -1}]}, "lights[0].intensity", "≥ 0"),
    ({"camera": {"near": -1}}, "camera.near", "> 0"),
])
def test_out_of_range_values_name_path_and_range(data, path, message):
    from crystal_studio.scene import load_scene

    with pytest.raises(SceneError) as e:
        load_scene(data, name_hint="s.json")
    msg = _one_line(e.value)
    assert msg.startswith(f"s.json: {path}: expected a number") and message in msg


@pytest.mark.parametrize("version, message", [
    (2, "schema_version 2 is newer than this Crystal Studio supports (1); update"),
    (99, "newer than this Crystal Studio supports"),
    (0, "not supported"),
    ("1", "expected an integer"),
    (True, "expected an integer"),
    (1.5, "expected an integer"),
])
def test_schema_versions(tmp_path, version, message):
    from crystal_studio.scene import load_scene

    path = tmp_path / "future.json"
    path.write_text(json.dumps({"schema_version": version, "objects": []}))
    with pytest.raises(SceneError) as e:
        load_scene(path)
    msg = _one_line(e.value)
    assert str(path) in msg and "schema_version" in msg and message in msg


@pytest.mark.parametrize("text, message", [
    ("", "invalid JSON"),
    ("[1, 2]", "expected a JSON object"),
    ("{\"objects\": [}", "line 1"),
    ("\ufeff{}", None),  # a UTF-8 BOM is fine
    ("[" * 100_000 + "]" * 100_000, "nested too deeply|invalid JSON|expected"),
    ("{\"a\": NaN}", None),  # NaN under an unknown key: warned and dropped
])
def test_malformed_scene_files(tmp_path, text, message):
    from crystal_studio.scene import load_scene

    path = tmp_path / "s.json"
    path.write_text(text, encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        if message is None:
            load_scene(path)
            return
        with pytest.raises(SceneError, match=message) as e:
            load_scene(path)
    assert str(path) in _one_line(e.value)


def test_scene_file_that_is_binary_or_a_folder(tmp_path):
    from crystal_studio.scene import load_scene

    (tmp_path / "b.json").write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(SceneError, match="not UTF-8"):
        load_scene(tmp_path / "b.json")
    (tmp_path / "d.json").mkdir()
    with pytest.raises(SceneError, match="folder"):
        load_scene(tmp_path / "d.json")


# --- odd paths (the scene fuzzer found a NUL byte escaping as ValueError) -------------


@pytest.mark.parametrize("name", ["a\x00b", "x" * 5000, "folder"])
def test_odd_paths_are_our_errors(tmp_path, name):
    import crystal_studio as cs
    from crystal_studio.compile import compile_scene
    from crystal_studio.errors import CrystalStudioError
    from crystal_studio.hdr import save_hdr
    from crystal_studio.images import load_image, load_texture, save_image
    from crystal_studio.mesh import read_obj, read_ply, read_stl
    from crystal_studio.mesh.meshjson import read_mesh_json, save_mesh_json
    from crystal_studio.mesh.mtl import read_mtl
    from crystal_studio.scene import load_scene, save_scene
    from crystal_studio.textures.environment import load_environment

    base = str(tmp_path / name)
    if name == "folder":  # every path below names a folder, not a file
        for suffix in (".json", ".obj", ".ply", ".stl", ".mtl", ".png", ".pfm"):
            (tmp_path / (name + suffix)).mkdir()
    rgb = np.zeros((2, 2, 3), np.float32)
    scene = load_scene({})
    mesh = cs.load_mesh({"primitive": "cube"})
    calls = [
        lambda: load_scene(base + ".json"), lambda: load_scene(name + ".json"),
        lambda: cs.load_mesh(base + ".obj"),
        lambda: read_obj(base + ".obj"), lambda: read_ply(base + ".ply"),
        lambda: read_stl(base + ".stl"), lambda: read_mesh_json(base + ".json"),
        lambda: read_mtl(base + ".mtl"), lambda: load_image(base + ".png"),
        lambda: load_texture(base + ".png"), lambda: load_environment(base + ".pfm"),
        lambda: save_scene(scene, base + ".json"), lambda: save_image(base + ".png", rgb),
        lambda: save_hdr(base + ".pfm", rgb), lambda: save_mesh_json(base + ".json", mesh),
        lambda: compile_scene(cs.load_scene({"objects": [{"mesh": {"path": base + ".obj"}}]})),
    ]
    for i, call in enumerate(calls):
        with pytest.raises(CrystalStudioError) as e:
            call()
        assert "\n" not in str(e.value), i
