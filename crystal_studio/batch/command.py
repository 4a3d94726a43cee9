"""``crystal-studio batch SPEC.json``: the progress bar and the report of the CLI."""

from __future__ import annotations

import sys
import time

from .runner import BatchProgress, FrameFailure, run_batch

__all__ = ["ProgressBar", "cmd_batch", "format_eta"]


def format_eta(seconds: float | None) -> str:
    """``0:42``, ``1:02:03`` or ``--:--`` when not known yet."""
    if seconds is None:
        return "--:--"
    s = int(round(seconds))
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class ProgressBar:
    """Frames done, rate and ETA on stderr: one line rewritten in place on a terminal,
    else a line at most every ``every`` seconds (and for each failure)."""

    def __init__(self, quiet: bool = False, stream=None, every: float = 5.0):
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.every = every
        self._last = -float("inf")

    def __call__(self, p: BatchProgress) -> None:
        if self.quiet:
            return
        if isinstance(p.last, FrameFailure):
            self._clear()
            self.stream.write(f"crystal-studio: warning: frame {p.last.name} failed "
                              f"({p.last.attempts} attempts): {p.last.error}\n")
        done = int(30 * p.fraction)
        rate = p.frames_per_second
        extra = "".join(f", {n} {what}" for n, what in
                        ((p.skipped, "skipped"), (p.failed, "failed"), (p.retried, "retried"))
                        if n)
        line = (f"[{'#' * done}{'-' * (30 - done)}] {p.finished}/{p.total} frames{extra}  "
                f"{f'{rate:.2f}' if rate else '-'} frames/s  ETA {format_eta(p.eta)}")
        now = time.monotonic()
        if self.tty:
            self.stream.write("\r\x1b[K" + line)
        elif now - self._last >= self.every or p.finished == p.total:
            self.stream.write(line + "\n")
            self._last = now
        self.stream.flush()

    def _clear(self) -> None:
        if self.tty:
            self.stream.write("\r\x1b[K")

    def done(self) -> None:
        if not self.quiet and self.tty:
            self.stream.write("\n")


def cmd_batch(args) -> int:
    """Run the batch; exit 0 when every frame exists, 1 when some failed."""
    bar = ProgressBar(args.quiet)
    if not args.quiet:
        kind = "worker processes" if args.processes else "render threads"
        where = args.scheduler or (f"a local cluster of {args.workers} {kind}" if args.workers
                                   else f"a local cluster ({kind})")
        print(f"batch {args.spec} on {where} …", file=sys.stderr)
    try:
        result = run_batch(args.spec, args.output, scheduler=args.scheduler,
                           workers=args.workers, processes=args.processes, progress=bar,
                           retries=args.retries, collect=args.collect)
    finally:
        bar.done()
    total = len(result.plan.jobs)
    for f in result.failures:
        print(f"crystal-studio: error: frame {f.name} ({f.label}) failed after {f.attempts} "
              f"attempts: {f.error}", file=sys.stderr)
    if not args.quiet:
        print(f"{len(result.rendered)} rendered, {len(result.skipped)} skipped, "
              f"{len(result.failures)} failed of {total} frames in {result.outdir} "
              f"({result.seconds:.1f} s)", file=sys.stderr)
        for path in result.outputs:
            print(f"wrote {path}", file=sys.stderr)
    if result.failures:
        if result.plan.spec.video or result.plan.spec.sheet():
            print("crystal-studio: error: videos and contact sheet not written: "
                  f"{len(result.failures)} of {total} frames failed; run again to retry them",
                  file=sys.stderr)
        return 1
    return 0
