"""Resource resolution: local search order, http(s) downloads into the cache, failures.

Every failure is one :class:`ResourceError` (a CrystalStudioError) with a one-line
message; nothing partial or unverified is ever left in the cache.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
import time

import pytest

from crystal_studio.errors import CrystalStudioError, ResourceError, SceneError
from crystal_studio.resources import ResourceRef, cached_path, resolve
from crystal_studio.resources import locations as loc

PNG_1x1 = bytes.fromhex(
    "89504e470d0a1a0a0000000d4948445200000001000000010802000000907753de0000000c4944415408"
    "d763f8cfc0f01f0005ff02fea0a1a25e0000000049454e44ae426082"
)
OBJ = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _cache_files(cache) -> list:
    return sorted(p for p in cache.rglob("*") if p.is_file()) if cache.exists() else []


def _one_line(exc: Exception) -> str:
    text = str(exc)
    assert "\n" not in text
    return text


# --- local search order ------------------------------------------------------------------


def test_search_order_scene_folder_then_data_then_bundled(dirs):
    scene_dir = dirs["tmp"] / "scene"
    scene_dir.mkdir()
    (dirs["data"] / "tex.png").write_bytes(PNG_1x1)
    # Only in the data folder: found there.
    assert resolve("tex.png", scene_dir) == (dirs["data"] / "tex.png").resolve()
    # Also beside the scene: the scene's folder wins.
    (scene_dir / "tex.png").write_bytes(PNG_1x1)
    assert resolve("tex.png", scene_dir) == (scene_dir / "tex.png").resolve()
    # A bundled resource is found when nowhere else.
    bundled = next(p for p in loc.RESOURCES_DIR.rglob("*") if p.is_file())
    rel = bundled.relative_to(loc.RESOURCES_DIR)
    assert resolve(str(rel), scene_dir) == bundled.resolve()


def test_not_found_lists_every_place_in_order(dirs):
    scene_dir = dirs["tmp"] / "s"
    with pytest.raises(ResourceError) as e:
        resolve({"path": "nope.png"}, scene_dir, what="texture")
    msg = _one_line(e.value)
    assert "texture not found; looked in:" in msg
    places = [str(scene_dir / "nope.png"), str(dirs["data"] / "nope.png"),
              str(loc.RESOURCES_DIR / "nope.png")]
    positions = [msg.index(p) for p in places]
    assert positions == sorted(positions)


def test_no_climbing_out_of_data_or_bundled_folders(dirs):
    secret = dirs["tmp"] / "secret.png"
    secret.write_bytes(PNG_1x1)
    # ../secret.png from the data folder would be secret.png; it is not looked at there.
    elsewhere = dirs["tmp"] / "a" / "b"
    with pytest.raises(ResourceError) as e:
        resolve("../secret.png", elsewhere)
    assert str(dirs["data"]) not in str(e.value)
    # From the scene's own folder, climbing is ordinary.
    (dirs["tmp"] / "a").mkdir(exist_ok=True)
    assert resolve("../secret.png", dirs["tmp"] / "a") == secret.resolve()


def test_path_that_is_a_url_is_refused_with_a_hint(dirs):
    with pytest.raises(ResourceError, match="looks like a URL.*'url'"):
        resolve("https://example.com/a.png", dirs["tmp"])


@pytest.mark.parametrize("url", ["file:///etc/passwd", "data:text/plain;base64,AAAA",
                                 "ftp://example.com/a.png", "gopher://x/y", "//host/a.png",
                                 "http:///nohost", "javascript:alert(1)"])
def test_other_schemes_are_refused(dirs, url):
    with pytest.raises(ResourceError) as e:
        resolve({"url": url}, dirs["tmp"], what="texture")
    msg = _one_line(e.value)
    assert "http" in msg
    assert not _cache_files(dirs["cache"])


# --- downloads ---------------------------------------------------------------------------


def test_download_then_cached_then_offline(dirs, server, monkeypatch):
    url = server.add("dl/a.png", PNG_1x1)
    p = resolve({"url": url, "sha256": _sha(PNG_1x1)}, dirs["tmp"], what="texture")
    assert p.read_bytes() == PNG_1x1
    assert p == cached_path(url)
    assert p.name == "a.png" and dirs["cache"] in p.parents
    hits = server.hits["/file/dl/a.png"]
    # Used again: no network.
    assert resolve({"url": url}, dirs["tmp"]) == p
    assert server.hits["/file/dl/a.png"] == hits
    # Offline (downloads forbidden) the cached copy still serves.
    monkeypatch.setenv("CRYSTAL_STUDIO_OFFLINE", "1")
    assert resolve({"path": "missing.png", "url": url}, dirs["tmp"]) == p
    with pytest.raises(ResourceError, match="downloads are off"):
        resolve({"url": server.add("dl/never.png", PNG_1x1)}, dirs["tmp"])


def test_local_file_wins_over_url(dirs, server):
    (dirs["tmp"] / "here.png").write_bytes(PNG_1x1)
    url = server.url("/file/not-registered.png")
    assert resolve({"path": "here.png", "url": url}, dirs["tmp"]) == \
        (dirs["tmp"] / "here.png").resolve()
    assert server.hits["/file/not-registered.png"] == 0


def test_checksum_mismatch_leaves_nothing_in_cache(dirs, server):
    url = server.add("bad-sum.png", PNG_1x1)
    with pytest.raises(ResourceError) as e:
        resolve({"url": url, "sha256": "0" * 64}, dirs["tmp"], what="texture")
    msg = _one_line(e.value)
    assert "checksum mismatch" in msg and "0" * 64 in msg and _sha(PNG_1x1) in msg
    assert not _cache_files(dirs["cache"])


def test_cached_copy_with_wrong_checksum_is_fetched_again(dirs, server):
    url = server.add("changed.png", b"old bytes")
    resolve({"url": url}, dirs["tmp"])
    server.add("changed.png", PNG_1x1)
    p = resolve({"url": url, "sha256": _sha(PNG_1x1)}, dirs["tmp"])
    assert p.read_bytes() == PNG_1x1


def test_slow_server_times_out(dirs, server, limits):
    t0 = time.monotonic()
    with pytest.raises(ResourceError) as e:
        resolve({"url": server.url("/slow/x.png")}, dirs["tmp"], what="texture")
    assert time.monotonic() - t0 < 2.5
    assert "sent nothing for 0.5 s" in _one_line(e.value)
    assert not _cache_files(dirs["cache"])


def test_trickling_server_hits_the_total_deadline(dirs, server, limits):
    t0 = time.monotonic()
    with pytest.raises(ResourceError) as e:
        resolve({"url": server.url("/trickle/x.png")}, dirs["tmp"])
    assert time.monotonic() - t0 < 3.0
    assert "longer than 1.5 s" in _one_line(e.value)
    assert not _cache_files(dirs["cache"])


def test_trickled_headers_hit_the_header_deadline(dirs, server, limits, monkeypatch):
    monkeypatch.setattr(limits, "TOTAL_TIMEOUT", 30.0)  # the header clock must act alone
    t0 = time.monotonic()
    with pytest.raises(ResourceError) as e:
        resolve({"url": server.url("/slow-headers/x.png")}, dirs["tmp"], what="texture")
    assert time.monotonic() - t0 < 5.0  # 0.8 s, for headers that take over 10 s to arrive
    assert "no complete response headers within 0.8 s" in _one_line(e.value)
    assert not _cache_files(dirs["cache"])


def test_default_download_limits_are_seconds_and_can_be_set(monkeypatch):
    import importlib

    from crystal_studio.resources import download

    assert (download.CONNECT_TIMEOUT, download.HEADER_TIMEOUT, download.READ_TIMEOUT,
            download.TOTAL_TIMEOUT) == (10.0, 15.0, 20.0, 120.0)
    monkeypatch.setenv("CRYSTAL_STUDIO_DOWNLOAD_TIMEOUT", "45")
    try:
        assert importlib.reload(download).TOTAL_TIMEOUT == 45.0
    finally:
        monkeypatch.delenv("CRYSTAL_STUDIO_DOWNLOAD_TIMEOUT")
        importlib.reload(download)


def test_truncated_download(dirs, server, limits):
    with pytest.raises(ResourceError) as e:
        resolve({"url": server.url("/truncated/x.obj")}, dirs["tmp"], what="mesh")
    assert "truncated" in _one_line(e.value)
    assert not _cache_files(dirs["cache"])


def test_oversized_by_content_length(dirs, server, limits):
    with pytest.raises(ResourceError) as e:
        resolve({"url": server.url("/huge")}, dirs["tmp"])
    msg = _one_line(e.value)
    assert "too large" in msg and "0.25 MiB" in msg
    assert not _cache_files(dirs["cache"])


def test_oversized_stream_without_length(dirs, server, limits):
    with pytest.raises(ResourceError) as e:
        resolve({"url": server.url("/endless")}, dirs["tmp"])
    assert "too large" in _one_line(e.value)
    assert not _cache_files(dirs["cache"])


def test_redirect_loop(dirs, server, limits):
    with pytest.raises(ResourceError) as e:
        resolve({"url": server.url("/loop")}, dirs["tmp"])
    assert "more than 3 redirects" in _one_line(e.value)
    assert server.hits["/loop"] == 4  # the first request and 3 redirects, then stop


def test_redirects_within_the_limit_are_followed(dirs, server, limits):
    server.add("hop.png", PNG_1x1)
    p = resolve({"url": server.url("/redirect/3/hop.png")}, dirs["tmp"])
    assert p.read_bytes() == PNG_1x1
    with pytest.raises(ResourceError, match="more than 3 redirects"):
        resolve({"url": server.url("/redirect/4/hop.png")}, dirs["tmp"])


def test_redirect_to_file_scheme_is_refused(dirs, server, limits):
    with pytest.raises(ResourceError) as e:
        resolve({"url": server.url("/to-file")}, dirs["tmp"])
    msg = _one_line(e.value)
    assert "refused a redirect" in msg and "file:" in msg


@pytest.mark.parametrize("code", [404, 500, 204])
def test_http_errors(dirs, server, code):
    with pytest.raises(ResourceError) as e:
        resolve({"url": server.url(f"/status/{code}")}, dirs["tmp"], what="mesh")
    assert f"HTTP {code}" in _one_line(e.value)


def test_connection_refused(dirs, limits):
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    with pytest.raises(ResourceError) as e:
        resolve({"path": "gone.png", "url": f"http://127.0.0.1:{port}/a.png"}, dirs["tmp"])
    msg = _one_line(e.value)
    assert "cannot connect" in msg and "not found locally either" in msg


@pytest.mark.parametrize("path", ["/file/..%2F..%2F..%2Fevil.png", "/file/%2e%2e/%2e%2e/x",
                                  "/file/a%00b.png", "/file/.hidden", "/file/"])
def test_cache_names_never_escape(dirs, path, server):
    url = server.url(path)
    target = cached_path(url)
    folder = target.parent
    assert folder.parent == dirs["cache"]
    assert "/" not in target.name and not target.name.startswith(".")
    assert os.path.commonpath([target.resolve(), dirs["cache"].resolve()]) == str(
        dirs["cache"].resolve())


def test_two_threads_download_once(dirs, server):
    url = server.add("shared.bin", os.urandom(100_000))
    results, errors = [], []

    def go():
        try:
            results.append(resolve({"url": url}, dirs["tmp"]))
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=go) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and len(set(results)) == 1
    assert server.hits["/file/shared.bin"] == 1


def test_bad_sha256_and_keys(dirs):
    with pytest.raises(ResourceError, match="64 hexadecimal"):
        resolve({"url": "https://example.com/a.png", "sha256": "abc"}, dirs["tmp"])
    with pytest.raises(ResourceError, match="unexpected key"):
        resolve({"path": "a.png", "mirror": "x"}, dirs["tmp"])
    with pytest.raises(ResourceError, match="'path' or a 'url'"):
        resolve({}, dirs["tmp"])
    assert ResourceRef(url="https://h/a", sha256="A" * 64).sha256 == "a" * 64


# --- scenes ------------------------------------------------------------------------------


def _scene_with_urls(server, with_sha=True):
    from crystal_studio.scene import load_scene

    png = server.add("scene/diffuse.png", PNG_1x1)
    obj = server.add("scene/tri.obj", OBJ)
    env = server.add("scene/env.png", PNG_1x1)
    sha = {"sha256": _sha(PNG_1x1)} if with_sha else {}
    data = {
        "objects": [{
            "mesh": {"url": obj, "sha256": _sha(OBJ)},
            "material": {"texture": {"path": "diffuse.png", "url": png, **sha},
                         "normal_map": "nowhere.png" if False else None,
                         "crystal": {"enabled": True}},
        }],
        "image": {"background": {"image": {"url": png, "fit": "tile"}}},
        "environment": {"image": {"url": env}},
    }
    return load_scene(data), data


def test_scene_object_form_round_trips(dirs, server, tmp_path):
    from crystal_studio.scene import load_scene, save_scene

    scene, data = _scene_with_urls(server)
    out = save_scene(scene, tmp_path / "s.json")
    written = json.loads(out.read_text())
    obj = written["objects"][0]
    assert obj["mesh"] == data["objects"][0]["mesh"]
    assert data["objects"][0]["material"]["texture"].items() <= obj["material"]["texture"].items()
    assert written["environment"]["image"] == {"url": data["environment"]["image"]["url"]}
    assert written["image"]["background"]["image"] == {
        "url": data["image"]["background"]["image"]["url"], "fit": "tile"}
    assert load_scene(out) == scene
    # The plain string form stays a string.
    plain = load_scene({"objects": [{"mesh": {"path": "m.obj"},
                                     "material": {"texture": "t.png"}}],
                        "environment": {"image": "e.png"}})
    d = plain.model_dump(mode="json")
    assert d["objects"][0]["mesh"] == {"path": "m.obj"}
    assert d["objects"][0]["material"]["texture"] == "t.png"
    assert d["environment"]["image"] == "e.png"


def test_scene_compiles_from_downloads(dirs, server):
    from crystal_studio.compile import compile_scene

    scene, _ = _scene_with_urls(server)
    inputs = compile_scene(scene)
    assert len(inputs.triangles) == 1
    assert len(_cache_files(dirs["cache"])) == 3  # the OBJ, the PNG (used twice), the env


def test_scene_download_failure_names_the_entry(dirs, server, limits):
    from crystal_studio.compile import compile_scene
    from crystal_studio.scene import load_scene

    scene = load_scene({"objects": [{"material": {"texture": {
        "url": server.add("sum.png", PNG_1x1), "sha256": "1" * 64}}}]})
    with pytest.raises(ResourceError) as e:
        compile_scene(scene)
    msg = _one_line(e.value)
    assert "objects[0].material.texture" in msg and "checksum mismatch" in msg


@pytest.mark.parametrize("where", [
    lambda u: {"objects": [{"mesh": {"url": u}}]},
    lambda u: {"objects": [{"material": {"texture": {"url": u}}}]},
    lambda u: {"image": {"background": {"image": {"url": u}}}},
    lambda u: {"environment": {"image": {"url": u}}},
])
@pytest.mark.parametrize("url", ["file:///etc/passwd", "data:image/png;base64,AAAA",
                                 "ftp://h/a.obj"])
def test_scene_rejects_other_schemes(where, url):
    from crystal_studio.scene import load_scene

    with pytest.raises(SceneError) as e:
        load_scene(where(url))
    msg = _one_line(e.value)
    assert "unsupported URL scheme" in msg and ".url" in msg


def test_scene_sha256_needs_url_and_hex():
    from crystal_studio.scene import load_scene

    with pytest.raises(SceneError, match="64 hexadecimal"):
        load_scene({"objects": [{"mesh": {"url": "https://h/a.obj", "sha256": "xyz"}}]})
    with pytest.raises(SceneError, match="'url' with 'sha256'"):
        load_scene({"objects": [{"mesh": {"path": "a.obj", "sha256": "a" * 64}}]})
    with pytest.raises(SceneError, match="not both"):
        load_scene({"objects": [{"mesh": {"primitive": "cube", "url": "https://h/a.obj"}}]})


def test_schema_shows_the_object_form():
    from crystal_studio.scene import scene_json_schema

    text = json.dumps(scene_json_schema())
    defs = scene_json_schema()["$defs"]
    for model in ("FileMesh", "TextureMap", "BackgroundImage", "FileRef"):
        props = defs[model]["properties"]
        assert {"path", "url", "sha256"} <= set(props), model
    env = defs["Environment"]["properties"]["image"]
    kinds = json.dumps(env)
    assert '"string"' in kinds and "FileRef" in kinds
    assert "https?" in text or "[Hh][Tt][Tt][Pp][Ss]?" in text


def test_errors_are_crystal_studio_errors():
    assert issubclass(ResourceError, CrystalStudioError)
