"""Run a batch on Dask: submit the frames not yet done, retry failures once, report progress.

:func:`run_batch` is the one entry point the CLI (``crystal-studio batch``) uses, and
the one a studio dialog should call from a worker thread: it takes a progress
callback and a cancel token and returns a :class:`BatchResult`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import os
import time
import traceback
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from renderer import CancelToken

from ..atomic import atomic_write_bytes
from .assemble import assemble_outputs, check_outputs
from .cluster import dask_client
from .errors import BatchError
from .manifest import prepare_outdir
from .plan import FrameJob, Plan, plan_batch
from .spec import BatchSpec, load_spec
from .task import FrameResult, register_cancel, render_frame

__all__ = ["BatchProgress", "BatchResult", "FrameFailure", "resolve_outdir", "run_batch"]

#: How often (seconds) the loop wakes to check the cancel token.
POLL = 0.1
#: After a cancel, how long to wait for in-process frames to stop (seconds).
STOP_WAIT = 30.0
#: Frames kept submitted at once: this many per worker thread, and at least MIN_WINDOW.
WINDOW_PER_THREAD = 4
MIN_WINDOW = 16
#: How often (seconds) the window is sized again to the workers the scheduler has.
WINDOW_RECHECK = 10.0


@dataclass(frozen=True)
class FrameFailure:
    """A frame that failed on every attempt."""

    index: int
    name: str
    label: str
    error: str  #: ``"ResourceError: …"``, one line
    attempts: int
    details: str = ""  #: the worker's traceback, for logs


@dataclass(frozen=True)
class BatchProgress:
    """A snapshot passed to the progress callback after each frame (and at the start)."""

    total: int
    rendered: int  #: rendered in this run
    skipped: int  #: already finished in the output folder (resume)
    failed: int
    retried: int  #: attempts that failed and were submitted again
    elapsed: float  #: seconds since the frames were submitted
    eta: float | None  #: seconds left, estimated from this run's rate (None before a frame)
    last: FrameResult | FrameFailure | None = None

    @property
    def finished(self) -> int:
        return self.rendered + self.skipped + self.failed

    @property
    def fraction(self) -> float:
        return self.finished / self.total if self.total else 1.0

    @property
    def frames_per_second(self) -> float | None:
        return self.rendered / self.elapsed if self.rendered and self.elapsed > 0 else None


@dataclass
class BatchResult:
    """What a batch did."""

    outdir: Path
    plan: Plan
    rendered: list[FrameResult] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)  #: file names resume kept
    failures: list[FrameFailure] = field(default_factory=list)
    cancelled: bool = False
    outputs: list[Path] = field(default_factory=list)  #: videos and contact sheet written
    seconds: float = 0.0  #: wall time of the whole run, cluster start included

    @property
    def ok(self) -> bool:
        """Every frame exists and nothing was cancelled."""
        return not self.failures and not self.cancelled


def resolve_outdir(spec: BatchSpec, outdir: str | os.PathLike | None) -> Path:
    """The output folder: ``outdir``, else the spec's ``output``, else beside the spec file.

    A spec ``turntable.json`` renders into ``turntable/`` next to it by default.
    """
    if outdir is not None:
        return Path(outdir)
    base = spec.base_dir or Path.cwd()
    if spec.output:
        return base / spec.output
    if spec.source:
        src = Path(spec.source)
        out = src.with_suffix("")
        return out if out != src else src.with_name(src.name + "_frames")
    raise BatchError("no output folder: pass one (-o OUTDIR) or set 'output' in the spec")


def _is_cancelled(cancel) -> bool:
    if cancel is None:
        return False
    flag = getattr(cancel, "cancelled", None)
    if flag is None and hasattr(cancel, "is_set"):
        flag = cancel.is_set()
    return bool(flag() if callable(flag) else flag)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def run_batch(
    spec,
    outdir: str | os.PathLike | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    processes: bool = False,
    client=None,
    render_threads: int | None = None,
    progress: Callable[[BatchProgress], None] | None = None,
    cancel=None,
    retries: int = 1,
    collect: bool = False,
    assemble: bool = True,
    base_dir: str | os.PathLike | None = None,
) -> BatchResult:
    """Render every frame of a batch that is not already done, then assemble its outputs.

    Parameters
    ----------
    spec : BatchSpec, path-like or dict
        The batch spec (see :mod:`crystal_studio.batch.spec`).
    outdir : path-like, optional
        Output folder (default: see :func:`resolve_outdir`). It receives
        ``frame_0001.png`` …, ``batch.json`` and any video and contact sheet.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running Dask scheduler, or its scheduler file (.json);
        default: start a LocalCluster.
    workers : int, optional
        Local cluster workers: frames rendered at once (default: one per core).
    processes : bool
        Local cluster of single-threaded worker processes (each renderer given
        cores / workers threads) instead of the default: task threads in this process
        (no process start-up, kernels already loaded; each frame keeps to cores /
        workers renderer threads). Frames are the same bit for bit either way.
    client : distributed.Client, optional
        Use this client (neither started nor closed here); overrides ``scheduler``.
    render_threads : int, optional
        Renderer threads each frame uses. Default: cores / workers on the local
        cluster in this process; each worker process's own otherwise (its
        ``CRYSTAL_STUDIO_THREADS``). Give it with a ``client`` of in-process workers.
    progress : callable, optional
        Called with a :class:`BatchProgress` in the calling thread: once at the start,
        after every frame, and when a failed frame is about to be tried again.
    cancel : CancelToken or threading.Event, optional
        When set, unfinished frames are cancelled and the call returns with
        ``result.cancelled``: frames rendering in this process (the default local
        cluster) stop within a wave and write nothing, the others are dropped with
        the cluster (or, on a scheduler given, finish on their worker); frames
        already written stay.
    retries : int
        Further attempts for a frame that fails (default 1); then it is reported in
        ``result.failures`` and the other frames go on.
    collect : bool
        Workers send PNG bytes back and this process writes them (for workers that
        do not share the output folder).
    assemble : bool
        Write the spec's videos and contact sheet once every frame exists.
    base_dir : path-like, optional
        For a dict spec, the folder its relative paths resolve against.

    Raises
    ------
    BatchError
        A bad spec or override (before anything renders), an output folder that
        cannot be written, or a scheduler that cannot be reached.
    """
    t_start = time.perf_counter()
    spec = load_spec(spec, base_dir=base_dir)  # the frame limit too: before any planning
    out = resolve_outdir(spec, outdir)
    check_outputs(spec, out)  # videos and sheet inside OUTDIR: before anything renders
    plan = plan_batch(spec)
    if plan.jobs and (spec.width is None or spec.height is None):
        check_outputs(spec, out, size=(plan.jobs[0].width, plan.jobs[0].height))
    todo, skipped = prepare_outdir(out, plan)
    result = BatchResult(outdir=out, plan=plan, skipped=[j.name for j in skipped])
    state = {"retried": 0, "t0": time.perf_counter()}

    def report(last=None) -> None:
        if progress is None:
            return
        elapsed = time.perf_counter() - state["t0"]
        n = len(result.rendered)
        left = len(plan.jobs) - n - len(result.skipped) - len(result.failures)
        progress(BatchProgress(
            total=len(plan.jobs), rendered=n, skipped=len(result.skipped),
            failed=len(result.failures), retried=state["retried"], elapsed=elapsed,
            eta=(elapsed / n * left) if n else None, last=last,
        ))

    if todo and not _is_cancelled(cancel):
        run = functools.partial(_run_on, todo=todo, out=out, result=result, state=state,
                                report=report, cancel=cancel, retries=retries,
                                collect=collect)
        if client is not None:
            run(client, threads=render_threads, in_process=False)
        else:
            with dask_client(scheduler, workers, processes=processes) as (c, mode):
                local = mode is not None and not mode.processes
                run(c, threads=render_threads or (mode.threads if mode else None),
                    in_process=local)
    elif todo:
        result.cancelled = True
    else:
        report()
    result.rendered.sort(key=lambda r: r.index)
    result.failures.sort(key=lambda f: f.index)
    if assemble and result.ok:
        result.outputs = assemble_outputs(out, plan)
    result.seconds = time.perf_counter() - t_start
    return result


def _run_on(client, *, threads: int | None, in_process: bool, todo: list[FrameJob],
            out: Path, result: BatchResult, state: dict, report, cancel, retries: int,
            collect: bool) -> None:
    run = uuid.uuid4().hex[:8]
    with register_cancel(run, CancelToken()) as token:
        _submit_and_wait(client, threads, in_process, run, token, todo, out, result, state,
                         report, cancel, retries, collect)


def _stop(client, in_process: bool, token: CancelToken, pending) -> None:
    """Cancel a batch: frames rendering in this process see ``token`` and end without
    writing (waited for, so no render outlives the call); the rest are cancelled."""
    from distributed import wait

    token.cancel()
    if in_process:
        with contextlib.suppress(TimeoutError):
            wait(list(pending), timeout=STOP_WAIT)
    client.cancel(list(pending))


def _window(client) -> int:
    """How many frames to keep submitted at once: enough to keep every worker thread busy
    (and the next frames queued), few enough that memory does not grow with the batch."""
    try:
        threads = sum(client.nthreads().values())
    except Exception:  # noqa: BLE001 - a scheduler that does not say: the floor
        threads = 0
    return max(MIN_WINDOW, WINDOW_PER_THREAD * threads)


def _submit_and_wait(client, threads: int | None, in_process: bool, run: str,
                     token: CancelToken, todo: list[FrameJob], out: Path,
                     result: BatchResult, state: dict, report, cancel, retries: int,
                     collect: bool) -> None:
    """Submit the frames a window at a time and handle each as it completes.

    Memory is flat in the frame count: at most :func:`_window` futures exist at once,
    each is dropped (and with it the scheduler's task and its result) as soon as it is
    handled, and a collected PNG is written the moment it arrives. Completion comes
    through one ``as_completed`` (one waiter a future; ``distributed.wait`` with
    FIRST_COMPLETED, called in a loop, leaves a waiter per pending future behind at every
    call, which grew without bound on long batches).
    """
    from distributed import as_completed

    target = None if collect else os.fspath(out.resolve())
    completed = as_completed(loop=client.loop)

    def submit(job: FrameJob, attempt: int):
        fut = client.submit(render_frame, job, target, threads=threads, run=run, pure=False,
                            key=f"crystal-studio-frame-{run}-{job.index}-{attempt}")
        pending[fut.key] = (fut, job, attempt)
        completed.add(fut)
        return fut

    state["t0"] = time.perf_counter()
    report()
    pending: dict[str, tuple] = {}
    jobs = iter(todo)
    window = _window(client)
    checked = time.monotonic()

    def fill() -> None:
        nonlocal window, checked
        if time.monotonic() - checked > WINDOW_RECHECK:  # workers that joined meanwhile
            window, checked = _window(client), time.monotonic()
        while len(pending) < window:
            job = next(jobs, None)
            if job is None:
                return
            submit(job, 1)

    with client.as_current():
        fill()
        while pending:
            if _is_cancelled(cancel):
                _stop(client, in_process, token, [f for f, _, _ in pending.values()])
                pending.clear()
                result.cancelled = True
                return
            if not completed.has_ready():
                with completed.thread_condition:  # notified as a future completes
                    completed.thread_condition.wait(timeout=POLL)
            for fut in completed.next_batch(block=False):
                entry = pending.pop(fut.key, None)
                if entry is None or entry[0] is not fut:
                    continue  # not ours any more (cannot happen with unique keys)
                _, job, attempt = entry
                outcome = _outcome(fut, job, out)
                del fut, entry  # ours: once the batch list goes too, the scheduler forgets it
                if isinstance(outcome, FrameResult):
                    result.rendered.append(outcome)
                    report(outcome)
                elif attempt <= retries:
                    state["retried"] += 1
                    report()  # before the new attempt is submitted
                    submit(job, attempt + 1)
                else:
                    error, details = outcome
                    failure = FrameFailure(index=job.index, name=job.name, label=job.label,
                                           error=error, attempts=attempt, details=details)
                    result.failures.append(failure)
                    report(failure)
            fill()


def _outcome(fut, job: FrameJob, out: Path):
    """A finished future's FrameResult (its collected PNG written), or (error, details)."""
    if fut.status == "finished":
        res = fut.result()
        if res.png is not None:
            _write(out / job.name, res.png)
            res = dataclasses.replace(res, png=None)
        return res
    if fut.status == "cancelled":
        return "CancelledError: the scheduler cancelled the frame", ""
    exc = fut.exception()
    details = "".join(traceback.format_exception(type(exc), exc, fut.traceback()))
    return _one_line(exc), details


def _write(path: Path, data: bytes) -> None:
    try:
        atomic_write_bytes(path, data)
    except OSError as exc:
        raise BatchError(f"cannot write: {exc.strerror or exc}", source=path) from None
