"""A record of every Numba compile of this process, for ``bench/bench_cold.py``.

Off unless ``CRYSTAL_STUDIO_COMPILE_LOG`` names a folder (renderer.config then
installs it before Numba compiles anything). Each process, the warm-up child
included, appends to ``compile-<pid>.jsonl`` there as it goes (a child stopped
half-way keeps what it finished): a first line with its ``argv``, then one line per
compiled signature, with

- ``seconds``: wall time of the compile, callees compiled meanwhile included;
- ``own_seconds``: the same less the callees' compiles (so the column sums to the
  total compile time);
- ``ir_lines``: instructions in the function's optimised LLVM module (its own body
  and whatever LLVM inlined into it).

Cache loads are not compiles and do not appear.
"""

from __future__ import annotations

import json
import os
import sys
import time


def _ir_instructions(text: str) -> int:
    # Lines inside function bodies that are neither labels nor comments nor braces.
    n = 0
    inside = False
    for line in text.splitlines():
        if line.startswith("define "):
            inside = True
        elif line.startswith("}"):
            inside = False
        elif inside and line.startswith("  ") and not line.lstrip().startswith(";"):
            n += 1
    return n


def install(folder: str) -> None:
    """Append a line per compile of this process to ``folder``/compile-<pid>.jsonl."""
    from numba.core import event

    os.makedirs(folder, exist_ok=True)
    log = open(os.path.join(folder, f"compile-{os.getpid()}.jsonl"), "a")  # noqa: SIM115
    log.write(json.dumps({"argv": sys.argv, "pid": os.getpid()}) + "\n")
    log.flush()
    stack: list[list] = []

    class _Listener(event.Listener):
        def on_start(self, ev):
            stack.append([time.perf_counter(), 0.0])

        def on_end(self, ev):
            t0, child = stack.pop()
            dt = time.perf_counter() - t0
            disp = ev.data["dispatcher"]
            args = tuple(ev.data["args"])
            rec = {
                "kernel": f"{disp.py_func.__module__}.{disp.py_func.__qualname__}",
                "signature": ", ".join(str(a) for a in args)[:300],
                "seconds": dt,
                "own_seconds": dt - child,
                "depth": len(stack),
            }
            cres = disp.overloads.get(args)
            if cres is not None:
                try:
                    rec["ir_lines"] = _ir_instructions(cres.library.get_llvm_str())
                except Exception:  # a library without its module (should not happen)
                    pass
            log.write(json.dumps(rec) + "\n")
            log.flush()
            if stack:  # the caller's own time excludes this compile and its measuring
                stack[-1][1] += time.perf_counter() - t0

    event.register("numba:compile", _Listener())
