"""One home for the renderer's Numba set-up and tunables (the packed rows: renderer.layout).

Importing this module (every renderer module does, first) points Numba's cache
at a writable folder and selects a thread-safe threading layer *before* the
first parallel kernel compiles: the default ``workqueue`` layer aborts the
process when two threads call parallel kernels at once (the studio renders on
a worker thread while the CLI and tests may run several renders).
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path


def _default_cache_dir() -> str:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache")
    return os.path.join(base, "crystal-studio", "numba")


def _sources_stamp() -> str:
    """A digest of the renderer's sources.

    Numba's cache checks only the file that defines a kernel, not the helpers it
    inlines from other files; a cache folder per version of the sources keeps a
    kernel from outliving a change to them (after an upgrade, or while editing).
    """
    h = hashlib.sha1()
    for path in sorted(Path(__file__).parent.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def _cache_dir(base: str, stamp: str) -> str:
    # A child process inherits the stamped folder: do not stamp it twice.
    return base if os.path.basename(os.path.normpath(base)) == stamp else os.path.join(base, stamp)


# NUMBA_CACHE_DIR is read when numba is first imported; set it before that import.
_STAMP = _sources_stamp()
os.environ["NUMBA_CACHE_DIR"] = _cache_dir(
    os.path.abspath(os.environ.get("NUMBA_CACHE_DIR") or _default_cache_dir()), _STAMP
)
try:
    os.makedirs(os.environ["NUMBA_CACHE_DIR"], exist_ok=True)
except OSError:  # read-only home: fall back to a temp folder
    import tempfile

    os.environ["NUMBA_CACHE_DIR"] = os.path.join(
        tempfile.gettempdir(), "crystal-studio-numba", _STAMP
    )
    os.makedirs(os.environ["NUMBA_CACHE_DIR"], exist_ok=True)

#: Cache folders of other source versions unused for this long are removed.
CACHE_KEEP_DAYS = 30


def prune_cache(folder: str, keep_days: float = CACHE_KEEP_DAYS) -> list[str]:
    """Mark ``folder`` (this version's cache) as used; remove stale sibling versions.

    A version folder counts as used when its mtime is recent (each start touches
    its own), so caches of other installed versions in use survive. Returns the
    removed folders.
    """
    import shutil
    import time

    removed = []
    try:
        os.utime(folder)
        parent = os.path.dirname(os.path.normpath(folder))
        cutoff = time.time() - keep_days * 86400.0
        for entry in os.scandir(parent):
            name = entry.name
            stale = len(name) == 12 and all(c in "0123456789abcdef" for c in name)
            if stale and entry.path != os.path.normpath(folder) and entry.is_dir():
                if entry.stat().st_mtime < cutoff:
                    shutil.rmtree(entry.path, ignore_errors=True)
                    removed.append(entry.path)
    except OSError:  # a read-only or vanished cache: nothing to tidy
        pass
    return removed


prune_cache(os.environ["NUMBA_CACHE_DIR"])

# Threading layer: "threadsafe" = omp or tbb, never workqueue (it aborts on concurrent
# calls); omp ships with gcc's libgomp. Set through the environment, which Numba reads at
# import and again before each compile, so importing this module does not import Numba.
os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", "omp tbb workqueue")
if os.environ.get("NUMBA_THREADING_LAYER", "default") == "default":
    os.environ["NUMBA_THREADING_LAYER"] = "threadsafe"
if "numba" in sys.modules:  # numba was imported before us: its config is already read
    _numba_config = sys.modules["numba"].config
    _numba_config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
    _numba_config.THREADING_LAYER_PRIORITY = os.environ["NUMBA_THREADING_LAYER_PRIORITY"].split()
    _numba_config.THREADING_LAYER = os.environ["NUMBA_THREADING_LAYER"]

# Diagnostics: every compile of this process recorded for bench/bench_cold.py.
if os.environ.get("CRYSTAL_STUDIO_COMPILE_LOG"):
    from . import compile_log

    compile_log.install(os.environ["CRYSTAL_STUDIO_COMPILE_LOG"])

#: Options every kernel is compiled with.
JIT = dict(nogil=True, cache=True, error_model="numpy")
#: Shading kernels may reorder float maths (not nan/inf semantics): same binary, same bits.
FAST = dict(JIT, fastmath={"nsz", "arcp", "contract", "afn", "reassoc"})
#: Per-pixel kernels allocate nothing, so they run without Numba's runtime (``_nrt``):
#: with it, every call of a helper that takes arrays costs atomic reference-count
#: updates on counters both threads share — measured at about 40% of the shading pass.
KERNEL = dict(JIT, _nrt=False)
FAST_KERNEL = dict(FAST, _nrt=False)
#: Helpers the kernels call per sample: functions of their own, compiled once per
#: signature and linked in (LLVM inlines the small ones), without the runtime either.
#: Inlining them into every caller at the Numba IR level instead made the kernels
#: huge: minutes and GiBs to compile (see bench/bench_cold.py).
HELPER = KERNEL
FAST_HELPER = FAST_KERNEL
INLINE = dict(JIT, inline="always")

# ---------------------------------------------------------------- raster
#: Tile edge in pixels for binning and parallel rasterization.
TILE = 32
#: Sub-pixel precision: vertex and sample positions snap to 1/SUBPIXEL of a pixel,
#: so edge functions are exact integers in float64 and the fill rule is exact.
SUBPIXEL = 256.0
#: Guard band in pixels: geometry beyond it is clipped in homogeneous space, which
#: keeps snapped coordinates small enough for exact edge arithmetic.
GUARD_BAND_PX = 8192.0

# ---------------------------------------------------------------- shading
#: Specular terms (n·h)^s below this are skipped: 1e-4 linear is a third of an 8-bit sRGB step.
SPEC_CUTOFF = 1e-4
#: How far (in image heights) the refraction look shifts the background at refraction = 1.
REFRACTION_SHIFT = 0.15

# ---------------------------------------------------------------- progressive
#: Preview pass resolution divisor.
PREVIEW_SCALE = 4
#: Target duration of one AA wave (seconds).
WAVE_SECONDS = 0.1

# ---------------------------------------------------------------- AA filters
FILTER_BOX = 0
FILTER_TENT = 1
FILTER_GAUSSIAN = 2
FILTERS = {"box": FILTER_BOX, "tent": FILTER_TENT, "gaussian": FILTER_GAUSSIAN}
#: Gaussian reconstruction: standard deviation and support radius in pixels.
GAUSSIAN_SIGMA = 0.5
GAUSSIAN_RADIUS = 1.5
