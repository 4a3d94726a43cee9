"""Cold-start warm-up: kernel groups compile in child processes and load from the cache."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

import renderer.warm as warm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _run(code: str, tmp_path, **env) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        cwd=ROOT,
        env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"), **env),
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_cold_cache_groups_split_between_this_process_and_the_child(tmp_path):
    # In a fresh process on an empty cache: a child is started; this process claims the
    # first group it needs (the shadow maps) and compiles it, the child takes the other
    # (the crystal composite), which then loads here from the cache instead of compiling.
    # (Two of the cheapest groups: the mechanism is the same for all.)
    r = _run(
        """
        import renderer.warm as w
        from renderer.crystal import _composite
        from renderer.shadow_raster import _fill
        assert not w.cached("crystal") and not w.cached("shadows")
        assert w.start(["shadows", "crystal"]), "no child started on a cold cache"
        assert not w.start(["shadows"]), "a second session started beside the first"
        w.warm_up(["shadows", "crystal"])
        assert w.cached("crystal") and w.cached("shadows")
        assert sum(_fill.stats.cache_misses.values()) == 1, _fill.stats  # compiled here
        w.GROUPS["crystal"]()  # as a render would: the kernel loads, it does not compile
        assert sum(_composite.stats.cache_misses.values()) == 0, _composite.stats
        assert sum(_composite.stats.cache_hits.values()) == 1, _composite.stats
        w.wait_all()
        print("ok")
        """,
        tmp_path,
        CRYSTAL_STUDIO_THREADS="2",
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "ok"


def test_a_stage_waits_for_the_childs_group_and_loads_it(tmp_path):
    # ensure(), which the pipeline calls before each stage: a group the child claimed is
    # waited for and then loaded, never compiled a second time here.
    r = _run(
        """
        import time
        import renderer.warm as w
        from renderer.crystal import _composite
        assert w.start(["crystal"])  # the child takes it at once
        deadline = time.time() + 60
        while not w.progress()[1] and time.time() < deadline:
            time.sleep(0.01)
        assert w.progress()[1] == 1, "the child claimed nothing"
        w.ensure("crystal")
        assert w.cached("crystal")
        w.GROUPS["crystal"]()
        assert sum(_composite.stats.cache_misses.values()) == 0, _composite.stats
        print("ok")
        """,
        tmp_path,
        CRYSTAL_STUDIO_THREADS="2",
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "ok"


def test_warm_cache_starts_no_child():
    warm.warm_up(["frame", "shade"])  # the test session's cache now holds them
    warm.wait_all()
    assert warm.cached("shade") and warm.cached("frame")
    assert warm.start(["frame", "shade"]) is False


def test_failing_child_warns_and_leaves_compiling_here(tmp_path):
    r = _run(
        """
        import warnings
        import renderer.warm as w
        assert w.start(["crystal"])
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            w.warm_up(["crystal"])
        msgs = [str(c.message) for c in caught]
        assert any("failing as asked" in m and "compiling here" in m for m in msgs), msgs
        assert w.cached("crystal")
        print("ok")
        """,
        tmp_path,
        CRYSTAL_STUDIO_THREADS="2",
        CRYSTAL_STUDIO_WARM_CHILD_FAIL="1",
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "ok"


@pytest.mark.parametrize("threads", ["1"])
def test_one_thread_starts_no_child(tmp_path, threads):
    r = _run(
        "import renderer.warm as w; print(w.start())", tmp_path, CRYSTAL_STUDIO_THREADS=threads
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_groups_needed_follow_the_features_a_scene_uses():
    plain = warm.tiny_inputs()
    assert warm.needed(plain) == ["frame", "shade"]
    assert warm.needed(plain, aovs=True) == ["frame", "shade", "aovs"]
    full = warm.tiny_inputs(shadows=True, noise=True, crystal=True, toon=True)
    assert warm.needed(full) == ["frame", "shadows", "noise", "shade", "toon", "crystal"]
    assert set(warm.GROUPS) == set(warm.COST) == set(warm._PROBES)


def test_prune_cache_removes_only_stale_version_folders(tmp_path):
    import time

    from renderer.config import prune_cache

    now = tmp_path / "0123456789ab"
    stale = tmp_path / "aaaaaaaaaaaa"
    recent = tmp_path / "bbbbbbbbbbbb"
    other = tmp_path / "notes"  # not a version folder: never touched
    for d in (now, stale, recent, other):
        d.mkdir()
    old = time.time() - 40 * 86400
    for d in (now, stale, other):
        os.utime(d, (old, old))
    removed = prune_cache(str(now), keep_days=30)
    assert removed == [str(stale)]
    assert now.exists() and recent.exists() and other.exists() and not stale.exists()
    assert now.stat().st_mtime > old + 86400  # marked as used
