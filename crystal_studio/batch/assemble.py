"""Assemble finished frames: MP4 (imageio's ffmpeg plugin) or GIF, and a contact sheet PNG.

Every output is written to a temp file beside it and renamed, like the frames. Frames
are read back from their files one at a time (the MP4 encoder takes them as they come,
the GIF encoder keeps them palettised, the contact sheet keeps only its thumbnails), so
the memory an assembly takes does not grow with the frames' size times their number.
:func:`check_outputs` checks, before anything renders, that every file a spec names for
writing stays inside the output folder.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .. import budget
from ..atomic import atomic_path
from ..images import write_rgb8
from .errors import BatchError
from .manifest import MANIFEST
from .plan import Plan
from .spec import BatchSpec, ContactSheet, Video

__all__ = [
    "SHEET_MAX_PIXELS",
    "SHEET_PAD",
    "assemble_outputs",
    "check_outputs",
    "sheet_layout",
    "write_contact_sheet",
    "write_video",
]

#: Gap between contact-sheet cells and around them (px).
SHEET_PAD = 4
#: Height of the caption strip under each cell (px).
SHEET_LABEL = 16
SHEET_BACKGROUND = (24, 24, 28)
SHEET_TEXT = (220, 220, 225)
#: The largest contact sheet (pixels): thumbnails shrink to fit (and lose their captions
#: below SHEET_LABEL_MIN pixels wide), so a sheet of 100 000 frames stays an image.
SHEET_MAX_PIXELS = 64 * 1024 * 1024
SHEET_LABEL_MIN = 32
#: Bytes a GIF frame's pixel takes while the GIF is written (Pillow keeps every frame
#: palettised, and a difference image beside it, until the end).
GIF_BYTES_PER_PIXEL = 2


def _output_names(spec: BatchSpec) -> list[tuple[str, str]]:
    """(JSON path, file name) of every file the assembly writes."""
    names = [(f"video[{k}]", v.path) for k, v in enumerate(spec.video)]
    sheet = spec.sheet()
    if sheet is not None:
        names.append(("contact_sheet.path", sheet.path))
    return names


def check_outputs(spec: BatchSpec, outdir: str | os.PathLike,
                  size: tuple[int, int] | None = None) -> list[Path]:
    """Check every file the spec names for writing, before anything renders.

    Each must resolve (links followed) to a file inside ``outdir``, not be a folder,
    not clash with a frame file, ``batch.json`` or another output; a GIF must fit the
    memory budget while it is written (``size``: the frames' size, when the spec leaves it
    to the scene). Returns the paths.

    Raises
    ------
    BatchError
        One line naming the spec, the JSON path and the file.
    """
    out = Path(outdir)
    root = out.resolve()
    paths, seen = [], {}
    for where, name in _output_names(spec):
        target = (root / name).resolve()
        if not target.is_relative_to(root) or target == root:
            raise BatchError(f"{name!r} resolves to {target}, outside the output folder "
                             f"{root}; expected a file inside it", source=spec.source,
                             location=where)
        rel = target.relative_to(root)
        if rel.name == MANIFEST and len(rel.parts) == 1 or (
                len(rel.parts) == 1 and rel.name.startswith("frame_")
                and rel.suffix.lower() == ".png"):
            raise BatchError(f"{name!r} would overwrite the batch's own "
                             f"{'manifest' if rel.name == MANIFEST else 'frame files'}; "
                             "expected another file name", source=spec.source, location=where)
        if target in seen:
            raise BatchError(f"{name!r} is also written by {seen[target]}; expected "
                             "another file name", source=spec.source, location=where)
        if target.is_dir():
            raise BatchError(f"{target} is a folder; expected a file name",
                             source=spec.source, location=where)
        for parent in rel.parents:
            folder = root / parent
            if folder.exists() and not folder.is_dir():
                raise BatchError(f"{folder} is a file; expected a folder for {name!r}",
                                 source=spec.source, location=where)
        seen[target] = where
        paths.append(target)
    for k, video in enumerate(spec.video):
        if Path(video.path).suffix.lower() == ".gif":
            _check_gif(spec, video, k, size)
    return paths


def _frame_count(spec: BatchSpec) -> int:
    if spec.turntable is not None:
        return spec.turntable.frames
    if spec.camera_path is not None:
        return spec.camera_path.frames
    return spec.sweep.combinations()


def _check_gif(spec: BatchSpec, video: Video, k: int, size) -> None:
    w, h = size or (spec.width, spec.height)
    if w is None or h is None:  # the scene's size: checked again once planned
        return
    need = _frame_count(spec) * w * h * GIF_BYTES_PER_PIXEL
    limit, why = budget.memory_budget()
    if need > limit:
        raise BatchError(f"a GIF of {_frame_count(spec)} frames of {w}×{h} needs about "
                         f"{budget.format_bytes(need)} while it is written; the memory budget "
                         f"is {budget.format_bytes(limit)} ({why}); expected an .mp4 (which "
                         "streams) or fewer frames", source=spec.source, location=f"video[{k}]")


def _read_rgb8(path: Path) -> np.ndarray:
    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"))
    except (OSError, ValueError, SyntaxError) as exc:
        raise BatchError(f"cannot read the frame: {exc}; run the batch again to render it "
                         "anew", source=path) from None


def _frames_rgb(outdir: Path, names: list[str]) -> Iterator[Image.Image]:
    for n in names:
        yield Image.fromarray(_read_rgb8(outdir / n), "RGB")


def write_video(outdir: str | os.PathLike, names: list[str], video: Video) -> Path:
    """Write the frames ``names`` (in ``outdir``) as ``outdir/video.path``.

    MP4 is H.264 (yuv420p, odd sizes padded by one pixel) through imageio-ffmpeg; GIF
    goes through imageio's Pillow plugin and loops.

    Raises
    ------
    BatchError
        When the encoder fails or is missing.
    """
    import imageio.v2 as iio2

    out = Path(outdir) / video.path
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        # The temp name keeps the suffix: ffmpeg picks the container from it.
        with atomic_path(out, suffix=out.suffix) as tmp:
            if out.suffix.lower() == ".gif":
                # Frames one at a time from their files (Pillow palettises each as it comes).
                frames = _frames_rgb(Path(outdir), names)
                first = next(frames)
                first.save(tmp, format="GIF", save_all=True, append_images=frames,
                           duration=1000.0 / video.fps, loop=0)
            else:
                writer = iio2.get_writer(
                    tmp, format="FFMPEG", mode="I", fps=video.fps, codec="libx264",
                    quality=video.quality, pixelformat="yuv420p", macro_block_size=1,
                    ffmpeg_log_level="error",
                )
                with writer:
                    for n in names:
                        rgb = _read_rgb8(Path(outdir) / n)
                        h, w = rgb.shape[:2]  # yuv420p needs even sides
                        rgb = np.pad(rgb, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
                        writer.append_data(rgb)
    except (OSError, RuntimeError, ValueError) as exc:
        raise BatchError(f"cannot write the video: {exc}", source=out) from None
    return out


def sheet_layout(n: int, columns: int, thumb: tuple[int, int], labels: bool):
    """Contact-sheet size and each cell's top-left corner (frames in row-major order).

    Cell ``k`` sits at ``(PAD + c·(tw + PAD), PAD + r·(th + L + PAD))`` with
    ``r, c = divmod(k, columns)`` and ``L`` the caption height (0 without labels).
    """
    tw, th = thumb
    lab = SHEET_LABEL if labels else 0
    rows = -(-n // columns)
    size = (SHEET_PAD + columns * (tw + SHEET_PAD), SHEET_PAD + rows * (th + lab + SHEET_PAD))
    corners = [(SHEET_PAD + (k % columns) * (tw + SHEET_PAD),
                SHEET_PAD + (k // columns) * (th + lab + SHEET_PAD)) for k in range(n)]
    return size, corners


def _fit(text: str, draw: ImageDraw.ImageDraw, font, width: int) -> str:
    if draw.textlength(text, font=font) <= width:
        return text
    while text and draw.textlength(text + "…", font=font) > width:
        text = text[:-1]
    return text + "…"


def write_contact_sheet(outdir: str | os.PathLike, plan: Plan, sheet: ContactSheet) -> Path:
    """One PNG of every frame as a thumbnail, captioned with what varies.

    Frames go left to right, top to bottom, ``plan.columns`` a row: for a two-parameter
    grid sweep the rows are the first parameter's values and the columns the second's.
    Thumbnails are the frames themselves when no side exceeds ``sheet.thumbnail``.
    """
    out = Path(outdir) / sheet.path
    jobs = plan.jobs
    w, h = jobs[0].width, jobs[0].height
    (tw, th), labels = _thumbnail_size(len(jobs), plan.columns, (w, h), sheet)
    size, corners = sheet_layout(len(jobs), plan.columns, (tw, th), labels)
    canvas = Image.new("RGB", size, SHEET_BACKGROUND)
    draw = ImageDraw.Draw(canvas)
    font = ImageFont.load_default()
    for job, (x, y) in zip(jobs, corners, strict=True):
        path = Path(outdir) / job.name
        try:
            with Image.open(path) as im:
                im.draft("RGB", (tw, th))  # JPEG-style reduced decoding where it exists
                im = im.convert("RGB")
                if im.size != (tw, th):
                    im = im.resize((tw, th), Image.Resampling.LANCZOS)
                canvas.paste(im, (x, y))
        except (OSError, ValueError, SyntaxError) as exc:
            raise BatchError(f"cannot read the frame: {exc}; run the batch again to render it "
                             "anew", source=path) from None
        if labels:
            draw.text((x + 2, y + th + 2), _fit(job.label, draw, font, tw - 4),
                      fill=SHEET_TEXT, font=font)
    out.parent.mkdir(parents=True, exist_ok=True)
    return write_rgb8(out, np.asarray(canvas), {".png": "PNG"}, "contact sheet")


def _thumbnail_size(n: int, columns: int, frame: tuple[int, int], sheet: ContactSheet):
    """The thumbnail size and whether captions fit, for a sheet of at most
    :data:`SHEET_MAX_PIXELS` pixels."""
    w, h = frame
    side, labels = sheet.thumbnail, sheet.labels
    while True:
        scale = min(1.0, side / max(w, h))
        tw, th = max(1, round(w * scale)), max(1, round(h * scale))
        (sw, sh), _ = sheet_layout(0, columns, (tw, th), labels)
        rows = -(-n // columns)
        sh = SHEET_PAD + rows * (th + (SHEET_LABEL if labels else 0) + SHEET_PAD)
        if sw * sh <= SHEET_MAX_PIXELS or (tw == 1 and th == 1 and not labels):
            return (tw, th), labels
        if labels and max(tw, th) <= SHEET_LABEL_MIN:
            labels = False
            continue
        side = max(1, min(max(tw, th) - 1, int(max(tw, th) * math.sqrt(
            SHEET_MAX_PIXELS / (sw * sh)))))


def assemble_outputs(outdir: str | os.PathLike, plan: Plan) -> list[Path]:
    """Write the spec's videos and contact sheet from the finished frames."""
    names = [j.name for j in plan.jobs]
    outputs = [write_video(outdir, names, v) for v in plan.spec.video]
    sheet = plan.spec.sheet()
    if sheet is not None:
        outputs.append(write_contact_sheet(outdir, plan, sheet))
    return outputs
