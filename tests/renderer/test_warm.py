"""Cold-start warm-up: the shading kernels compile in a second process and load from the cache."""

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


def test_cold_cache_shading_kernel_comes_from_the_child(tmp_path):
    # In a fresh process on an empty cache: the child is started, and the shading kernel
    # this process then calls is a cache hit (the child compiled it), not a compile here.
    r = _run(
        """
        import renderer.warm as w
        from renderer.shade import _shade, _surface_aovs
        from renderer.threads import N_THREADS
        assert not w.shading_cached()
        assert w.start(), "no child started on a cold cache"
        assert not w.start(), "a second child started"
        import renderer
        renderer.warm_up()
        assert sum(_shade.stats.cache_hits.values()) == 1, _shade.stats
        assert sum(_shade.stats.cache_misses.values()) == 0, _shade.stats
        w.wait("aovs")
        assert w._child is None
        assert w.shading_cached()
        print("ok")
        """,
        tmp_path,
        CRYSTAL_STUDIO_THREADS="2",
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "ok"


def test_warm_cache_starts_no_child():
    from renderer.shade import _shade

    warm.warm_up()  # the test session's cache now holds the shading kernel
    warm.wait("aovs")  # a child this started on a cold cache finishes
    assert warm._in_cache(_shade)
    assert warm.start() is False
    assert warm._child is None


def test_failing_child_warns_and_leaves_compiling_here(tmp_path):
    r = _run(
        """
        import warnings
        import renderer.warm as w
        assert w.start()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            w.wait("shade")
        assert w._child is None
        msgs = [str(c.message) for c in caught]
        assert any("failing as asked" in m and "compiling here" in m for m in msgs), msgs
        w.wait("shade")  # nothing left to wait for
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
