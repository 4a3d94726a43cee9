"""Run a benchmark script in this checkout and in another one, alternately, and compare.

For a before/after of a change: ``OTHER`` is a worktree of the earlier commit (``git
worktree add /tmp/before HEAD~3``). Each round runs the script once in each tree, in
alternating order, each in a fresh process on its own warm Numba cache (one untimed
run per tree first fills it), so both meet the same machine. The lines the script
prints that contain one of the ``--keep`` words are shown per run, and every number
on a line whose words match across the trees is summarised as the median per tree and
the ratio new / old.

    .venv/bin/python bench/side_by_side.py /tmp/before bench/bench_crystal.py [--rounds 3]
        [--keep ratio,median] [-- ARGS…]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_NUMBER = re.compile(r"-?\d+(?:\.\d+)?")


def run(tree: Path, script: str, args: list[str], cache: str) -> str:
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, str(tree / script), *args], cwd=tree, env=env,
                         capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{script} failed in {tree}:\n{out.stderr[-2000:]}")
    return out.stdout


_VERDICT = re.compile(r":\s*(NOT )?met\b|\b(ok|MISSED)\b")


def _key(line: str) -> str:
    # The line without its numbers and its verdict: the same line in either tree.
    return _VERDICT.sub("", _NUMBER.sub("#", line)).strip()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("other", type=Path, help="the other checkout (the 'old' tree)")
    ap.add_argument("script", help="a bench script, relative to each tree's root")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--keep", default="ratio,median", help="words of the lines to compare")
    ap.add_argument("args", nargs="*", help="arguments for the script (after --)")
    a = ap.parse_args(argv)
    keep = [w for w in a.keep.split(",") if w]
    trees = {"old": a.other.resolve(), "new": ROOT}
    with tempfile.TemporaryDirectory(prefix="cs-side-") as tmp:
        caches = {k: os.path.join(tmp, k) for k in trees}
        for k, tree in trees.items():  # fill each tree's cache, untimed
            run(tree, a.script, a.args, caches[k])
        lines: dict[str, dict[str, list[list[float]]]] = {"old": {}, "new": {}}
        for r in range(a.rounds):
            order = ("old", "new") if r % 2 == 0 else ("new", "old")
            for k in order:
                out = run(trees[k], a.script, a.args, caches[k])
                print(f"--- round {r + 1}, {k} ({trees[k]}), load {os.getloadavg()[0]:.1f}")
                for line in out.splitlines():
                    if any(w in line for w in keep):
                        print("   ", line)
                        nums = [float(x) for x in _NUMBER.findall(line)]
                        lines[k].setdefault(_key(line), []).append(nums)
    print("\nmedians over the rounds (old → new, new / old):")
    for key, runs_old in lines["old"].items():
        runs_new = lines["new"].get(key)
        if not runs_new:
            continue
        cols = []
        for i in range(min(len(runs_old[0]), len(runs_new[0]))):
            o = statistics.median(x[i] for x in runs_old if len(x) > i)
            n = statistics.median(x[i] for x in runs_new if len(x) > i)
            if o != n:
                cols.append(f"{o:g} → {n:g} ({n / o:.3f})" if o else f"{o:g} → {n:g}")
        if cols:
            print(f"  {key[:70]}\n      " + "; ".join(cols))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
