"""Progressive rendering: a generator of Frames, coarse to fine.

1. ``preview``: one sample per pixel at 1/PREVIEW_SCALE resolution, upsampled.
2. ``full``: one sample at every pixel centre; the AOVs come from this pass.
3. ``aa``: jittered samples 1 … N-1 in waves of about WAVE_SECONDS each; they take the
   full pass's shadow visibility where it is flat around the pixel (``shadow_reuse``).

A cancel token is checked between samples and polled inside the kernels;
a cancelled render stops without yielding more frames.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np

from . import buffers
from . import config as C
from .aa import Accumulator, upsample_nearest
from .frame import AOVs, CancelToken, Frame
from .inputs import RenderInputs
from .pipeline import Pass, aovs_of, prepare
from .raster import VisibilityBuffer
from .shadow_reuse import SampleShadows
from .vertex import to_clip
from .warm import ensure


def _check(inputs, width, height, samples, wave_seconds):
    if not isinstance(inputs, RenderInputs):
        raise TypeError(f"expected RenderInputs, got {type(inputs).__name__}")
    if int(width) < 1 or int(height) < 1:
        raise ValueError(f"image size must be at least 1×1, got {width}×{height}")
    if int(samples) < 1:
        raise ValueError(f"samples must be ≥ 1, got {samples}")
    if not wave_seconds >= 0.0:  # also rejects NaN
        raise ValueError(f"wave_seconds must be ≥ 0, got {wave_seconds}")


def render_progressive(
    inputs: RenderInputs,
    width: int,
    height: int,
    samples: int = 1,
    *,
    cancel: CancelToken | None = None,
    preview: bool = True,
    wave_seconds: float = C.WAVE_SECONDS,
    shadow_reuse: bool = True,
) -> Iterator[Frame]:
    """Render ``inputs`` progressively, yielding :class:`Frame` objects.

    Parameters
    ----------
    inputs : RenderInputs
    width, height : int
        Image size in pixels.
    samples : int
        Samples per pixel of the final image (1 = no anti-aliasing).
    cancel : CancelToken, optional
        Stops the render early; no frame follows a cancel.
    preview : bool
        Yield the coarse preview first.
    wave_seconds : float
        Target duration of one anti-aliasing wave.
    shadow_reuse : bool
        AA samples take the pixel-centre pass's shadow visibility where it is flat
        around them (:mod:`renderer.shadow_reuse`); False looks every sample up.

    Yields
    ------
    Frame
        The last one has ``final=True`` (unless cancelled).
    """
    _check(inputs, width, height, samples, wave_seconds)
    width, height, samples = int(width), int(height), int(samples)
    token = cancel if cancel is not None else CancelToken()
    flag = token.flag
    seed = int(inputs.seed)
    # Clip coordinates depend on the aspect only, so the preview shares them.
    cam = inputs.camera
    ensure("frame")  # on a cold cache maybe compiling in a second process (renderer.warm)
    clip, depth = to_clip(inputs.positions, cam.view(), cam.projection(width / height))
    prep = prepare(inputs, flag)  # bundles and shadow maps: every pass shares them
    if token.cancelled:
        return

    if preview and width >= 2 * C.PREVIEW_SCALE and height >= 2 * C.PREVIEW_SCALE:
        t0 = time.perf_counter()
        pw, ph = width // C.PREVIEW_SCALE, height // C.PREVIEW_SCALE
        pp = Pass(prep, pw, ph, clip, depth, scale=(width / pw, height / ph),
                  full_size=(width, height))
        small_alpha = buffers.empty((ph, pw), np.float32)
        pp.sample(0, seed, flag, alpha=small_alpha)
        if token.cancelled:
            return
        rgb = upsample_nearest(pp.color, height, width)
        alpha = upsample_nearest(small_alpha, height, width)
        yield Frame(rgb, alpha, {}, "preview", 0, samples, (time.perf_counter() - t0) * 1e3)

    t0 = time.perf_counter()
    p = Pass(prep, width, height, clip, depth)
    centre_alpha = buffers.empty((height, width), np.float32)
    # The centre pass's shadow lookups, for the AA samples to reuse where flat.
    recorder = (
        SampleShadows.record(prep.shadows.lights, height, width)
        if samples > 1 and shadow_reuse
        else SampleShadows()
    )
    acc = Accumulator(height, width, int(inputs.aa_filter)) if samples > 1 else None
    p.sample(0, seed, flag, alpha=centre_alpha, sample_shadows=recorder, acc=acc)
    if token.cancelled:
        return
    # Depth at pixel centres (inf where nothing was hit) now; the rest when first read.
    centre = p.samples()
    aovs = AOVs(centre.depth, lambda: aovs_of(centre, prep))
    if acc is None:  # no reconstruction filter: the image is the centre sample
        rgb, alpha = p.color, centre_alpha
    else:
        rgb, alpha = acc.resolve()
        reuse = recorder.for_samples(p.vbuf.sid, flag)
        p.vbuf = VisibilityBuffer(height, width)  # the first one now belongs to the AOVs
        p.color = buffers.empty(p.color.shape, np.float32)
    t_first = time.perf_counter() - t0
    yield Frame(rgb, alpha, aovs, "full", 1, samples, t_first * 1e3, final=samples == 1)

    s = 1
    per_sample = max(t_first, 1e-4)
    while s < samples:
        t0 = time.perf_counter()
        n = (
            samples - s
            if wave_seconds / per_sample >= samples
            else max(1, int(wave_seconds / per_sample))
        )
        n = min(n, samples - s)
        for _ in range(n):
            if token.cancelled:
                return
            p.sample(s, seed, flag, sample_shadows=reuse, acc=acc)
            s += 1
        if token.cancelled:
            return
        dt = time.perf_counter() - t0
        per_sample = max(dt / n, 1e-4)
        rgb, alpha = acc.resolve()
        yield Frame(rgb, alpha, aovs, "aa", s, samples, dt * 1e3, final=s == samples)


def render(
    inputs: RenderInputs,
    width: int,
    height: int,
    samples: int = 1,
    *,
    cancel: CancelToken | None = None,
) -> Frame | None:
    """Render to completion and return the final :class:`Frame` (None if cancelled)."""
    last = None
    for frame in render_progressive(
        inputs, width, height, samples, cancel=cancel, preview=False, wave_seconds=float("inf")
    ):
        last = frame
    return last if last is not None and last.final else None
