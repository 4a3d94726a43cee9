"""The output folder's record of a batch (``batch.json``), and what resume may skip.

A frame counts as finished when its PNG exists, the manifest written before it was
rendered gave it the same key (a digest of the frame's scene and settings), *and* the
file is a whole PNG of the frame's size (every chunk's checksum read, see
:func:`frame_file_ok`): a truncated or damaged frame is rendered again rather than
trusted until the video fails to read it. A frame file that does not qualify (another
spec, a changed scene, no manifest, damaged) is removed before the new manifest is
written, so an interrupted run never leaves a file that a later run would wrongly skip.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

from PIL import Image

from ..atomic import atomic_write_text, clean_stale_temps
from .errors import BatchError
from .plan import FrameJob, Plan

__all__ = ["MANIFEST", "frame_file_ok", "prepare_outdir", "read_manifest"]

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


def frame_file_ok(path: str | os.PathLike, width: int, height: int) -> bool:
    """Is ``path`` a whole PNG of ``width`` × ``height``? (Its chunks are read and their
    checksums checked, without decoding the pixels.)"""
    try:
        with Image.open(path) as im:
            if im.format != "PNG" or im.size != (width, height):
                return False
            im.verify()
    except Exception:  # noqa: BLE001 - whatever a damaged file raises: not finished
        return False
    return True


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
    if out.exists() and not out.is_dir():
        raise BatchError("expected an output folder, found a file", source=out)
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
        done = (old.get(job.name) == job.key and (out / job.name).is_file()
                and frame_file_ok(out / job.name, job.width, job.height))
        (skipped if done else todo).append(job)
    keep = {job.name for job in skipped}
    try:
        for path in _frame_files(out):
            if path.name not in keep and (path.name in wanted or path.name in old):
                path.unlink()
        for path in out.glob(".frame_*.tmp"):  # left by a killed writer
            with contextlib.suppress(OSError):
                path.unlink()
        clean_stale_temps(out, force=True)  # a killed video, sheet or manifest write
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
