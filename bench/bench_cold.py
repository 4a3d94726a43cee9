"""Cold start per preset: a new user's first image on an empty Numba cache.

For each bundled preset, a new process with an empty ``NUMBA_CACHE_DIR`` (and an
empty texture cache) runs

    crystal-studio render PRESET -o X.png --size 400x300 --aa 1

and the script prints its wall time, CPU time (user + system, the warm-up child
included) and peak RSS (the largest process of the tree: ``wait4`` reports the
maximum over the process and the children it waited for). The renderer records
every compile of both processes (``CRYSTAL_STUDIO_COMPILE_LOG``); a table per
kernel follows: compile seconds (own, callees' compiles excluded) and the
optimised LLVM IR's instruction count.

Goals (issue 18), 2 cores: every preset ≤ 30 s wall and ≤ 1.5 GiB peak RSS.

    .venv/bin/python bench/bench_cold.py [--presets a,b] [--json OUT.json] [--kernels 25]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = Path(sys.executable).with_name("crystal-studio")
GOAL_S = 30.0
GOAL_GIB = 1.5


def cold_render(preset: str, size: str, aa: int, tmp: str) -> dict:
    """One cold render in a fresh process tree; its figures and compile records."""
    log = os.path.join(tmp, "log")
    env = dict(
        os.environ,
        NUMBA_CACHE_DIR=os.path.join(tmp, "numba"),
        CRYSTAL_STUDIO_TEXTURE_CACHE=os.path.join(tmp, "textures"),
        CRYSTAL_STUDIO_COMPILE_LOG=log,
    )
    out = os.path.join(tmp, f"{preset}.png")
    cmd = [str(CLI), "render", preset, "-o", out, "--size", size, "--aa", str(aa), "--quiet"]
    t0 = time.perf_counter()
    pid = os.posix_spawn(cmd[0], cmd, env)
    _, status, ru = os.wait4(pid, 0)
    wall = time.perf_counter() - t0
    compiles = []
    for p in sorted(Path(log).glob("compile-*.jsonl")) if os.path.isdir(log) else []:
        lines = [json.loads(line) for line in p.read_text().splitlines() if line.strip()]
        argv0 = (lines[0]["argv"] or [""])[0]  # "-m" while `python -m renderer.warm` imports
        child = argv0 == "-m" or argv0.endswith("warm.py")
        for c in lines[1:]:
            c["process"] = "child" if child else "main"
            compiles.append(c)
    return {
        "preset": preset,
        "exit": os.waitstatus_to_exitcode(status),
        "wall_s": wall,
        "cpu_s": ru.ru_utime + ru.ru_stime,
        "peak_rss_gib": ru.ru_maxrss / 2**20,  # KiB on Linux
        "compile_s": sum(c["own_seconds"] for c in compiles),
        "compiles": compiles,
    }


def _presets() -> list[str]:
    sys.path.insert(0, str(ROOT))
    from crystal_studio.presets import list_presets

    return list_presets()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", help="comma-separated names (default: every bundled preset)")
    ap.add_argument("--size", default="400x300")
    ap.add_argument("--aa", type=int, default=1)
    ap.add_argument("--kernels", type=int, default=25, help="rows of the per-kernel table")
    ap.add_argument("--json", help="also write every figure to this file")
    args = ap.parse_args(argv)
    names = args.presets.split(",") if args.presets else _presets()
    print(f"cold render, {args.size}, --aa {args.aa}, {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.1f}", flush=True)
    print(f"{'preset':18s} {'wall s':>7s} {'cpu s':>7s} {'peak GiB':>8s} {'compile s':>9s}"
          f"  goal ≤ {GOAL_S:.0f} s, ≤ {GOAL_GIB} GiB", flush=True)
    results = []
    for name in names:
        with tempfile.TemporaryDirectory(prefix="cs-cold-") as tmp:
            r = cold_render(name, args.size, args.aa, tmp)
        results.append(r)
        ok = r["exit"] == 0 and r["wall_s"] <= GOAL_S and r["peak_rss_gib"] <= GOAL_GIB
        note = "" if r["exit"] == 0 else f"  EXIT {r['exit']}"
        print(f"{name:18s} {r['wall_s']:7.1f} {r['cpu_s']:7.1f} {r['peak_rss_gib']:8.2f} "
              f"{r['compile_s']:9.1f}  {'ok' if ok else 'MISSED'}{note}", flush=True)
    walls = [r["wall_s"] for r in results]
    print(f"worst wall {max(walls):.1f} s ({results[walls.index(max(walls))]['preset']}), "
          f"worst peak {max(r['peak_rss_gib'] for r in results):.2f} GiB, "
          f"load at the end {os.getloadavg()[0]:.1f}")

    # Per kernel: the largest compile of each over all presets (every preset compiles
    # the kernels it needs from scratch, so a kernel's cost is the same in each).
    worst: dict = defaultdict(lambda: {"own_seconds": 0.0})
    used: dict = defaultdict(set)
    for r in results:
        for c in r["compiles"]:
            key = c["kernel"]
            used[key].add(r["preset"])
            if c["own_seconds"] > worst[key]["own_seconds"]:
                worst[key] = c
    rows = sorted(worst.items(), key=lambda kv: -kv[1]["own_seconds"])
    print(f"\nper kernel (largest compile over the presets; {len(rows)} kernels compiled)")
    print(f"{'kernel':56s} {'own s':>6s} {'IR instr':>9s} {'proc':>5s} presets")
    for key, c in rows[: args.kernels]:
        print(f"{key[-56:]:56s} {c['own_seconds']:6.1f} {c.get('ir_lines', 0):9d} "
              f"{c['process']:>5s} {len(used[key])}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
