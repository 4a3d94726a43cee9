"""Kernel warm-up, and on a cold cache the shading kernels compiled in a second process.

The shading kernel is most of a cold start (about 20 of 28 s of compiling): one large
function, which Numba compiles on one core. On an empty cache a child process
(``python -m renderer.warm``) compiles the shading kernels into the shared Numba
cache while this process compiles the vertex, clipping, raster and AA kernels;
:func:`wait`, called before the first shading call, then lets the shading kernel load
from the cache. Both processes write their own cache entries (Numba writes them
atomically), and if the child fails this process simply compiles the kernel itself.
"""

from __future__ import annotations

import atexit
import os
import subprocess
import sys
import threading
import time
import warnings

from . import config as C
from .threads import N_THREADS

_lock = threading.Lock()
_child: subprocess.Popen | None = None
_PACKAGE_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_KERNELS = ("shade", "aovs")
_done: set[str] = set()
#: Longest wait for the child; beyond it this process compiles the kernel itself.
CHILD_TIMEOUT_S = 600.0


def tiny_inputs():
    """A one-triangle scene whose arrays have the types of every real scene's."""
    from .inputs import RenderInputs, background_row, default_flags, default_material, light_row

    m, s = default_material()
    return RenderInputs(
        positions=[[-1, -1, 0], [1, -1, 0], [0, 1, 0]],
        normals=[[0, 0, 1]] * 3,
        uvs=[[0, 0], [1, 0], [0.5, 1]],
        triangles=[[0, 1, 2]],
        tri_object=[0],
        materials=m[None],
        slots=s[None],
        lights=[light_row(C.LIGHT_DIRECTIONAL, vector=(0, 0, -1)), light_row(C.LIGHT_AMBIENT)],
        background=background_row(),
        flags=default_flags(),
    )


def _in_cache(dispatcher) -> bool:
    # Numba keeps one index file per cached function; it exists once any signature
    # has been compiled (every scene calls the shading kernels with the same types).
    try:
        return os.path.exists(dispatcher._cache._cache_file._index_path)
    except AttributeError:  # another Numba cache layout: behave as if warm
        return True


def _shade_kernel():
    from .shade import _shade

    return _shade


def shading_cached() -> bool:
    """Are the shading kernels in the Numba cache?"""
    from .shade import _shade, _surface_aovs

    return _in_cache(_shade) and _in_cache(_surface_aovs)


def start() -> bool:
    """Start compiling the shading kernels in a second process if the cache lacks them.

    Returns True when a child was started. Does nothing with one renderer thread
    (nothing to overlap), when the shading kernel is cached, or when a child runs.
    """
    global _child
    with _lock:
        # Only for the shading kernel: the AOV kernel alone is not worth a process (a
        # CLI render without AOVs stops the child before it has compiled that one).
        if _child is not None or N_THREADS < 2 or _in_cache(_shade_kernel()):
            return False
        _child = subprocess.Popen(
            [sys.executable, "-m", "renderer.warm"],
            cwd=_PACKAGE_ROOT,  # the child imports this very renderer package
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        _done.clear()
        atexit.register(_stop_child)
        return True


def _stop_child() -> None:
    # At exit: a child still compiling (the AOV kernel, say, which this process never
    # needed) is stopped rather than left running; it writes nothing half-done.
    child = _child
    if child is not None and child.poll() is None:
        child.kill()
        child.wait()


def wait(kernel: str = "aovs") -> None:
    """Block until a started child has compiled ``kernel`` ("shade", then "aovs").

    A no-op when no child was started or it has finished.
    """
    global _child
    if _child is None or kernel in _done:
        return
    with _lock:
        child = _child
        if child is None:
            return
        # The child prints each kernel's name once it is in the cache.
        while kernel not in _done:
            line = child.stdout.readline()
            if not line:
                break
            _done.add(line.decode().strip())
        if kernel in _done and len(_done) < len(_KERNELS):
            return
        try:
            _, err = child.communicate(timeout=CHILD_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            child.kill()
            _, err = child.communicate()
        if child.returncode != 0:
            tail = (err or b"").decode(errors="replace").strip().splitlines()[-1:]
            warnings.warn(
                "compiling the shading kernels in a second process failed "
                f"({tail[0] if tail else f'exit {child.returncode}'}); compiling here",
                RuntimeWarning,
                stacklevel=2,
            )
        _done.update(_KERNELS)
        _child = None


def wait_all() -> None:
    """Block until a started child has compiled every kernel it was given (no-op without one).

    :func:`warm_up` returns once the kernels a render needs first are ready; a
    benchmark calls this too, so that no compile runs beside its timings.
    """
    for kernel in _KERNELS:
        wait(kernel)


def warm_up() -> float:
    """Compile (or load from the cache) every kernel by rendering a tiny scene.

    On a cold cache the shading kernels compile in a second process meanwhile
    (:func:`start`). Returns the seconds it took.
    """
    from .progressive import render_progressive

    t0 = time.perf_counter()
    if start():
        # Kernels that run after shading compile here while the child compiles the
        # shading. On a warm cache they load when first used (tens of ms each).
        _warm_aa()
        _warm_crystal()
        _warm_toon()
    for _ in render_progressive(tiny_inputs(), 16, 16, 2):
        pass
    _warm_shadow_reuse()  # the tiny scene casts no shadows
    return time.perf_counter() - t0


def _warm_shadow_reuse() -> None:
    import numpy as np

    from .shadow_reuse import flat_visibility

    flat_visibility(np.zeros((1, 1, 1), np.float32), np.zeros(1, np.uint8))


def _warm_aa() -> None:
    # Every reconstruction filter's kernels, with and without jitter, on a blank 4×4.
    import numpy as np

    from .aa import Accumulator, sample_offsets

    color = np.zeros((4, 4, 3), np.float32)
    sid = np.full((4, 4), -1, np.int32)
    for kind in (C.FILTER_BOX, C.FILTER_TENT):  # the Gaussian shares the box's gather
        acc = Accumulator(4, 4, kind)
        acc.add(color, sid)
        acc.add(color, sid, sample_offsets(4, 4, 1))
        acc.resolve()


def _blank_pass():
    # A 1×1 all-background visibility buffer, no triangles, the tiny scene: kernels
    # called on it compile for the argument types of a real render and do nothing.
    from .clip import ScreenTriangles, empty_triangles
    from .raster import VisibilityBuffer

    vbuf = VisibilityBuffer(1, 1)
    vbuf.sid[:] = -1
    return vbuf, ScreenTriangles(*empty_triangles(0), 1, 1), tiny_inputs()


def _warm_crystal() -> None:
    import numpy as np

    from .crystal import composite

    vbuf, tris, inputs = _blank_pass()
    rgb = np.zeros((1, 1, 3), np.float32)
    composite(vbuf, tris, inputs, rgb.copy(), rgb)


def _warm_toon() -> None:
    import numpy as np

    from .shadow import shadow_maps
    from .toon import outline, stylize

    vbuf, tris, inputs = _blank_pass()
    rgb = np.zeros((1, 1, 3), np.float32)
    stylize(vbuf, tris, inputs, shadow_maps(inputs), rgb.copy(), rgb.copy(), rgb)
    inputs.toon_style[C.OUTLINE_ON] = 1.0
    outline(vbuf, inputs, rgb.copy(), rgb)


def _compile_shading() -> None:
    # The child: the shading kernels, one after the other, each announced when cached.
    import numpy as np

    from .shade import shade, surface_aovs

    vbuf, tris, inputs = _blank_pass()
    shade(vbuf, tris, inputs, np.empty((1, 1, 3), np.float32))
    print("shade", flush=True)
    surface_aovs(vbuf, tris, inputs)
    print("aovs", flush=True)


if __name__ == "__main__":
    if os.environ.get("CRYSTAL_STUDIO_WARM_CHILD_FAIL"):  # for the tests of the fallback
        sys.exit("failing as asked")
    _compile_shading()
