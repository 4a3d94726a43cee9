"""One home for the renderer's Numba set-up, flags and tunables.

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
#: Small helpers called per sample: inlined into the kernel at the Numba IR level
#: (a call with array arguments costs reference-count updates per sample).
INLINE = dict(JIT, inline="always")
#: Shading kernels may reorder float maths (not nan/inf semantics): same binary, same bits.
FAST = dict(JIT, fastmath={"nsz", "arcp", "contract", "afn", "reassoc"})
#: Per-pixel kernels allocate nothing, so they run without Numba's runtime (``_nrt``):
#: with it, every call of an inlined helper that takes arrays costs atomic reference-count
#: updates on counters both threads share — measured at about 40% of the shading pass.
KERNEL = dict(JIT, _nrt=False)
FAST_KERNEL = dict(FAST, _nrt=False)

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

# ---------------------------------------------------------------- progressive
#: Preview pass resolution divisor.
PREVIEW_SCALE = 4
#: Target duration of one AA wave (seconds).
WAVE_SECONDS = 0.1

# ---------------------------------------------------------------- flags (int32 array)
FLAG_TEXTURE = 0
FLAG_SPECULAR_MAP = 1
FLAG_NORMAL_MAP = 2
FLAG_SHADOWS = 3
FLAG_CULL_BACK = 4
FLAG_CRYSTAL = 5
FLAG_SOLID_FACETS = 6
FLAG_NOISE = 7
N_FLAGS = 8

# ---------------------------------------------------------------- materials (float32 rows)
MAT_BASE_R, MAT_BASE_G, MAT_BASE_B = 0, 1, 2
MAT_AMBIENT = 3
MAT_DIFFUSE = 4
MAT_SPECULAR = 5
MAT_SHININESS = 6
MAT_NORMAL_STRENGTH = 7
MAT_NORMAL_GREEN = 8  # +1 OpenGL, -1 DirectX
MAT_TANGENT_MODE = 9  # where the normal map's frame comes from:
TANGENT_VERTEX = 0  # the per-vertex tangents (seed, mikktspace or from the file)
TANGENT_FRAGMENT = 1  # per pixel, from the triangle's position and UV deltas
# Crystal shading (renderer.crystal): on/off, Fresnel F0, reflection, glint intensity and
# exponent, tint, transparency, refraction offset.
MAT_CRYSTAL = 10
MAT_F0 = 11
MAT_REFLECT = 12
MAT_SPARKLE = 13
MAT_SPARKLE_EXP = 14
MAT_TINT_R, MAT_TINT_G, MAT_TINT_B = 15, 16, 17
MAT_TRANSPARENCY = 18
MAT_REFRACTION = 19
# Solid facets (renderer.facets): on/off, 1 / cell size, tan(tilt), seed, bevel, darkening.
MAT_FACETS = 20
MAT_INV_CELL = 21
MAT_TAN_TILT = 22
MAT_FACET_SEED = 23
MAT_BEVEL = 24
MAT_EDGE_DARK = 25
# Noise materials (renderer.procedural): 1 = the object's row of RenderInputs.noise is used.
MAT_NOISE = 26
MAT_STRIDE = 32

# ---------------------------------------------------------------- noise materials (float32 rows)
# RenderInputs.noise, one row per material: [kind, space, scale, octaves, persistence,
# lacunarity, base, colour A (3), colour B (3), colour C (3), frequency, warp, sharpness,
# colour amount, specular variation, bump strength, -, -, world → pattern map (12)].
NOISE_KIND = 0
NOISE_NONE = 0
NOISE_MARBLE = 1
NOISE_WOOD = 2
NOISE_GRASS = 3
NOISE_GRANITE = 4
NOISE_KINDS = {"none": NOISE_NONE, "marble": NOISE_MARBLE, "wood": NOISE_WOOD,
               "grass": NOISE_GRASS, "granite": NOISE_GRANITE}
NOISE_SPACE = 1
SPACE_OBJECT = 0
SPACE_UV = 1
NOISE_SCALE = 2
NOISE_OCTAVES = 3
NOISE_PERSISTENCE = 4
NOISE_LACUNARITY = 5
NOISE_BASE = 6
NOISE_COLOR_A = 7  # 7 … 9
NOISE_COLOR_B = 10  # 10 … 12
NOISE_COLOR_C = 13  # 13 … 15
NOISE_FREQUENCY = 16
NOISE_WARP = 17
NOISE_SHARPNESS = 18
NOISE_COLOR_AMOUNT = 19
NOISE_SPEC_VAR = 20
NOISE_BUMP = 21
# World → pattern affine map of object space (rows of [M | m], 12 numbers): the object's
# world → object map, then the pattern's rotation, offset and scale.
NOISE_XF = 24  # 24 … 35
NOISE_STRIDE = 36
# The per-sample buffer the noise pass writes: albedo (3), specular factor, ∇h (3, world).
NOISE_SAMPLE = 8

# Texture slots of a material: each row is [tex_index, a, b, c, d, e, f, wrap] where the
# UV transform is (u', v') = (a u + b v + c, d u + e v + f).
SLOT_DIFFUSE = 0
SLOT_SPECULAR = 1
SLOT_NORMAL = 2
N_SLOTS = 3
SLOT_STRIDE = 8
WRAP_REPEAT = 0
WRAP_CLAMP = 1
# Texture storage kinds (Textures.meta[:, 4]).
TEX_F32 = 0
TEX_U8 = 1

# ---------------------------------------------------------------- lights (float32 rows)
LIGHT_AMBIENT = 0
LIGHT_DIRECTIONAL = 1
LIGHT_POINT = 2
# [kind, r, g, b, x, y, z, falloff, shadows, map, -, -]: rgb = colour * intensity; xyz =
# direction the light travels (directional, unit) or position (point); falloff 1 =
# inverse square; shadows 1 = casts shadows; map = its shadow map's index (-1 = none,
# filled in per render by renderer.shadow).
LIGHT_STRIDE = 12
LIGHT_SHADOWS = 8
LIGHT_MAP = 9

# ---------------------------------------------------------------- shadow maps
# Settings row (RenderInputs.shadow_settings): [resolution, pcf, bias, slope bias,
# normal offset, Poisson radius]; biases and offsets in texels of the map.
SHADOW_SETTINGS = 6
PCF_OFF = 0
PCF_3X3 = 1
PCF_5X5 = 2
PCF_POISSON = 3
PCF_KINDS = {"off": PCF_OFF, "3x3": PCF_3X3, "5x5": PCF_5X5, "poisson": PCF_POISSON}
# Per-map row: [0:16] light clip matrix M = P V (row-major), [16:20] the depth row
# (eye depth along the light = -V[2]·[p, 1]), [20] size S, [21] pcf, [22] texel size
# (world; for a cube face the texel size per unit of eye depth), [23] bias, [24] slope
# bias, [25] normal offset, [26] Poisson radius, [27] 1 = a point light's cube face
# (perspective; its six faces are consecutive maps, +X -X +Y -Y +Z -Z), [28:31] the
# point light's position.
SHADOW_ROW = 32
SHADOW_CUBE = 27

# ---------------------------------------------------------------- background (float32 row)
BG_COLOR = 0
BG_GRADIENT = 1
BG_IMAGE = 2
FIT_STRETCH = 0
FIT_FIT = 1
FIT_FILL = 2
FIT_TILE = 3
# [mode, r, g, b, top r, g, b, bottom r, g, b, tex_index, fit]
BG_STRIDE = 12

# ---------------------------------------------------------------- environment (float32 row)
# [tex_index (-1 = none), intensity, cos θ, sin θ] with θ the turn about +Y.
ENV_STRIDE = 4
#: How far (in image heights) the refraction look shifts the background at refraction = 1.
REFRACTION_SHIFT = 0.15

# ---------------------------------------------------------------- toon (float32 row)
# RenderInputs.toon_style: mode; toon bands, thresholds (up to 7), tones (up to 8) and
# the specular band; X-Toon texture, detail kind and its parameters; outlines.
TOON_MODE = 0
TOON_MODE_OFF = 0
TOON_MODE_TOON = 1
TOON_MODE_XTOON = 2
TOON_BANDS = 1
TOON_THRESHOLDS = 2  # 2 … 8
TOON_TONES = 9  # 9 … 16
TOON_MAX_BANDS = 8
TOON_SPEC = 17
TOON_SPEC_THRESHOLD = 18
TOON_SPEC_TONE = 19
XTOON_TEXTURE = 20
XTOON_DETAIL = 21
XTOON_ZMIN = 22
XTOON_LOG_R = 23  # log r of the depth detail
XTOON_ORIENT_R = 24
XTOON_HIGHLIGHT_S = 25
XTOON_DEPTH = 0
XTOON_ORIENTATION = 1
XTOON_HIGHLIGHT = 2
XTOON_DETAILS = {"depth": XTOON_DEPTH, "orientation": XTOON_ORIENTATION,
                 "highlight": XTOON_HIGHLIGHT}
OUTLINE_ON = 26
OUTLINE_WIDTH = 27  # pixels at full resolution
OUTLINE_DEPTH = 28  # relative depth jump
OUTLINE_ANGLE = 29  # degrees between normals
OUTLINE_COLOR = 30  # 30 … 32
TOON_STRIDE = 34

# ---------------------------------------------------------------- AA filters
FILTER_BOX = 0
FILTER_TENT = 1
FILTER_GAUSSIAN = 2
FILTERS = {"box": FILTER_BOX, "tent": FILTER_TENT, "gaussian": FILTER_GAUSSIAN}
#: Gaussian reconstruction: standard deviation and support radius in pixels.
GAUSSIAN_SIGMA = 0.5
GAUSSIAN_RADIUS = 1.5
