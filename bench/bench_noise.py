"""Perlin noise figures (issue 7 goals on 2 cores: a 1024² tileable bake at 6 octaves ≤ 1 s,
then cached; solid noise of 4 octaves per pixel over an 800×800 frame ≤ 20 ms).

Prints, warm (kernels compiled or loaded by a first call):

- the 1024² 6-octave bake: our Numba ``pnoise2`` (equal to the package), the ``noise``
  package's own ``pnoise2`` in a Python loop (timed on a slice, scaled up: the peer), and
  a cached bake read back from the disk cache and from memory;
- 4-octave solid noise at 800×800 = 640 000 points: value only (``pnoise3``) and with
  its analytic gradient (what a bump needs);
- the noise-material pass of ``marble-teapot`` at 800×600 (all its samples, 6 octaves of
  turbulence with gradient), beside the whole frame's shading pass.

Asserts nothing. Run: ``python bench/bench_noise.py [--repeat 5]``
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np
from _common import best_of


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (best is shown)")
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="bench-noise-")
    os.environ["CRYSTAL_STUDIO_TEXTURE_CACHE"] = tmp

    import noise

    from crystal_studio.textures import NoiseTexture, bake_noise_texture, fbm3, pnoise3
    from crystal_studio.textures import noise as T
    from renderer.threads import N_THREADS

    print(f"threads: {N_THREADS}")
    p = NoiseTexture(frequency=8, octaves=6, resolution=1024)
    T._bake(NoiseTexture(resolution=16))  # compile / load the kernel
    t_bake, _ = best_of(lambda: T._bake(p), args.repeat)
    rows = 32
    t0 = time.perf_counter()
    for r in range(rows):
        y = r / 1024 * 8
        for c in range(1024):
            noise.pnoise2(c / 1024 * 8, y, octaves=6, repeatx=8, repeaty=8)
    t_pkg = (time.perf_counter() - t0) * 1024 / rows
    print(f"bake 1024² 6 octaves, Numba pnoise2:        {t_bake * 1e3:8.1f} ms   goal ≤ 1000 ms")
    print(f"  peer: noise.pnoise2 loop (scaled from {rows} rows): {t_pkg * 1e3:8.1f} ms   "
          f"ratio {t_pkg / t_bake:.1f}×")

    def cold_memory():
        T._cache.clear()

    T._cache.clear()
    bake_noise_texture(p)  # writes the disk cache
    t_disk, _ = best_of(lambda: bake_noise_texture(p), args.repeat, before=cold_memory)
    t_mem, _ = best_of(lambda: bake_noise_texture(p), args.repeat)
    print(f"  cached: from disk {t_disk * 1e3:.1f} ms, from memory {t_mem * 1e6:.1f} µs")

    rng = np.random.default_rng(0)
    x, y, z = (rng.uniform(-8, 8, (800, 800)).astype(np.float32) for _ in range(3))
    pnoise3(x[:2, :2], y[:2, :2], z[:2, :2], octaves=4)
    fbm3(x[:2, :2], y[:2, :2], z[:2, :2], octaves=4, gradient=True)
    t_v, _ = best_of(lambda: pnoise3(x, y, z, octaves=4), args.repeat)
    t_g, _ = best_of(lambda: fbm3(x, y, z, octaves=4, gradient=True), args.repeat)
    print(f"solid noise 4 octaves, 800×800 points:      {t_v * 1e3:8.1f} ms   goal ≤ 20 ms")
    print(f"  with its analytic gradient:               {t_g * 1e3:8.1f} ms")

    import crystal_studio as cs
    from crystal_studio.compile import compile_scene
    from renderer.frame import cancel_flag
    from renderer.pipeline import Pass, prepare
    from renderer.procedural import noise_samples
    from renderer.raster import rasterize
    from renderer.shade import shade
    from renderer.shadow_reuse import SampleShadows
    from renderer.vertex import to_clip

    inputs = compile_scene(cs.load_scene("marble-teapot"))
    w, h = 800, 600
    cam = inputs.camera
    clip, depth = to_clip(inputs.positions, cam.view(), cam.projection(w / h))
    prep = prepare(inputs)
    p = Pass(prep, w, h, clip, depth)
    flag = cancel_flag(None)
    rasterize(p.tris, p.bins, p.vbuf, cam.far, None, flag)
    smp = p.samples()
    noise_samples(smp, prep, flag)
    t_pass, _ = best_of(lambda: noise_samples(smp, prep, flag), args.repeat)
    out = np.empty((h, w, 3), np.float32)

    def shading():
        gbuf = p.gbuffer()._replace(noise=noise_samples(smp, prep, flag))
        shade(smp, prep, gbuf, out, SampleShadows(), flag)

    shading()
    t_shade, _ = best_of(shading, args.repeat)
    vbuf = p.vbuf
    covered = int((vbuf.sid >= 0).sum())
    print(f"marble-teapot {w}×{h}: noise pass {t_pass * 1e3:.1f} ms over {covered} samples "
          f"({t_pass / max(covered, 1) * 1e9:.0f} ns each); whole shading pass with it "
          f"{t_shade * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
