"""The ``crystal-studio`` command line (see DESIGN.md, "CLI").

Bad input prints one line, ``crystal-studio: error: …``, and exits 1;
usage errors exit 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time
import warnings
from pathlib import Path

from .errors import CrystalStudioError, short_name

SUBCOMMANDS = ("render", "batch", "mesh", "presets", "schema", "texture", "open")
AOVS = ("depth", "normal", "shadow", "object_id")
TANGENT_MODES = ("seed", "per_fragment", "mikktspace")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"expected WxH such as 800x600, found {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise argparse.ArgumentTypeError(f"expected 1…16384 pixels a side, found {text!r}")
    return w, h


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, found {text!r}") from None
    if not 1 <= n <= 4096:
        raise argparse.ArgumentTypeError(f"expected 1…4096, found {n}")
    return n


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for docs and tests)."""
    p = _Parser(prog="crystal-studio", description="Design and render crystal-like materials.")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    r = sub.add_parser("render", help="render a scene, preset or mesh file to an image",
                       description="Render a scene JSON or a bundled preset; or a mesh "
                       "file (.obj, .ply, .stl, .gltf, .glb or mesh JSON) as it is, with its "
                       "own materials, framed by a camera from a 3/4 view, under default "
                       "lights.")
    r.add_argument("scene", metavar="SCENE|MESH",
                   help="scene JSON path, bundled preset name, or mesh file (.obj, .ply, "
                        ".stl, .gltf, .glb, mesh JSON), framed automatically")
    r.add_argument("-o", "--output", required=True,
                   help="output image: .png, .tif, .jpg (8-bit sRGB) or .exr, .pfm (32-bit "
                        "float linear; an EXR also holds the --aov layers)")
    r.add_argument("--size", type=_size,
                   help="image size WxH (default: the scene's; 800x800 for a mesh)")
    r.add_argument("--aa", type=_positive, help="anti-aliasing samples per pixel")
    r.add_argument(
        "--aov",
        action="append",
        choices=AOVS,
        default=[],
        help="also write OUT.NAME.npy (repeatable); in an .exr also as channels",
    )
    r.add_argument("--quiet", action="store_true", help="no progress on stderr")
    b = sub.add_parser("batch", help="render a turntable, camera path or sweep on Dask")
    b.add_argument("spec", help="batch spec JSON (scene, and a turntable, camera_path or sweep)")
    b.add_argument("-o", "--output", metavar="OUTDIR",
                   help="output folder (default: the spec's 'output', else beside the spec, "
                        "named after it)")
    b.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="submit to a running Dask scheduler, given by address or scheduler "
                        "file (default: start a local cluster)")
    b.add_argument("--workers", type=_positive, metavar="N",
                   help="local cluster: frames rendered at once (default: one per core)")
    b.add_argument("--processes", action="store_true",
                   help="local cluster of worker processes (default: task threads in this "
                        "process, which start at once with the kernels already loaded)")
    b.add_argument("--retries", type=int, choices=range(0, 11), default=1, metavar="0…10",
                   help="further attempts for a failed frame (default 1)")
    b.add_argument("--collect", action="store_true",
                   help="workers send frames back to be written here (no shared folder)")
    b.add_argument("--quiet", action="store_true", help="no progress on stderr")
    m = sub.add_parser("mesh", help="mesh tools")
    msub = m.add_subparsers(dest="mesh_command", parser_class=_Parser, required=True)
    mi = msub.add_parser("inspect", help="print a mesh's statistics")
    mi.add_argument("input", help="mesh file (.obj, .ply, .stl or .json)")
    mi.add_argument("--json", action="store_true", help="print JSON")
    mi.add_argument("--tangents", choices=TANGENT_MODES, default="mikktspace",
                    help="tangent mode the tangent statistics use (default: mikktspace)")
    mc = msub.add_parser("convert", help="write a mesh as mesh JSON with tangent frames")
    mc.add_argument("input", help="mesh file (.obj, .ply, .stl or .json)")
    mc.add_argument("output", help="output mesh JSON (.json)")
    mc.add_argument("--tangents", choices=TANGENT_MODES, default=None,
                    help="how to compute the frames (default: mikktspace; a mesh JSON "
                         "input keeps its stored frames unless a mode is given)")
    t = sub.add_parser("texture", help="generate textures")
    tsub = t.add_subparsers(dest="texture_command", parser_class=_Parser, required=True)
    tv = tsub.add_parser(
        "voronoi", help="write a tileable Voronoi (crystal facet) normal map as a PNG"
    )
    tv.add_argument("output", help="output image (.png, .tif)")
    _add_model_options(tv, _voronoi_model(), VORONOI_OPTIONS)
    tv.add_argument("--quiet", action="store_true", help="print nothing on success")
    tn = tsub.add_parser(
        "noise", help="write a tileable 2D Perlin noise texture (fBm or turbulence) as a PNG"
    )
    tn.add_argument("output", help="output image (.png, .tif)")
    _add_model_options(tn, _noise_model(), NOISE_OPTIONS)
    tn.add_argument("--quiet", action="store_true", help="print nothing on success")
    sub.add_parser("presets", help="list the bundled presets")
    sub.add_parser("schema", help="print the scene JSON Schema")
    o = sub.add_parser("open", help="open the studio (default when no command is given)")
    o.add_argument("path", nargs="?", help="scene JSON, preset name or mesh to open")
    return p


# --- options generated from a parameter model's fields -------------------------------------

#: Short option names for VoronoiMap fields; every other field is --field-name.
VORONOI_OPTIONS = {
    "tilt_deg": "--tilt",
    "tilt_distribution": "--distribution",
    "resolution": "--size",
}


#: Short option names for NoiseTexture fields (colours are not options: grey, 0 to 1).
NOISE_OPTIONS = {"resolution": "--size"}


def _noise_model():
    from .textures import NoiseTexture

    return NoiseTexture


def _voronoi_model():
    from .textures import VoronoiMap

    return VoronoiMap


def _option_names(name: str, aliases: dict[str, str]) -> list[str]:
    long = "--" + name.replace("_", "-")
    short = aliases.get(name)
    return [short, long] if short and short != long else [long]


def _num(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _expected(info: dict) -> str:
    """What a field accepts, in words: "an integer 1…512", "one of uniform, cone, fixed"."""
    if info["choices"]:
        return "one of " + ", ".join(map(str, info["choices"]))
    kind = "an integer" if info["type"] == "int" else "a number"
    lo = info["ge"] if info["ge"] is not None else info["gt"]
    hi = info["le"] if info["le"] is not None else info["lt"]
    if lo is not None and hi is not None:
        return f"{kind} {_num(lo)}…{_num(hi)}"
    if lo is not None:
        return f"{kind} {'≥' if info['ge'] is not None else '>'} {_num(lo)}"
    if hi is not None:
        return f"{kind} {'≤' if info['le'] is not None else '<'} {_num(hi)}"
    return kind


def _scalar_fields(model_cls) -> list[dict]:
    # The fields an option can set: numbers and choices (not vectors such as colours).
    from .scene import field_info

    return [fi for fi in field_info(model_cls) if not fi["type"].startswith("vector")]


def _add_model_options(parser, model_cls, aliases: dict[str, str]) -> None:
    """One ``--option`` per field of ``model_cls`` (values are checked by :func:`_model_values`)."""

    for info in _scalar_fields(model_cls):
        unit = f" {info['unit']}" if info["unit"] else ""
        parser.add_argument(
            *_option_names(info["name"], aliases),
            dest=info["name"],
            metavar="|".join(info["choices"]) if info["choices"] else info["type"].upper(),
            help=f"{info['description']} ({_expected(info)}{unit}; "
            f"default {_num(info['default'])})",
        )


def _parse_value(info: dict, text: str):
    # The option's text as the field's type, or None when it is not one.
    if info["choices"]:
        return text if text in info["choices"] else None
    try:
        value = float(text)
    except ValueError:
        return None
    if not math.isfinite(value):
        return None
    if info["type"] == "int":
        return int(value) if value.is_integer() else None
    return value


def _in_range(info: dict, value) -> bool:
    if info["choices"]:
        return True
    return not (
        (info["ge"] is not None and value < info["ge"])
        or (info["gt"] is not None and value <= info["gt"])
        or (info["le"] is not None and value > info["le"])
        or (info["lt"] is not None and value >= info["lt"])
    )


def _model_values(args, model_cls, aliases: dict[str, str]):
    """Build ``model_cls`` from the options given; a bad one raises naming the option."""

    values = {}
    for info in _scalar_fields(model_cls):
        text = getattr(args, info["name"], None)
        if text is None:
            continue
        value = _parse_value(info, text)
        if value is None or not _in_range(info, value):
            option = _option_names(info["name"], aliases)[0]
            raise CrystalStudioError(f"{option}: expected {_expected(info)}, found {text!r}")
        values[info["name"]] = value
    return model_cls(**values)


class _Progress:
    """One status line on stderr, rewritten in place on a terminal."""

    def __init__(self, quiet: bool):
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self.t0 = time.perf_counter()

    def update(self, frame) -> None:
        if self.quiet:
            return
        done = frame.samples / max(frame.total_samples, 1)
        bar = "#" * int(20 * done) + "-" * (20 - int(20 * done))
        line = (
            f"[{bar}] {frame.pass_name:7s} samples {frame.samples}/{frame.total_samples}"
            f"  {time.perf_counter() - self.t0:6.2f} s"
        )
        sys.stderr.write(("\r" + line) if self.tty else line + "\n")
        sys.stderr.flush()

    def done(self) -> None:
        if not self.quiet and self.tty:
            sys.stderr.write("\n")


def aov_path(output: str | os.PathLike, name: str) -> Path:
    """``OUT.png`` → ``OUT.NAME.npy``."""
    from .images import aov_path as path

    return path(output, name)


def _warm_up(groups: list[str], quiet: bool) -> None:
    """Load (or, on a fresh machine, compile) the renderer's kernels, saying so."""
    import renderer

    if not quiet:
        sys.stderr.write("loading renderer kernels (the first run compiles them) …")
        sys.stderr.flush()
    seconds = renderer.warm_up(groups)
    if not quiet:
        sys.stderr.write(f" {seconds:.1f} s\n")


def _render_scene(source: str, size: tuple[int, int] | None):
    """The scene ``render`` draws: a mesh file framed at ``size``, else a scene or preset."""
    from .api import load_scene
    from .framing import is_mesh_path, mesh_scene

    if is_mesh_path(source):
        w, h = size if size else (None, None)
        return mesh_scene(source, width=w, height=h)
    return load_scene(source)


def cmd_render(args) -> int:
    from .api import check_render, render_progressive
    from .images import check_render_output, save_render

    out = Path(args.output)
    aovs = list(dict.fromkeys(args.aov))
    check_render_output(out, aovs)  # format, folder, writable: before anything renders
    import renderer.warm

    from .compile import compile_scene, kernel_groups

    scene = _render_scene(args.scene, args.size)
    w, h = args.size if args.size else (None, None)
    w, h, n = check_render(scene, w, h, args.aa)  # the render limits (crystal_studio.budget)
    groups = kernel_groups(scene, aovs=bool(set(aovs) - {"depth"}))
    renderer.warm.start(groups)  # on a cold cache, other processes compile meanwhile
    inputs = compile_scene(scene)  # meshes, tangents, textures, generated maps
    _warm_up(groups, args.quiet)
    progress = _Progress(args.quiet)
    final = None
    for frame in render_progressive(scene, w, h, n, preview=False, inputs=inputs):
        progress.update(frame)
        final = frame
    progress.done()
    save_render(out, final.rgb, {name: final.aovs[name] for name in aovs}, alpha=final.alpha)
    if not args.quiet:
        print(f"wrote {out}", file=sys.stderr)
    return 0


def cmd_batch(args) -> int:
    if args.scheduler and args.workers:
        build_parser().error("--workers sizes the local cluster; it cannot go with --scheduler")
    from .batch.command import cmd_batch as run

    return run(args)


def cmd_mesh(args) -> int:
    return cmd_mesh_convert(args) if args.mesh_command == "convert" else cmd_mesh_inspect(args)


def cmd_mesh_convert(args) -> int:
    from .mesh import load_mesh
    from .mesh.meshjson import save_mesh_json
    from .mesh.tangents import tangent_frames

    src, out = Path(args.input), Path(args.output)
    if not src.exists():
        raise CrystalStudioError("no such file", source=src)
    if out.suffix.lower() != ".json":
        raise CrystalStudioError(f"unsupported output format '{out.suffix or '(none)'}'; "
                                 "expected .json", source=out)
    if not out.parent.exists():
        raise CrystalStudioError("output folder does not exist", source=out.parent)
    mesh = load_mesh(src)
    frames = tangent_frames(mesh, args.tangents or "mikktspace",
                            use_stored=args.tangents is None)
    save_mesh_json(out, mesh, frames)
    print(f"wrote {out} ({frames.mesh.vertex_count} vertices, {frames.mesh.triangle_count} "
          f"triangles, tangents {frames.mode}, fallback {frames.fallback_count})",
          file=sys.stderr)
    return 0


def cmd_mesh_inspect(args) -> int:
    from .mesh import load_mesh, mesh_stats
    from .mesh.tangents import tangent_frames, tangent_stats

    path = Path(args.input)
    if not path.exists():
        raise CrystalStudioError("no such file", source=path)
    mesh = load_mesh(path)
    stats = mesh_stats(mesh)
    stats.update(tangent_stats(mesh, tangent_frames(mesh, args.tangents)))
    if args.json:
        print(json.dumps(stats, indent=2))
        return 0
    lo, hi = stats["bounds"]["min"], stats["bounds"]["max"]
    rows = [
        ("file", stats.get("source") or path),
        ("vertices", stats["vertex_count"]),
        ("triangles", stats["triangle_count"]),
        ("bounds", f"[{', '.join(f'{v:g}' for v in lo)}] … [{', '.join(f'{v:g}' for v in hi)}]"),
        ("uvs", "yes" if stats["has_uvs"] else "no"),
        ("normals", "from file" if stats["has_normals"] else "computed"),
        ("degenerate triangles", stats["degenerate_triangles"]),
    ]
    if stats["has_uvs"]:
        rows.append(("degenerate UV triangles", stats["degenerate_uv_triangles"]))
    if stats.get("materials"):
        rows.append(("materials", ", ".join(stats["materials"])))
    rows += [
        ("watertight", "yes" if stats["watertight"] else "no"),
        ("boundary / non-manifold edges",
         f"{stats['boundary_edges']} / {stats['non_manifold_edges']}"),
        ("duplicate vertices", stats["duplicate_vertices"]),
    ]
    if stats["has_uvs"]:
        rows.append(("UV seam edges", stats["uv_seam_edges"]))
    rows += [
        ("tangents", f"{stats['tangent_mode']} (fallback at {stats['tangent_fallback_count']}"
                     f" vertices, {stats['tangent_split_vertices']} split)"),
        ("handedness flips", stats["handedness_flips"]),
    ]
    if stats["mirrored_uv_islands"] is not None:
        rows.append(("mirrored UV islands",
                     f"{stats['mirrored_uv_islands']} of {stats['uv_islands']}"))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    return 0


def cmd_texture_voronoi(args) -> int:
    from .textures import NORMAL_MAP_FORMATS, save_voronoi_map

    out = Path(args.output)
    if out.suffix.lower() not in NORMAL_MAP_FORMATS:
        raise CrystalStudioError(
            f"unsupported output format '{out.suffix}'; expected one of "
            f"{', '.join(sorted(NORMAL_MAP_FORMATS))}",
            source=out,
        )
    params = _model_values(args, _voronoi_model(), VORONOI_OPTIONS)
    if not out.parent.exists():
        raise CrystalStudioError("output folder does not exist", source=out.parent)
    t0 = time.perf_counter()
    save_voronoi_map(out, params)
    if not args.quiet:
        n = params.resolution
        print(f"wrote {out} ({n}×{n}, {time.perf_counter() - t0:.2f} s)", file=sys.stderr)
    return 0


def cmd_texture_noise(args) -> int:
    from .textures import save_noise_texture
    from .textures.noise import FORMATS

    out = Path(args.output)
    if out.suffix.lower() not in FORMATS:
        raise CrystalStudioError(
            f"unsupported output format '{out.suffix}'; expected one of "
            f"{', '.join(sorted(FORMATS))}",
            source=out,
        )
    params = _model_values(args, _noise_model(), NOISE_OPTIONS)
    if not out.parent.exists():
        raise CrystalStudioError("output folder does not exist", source=out.parent)
    t0 = time.perf_counter()
    save_noise_texture(out, params)
    if not args.quiet:
        n = params.resolution
        print(f"wrote {out} ({n}×{n}, {time.perf_counter() - t0:.2f} s)", file=sys.stderr)
    return 0


def cmd_texture(args) -> int:
    if args.texture_command == "noise":
        return cmd_texture_noise(args)
    return cmd_texture_voronoi(args)


def cmd_presets(args) -> int:
    from .presets import DEFAULT_PRESET, list_presets, preset_description

    names = list_presets()
    width = max((len(n) for n in names), default=0)
    for n in names:
        mark = " (default)" if n == DEFAULT_PRESET else ""
        print(f"{n:<{width}}  {preset_description(n)}{mark}")
    return 0


def cmd_schema(args) -> int:
    from .scene import scene_json_schema

    print(json.dumps(scene_json_schema(), indent=2))
    return 0


def cmd_open(args) -> int:
    """Open the studio window on a scene, mesh or preset (the default preset without one).

    The Qt layer is imported by name here, so ``crystal_studio`` itself never
    imports it (see the import contracts in pyproject.toml).
    """
    import importlib

    try:
        app = importlib.import_module("ui.app")
    except ImportError as exc:
        raise CrystalStudioError(
            f"the studio needs PySide6, pyvista and pyvistaqt ({exc}); "
            "`crystal-studio render` works without them"
        ) from None
    return int(app.run(args.path) or 0)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``crystal-studio`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or (argv[0] not in SUBCOMMANDS and not argv[0].startswith("-")):
        argv = ["open", *argv]
    args = build_parser().parse_args(argv)
    handlers = {
        "render": cmd_render,
        "batch": cmd_batch,
        "presets": cmd_presets,
        "schema": cmd_schema,
        "open": cmd_open,
        "mesh": cmd_mesh,
        "texture": cmd_texture,
    }
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            warnings.showwarning = _warn_line
            return handlers[args.command](args)
    except CrystalStudioError as e:
        print(f"crystal-studio: error: {e}", file=sys.stderr)
        return 1
    except MemoryError as e:  # past the estimates of crystal_studio.budget: still one line
        detail = " ".join(str(e).split())
        print(f"crystal-studio: error: out of memory{f' ({detail})' if detail else ''}; set "
              "CRYSTAL_STUDIO_MEMORY_BUDGET lower to have such renders refused up front",
              file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("crystal-studio: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (`| head`): stop quietly, as Unix tools do,
        # and keep Python from failing again when it flushes stdout at exit.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE
    except OSError as e:  # a path the system refuses (name too long, a loop...): one line
        print(f"crystal-studio: error: {_os_error_text(e)}", file=sys.stderr)
        return 1


def _os_error_text(e: OSError) -> str:
    """``PATH: reason`` with a path of hundreds of characters cut in the middle."""
    name = "" if e.filename is None else short_name(os.fsdecode(e.filename))
    reason = (e.strerror or str(e)).lower()
    return f"{name}: {reason}" if name else reason


def _warn_line(message, category, filename, lineno, file=None, line=None):
    print(f"crystal-studio: warning: {message}", file=sys.stderr)


if __name__ == "__main__":
    raise SystemExit(main())
