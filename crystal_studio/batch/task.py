"""What a worker runs for one frame: load the scene from its JSON, render, write the PNG.

Plain functions of plain data: the same code renders a frame on a Dask worker and in
a sequential loop. Nothing here imports Dask at module level.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import socket
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from PIL import Image

from renderer import CancelToken
from renderer.color import to_srgb8
from renderer.threads import limit

from ..api import render
from ..images import save_image
from .plan import FrameJob, frame_scene

__all__ = ["FrameCancelled", "FrameResult", "encode_png", "register_cancel", "render_frame"]

#: Cancel tokens of the batches running in this process, by run id (see register_cancel).
_CANCELS: dict[str, CancelToken] = {}
_CANCELS_LOCK = threading.Lock()


class FrameCancelled(Exception):
    """The batch was cancelled while this frame rendered; nothing was written."""


@contextlib.contextmanager
def register_cancel(run: str, token: CancelToken):
    """While the block runs, frames of batch ``run`` rendered *in this process* stop
    within a wave when ``token`` is cancelled (in-process workers share the token;
    a frame in another process finishes or dies with its worker)."""
    with _CANCELS_LOCK:
        _CANCELS[run] = token
    try:
        yield token
    finally:
        with _CANCELS_LOCK:
            _CANCELS.pop(run, None)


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


def render_frame(job: FrameJob, outdir: str | os.PathLike | None, *,
                 threads: int | None = None, run: str | None = None) -> FrameResult:
    """Render one frame and write ``outdir/job.name`` atomically.

    With ``outdir=None`` nothing is written and the PNG bytes are returned instead
    (for workers that do not share the client's file system).

    Parameters
    ----------
    job : FrameJob
    outdir : path-like or None
    threads : int, optional
        Renderer threads for this frame (a task thread of an in-process worker keeps to
        its share of the cores); default: the process's.
    run : str, optional
        The batch's run id: a cancel token registered for it in this process
        (:func:`register_cancel`) stops the render.

    Raises
    ------
    CrystalStudioError
        Whatever loading the scene, compiling or writing raised.
    FrameCancelled
        The batch was cancelled before the frame was finished (nothing written).
    """
    t0 = time.perf_counter()
    token = _CANCELS.get(run) if run is not None else None
    if token is not None and token.cancelled:
        raise FrameCancelled(job.name)
    scene = frame_scene(job)
    with limit(threads) if threads else contextlib.nullcontext():
        frame = render(scene, job.width, job.height, job.samples, cancel=token)
    if frame is None:
        raise FrameCancelled(job.name)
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
