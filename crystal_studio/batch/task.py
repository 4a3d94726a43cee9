"""What a worker runs for one frame: load the scene from its JSON, render, write the PNG.

Plain functions of plain data: the same code renders a frame on a Dask worker and in
a sequential loop. Nothing here imports Dask at module level.
"""

from __future__ import annotations

import hashlib
import io
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path

from PIL import Image

from renderer.color import to_srgb8

from ..api import render
from ..images import save_image
from .plan import FrameJob, frame_scene

__all__ = ["FrameResult", "encode_png", "render_frame"]


@dataclass(frozen=True)
class FrameResult:
    """What came back from one frame."""

    index: int
    name: str
    seconds: float  #: load + render + write, on the worker
    worker: str  #: host:pid that rendered it
    digest: str  #: SHA-1 of the float32 linear RGB, for bit-for-bit comparisons
    png: bytes | None = None  #: the encoded frame, when the client writes it


def encode_png(rgb) -> bytes:
    """The PNG bytes :func:`crystal_studio.images.save_image` would write for ``rgb``."""
    buf = io.BytesIO()
    Image.fromarray(to_srgb8(rgb), "RGB").save(buf, format="PNG")
    return buf.getvalue()


def render_frame(job: FrameJob, outdir: str | os.PathLike | None) -> FrameResult:
    """Render one frame and write ``outdir/job.name`` atomically.

    With ``outdir=None`` nothing is written and the PNG bytes are returned instead
    (for workers that do not share the client's file system).

    Raises
    ------
    CrystalStudioError
        Whatever loading the scene, compiling or writing raised.
    """
    t0 = time.perf_counter()
    scene = frame_scene(job)
    frame = render(scene, job.width, job.height, job.samples)
    digest = hashlib.sha1(frame.rgb.tobytes()).hexdigest()
    png = None
    if outdir is None:
        png = encode_png(frame.rgb)
    else:
        save_image(Path(outdir) / job.name, frame.rgb)
    return FrameResult(
        index=job.index,
        name=job.name,
        seconds=time.perf_counter() - t0,
        worker=f"{socket.gethostname()}:{os.getpid()}",
        digest=digest,
        png=png,
    )
