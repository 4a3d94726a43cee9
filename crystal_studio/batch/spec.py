"""The batch spec: which scene, what varies (turntable, camera path or sweep), what to assemble.

A spec is a small JSON file (or dict)::

    {
      "scene": "crystal-sphere",
      "width": 512, "height": 512, "samples": 4,
      "turntable": {"frames": 36, "axis": [0, 1, 0], "degrees": 360, "still": ["floor"]},
      "video": {"path": "turntable.mp4", "fps": 24}
    }

Exactly one of ``turntable``, ``camera_path`` or ``sweep`` says what varies. A bad
spec raises one :class:`BatchError` naming the spec file and the JSON path in it.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from .. import budget
from ..files import check_regular
from ..jsonio import load_json
from ..scene.base import Direction, Flag, Integer, Number, Vec3
from ..scene.errors_format import describe_error, json_type_name
from .errors import BatchError

__all__ = [
    "BatchSpec",
    "CameraKey",
    "CameraPath",
    "ContactSheet",
    "Sweep",
    "Turntable",
    "Video",
    "load_spec",
    "MAX_FRAMES",
]

#: The most frames one batch may have by default (``CRYSTAL_STUDIO_MAX_FRAMES`` changes it;
#: :func:`crystal_studio.budget.max_frames`): turntables, camera paths and sweeps alike.
MAX_FRAMES = budget.DEFAULT_MAX_FRAMES
#: Video formats by suffix.
VIDEO_FORMATS = (".mp4", ".gif")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, populate_by_name=True)


def _frame_count(value: int) -> int:
    limit = budget.max_frames()
    if value > limit:
        raise ValueError(f"expected at most {limit} frames a batch (set {budget.FRAMES_ENV} "
                         f"to allow more), found {value}")
    return value


def _output_name(value: str, what: str) -> str:
    # A file the batch writes: a relative path that stays in OUTDIR (checked again, links
    # followed, once OUTDIR is known: crystal_studio.batch.outputs).
    p = Path(value)
    if p.is_absolute() or p.drive or ".." in p.parts or value.strip() in ("", "."):
        raise ValueError(f"expected a {what} file name inside the output folder, found "
                         f"{value!r}")
    return value


class Turntable(_Model):
    """The objects turn about an axis (or the camera orbits it) in equal steps."""

    frames: Integer = Field(..., ge=1, description="Number of frames (at most MAX_FRAMES).")
    axis: Direction = Field((0.0, 1.0, 0.0), description="Axis of the turn (world space).")
    degrees: Number = Field(360.0, description="Total angle turned, in degrees.")
    center: Vec3 = Field((0.0, 0.0, 0.0), description="A point on the axis.")
    rotate: Literal["objects", "camera"] = Field(
        "objects",
        description="Turn every object under fixed lights and camera, or orbit the camera "
        "(the opposite way, so the view turns the same way).",
    )
    endpoint: Flag | None = Field(
        None,
        description="Whether the last frame is at the full angle. Default: no for a whole "
        "number of turns (so the loop does not repeat a frame), yes otherwise.",
    )
    still: list[int | str] = Field(
        default_factory=list,
        description="Objects that do not turn (a floor): names or 0-based indices into the "
        "scene's objects. Only with rotate 'objects' (an orbiting camera moves the view of "
        "every object).",
    )

    _frames = field_validator("frames")(_frame_count)

    @field_validator("still", mode="before")
    @classmethod
    def _still_input(cls, value: Any) -> Any:
        if not isinstance(value, list):
            raise ValueError(f"expected a list of object names or indices, found "
                             f"{json_type_name(value)}")
        for k, v in enumerate(value):
            ok = (isinstance(v, int) and not isinstance(v, bool) and v >= 0) or (
                isinstance(v, str) and v.strip() != "")
            if not ok:
                raise ValueError(f"expected object names or indices 0, 1, …; found "
                                 f"{json.dumps(v)} at [{k}]")
        return value

    @model_validator(mode="after")
    def _still_turns_objects(self) -> Turntable:
        if self.still and self.rotate == "camera":
            raise ValueError("still: expected rotate 'objects' (an orbiting camera moves the "
                             "view of every object, so none can stay still)")
        return self

    def includes_end(self) -> bool:
        if self.endpoint is not None:
            return self.endpoint
        return not (self.degrees != 0 and float(self.degrees) % 360.0 == 0.0)


class CameraKey(_Model):
    """One camera key; a value left out is the scene camera's."""

    position: Vec3 | None = None
    target: Vec3 | None = None
    up: Direction | None = None
    fov_y_deg: Number | None = Field(None, gt=0, lt=180)


class CameraPath(_Model):
    """The camera moves through keys spaced evenly in time."""

    frames: Integer = Field(..., ge=2, description="Number of frames (at most MAX_FRAMES).")
    keys: list[CameraKey] = Field(..., min_length=2, description="At least two camera keys.")
    interpolation: Literal["linear", "smooth"] = Field(
        "smooth", description="Straight lines between keys, or a Catmull-Rom curve through them."
    )

    _frames = field_validator("frames")(_frame_count)


class Sweep(_Model):
    """Scene values by JSON path: a grid (every combination) or a list of override sets."""

    grid: dict[str, list[Any]] | None = Field(
        None,
        description="JSON path -> values; every combination renders, the first path "
        "varying slowest (contact-sheet rows) and the last fastest (columns).",
    )
    overrides: list[dict[str, Any]] | None = Field(
        None, alias="list", description="One {JSON path: value} object per frame."
    )
    columns: Integer | None = Field(None, ge=1, le=1000, description="Contact-sheet columns.")

    @model_validator(mode="after")
    def _one_kind(self) -> Sweep:
        if (self.grid is None) == (self.overrides is None):
            raise ValueError("expected exactly one of 'grid' or 'list'")
        if self.grid is not None:
            if not self.grid:
                raise ValueError("expected at least one JSON path in 'grid'")
            for path, values in self.grid.items():
                if not values:
                    raise ValueError(f"expected at least one value for {path!r} in 'grid'")
        elif not self.overrides:
            raise ValueError("expected at least one override set in 'list'")
        count = self.combinations()
        if count > budget.max_frames():
            sizes = " × ".join(str(len(v)) for v in (self.grid or {}).values())
            what = f"combinations ({sizes})" if self.grid is not None else "override sets"
            raise ValueError(f"{count} {what}; expected at most {budget.max_frames()} frames a "
                             f"batch (set {budget.FRAMES_ENV} to allow more)")
        return self

    def combinations(self) -> int:
        """How many frames the sweep renders (the grid's product, or the list's length)."""
        if self.grid is not None:
            return math.prod(len(v) for v in self.grid.values())
        return len(self.overrides or ())


def _video_input(value: Any) -> Any:
    items = value if isinstance(value, list) else [value]
    return [{"path": v} if isinstance(v, str) else v for v in items]


class Video(_Model):
    """A movie made of the frames, written in OUTDIR (MP4 through ffmpeg, or GIF)."""

    path: str = Field(..., min_length=1, description="File name (.mp4 or .gif), in OUTDIR.")
    fps: Number = Field(24.0, gt=0, le=240, description="Frames per second.")
    quality: Integer = Field(8, ge=1, le=10, description="MP4 quality, 1 (small) … 10 (best).")

    @model_validator(mode="after")
    def _suffix(self) -> Video:
        if Path(self.path).suffix.lower() not in VIDEO_FORMATS:
            raise ValueError(
                f"expected a .mp4 or .gif file name, found {self.path!r}"
            )
        _output_name(self.path, "video")
        return self


class ContactSheet(_Model):
    """One PNG with every frame as a labelled thumbnail (sweeps)."""

    path: str = Field("contact_sheet.png", min_length=1, description="File name, in OUTDIR.")
    thumbnail: Integer = Field(256, ge=16, le=4096, description="Largest thumbnail side (px).")
    labels: Flag = Field(True, description="Print each frame's values under it.")


class BatchSpec(_Model):
    """A whole batch: the scene, its render settings, what varies and what to assemble."""

    scene: str | dict[str, Any] = Field(
        ..., description="Preset name, scene JSON path (relative to the spec) or a scene object."
    )
    width: Integer | None = Field(None, ge=1, le=16384, description="Default: the scene's.")
    height: Integer | None = Field(None, ge=1, le=16384, description="Default: the scene's.")
    samples: Integer | None = Field(None, ge=1, le=4096, description="AA samples per pixel.")
    turntable: Turntable | None = None
    camera_path: CameraPath | None = None
    sweep: Sweep | None = None
    output: str | None = Field(
        None, description="Output folder (relative to the spec); the CLI's -o wins."
    )
    video: Annotated[list[Video], BeforeValidator(_video_input)] = Field(
        default_factory=list, description="Movies to assemble: a file name, an object or a list."
    )
    contact_sheet: ContactSheet | Flag | None = Field(
        None, description="true, false or an object; default: on for sweeps."
    )

    _base_dir: Path | None = None
    _source: str | None = None

    @model_validator(mode="after")
    def _one_motion(self) -> BatchSpec:
        given = [k for k in ("turntable", "camera_path", "sweep") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(
                "expected exactly one of 'turntable', 'camera_path' or 'sweep'"
                + (f", found {' and '.join(given)}" if given else "")
            )
        if isinstance(self.contact_sheet, ContactSheet):  # here: not inside the union's error
            path = self.contact_sheet.path
            try:
                if Path(path).suffix.lower() != ".png":
                    raise ValueError(f"expected a .png file name, found {path!r}")
                _output_name(path, "contact sheet")
            except ValueError as exc:
                raise ValueError(f"contact_sheet.path: {exc}") from None
        return self

    @property
    def base_dir(self) -> Path | None:
        """The folder relative paths in the spec resolve against."""
        return self._base_dir

    @property
    def source(self) -> str | None:
        """The spec file, for messages."""
        return self._source

    def sheet(self) -> ContactSheet | None:
        """The contact sheet to write, if any (on by default for sweeps)."""
        sheet = self.contact_sheet
        if sheet is None:
            sheet = self.sweep is not None
        if isinstance(sheet, bool):
            return ContactSheet() if sheet else None
        return sheet


def load_spec(source, *, base_dir: str | os.PathLike | None = None) -> BatchSpec:
    """Read and validate a batch spec.

    Parameters
    ----------
    source : path-like, dict or BatchSpec
        A spec JSON file, or the parsed JSON object.
    base_dir : path-like, optional
        For a dict, the folder its relative paths resolve against (default: the
        current folder). For a file it is always the file's folder.

    Raises
    ------
    BatchError
        The file cannot be read or is not valid JSON, or a value does not validate;
        the message names the file and the JSON path in it.
    """
    if isinstance(source, BatchSpec):
        return source
    label = None
    if isinstance(source, dict):
        data = source
        folder = Path(base_dir) if base_dir is not None else Path.cwd()
    elif isinstance(source, (str, os.PathLike)):
        path = Path(source)
        label = os.fspath(path)
        check_regular(path, "batch spec", error=BatchError)  # a FIFO or device never blocks
        data = _read_json(path)
        folder = path.resolve().parent
    else:
        raise BatchError(f"expected a spec file path or a JSON object, found "
                         f"{json_type_name(source)}")
    if not isinstance(data, dict):
        raise BatchError(f"expected a JSON object, found {json_type_name(data)}", source=label)
    try:
        spec = BatchSpec.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        where, message = describe_error(errors[0], data)
        if errors[0]["type"] == "value_error":  # our own checks: the message says it all
            message = str(errors[0]["msg"]).removeprefix("Value error, ")
        if len(errors) > 1:
            message += f" (and {len(errors) - 1} more)"
        raise BatchError(message, source=label, location=where or None) from None
    spec._base_dir = folder
    spec._source = label
    return spec


def _read_json(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise BatchError("cannot open: no such file", source=path) from None
    except IsADirectoryError:
        raise BatchError("cannot open: it is a folder, not a file", source=path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BatchError(f"cannot open: {getattr(exc, 'strerror', None) or exc}",
                         source=path) from None
    try:
        return load_json(text, source=path, error=BatchError, what="batch spec")
    except json.JSONDecodeError as exc:
        raise BatchError(f"invalid JSON: {exc.msg} (column {exc.colno})", source=path,
                         location=exc.lineno) from None
