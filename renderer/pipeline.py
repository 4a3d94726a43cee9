"""The render pipeline, in one place.

Once per render (:func:`prepare`): the bundles every kernel takes, the shadow maps,
the specular cut-offs and which texture footprints materials share. Once per
resolution (:class:`Pass`): clipping, projection and binning. Then per sample
(:meth:`Pass.sample`), one sample per pixel through the stages

    rasterize → noise → shade → stylize → composite → outline → accumulate

of which a scene runs only those it uses (noise materials; toon or X-Toon; crystals;
outlines; more than one sample); the progressive scheduler (:mod:`renderer.progressive`)
decides how many samples a wave takes. Each stage is a kernel of its own that reads
what the stages before it left in the G-buffer (:class:`renderer.bundles.GBuffer`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import buffers
from . import config as C
from . import layout as L
from .aa import NO_JITTER, sample_offsets
from .bundles import (
    NO_ALBEDO,
    NO_ALPHA,
    NO_NOISE,
    NO_SURFACE,
    GBuffer,
    Geometry,
    Look,
    Materials,
    Samples,
    View,
)
from .clip import ScreenTriangles, empty_triangles, setup_triangles
from .crystal import composite, uses_crystal
from .inputs import RenderInputs, Textures
from .procedural import noise_samples, uses_noise
from .raster import Bins, VisibilityBuffer, bin_triangles, rasterize
from .shade import shade, surface_aovs
from .shadow import ShadowMaps, shadow_maps, uses_shadows
from .shadow_reuse import SampleShadows
from .texture import same_footprint
from .toon import outline, stylize, uses_outline, uses_toon
from .warm import ensure


def _spec_cutoffs(materials: np.ndarray, column: int) -> np.ndarray:
    # n·h below c gives (n·h)^s < SPEC_CUTOFF: c = SPEC_CUTOFF^(1/s).
    shin = np.maximum(materials[:, column].astype(np.float64), 1e-6)
    return np.ascontiguousarray(C.SPEC_CUTOFF ** (1.0 / shin), dtype=np.float32)


@dataclass(frozen=True)
class Prepared:
    """A render's bundles and the stages it runs (see :func:`prepare`)."""

    inputs: RenderInputs
    geometry: Geometry
    textures: Textures
    materials: Materials
    shadows: ShadowMaps
    look: Look
    view: View
    noise: bool  # some material uses noise
    toon: bool  # toon or X-Toon
    crystal: bool  # some material is a crystal
    outline: bool  # toon outlines


def prepare(inputs: RenderInputs, cancel=None) -> Prepared:
    """Everything a render computes once: bundles, shadow maps and derived material values.

    A set ``cancel`` flag stops the shadow-map build (the maps are then incomplete and
    the render must stop).
    """
    m, tex = inputs.materials, inputs.textures
    if uses_shadows(inputs):
        ensure("shadows")
    return Prepared(
        inputs=inputs,
        geometry=Geometry(inputs.positions, inputs.normals, inputs.uvs, inputs.tangents,
                          inputs.triangles, inputs.tri_material, inputs.object_xf,
                          inputs.material_object),
        textures=tex,
        materials=Materials(
            m, inputs.slots, inputs.noise,
            _spec_cutoffs(m, L.MAT_SHININESS), _spec_cutoffs(m, L.MAT_SPARKLE_SHARPNESS),
            same_footprint(inputs.slots, tex.meta, L.SLOT_DIFFUSE, L.SLOT_SPECULAR),
            same_footprint(inputs.slots, tex.meta, L.SLOT_DIFFUSE, L.SLOT_NORMAL),
        ),  # fmt: skip
        shadows=shadow_maps(inputs, cancel),  # camera-independent: every pass shares them
        look=Look(inputs.flags, inputs.background, inputs.environment, inputs.toon_style),
        view=view_of(inputs.camera),
        noise=uses_noise(inputs),
        toon=uses_toon(inputs),
        crystal=uses_crystal(inputs),
        outline=uses_outline(inputs),
    )


def view_of(camera) -> View:
    """The :class:`renderer.bundles.View` of a camera, from its view matrix: the rows are
    the image's right and up directions and the backward axis (float32)."""
    v = camera.view()
    f32 = np.float32
    return View(np.asarray(camera.position, f32), (-v[2, :3]).astype(f32), v[0, :3].astype(f32),
                v[1, :3].astype(f32), bool(camera.orthographic))


class Pass:
    """One resolution of a render: its screen triangles, bins and buffers.

    Parameters
    ----------
    prep : Prepared
    width, height : int
        This pass's image size.
    clip, depth : numpy.ndarray
        Clip-space vertices and their eye depths (:func:`renderer.vertex.to_clip`).
    scale : (float, float)
        This pass's pixel in full-resolution pixels (a preview pass's is > 1).
    full_size : (int, int)
        The full-resolution (width, height) the background is laid out in.
    """

    def __init__(self, prep: Prepared, width: int, height: int, clip, depth, scale=(1.0, 1.0),
                 full_size=None):
        cam = prep.inputs.camera
        cull = bool(prep.look.flags[L.FLAG_CULL_BACK])
        self.tris = setup_triangles(
            clip, depth, prep.geometry.triangles, width, height, cam.near, cam.far, cull
        )
        self.bins = bin_triangles(self.tris)
        self.vbuf = VisibilityBuffer(height, width)
        self.color = buffers.empty((height, width, 3), np.float32)
        self.prep = prep
        self.width, self.height = width, height
        self.scale = (float(scale[0]), float(scale[1]))
        fw, fh = full_size if full_size is not None else (width, height)
        self.full_size = (float(fw), float(fh))

    @classmethod
    def empty(cls, prep: Prepared) -> Pass:
        """A 1×1 pass with no triangles, its one sample on background: stages called on
        it compile for a real render's argument types and do next to nothing (warm-ups;
        no clipping or binning runs)."""
        p = cls.__new__(cls)
        p.prep, p.width, p.height = prep, 1, 1
        p.scale = p.full_size = (1.0, 1.0)
        p.tris = ScreenTriangles(*empty_triangles(0), 1, 1)
        p.bins = Bins(np.zeros(2, np.int64), np.zeros(0, np.int32), 1, 1)
        p.vbuf = VisibilityBuffer(1, 1)
        p.vbuf.sid[:] = -1
        p.color = np.zeros((1, 1, 3), np.float32)
        return p

    def samples(self, jitter=None) -> Samples:
        """The :class:`renderer.bundles.Samples` of this pass's visibility buffer."""
        v, t = self.vbuf, self.tris
        return Samples(v.sid, v.l1, v.l2, v.depth, t.tri, t.bary,
                       NO_JITTER if jitter is None else jitter, jitter is not None,
                       *self.scale, *self.full_size)  # fmt: skip

    def gbuffer(self, alpha=None) -> GBuffer:
        """Buffers for the stages this render runs (1-pixel dummies for the others)."""
        p, shape = self.prep, (self.height, self.width)
        surf = p.crystal or p.toon
        return GBuffer(
            buffers.empty(shape + (L.SURF_STRIDE,), np.float32) if surf else NO_SURFACE,
            buffers.empty(shape + (3,), np.float32) if p.toon else NO_ALBEDO,
            NO_NOISE, NO_ALPHA if alpha is None else alpha, alpha is not None,
        )  # fmt: skip

    def sample(self, s: int, seed: int, flag, alpha=None, sample_shadows=None, acc=None):
        """Sample ``s`` of every pixel through the pipeline into ``self.color``.

        ``alpha`` (float32 H×W) receives the coverage; ``sample_shadows`` records the
        shadow lookups or reuses them (:mod:`renderer.shadow_reuse`); ``acc`` (a
        :class:`renderer.aa.Accumulator`) adds the sample to its sums. Returns the
        samples' offsets (None at pixel centres).
        """
        # ensure(): on a cold cache a stage's kernels may be compiling in a second
        # process (renderer.warm); this one then waits and loads them from the cache.
        prep, out = self.prep, self.color
        jitter = sample_offsets(self.width, self.height, s, seed)
        rasterize(self.tris, self.bins, self.vbuf, prep.inputs.camera.far, jitter, flag)
        smp = self.samples(jitter)
        gbuf = self.gbuffer(alpha)
        if prep.noise:
            ensure("noise")
            gbuf = gbuf._replace(noise=noise_samples(smp, prep, flag))
        ensure("shade")
        shade(smp, prep, gbuf, out, sample_shadows or SampleShadows(), flag)
        if prep.toon and not flag[0]:
            ensure("toon")
            stylize(smp, prep, gbuf, out, flag)
        if prep.crystal and not flag[0]:
            ensure("crystal")
            composite(smp, prep, gbuf, out, flag)
        if prep.outline and not flag[0]:
            outline(smp, prep, gbuf, out, flag)
        if acc is not None and not flag[0]:
            acc.add(out, self.vbuf.sid, jitter, flag)
        return jitter


def aovs_of(smp: Samples, prep: Prepared) -> dict:
    """The surface AOVs (normal, object id, shadow) of a pass's samples at pixel centres."""
    noise = noise_samples(smp, prep, np.zeros(1, np.uint8))
    ensure("aovs")
    return surface_aovs(smp, prep, noise)
