"""Assemble finished frames: MP4 (imageio's ffmpeg plugin) or GIF, and a contact sheet PNG.

Every output is written to a temp file beside it and renamed, like the frames.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ..atomic import _UMASK
from ..images import write_rgb8
from .errors import BatchError
from .plan import Plan
from .spec import ContactSheet, Video

__all__ = ["SHEET_PAD", "assemble_outputs", "sheet_layout", "write_contact_sheet", "write_video"]

#: Gap between contact-sheet cells and around them (px).
SHEET_PAD = 4
#: Height of the caption strip under each cell (px).
SHEET_LABEL = 16
SHEET_BACKGROUND = (24, 24, 28)
SHEET_TEXT = (220, 220, 225)


@contextlib.contextmanager
def _atomic_with_suffix(path: Path) -> Iterator[Path]:
    # Like atomic.atomic_path, but the temp name keeps the suffix (ffmpeg picks the
    # container from it).
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _read_rgb8(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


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
    import imageio.v3 as iio3

    out = Path(outdir) / video.path
    try:
        with _atomic_with_suffix(out) as tmp:
            if out.suffix.lower() == ".gif":
                frames = np.stack([_read_rgb8(Path(outdir) / n) for n in names])
                iio3.imwrite(tmp, frames, extension=".gif", duration=1000.0 / video.fps, loop=0)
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
    scale = min(1.0, sheet.thumbnail / max(w, h))
    tw, th = max(1, round(w * scale)), max(1, round(h * scale))
    size, corners = sheet_layout(len(jobs), plan.columns, (tw, th), sheet.labels)
    canvas = Image.new("RGB", size, SHEET_BACKGROUND)
    draw = ImageDraw.Draw(canvas)
    font = ImageFont.load_default()
    for job, (x, y) in zip(jobs, corners, strict=True):
        with Image.open(Path(outdir) / job.name) as im:
            im = im.convert("RGB")
            if im.size != (tw, th):
                im = im.resize((tw, th), Image.Resampling.LANCZOS)
            canvas.paste(im, (x, y))
        if sheet.labels:
            draw.text((x + 2, y + th + 2), _fit(job.label, draw, font, tw - 4),
                      fill=SHEET_TEXT, font=font)
    return write_rgb8(out, np.asarray(canvas), {".png": "PNG"}, "contact sheet")


def assemble_outputs(outdir: str | os.PathLike, plan: Plan) -> list[Path]:
    """Write the spec's videos and contact sheet from the finished frames."""
    names = [j.name for j in plan.jobs]
    outputs = [write_video(outdir, names, v) for v in plan.spec.video]
    sheet = plan.spec.sheet()
    if sheet is not None:
        outputs.append(write_contact_sheet(outdir, plan, sheet))
    return outputs
