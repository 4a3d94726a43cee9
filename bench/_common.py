"""Helpers shared by the benchmark scripts."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAD_DIR = ROOT.parent / "shared" / "assets" / "african_head"


def best_of(fn, repeat: int, before=None) -> tuple[float, object]:
    """The best of ``repeat`` timings of ``fn()`` (seconds) and its last result.

    ``before()``, when given, runs untimed before each call (e.g. to empty a cache).
    """
    best, out = float("inf"), None
    for _ in range(repeat):
        if before is not None:
            before()
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def warm_all() -> None:
    """Compile (or load) every kernel and wait for the second process's compiles too.

    ``renderer.warm_up`` returns once the kernels a first render needs are ready (the
    studio wants that); a benchmark must not time anything beside a compile.
    """
    import renderer

    renderer.warm_up()
    renderer.warm.wait_all()


def vtk_light_and_camera(pl, scene) -> None:
    """Give a pyvista plotter the scene's first light (directional) and its camera."""
    import numpy as np
    import pyvista as pv

    light = pv.Light(light_type="scene light")
    light.positional = False
    light.position = tuple(-np.asarray(scene.lights[0].direction, float))
    light.focal_point = (0, 0, 0)
    pl.add_light(light)
    c = scene.camera
    pl.camera.position, pl.camera.focal_point, pl.camera.up = c.position, c.target, c.up
    pl.camera.view_angle = c.fov_y_deg
    pl.camera.clipping_range = (c.near, c.far)


def start_xvfb(screen: str = "1920x1080x24") -> tuple[subprocess.Popen, str]:
    """A private Xvfb and its display name (``:N``); kill the process when done."""
    # -displayfd: the server picks a free display number and writes it to the pipe.
    r, w = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", screen],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as f:
        return xvfb, ":" + f.readline().strip()
