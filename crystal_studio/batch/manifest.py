"""The output folder's record of a batch (``batch.json``), and what resume may skip.

A frame counts as finished when its PNG exists *and* the manifest written before it
was rendered gave it the same key (a digest of the frame's scene and settings). A
frame file that does not qualify (another spec, a changed scene, no manifest) is
removed before the new manifest is written, so an interrupted run never leaves a
file that a later run would wrongly skip.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

from ..atomic import atomic_write_text
from .errors import BatchError
from .plan import FrameJob, Plan

__all__ = ["MANIFEST", "prepare_outdir", "read_manifest"]

#: The manifest's file name in the output folder.
MANIFEST = "batch.json"
FORMAT = "crystal-studio-batch"


def read_manifest(outdir: str | os.PathLike) -> dict | None:
    """The manifest in ``outdir``, or None when there is none (or it is unreadable)."""
    try:
        data = json.loads((Path(outdir) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        return None
    return data


def _finished_keys(manifest: dict | None) -> dict[str, str]:
    if manifest is None:
        return {}
    frames = manifest.get("frames")
    if not isinstance(frames, list):
        return {}
    return {f["file"]: f["key"] for f in frames
            if isinstance(f, dict) and isinstance(f.get("file"), str)
            and isinstance(f.get("key"), str)}


def _frame_files(outdir: Path) -> list[Path]:
    return [p for p in outdir.glob("frame_*.png") if p.is_file()]


def prepare_outdir(outdir: str | os.PathLike, plan: Plan) -> tuple[list[FrameJob], list[FrameJob]]:
    """Create ``outdir``, drop stale frames, write the manifest; return (to render, skipped).

    Raises
    ------
    BatchError
        When the folder cannot be created or written.
    """
    out = Path(outdir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BatchError(f"cannot create the output folder: {exc.strerror or exc}",
                         source=out) from None
    if not out.is_dir():
        raise BatchError("expected an output folder, found a file", source=out)
    old = _finished_keys(read_manifest(out))
    todo, skipped = [], []
    wanted = {job.name: job for job in plan.jobs}
    for job in plan.jobs:
        done = (out / job.name).is_file() and old.get(job.name) == job.key
        (skipped if done else todo).append(job)
    keep = {job.name for job in skipped}
    try:
        for path in _frame_files(out):
            if path.name not in keep and (path.name in wanted or path.name in old):
                path.unlink()
        for path in out.glob(".frame_*.tmp"):  # left by a killed writer
            with contextlib.suppress(OSError):
                path.unlink()
        atomic_write_text(out / MANIFEST, json.dumps(_manifest(plan), indent=1) + "\n")
    except OSError as exc:
        raise BatchError(f"cannot write: {exc.strerror or exc}", source=out) from None
    return todo, skipped


def _manifest(plan: Plan) -> dict:
    spec = plan.spec
    return {
        "format": FORMAT,
        "version": 1,
        "spec": spec.source,
        "scene": spec.scene if isinstance(spec.scene, str) else "(inline)",
        "rows": plan.rows,
        "columns": plan.columns,
        "frames": [
            {"file": j.name, "key": j.key, "label": j.label, "width": j.width,
             "height": j.height, "samples": j.samples,
             "overrides": {p: v for p, v in j.overrides}}
            for j in plan.jobs
        ],
    }
