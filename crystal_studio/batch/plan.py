"""From a spec to frame jobs: small, picklable descriptions a worker renders from.

A :class:`FrameJob` carries the scene as JSON text (or a preset name) and the
frame's overrides by JSON path, never arrays or models: every worker loads and
validates the scene itself. Planning applies every override once on the client, so
a bad path or value fails before anything is submitted, naming the spec's JSON path.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import budget, files
from ..api import check_render, load_scene
from ..errors import CrystalStudioError, SceneWarning
from ..presets import list_presets
from ..scene import Scene, parse_path
from ..scene import load_scene as load_scene_data
from ..scene.paths import set_by_path
from .errors import BatchError
from .motion import camera_path_overrides, turntable_angles, turntable_overrides
from .spec import BatchSpec, load_spec

__all__ = ["FrameJob", "Plan", "SceneRef", "frame_name", "frame_scene", "plan_batch"]


@dataclass(frozen=True)
class SceneRef:
    """How a worker gets the base scene: a bundled preset's name, or the scene's JSON text.

    ``base_dir`` is where the scene's relative paths (meshes, textures) resolve; on a
    multi-machine cluster it must exist on the workers too (a shared folder).
    """

    preset: str | None = None
    text: str | None = None
    base_dir: str | None = None
    source: str | None = None

    def load(self, quiet: bool = True) -> Scene:
        """Load and validate the scene.

        ``quiet`` drops unknown-key warnings: the client shows them once, when planning.
        """
        with warnings.catch_warnings():
            if quiet:
                warnings.simplefilter("ignore", SceneWarning)
            if self.preset is not None:
                return load_scene(self.preset)
            return load_scene_data(
                json.loads(self.text), name_hint=self.source, base_dir=self.base_dir
            )


@dataclass(frozen=True)
class FrameJob:
    """One frame to render: the scene, its overrides and where it goes."""

    index: int  #: 1-based frame number
    name: str  #: file name in the output folder, ``frame_0001.png``
    scene: SceneRef
    overrides: tuple[tuple[str, Any], ...]  #: (JSON path, value), applied in order
    width: int
    height: int
    samples: int
    key: str  #: digest of the frame's scene content and settings (resume compares it)
    label: str  #: what varies, in words (contact-sheet captions, messages)


@dataclass
class Plan:
    """Every frame of a batch, and the contact-sheet grid shape."""

    spec: BatchSpec
    jobs: list[FrameJob]
    rows: int
    columns: int


def frame_name(index: int, total: int) -> str:
    """``frame_0001.png``; more digits when there are more than 9999 frames."""
    return f"frame_{index:0{max(4, len(str(total)))}d}.png"


def frame_scene(job: FrameJob) -> Scene:
    """The scene of one frame: the base scene with the job's overrides applied."""
    scene = job.scene.load()
    for path, value in job.overrides:
        scene = set_by_path(scene, path, value)
    return scene


def _scene_ref(spec: BatchSpec) -> tuple[SceneRef, Scene]:
    src = spec.scene
    base = spec.base_dir or Path.cwd()
    if isinstance(src, dict):
        ref = SceneRef(text=json.dumps(src), base_dir=os.fspath(base),
                       source=f"{spec.source or 'spec'}: scene")
    elif src in list_presets() and not (base / src).is_file():
        ref = SceneRef(preset=src, source=src)
    else:
        path = (base / src).resolve()
        try:  # a regular file within the JSON cap: a FIFO or /dev/zero never blocks
            data = files.read_input(path, "scene", files.MAX_JSON_BYTES,
                                    env="CRYSTAL_STUDIO_MAX_JSON_BYTES")
            text = data.decode("utf-8-sig")
        except (CrystalStudioError, UnicodeDecodeError) as exc:
            reason = exc.message.removeprefix("cannot open: ") if isinstance(
                exc, CrystalStudioError) else f"not UTF-8 text ({exc.reason})"
            raise BatchError(
                f"cannot open scene {src!r} ({reason}); expected a scene JSON "
                f"file or a preset name: {', '.join(list_presets())}",
                source=spec.source, location="scene",
            ) from None
        ref = SceneRef(text=text, base_dir=os.fspath(path.parent), source=os.fspath(path))
    try:
        scene = ref.load(quiet=False)
    except json.JSONDecodeError as exc:
        raise BatchError(f"{ref.source}: invalid JSON: {exc.msg} (line {exc.lineno})",
                         source=spec.source, location="scene") from None
    except CrystalStudioError as exc:
        raise BatchError(str(exc), source=spec.source, location="scene") from None
    return ref, scene


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, dict):
        return json.dumps(value, separators=(",", ":"))
    return str(value)


def _short_names(paths: list[str]) -> dict[str, str]:
    """The last key of each path (``shininess``), or the whole path where two would clash."""
    def last(p: str) -> str:
        parts = parse_path(p)
        k = max(i for i, x in enumerate(parts) if isinstance(x, str))
        return parts[k] + "".join(f"[{x}]" for x in parts[k + 1:])

    names = {p: last(p) for p in paths}
    counts: dict[str, int] = {}
    for n in names.values():
        counts[n] = counts.get(n, 0) + 1
    return {p: (n if counts[n] == 1 else p) for p, n in names.items()}


def _label(overrides: dict, names: dict[str, str]) -> str:
    return ", ".join(f"{names.get(p, p)}={_fmt(v)}" for p, v in overrides.items())


def _apply(scene: Scene, overrides: dict, spec: BatchSpec, location: str, what: str) -> Scene:
    for path, value in overrides.items():
        try:
            scene = set_by_path(scene, path, value)
        except CrystalStudioError as exc:
            where = f"{exc.location}: " if exc.location else ""
            raise BatchError(f"{what}{where}{exc.message}", source=spec.source,
                             location=location) from None
    return scene


def _sweep_frames(spec: BatchSpec, base: Scene) -> tuple[list[dict], int, list[str]]:
    sweep = spec.sweep
    budget.check_frames(sweep.combinations(), what="sweep combinations", source=spec.source,
                        location="sweep", error=BatchError)  # before any is made
    if sweep.grid is not None:
        paths = list(sweep.grid)
        # Each value alone first: an error names the exact entry of the grid.
        for path, values in sweep.grid.items():
            for j, value in enumerate(values):
                _apply(base, {path: value}, spec, f"sweep.grid[{json.dumps(path)}][{j}]", "")
        combos = [dict(zip(paths, vs, strict=True))
                  for vs in itertools.product(*sweep.grid.values())]
        last = len(sweep.grid[paths[-1]])
        if sweep.columns:
            columns = sweep.columns
        elif len(paths) > 1:
            columns = last
        else:
            columns = min(last, 8)
        return combos, columns, paths
    combos = [dict(o) for o in sweep.overrides]
    for k, combo in enumerate(combos):
        for path, value in combo.items():
            _apply(base, {path: value}, spec, f"sweep.list[{k}][{json.dumps(path)}]", "")
    paths = list(dict.fromkeys(p for o in combos for p in o))
    return combos, sweep.columns or math.ceil(math.sqrt(len(combos))), paths


def plan_batch(spec, *, base_dir=None) -> Plan:
    """Expand a spec (a :class:`BatchSpec`, a spec file or a dict) into frame jobs.

    Every frame's overrides are applied and validated here.

    Raises
    ------
    BatchError
        For a bad spec, an unreadable scene, or an override whose path does not exist
        in the scene or whose value does not validate (the message names the spec's
        JSON path, e.g. ``sweep.grid["objects[0].material.shininess"][2]``, and the
        scene's).
    """
    spec = load_spec(spec, base_dir=base_dir)
    ref, base = _scene_ref(spec)
    if spec.sweep is None:  # a contact sheet of a turntable or path: about square
        columns = math.ceil(math.sqrt(spec.turntable.frames if spec.turntable
                                      else spec.camera_path.frames))
    if spec.turntable is not None:
        frames = turntable_overrides(base, spec.turntable, source=spec.source)
        angles = turntable_angles(spec.turntable)
        labels = [f"{a:.4g}°" for a in angles]
        where = "turntable"
    elif spec.camera_path is not None:
        frames = camera_path_overrides(base, spec.camera_path)
        n = len(frames)
        labels = [f"t={k / (n - 1):.3g}" for k in range(n)]
        where = "camera_path"
    else:
        frames, columns, paths = _sweep_frames(spec, base)
        names = _short_names(paths)
        labels = [_label(f, names) for f in frames]
        where = "sweep.grid" if spec.sweep.grid is not None else "sweep.list"
    rows = math.ceil(len(frames) / columns)
    jobs = []
    for k, (overrides, label) in enumerate(zip(frames, labels, strict=True)):
        index = k + 1
        location = f"{where}[{k}]" if where == "sweep.list" else where
        scene = _apply(base, overrides, spec, location, f"frame {index} ({label}): ")
        w = spec.width or scene.image.width
        h = spec.height or scene.image.height
        n = spec.samples or scene.shading.antialiasing.samples
        try:  # the render limits (crystal_studio.budget), before any frame renders
            check_render(scene, w, h, n)
        except CrystalStudioError as exc:
            where = f"{exc.location}: " if exc.location else ""
            raise BatchError(f"frame {index} ({label}): {where}{exc.message}",
                             source=spec.source, location=location) from None
        key = hashlib.sha1(f"{scene.content_hash()} {w}x{h} {n}".encode()).hexdigest()
        jobs.append(FrameJob(
            index=index, name=frame_name(index, len(frames)), scene=ref,
            overrides=tuple(overrides.items()), width=int(w), height=int(h), samples=int(n),
            key=key, label=label,
        ))
    return Plan(spec=spec, jobs=jobs, rows=rows, columns=columns)
