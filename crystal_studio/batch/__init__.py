"""Batch rendering on Dask: turntables, camera paths and parameter sweeps.

>>> from crystal_studio.batch import run_batch
>>> result = run_batch({"scene": "crystal-sphere", "width": 256, "height": 256,
...                     "turntable": {"frames": 36}}, "out/turntable")   # doctest: +SKIP

Each frame is one Dask task that loads the scene from its JSON, applies the frame's
overrides by JSON path, renders and writes ``OUTDIR/frame_0001.png`` atomically.
Without a scheduler a ``LocalCluster`` sized to the machine runs them. A UI calls
:func:`run_batch` from a worker thread with a ``progress`` callback and a ``cancel``
token (see :class:`BatchProgress`).
"""

from .errors import BatchError
from .plan import FrameJob, Plan, SceneRef, frame_scene, plan_batch
from .runner import BatchProgress, BatchResult, FrameFailure, resolve_outdir, run_batch
from .spec import BatchSpec, load_spec
from .task import FrameResult, render_frame

__all__ = [
    "BatchError",
    "BatchProgress",
    "BatchResult",
    "BatchSpec",
    "FrameFailure",
    "FrameJob",
    "FrameResult",
    "Plan",
    "SceneRef",
    "frame_scene",
    "load_spec",
    "plan_batch",
    "render_frame",
    "resolve_outdir",
    "run_batch",
]
