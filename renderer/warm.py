"""Kernel warm-up: compile what a scene needs, on a cold cache in several processes at once.

The kernels are grouped by the stage that uses them (:data:`GROUPS`). A group's warmer
calls its kernels on a one-pixel pass of a tiny scene whose arrays have the types of every
real scene's, so that what it compiles is what a render then loads from Numba's cache.

On a cold cache :func:`start` starts up to ``N_THREADS - 1`` child processes
(``python -m renderer.warm GROUP …``) for the groups a scene needs. Each child takes the
dearest group nobody has claimed — a claim is a file created with ``O_EXCL`` in a folder
of this session — compiles it and marks it done.
This process, before a stage's first call (:func:`ensure`), claims the stage's group
if no child has (and then compiles it in that call), or waits until the child that
claimed it is done and loads it from the cache. Every compile lands in the cache
either way, so nothing depends on who wins a claim; a child that fails only means
that this process compiles its groups itself. Helpers are cached on their own, so a
kernel compiled later finds the helpers another process compiled already.
"""

from __future__ import annotations

import atexit
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import warnings

from . import layout as L
from .threads import N_THREADS

#: Longest wait for a child's group; beyond it this process compiles the group itself.
CHILD_TIMEOUT_S = 600.0
_PACKAGE_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

_lock = threading.Lock()
_children: list[subprocess.Popen] = []
_claims: str | None = None  # this session's claims folder
_mine: set[str] = set()  # groups this process claimed


def tiny_inputs(**flags):
    """A one-triangle scene whose arrays have the types of every real scene's.

    ``flags`` switch features on in its material and rows (``crystal``, ``facets``,
    ``noise``, ``toon``, ``shadows``), so that a warmer's stage runs at all.
    """
    from .inputs import (
        RenderInputs,
        background_row,
        default_flags,
        default_material,
        light_row,
        noise_row,
        toon_row,
    )

    m, s = default_material(crystal=flags.get("crystal", False),
                            facets=flags.get("facets", False), noise=flags.get("noise", False))
    return RenderInputs(
        positions=[[-1, -1, 0], [1, -1, 0], [0, 1, 0]],
        normals=[[0, 0, 1]] * 3,
        uvs=[[0, 0], [1, 0], [0.5, 1]],
        triangles=[[0, 1, 2]],
        tri_material=[0],
        materials=m[None],
        slots=s[None],
        lights=[light_row(L.LIGHT_DIRECTIONAL, vector=(0, 0, -1),
                          shadows=flags.get("shadows", False)),
                light_row(L.LIGHT_AMBIENT)],
        background=background_row(),
        flags=default_flags(),
        noise=noise_row()[None],
        toon_style=toon_row(mode=L.TOON_MODE_TOON if flags.get("toon") else L.TOON_MODE_OFF),
    )


def _pass(**flags):
    # A 1×1 pass of the tiny scene (renderer.pipeline.Pass.empty) and an unset cancel flag.
    import numpy as np

    from .pipeline import Pass, prepare

    return Pass.empty(prepare(tiny_inputs(**flags))), np.zeros(1, np.uint8)


def _warm_frame() -> None:
    # Vertex stage, clipping, binning, rasterization, sample offsets, every
    # reconstruction filter, the preview's enlargement.
    import numpy as np

    from . import config as C
    from .aa import Accumulator, sample_offsets, upsample_nearest
    from .pipeline import Pass, prepare
    from .raster import rasterize
    from .vertex import to_clip

    inputs = tiny_inputs()
    cam = inputs.camera
    clip, depth = to_clip(inputs.positions, cam.view(), cam.projection(1.0))
    p = Pass(prepare(inputs), 2, 2, clip, depth)  # clipping, projection, binning
    flag = np.zeros(1, np.uint8)
    rasterize(p.tris, p.bins, p.vbuf, 100.0, None, flag)
    rasterize(p.tris, p.bins, p.vbuf, 100.0, sample_offsets(2, 2, 1), flag)
    color = np.zeros((4, 4, 3), np.float32)
    sid = np.full((4, 4), -1, np.int32)
    for kind in (C.FILTER_BOX, C.FILTER_TENT):  # the Gaussian shares the box's gather
        acc = Accumulator(4, 4, kind)
        acc.add(color, sid)
        acc.add(color, sid, sample_offsets(4, 4, 1))
        acc.resolve()
    upsample_nearest(color, 8, 8)
    upsample_nearest(np.zeros((4, 4), np.float32), 8, 8)


def _warm_shade() -> None:
    import numpy as np

    from .shade import shade
    from .shadow_reuse import SampleShadows

    p, flag = _pass()
    shade(p.samples(), p.prep, p.gbuffer(np.zeros((1, 1), np.float32)), p.color,
          SampleShadows(), flag)


def _warm_aovs() -> None:
    from .pipeline import aovs_of

    p, _ = _pass()
    aovs_of(p.samples(), p.prep)


def _warm_shadows() -> None:
    import numpy as np

    from .shadow_reuse import flat_visibility

    _pass(shadows=True)  # the maps of a directional light: depth rasterizer, block ranges
    flat_visibility(np.zeros((1, 1, 1), np.float32), np.zeros(1, np.uint8))


def _warm_noise() -> None:
    from .procedural import noise_samples

    p, flag = _pass(noise=True)
    noise_samples(p.samples(), p.prep, flag)


def _warm_crystal() -> None:
    from .crystal import composite

    p, flag = _pass(crystal=True)
    composite(p.samples(), p.prep, p.gbuffer(), p.color, flag)


def _warm_toon() -> None:
    from .toon import outline, stylize

    p, flag = _pass(toon=True)
    gbuf = p.gbuffer()
    stylize(p.samples(), p.prep, gbuf, p.color, flag)
    outline(p.samples(), p.prep, gbuf, p.color, flag)


def _warm_voronoi() -> None:
    from .voronoi import bake_voronoi_normals

    bake_voronoi_normals(2, 2, 2, 2)


#: Kernel groups: name → the warmer that compiles them. "frame" and "shade" every render
#: needs; "aovs" only where the normal, shadow or object-id AOV is read.
GROUPS = {
    "frame": _warm_frame,
    "shade": _warm_shade,
    "shadows": _warm_shadows,
    "noise": _warm_noise,
    "crystal": _warm_crystal,
    "toon": _warm_toon,
    "aovs": _warm_aovs,
    "voronoi": _warm_voronoi,
}
#: Rough compile seconds of each group on one core (bench/bench_cold.py prints them): a
#: child takes the dearest group nobody has claimed, this process the next it needs.
COST = {"shade": 12.0, "frame": 8.0, "noise": 6.0, "aovs": 6.0, "toon": 4.0, "shadows": 3.0,
        "crystal": 2.5, "voronoi": 2.0}
#: The kernel each group's first compile writes to the cache: the group is cached when it is.
_PROBES = {
    "frame": ("raster", "_raster"),
    "shade": ("shade", "_shade"),
    "shadows": ("shadow_raster", "_fill"),
    "noise": ("procedural", "_noise_pass"),
    "crystal": ("crystal", "_composite"),
    "toon": ("toon", "_stylize"),
    "aovs": ("shade", "_surface_aovs"),
    "voronoi": ("voronoi", "_bake_rows"),
}


def needed(inputs, aovs: bool = False) -> list[str]:
    """The groups a render of ``inputs`` needs, in the order it first calls them."""
    from .crystal import uses_crystal
    from .procedural import uses_noise
    from .shadow import uses_shadows
    from .toon import uses_toon

    out = ["frame"] + (["shadows"] if uses_shadows(inputs) else [])
    out += ["noise"] if uses_noise(inputs) else []
    out.append("shade")
    out += ["toon"] if uses_toon(inputs) else []
    out += ["crystal"] if uses_crystal(inputs) else []
    return out + (["aovs"] if aovs else [])


def _in_cache(dispatcher) -> bool:
    # Numba keeps one index file per cached function; it exists once any signature
    # has been compiled (every scene calls the kernels with the same types).
    try:
        return os.path.exists(dispatcher._cache._cache_file._index_path)
    except AttributeError:  # another Numba cache layout: behave as if warm
        return True


def cached(group: str) -> bool:
    """Is ``group`` in the Numba cache (so loading it takes milliseconds)?"""
    import importlib

    module, name = _PROBES[group]
    return _in_cache(getattr(importlib.import_module(f"{__package__}.{module}"), name))


def _claim(folder: str, group: str) -> bool:
    try:
        os.close(os.open(os.path.join(folder, group), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        return True
    except FileExistsError:
        return False


def _done(folder: str, group: str) -> bool:
    return os.path.exists(os.path.join(folder, group + ".done"))


def start(groups=("frame", "shade", "aovs"), extra=(), children: int | None = None) -> bool:
    """On a cold cache, start child processes compiling ``groups``, then ``extra``.

    Children take the groups a render needs first, dearest first, and then the
    ``extra`` ones (at a lower priority: the studio warms every group in the background
    this way). Groups already cached are left out. Returns True when children were
    started; does nothing with one renderer thread (nothing to overlap), with every
    group cached, or while an earlier start's children still run.
    """
    global _claims
    with _lock:
        if _claims is not None and any(c.poll() is None for c in _children):
            return False
        todo = [g for g in dict.fromkeys(groups) if not cached(g)]
        later = [g for g in dict.fromkeys(extra) if g not in todo and not cached(g)]
        n = min(N_THREADS - 1 if children is None else children, len(todo) + len(later))
        if n < 1:
            return False
        _forget()
        _claims = tempfile.mkdtemp(prefix="cs-warm-")
        _mine.clear()
        for k in range(n):
            # Its messages go to a file (a pipe nobody reads while it runs could fill up
            # and stop it); a failure's last line is reported from there.
            with open(os.path.join(_claims, f"child{k}.log"), "wb") as log:
                child = subprocess.Popen(
                    [sys.executable, "-m", "renderer.warm", _claims, *todo, "--", *later],
                    cwd=_PACKAGE_ROOT,  # the child imports this very renderer package
                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log,
                )
            child.log = log.name
            _children.append(child)
        atexit.register(_stop_children)
        return True


def _forget() -> None:
    # Drop a finished session's claims.
    global _claims
    if _claims is not None:
        shutil.rmtree(_claims, ignore_errors=True)
    _claims = None
    _children.clear()


def _stop_children() -> None:
    # At exit: children still compiling (groups this process never needed) are stopped
    # rather than left running; they write nothing half-done.
    for child in _children:
        if child.poll() is None:
            child.kill()
            child.wait()
    _forget()


def ensure(group: str) -> None:
    """Before ``group``'s first call here: wait for a child compiling it, else claim it.

    A no-op without children, for a group this process claimed, or one that is done.
    """
    if _mine_or_done(group):
        return
    folder = _claims
    deadline = time.monotonic() + CHILD_TIMEOUT_S
    while not _done(folder, group):
        if not any(c.poll() is None for c in list(_children)):
            _report_failures()
            return  # no child left to finish it: the call compiles it here
        if time.monotonic() > deadline:
            warnings.warn(f"the warm-up child took over {CHILD_TIMEOUT_S:.0f} s for "
                          f"{group!r}; compiling here", RuntimeWarning, stacklevel=2)
            return
        time.sleep(0.02)


def wait_all() -> None:
    """Block until every child has finished (no-op without children).

    :func:`warm_up` returns once the groups a render needs first are ready; a benchmark
    calls this too, so that no compile runs beside its timings.
    """
    for child in list(_children):
        try:
            child.wait(timeout=CHILD_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
    _report_failures()


def _report_failures() -> None:
    for child in list(_children):
        if child.poll() not in (None, 0) and not getattr(child, "reported", False):
            child.reported = True
            try:
                with open(child.log, "rb") as f:
                    err = f.read().decode(errors="replace")
            except OSError:
                err = ""
            tail = err.strip().splitlines()[-1:]
            warnings.warn(
                "compiling kernels in a second process failed "
                f"({tail[0] if tail else f'exit {child.returncode}'}); compiling here",
                RuntimeWarning,
                stacklevel=3,
            )


def progress() -> tuple[int, int]:
    """(groups done, groups in this session) of the running warm-up; (0, 0) without one."""
    folder = _claims
    if folder is None:
        return 0, 0
    names = [n for n in os.listdir(folder) if not n.endswith(".log")]
    claimed = [n for n in names if not n.endswith(".done")]
    return sum(n.endswith(".done") for n in names), len(claimed)


def warm_up(groups=("frame", "shade"), extra=(), progress=None) -> float:
    """Compile (or load from the cache) the kernels of ``groups``; returns the seconds.

    On a cold cache the groups compile in child processes too (:func:`start`), which go
    on with ``extra`` in the background; this returns once every group of ``groups``
    is in the cache. ``progress(done, total, group)`` is called as each is.
    """
    t0 = time.perf_counter()
    groups = list(dict.fromkeys(groups))
    start(groups, extra)
    left = list(groups)
    while left:
        # The first group that is done or that this process holds or can claim; when
        # children hold every group left, wait for the first of them.
        g = next((g for g in left if _mine_or_done(g)), left[0])
        ensure(g)  # a child's: wait for it (if it died, compile here)
        folder = _claims
        if folder is None or not _done(folder, g):
            GROUPS[g]()
            if folder is not None:
                _mark_done(folder, g)
        left.remove(g)
        if progress is not None:
            progress(len(groups) - len(left), len(groups), g)
    _report_failures()  # a child that failed: its groups compiled here (slower)
    return time.perf_counter() - t0


def _mine_or_done(group: str) -> bool:
    # Without a session every group is this process's; with one, a group is if it is
    # done, claimed here before, or claimable now (the claim is then taken).
    folder = _claims
    if folder is None or group in _mine or _done(folder, group):
        return True
    if _claim(folder, group):
        _mine.add(group)
        return True
    return False


def _mark_done(folder: str, group: str) -> None:
    try:
        with open(os.path.join(folder, group + ".done"), "w"):
            pass
    except OSError:  # the session's folder is gone: nobody waits for it any more
        pass


def _child(folder: str, groups: list[str], later: list[str]) -> None:
    # Take the groups nobody has claimed, dearest first, compiling each into the cache;
    # then the later ones, yielding the cores to the render that now runs.
    for batch in (groups, later):
        if batch is later and later:
            try:
                os.nice(10)
            except OSError:
                pass
        for g in sorted(batch, key=lambda g: -COST.get(g, 0.0)):
            if _claim(folder, g):
                GROUPS[g]()
                _mark_done(folder, g)


if __name__ == "__main__":
    if os.environ.get("CRYSTAL_STUDIO_WARM_CHILD_FAIL"):  # for the tests of the fallback
        sys.exit("failing as asked")
    args = sys.argv[2:]
    cut = args.index("--") if "--" in args else len(args)
    _child(sys.argv[1], args[:cut], args[cut + 1 :])
