"""Background work of the studio: renders, kernel compiles and small jobs, newest first.

- :class:`LatestLoop`: the one "latest request wins" loop — a QThread handling the newest
  submitted item; an item not yet started is dropped when a newer one arrives.
- :class:`RenderWorker` (a LatestLoop): renders the newest requested scene with
  ``render_progressive``. Frames cross to the GUI thread through a queued signal as
  :class:`RenderedFrame` objects holding a *copied* QImage (no widget or VTK call ever
  happens here). A scene whose kernels are not compiled yet waits for them *without*
  holding up a newer request (``kernelsPending``), and a request during a drag lets the
  running render show its coarse frame first (``throttle_s``).
- :class:`KernelCompiler`: one background thread compiling the renderer's kernel groups
  in child processes, the groups a render waits for first, then every group the bundled
  presets use; quitting kills the children at once.
- :class:`LatestWorker` (a LatestLoop): runs submitted callables; :class:`FunctionThread`
  runs one.
"""

from __future__ import annotations

import atexit
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import weakref
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
from PySide6.QtCore import QThread, QTimer, Signal
from PySide6.QtGui import QImage

from crystal_studio.errors import CrystalStudioError
from crystal_studio.scene import Scene
from renderer import CancelToken
from renderer.color import to_srgb8

#: Every worker thread ever started (tests check that none outlives its window).
LIVE_THREADS: weakref.WeakSet = weakref.WeakSet()

#: What each kernel group (renderer.warm.GROUPS) compiles, in a user's words.
GROUP_WORDS = {
    "frame": "rasterizer",
    "shade": "surface shader",
    "shadows": "shadow maps",
    "noise": "marble/wood noise shader",
    "crystal": "crystal shader",
    "toon": "toon shader",
    "aovs": "pixel readout (depth, normal, object id)",
    "voronoi": "Voronoi facet baker",
}

#: During a drag a new request lets the running render go on until it has shown its
#: first (coarse) frame, or this long, whichever comes first (the studio's setting).
DRAG_THROTTLE_S = 0.2
#: The longest a newer request waits for a slow coarse frame (see RenderWorker.throttle_s).
MAX_COARSE_WAIT_S = 2.0


def group_words(groups: Iterable[str]) -> str:
    """``["noise"]`` → "marble/wood noise shader"; several are joined with "and"."""
    words = [GROUP_WORDS.get(g, g) for g in groups]
    if len(words) < 2:
        return "".join(words)
    return ", ".join(words[:-1]) + " and " + words[-1]


def rgb_to_qimage(rgb: np.ndarray) -> QImage:
    """Linear float32 H×W×3 → an sRGB QImage that owns its pixels (safe across threads)."""
    a = np.ascontiguousarray(to_srgb8(np.clip(rgb, 0.0, 1.0)))
    h, w, _ = a.shape
    return QImage(a.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()


@dataclass
class RenderJob:
    scene: Scene
    width: int
    height: int
    samples: int
    generation: int


@dataclass
class RenderedFrame:
    """One progressive frame, ready for the GUI thread."""

    image: QImage
    rgb: np.ndarray
    pass_name: str
    samples: int
    total_samples: int
    elapsed_ms: float
    final: bool
    generation: int
    #: The render's AOVs (depth, normal, shadow, object_id), computed when first read
    #: (see :class:`renderer.frame.AOVs`); empty for the coarse preview pass.
    aovs: Mapping = field(default_factory=dict)


# --- the one "latest request wins" loop --------------------------------------------------


class LatestLoop(QThread):
    """A QThread that handles the newest submitted item, one at a time.

    :meth:`_submit` replaces an item not yet started (it is dropped); the running one
    goes on unless the subclass stops it. Subclasses implement :meth:`_handle` and may
    add :meth:`_begin` (once, first in the thread) and :meth:`_on_halt` (under the lock,
    when :meth:`stop` is called).
    """

    def __init__(self, parent=None):
        super().__init__(parent)
        self._cond = threading.Condition()
        self._pending = None
        self._stop = False
        self._running = False
        LIVE_THREADS.add(self)

    # --- any thread ------------------------------------------------------------------

    def _submit(self, item) -> None:
        with self._cond:
            self._pending = item
            self._cond.notify_all()

    def _wake(self) -> None:
        """Wake a wait in the loop (something it waits for may have changed)."""
        with self._cond:
            self._cond.notify_all()

    @property
    def busy(self) -> bool:
        """An item is pending or being handled."""
        with self._cond:
            return self._pending is not None or self._running

    def stop(self, timeout_ms: int = 10000) -> bool:
        """Drop what is pending, end the thread and wait for it (before the window goes)."""
        with self._cond:
            self._stop = True
            self._pending = None
            self._on_halt()
            self._cond.notify_all()
        if self.isRunning():
            return self.wait(timeout_ms)
        return True

    def _on_halt(self) -> None:
        """Called under the lock by :meth:`stop` (cancel what runs)."""

    # --- the thread ------------------------------------------------------------------

    def _newer(self) -> bool:
        """(Under the lock.) A newer item waits, or the loop is stopping."""
        return self._pending is not None or self._stop

    def _take(self):
        with self._cond:
            while self._pending is None and not self._stop:
                self._cond.wait()
            if self._stop:
                return None
            item, self._pending = self._pending, None
            self._running = True
            return item

    def run(self) -> None:
        self._begin()
        while (item := self._take()) is not None:
            try:
                self._handle(item)
            finally:
                with self._cond:
                    self._running = False

    def _begin(self) -> None:
        """Runs once in the thread before the first item."""

    def _handle(self, item) -> None:
        raise NotImplementedError


# --- kernel compiles ---------------------------------------------------------------------


def bundled_groups() -> list[str]:
    """Every kernel group a bundled preset's render needs, then the readout's ("aovs")."""
    from crystal_studio.api import load_scene
    from crystal_studio.compile import kernel_groups
    from crystal_studio.presets import list_presets

    out = {"aovs": None}  # the readout, first: any hover over the render needs it
    for name in list_presets():
        try:
            out.update(dict.fromkeys(kernel_groups(load_scene(name))))
        except CrystalStudioError:
            continue
    return list(out)


def _partial_marker(group: str, env: Mapping | None = None) -> str:
    # In the Numba cache folder the compile writes to (this version's, as renderer.config
    # stamps it): a compile of ``group`` began and has not finished. renderer.warm.cached()
    # looks at the group's first kernel only, so a compile killed half-way (the studio
    # quit) would otherwise pass for a finished one at the next start.
    from renderer import config

    base = os.environ["NUMBA_CACHE_DIR"] if env is None else env.get("NUMBA_CACHE_DIR")
    folder = config._cache_dir(os.path.abspath(base or config._default_cache_dir()),
                               config._STAMP)
    os.makedirs(folder, exist_ok=True)
    return os.path.join(folder, f"warm-{group}.partial")


def group_cached(group: str) -> bool:
    """Is every kernel of ``group`` in Numba's cache (a render loads it in milliseconds)?"""
    import renderer.warm as warm

    return warm.cached(group) and not os.path.exists(_partial_marker(group))


class ChildCompile:
    """``python -m renderer.warm`` compiling one group into the cache, in its own process.

    ``background``: at a lower priority (the child renices itself), leaving the cores to
    renders. ``poll()`` / ``kill()`` as :class:`subprocess.Popen`'s; the group's partial
    marker is removed once the child succeeds.
    """

    def __init__(self, group: str, background: bool, folder: str,
                 env: Mapping | None = None):
        import renderer.warm as warm

        self.group = group
        self.marker = _partial_marker(group, env)
        with open(self.marker, "w"):
            pass
        own = tempfile.mkdtemp(prefix=f"{group}-", dir=folder)  # its claims, its own
        self.log = os.path.join(own, "child.log")
        args = [sys.executable, "-m", "renderer.warm", own]
        args += ["--", group] if background else [group]
        with open(self.log, "wb") as log:
            self.proc = subprocess.Popen(args, cwd=warm._PACKAGE_ROOT, env=env,
                                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                         stderr=log)

    def poll(self) -> int | None:
        rc = self.proc.poll()
        if rc == 0 and os.path.exists(self.marker):
            try:
                os.remove(self.marker)
            except OSError:
                pass
        return rc

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            try:
                self.proc.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                pass

    def error(self) -> str:
        """The last line the child wrote (why it failed)."""
        try:
            with open(self.log, "rb") as f:
                tail = f.read().decode(errors="replace").strip().splitlines()[-1:]
        except OSError:
            tail = []
        return tail[0] if tail else f"exit {self.proc.returncode}"


@dataclass
class _Compile:
    group: str
    proc: object
    since: float
    background: bool
    preempted: bool = False


class KernelCompiler:
    """Compiles the renderer's kernel groups in the background, the ones wanted now first.

    One daemon thread runs at most ``jobs`` compiles at once, each a child process
    (:class:`ChildCompile`) writing into Numba's cache, which a render then loads in
    milliseconds. Groups a render waits for (:meth:`want`) go ahead of the background
    ones (``background`` of :meth:`start`); a background compile is stopped (and redone
    later) to make room for them. :meth:`stop` kills the children and returns at once.

    Parameters
    ----------
    start_compile : callable, optional
        ``start_compile(group, background)`` begins compiling ``group`` and returns an
        object with ``poll()`` (None while it runs, else the exit status) and ``kill()``.
        Default: a :class:`ChildCompile`. This is the seam where a test holds a compile.
    is_cached : callable, optional
        ``is_cached(group) -> bool`` (default :func:`group_cached`).
    jobs : int, optional
        Compiles at once (default: 2 with two or more renderer threads, else 1).
    env : mapping, optional
        The children's environment (default: this process's).
    """

    def __init__(self, *, start_compile: Callable | None = None,
                 is_cached: Callable[[str], bool] | None = None, jobs: int | None = None,
                 env: Mapping | None = None):
        self._start_compile = start_compile or self.start_child
        self._is_cached = is_cached or group_cached
        self._jobs = jobs
        self._env = None if env is None else dict(env)
        self._cond = threading.Condition()
        self._checked: set[str] = set()
        self._ready: set[str] = set()
        self._urgent: list[str] = []
        self._background: list[str] = []
        self._running: dict[str, _Compile] = {}
        self._wanted_at: dict[str, float] = {}
        self._listeners: list[Callable[[], None]] = []
        self._thread: threading.Thread | None = None
        self._stopped = False
        self._held = False  # background compiles wait (see hold_background)
        self._folder: str | None = None
        #: (group, seconds) of each compile that finished; failures: group → message.
        self.compiled: list[tuple[str, float]] = []
        self.failures: dict[str, str] = {}
        #: ``on_all_ready(message)``: once, when every background group is ready.
        self.on_all_ready: Callable[[str], None] | None = None

    # --- any thread ------------------------------------------------------------------

    def hold_background(self, held: bool = True) -> None:
        """Keep background compiles from starting (True) or let them go (False).

        The studio holds them until its first final frame: on two cores they would
        otherwise take a core from the first render's own compiles and passes.
        """
        with self._cond:
            self._held = held
            self._cond.notify_all()

    def add_listener(self, fn: Callable[[], None]) -> None:
        """``fn()`` is called (from the compile thread) whenever a compile ends."""
        self._listeners.append(fn)

    def start(self, background: Iterable[str] | Callable[[], Iterable[str]] = ()) -> None:
        """Start the compile thread; it then compiles ``background`` (or what that callable
        returns, worked out in the thread) after whatever :meth:`want` asks for."""
        with self._cond:
            if self._thread is not None or self._stopped:
                return
            self._thread = threading.Thread(target=self._run, args=(background,),
                                             name="kernel-compiler", daemon=True)
            self._thread.start()
        atexit.register(self.stop)

    def want(self, groups: Iterable[str]) -> None:
        """A render waits for ``groups``: compile those not ready before anything else."""
        groups = [g for g in dict.fromkeys(groups) if not self.ready(g)]
        now = time.monotonic()
        with self._cond:
            for g in groups:
                self._wanted_at.setdefault(g, now)
                if g in self._running:
                    self._running[g].background = False  # never stopped to make room
            todo = [g for g in groups if g not in self._running and g not in self._ready]
            self._background = [g for g in self._background if g not in todo]
            self._urgent = todo + [g for g in self._urgent if g not in todo]
            self._cond.notify_all()

    def ready(self, group: str) -> bool:
        """Is ``group`` compiled (in the cache, or failed to compile here: the render then
        compiles it itself and says so if it cannot)?"""
        if group not in self._checked:
            cached = self._is_cached(group)  # outside the lock: imports Numba the first time
            with self._cond:
                self._checked.add(group)
                if cached:
                    self._ready.add(group)
        with self._cond:
            return group in self._ready

    def missing(self, groups: Iterable[str]) -> list[tuple[str, float]]:
        """``(group, since)`` of each group of ``groups`` not ready, in order; ``since`` is
        when its compile began (or, while it waits for a free slot, when it was wanted)."""
        todo = [g for g in dict.fromkeys(groups) if not self.ready(g)]
        now = time.monotonic()
        with self._cond:
            return [(g, self._running[g].since if g in self._running
                     else self._wanted_at.get(g, now)) for g in todo]

    def pids(self) -> list[int]:
        """Process ids of the child compiles running now."""
        with self._cond:
            return [c.proc.proc.pid for c in self._running.values()
                    if isinstance(c.proc, ChildCompile)]

    def stop(self) -> None:
        """Kill the running compiles and end the thread; returns at once (the thread is a
        daemon; a killed compile leaves its group marked partial for the next start)."""
        with self._cond:
            self._stopped = True
            running = list(self._running.values())
            self._running.clear()
            self._urgent.clear()
            self._background.clear()
            self._cond.notify_all()
            # Drop what refers to the worker and its window (atexit would keep them).
            self._listeners.clear()
            self.on_all_ready = None
        atexit.unregister(self.stop)
        for c in running:
            try:
                c.proc.kill()
            except OSError:
                pass
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)
            self._folder = None

    # --- the compile thread ----------------------------------------------------------

    def start_child(self, group: str, background: bool) -> ChildCompile:
        """The default compile: a child process (:class:`ChildCompile`)."""
        if self._folder is None:
            self._folder = tempfile.mkdtemp(prefix="cs-compile-")
        return ChildCompile(group, background, self._folder, self._env)

    def _slots(self) -> int:
        if self._jobs is None:
            from renderer.threads import N_THREADS

            self._jobs = 2 if N_THREADS >= 2 else 1
        return self._jobs

    def _run(self, background) -> None:
        t0 = time.monotonic()
        try:
            groups = list(background() if callable(background) else background)
        except Exception:  # a preset that cannot be read: warm what the renders ask for
            traceback.print_exc()
            groups = []
        groups = [g for g in groups if not self.ready(g)]
        announced = False
        note: str | None = None  # the "all ready" line, to hand out
        with self._cond:
            self._background += [g for g in groups
                                 if g not in self._urgent and g not in self._running]
        while True:
            ended = []
            with self._cond:
                if self._stopped:
                    return
                self._fill(self._slots())
                if not self._running and not self._urgent and self._background \
                        and self._held:
                    self._cond.wait()  # until released, wanted or stopped
                    continue
                if not self._running and not self._urgent and not self._background:
                    if not announced:
                        announced = True
                        note = self._summary(time.monotonic() - t0)
                    else:
                        self._cond.wait()
                        continue
                else:
                    self._cond.wait(0.05)
                    ended = self._reap()
            try:  # (a listener of a window just closed may be gone: RuntimeError)
                if ended:
                    for fn in list(self._listeners):
                        fn()
                elif note is not None:
                    notify, text, note = self.on_all_ready, note, None
                    if notify is not None:
                        notify(text)
            except RuntimeError:
                pass

    def _fill(self, slots: int) -> None:
        # (Under the lock.) Start compiles, wanted groups first; stop a background compile
        # to make room for a wanted group.
        while (self._urgent or (self._background and not self._held)) \
                and len(self._running) < slots:
            urgent = bool(self._urgent)
            g = (self._urgent if urgent else self._background).pop(0)
            if g in self._ready or g in self._running:
                continue
            try:
                proc = self._start_compile(g, not urgent)
            except Exception as exc:  # cannot start one: the render compiles it itself
                self._fail(g, f"{type(exc).__name__}: {exc}")
                continue
            self._running[g] = _Compile(g, proc, time.monotonic(), not urgent)
        if self._urgent and len(self._running) >= slots:
            victims = [c for c in self._running.values() if c.background and not c.preempted]
            if victims:
                c = max(victims, key=lambda c: c.since)  # the youngest loses least
                c.preempted = True
                c.proc.kill()

    def _reap(self) -> list[str]:
        # (Under the lock.) Collect the compiles that ended.
        ended = []
        for g, c in list(self._running.items()):
            rc = c.proc.poll()
            if rc is None:
                continue
            del self._running[g]
            ended.append(g)
            if rc == 0:
                self._ready.add(g)
                self.compiled.append((g, time.monotonic() - c.since))
            elif c.preempted:
                self._background.insert(0, g)  # again later (what it compiled is kept)
            else:
                error = getattr(c.proc, "error", None)
                self._fail(g, error() if error is not None else f"exit {rc}")
        return ended

    def _fail(self, group: str, message: str) -> None:
        self.failures[group] = message
        self._ready.add(group)  # nothing left to wait for: the render compiles it itself

    def _summary(self, seconds: float) -> str:
        done = [g for g, _ in self.compiled]
        text = (f"renderer kernels ready for every bundled preset ({len(self._ready)} groups"
                + (f"; {len(done)} compiled in the background in {seconds:.1f} s: "
                   f"{', '.join(done)}" if done else "; all were in the cache") + ")")
        if self.failures:
            text += "; could not compile in a second process (the render compiles them: "
            text += "; ".join(f"{g}: {m}" for g, m in self.failures.items()) + ")"
        return text


#: Makes each RenderWorker's compiler (tests replace it to hold a compile).
def make_compiler() -> KernelCompiler:
    return KernelCompiler()


# --- renders -----------------------------------------------------------------------------


class RenderWorker(LatestLoop):
    """Renders the newest requested scene progressively in its own thread.

    A request cancels the running render — at once, or, with ``throttle_s``, once that
    render has shown its first (coarse) frame or run ``throttle_s`` seconds, so that a
    continuous drag still shows coarse frames. A scene whose kernel groups are not
    compiled waits for them (they compile in the background, :class:`KernelCompiler`)
    while a newer request is free to go first; the compile goes on meanwhile.

    Signals
    -------
    warming(str)          a render waits for kernels to compile (a line for the log)
    warmedUp(float, str)  kernels are ready: seconds waited and which (a line for the log)
    kernelsPending(int, object)
                          the render of that generation waits for these kernel groups:
                          a list of ``(group, since)`` (``time.monotonic()`` when their
                          compile began); an empty list when they are ready
    renderStarted(int)    a render of that generation began
    frameReady(object)    a :class:`RenderedFrame`
    cancelled(int)        that generation was cancelled before its final frame
    failed(int, str)      that generation could not be rendered (message names file / path)
    """

    warming = Signal(str)
    warmedUp = Signal(float, str)
    kernelsPending = Signal(int, object)
    renderStarted = Signal(int)
    frameReady = Signal(object)
    cancelled = Signal(int)
    failed = Signal(int, str)

    def __init__(self, parent=None, *, warm_up: bool = True, throttle_s: float = 0.0):
        super().__init__(parent)
        self.setObjectName("RenderWorker")
        self._token: CancelToken | None = None
        self._render_t0 = 0.0
        self._shown = False  # the running render has emitted a frame
        self._coarse_s = 0.0  # how long the last render took to its first frame
        self._generation = 0
        self.throttle_s = float(throttle_s)
        #: Compiles kernel groups in the background (None: a render compiles what it needs).
        self.compiler: KernelCompiler | None = make_compiler() if warm_up else None
        self.cancel_count = 0  # renders cancelled by a newer request (for tests and the log)
        self._throttle = QTimer(self)
        self._throttle.setSingleShot(True)
        self._throttle.timeout.connect(self._throttle_expired)

    # --- GUI thread ----------------------------------------------------------------------

    def request(self, scene: Scene, width: int, height: int, samples: int) -> int:
        """Render ``scene`` (the running render stops: now, or after its coarse frame with
        a throttle). Returns the new generation."""
        with self._cond:
            self._generation += 1
            self._pending = RenderJob(scene, int(width), int(height), int(samples),
                                      self._generation)
            left = self._throttle_left()
            if left <= 0:
                self._cancel_running()
            self._cond.notify_all()
            generation = self._generation
        if left > 0:
            self._throttle.start(max(1, round(left * 1000)))
        return generation

    @property
    def generation(self) -> int:
        return self._generation

    def cancel(self) -> None:
        """Stop the running render and forget any pending one."""
        with self._cond:
            self._pending = None
            if self._token is not None:
                self._token.cancel()

    def stop(self, timeout_ms: int = 10000) -> bool:
        """Cancel, kill the background compiles, end the thread and wait for it."""
        self._throttle.stop()
        if self.compiler is not None:
            self.compiler.stop()
        return super().stop(timeout_ms)

    def _on_halt(self) -> None:
        if self._token is not None:
            self._token.cancel()

    def _throttle_left(self) -> float:
        # (Under the lock.) Seconds the running render may go on before a newer request
        # stops it: none once it has shown a frame, or without a throttle. A scene whose
        # coarse pass takes longer than the throttle gets that long and a half (at most
        # MAX_COARSE_WAIT_S), or a drag over it would never show a frame.
        if self._token is None or self._token.cancelled or self._shown or not self.throttle_s:
            return 0.0
        allowed = max(self.throttle_s, min(1.5 * self._coarse_s, MAX_COARSE_WAIT_S))
        return allowed - (time.monotonic() - self._render_t0)

    def _cancel_running(self) -> None:
        # (Under the lock.)
        if self._token is not None and not self._token.cancelled:
            self._token.cancel()
            self.cancel_count += 1

    def _throttle_expired(self) -> None:
        with self._cond:
            if self._pending is None:
                return
            left = self._throttle_left()
            if left <= 0.002:
                self._cancel_running()
        if left > 0.002:
            self._throttle.start(max(1, round(left * 1000)))

    # --- worker thread -------------------------------------------------------------------

    def _begin(self) -> None:
        if self.compiler is not None:
            self.compiler.add_listener(self._wake)
            self.compiler.on_all_ready = lambda message: self.warmedUp.emit(-1.0, message)
            self.compiler.hold_background()  # until the first final frame (see _render)
            self.compiler.start(background=bundled_groups)

    def _handle(self, job: RenderJob) -> None:
        if self.compiler is not None and not self._kernels_ready(job):
            return  # a newer request goes first; the kernels go on compiling
        self._render(job)

    def _kernels_ready(self, job: RenderJob) -> bool:
        """Wait until the kernel groups ``job`` needs are compiled; False as soon as a
        newer request (or stop) comes instead, which the loop then takes."""
        from crystal_studio.compile import kernel_groups

        try:
            groups = kernel_groups(job.scene)
        except Exception:  # a scene that cannot be read: the render will say why
            groups = ["frame", "shade"]
        compiler = self.compiler
        compiler.want(groups)
        missing = compiler.missing(groups)
        if not missing:
            return True
        t0 = time.monotonic()
        self.kernelsPending.emit(job.generation, missing)
        self.warming.emit(f"the render waits for the {group_words(g for g, _ in missing)} "
                          "to compile (first use)")
        while True:
            with self._cond:
                if self._newer():
                    return False
                self._cond.wait(0.5)  # a compile's end or a request wakes it sooner
                if self._newer():
                    return False
            now_missing = compiler.missing(groups)
            if not now_missing:
                break
            if [g for g, _ in now_missing] != [g for g, _ in missing]:
                missing = now_missing
                self.kernelsPending.emit(job.generation, missing)
        self.kernelsPending.emit(job.generation, [])
        self.warmedUp.emit(time.monotonic() - t0, group_words(groups))
        return True

    def _release_background(self) -> None:
        """A render has ended (its final frame, or an error): background compiles may go."""
        if self.compiler is not None:
            self.compiler.hold_background(False)

    def _render(self, job: RenderJob) -> None:
        from crystal_studio.api import render_progressive

        with self._cond:
            if self._newer():
                return
            token = self._token = CancelToken()
            self._render_t0, self._shown = time.monotonic(), False
        self.renderStarted.emit(job.generation)
        final_seen = False
        try:
            for frame in render_progressive(job.scene, job.width, job.height, job.samples,
                                            cancel=token):
                if token.cancelled:
                    break
                # The AOVs stay lazy (the renderer computes normal / shadow / object id
                # when first read): the render panel reads them off the GUI thread, and
                # only when the cursor asks, so rendering never waits for them.
                aovs = frame.aovs if len(frame.aovs) else {}
                self.frameReady.emit(
                    RenderedFrame(rgb_to_qimage(frame.rgb), np.array(frame.rgb), frame.pass_name,
                                  frame.samples, frame.total_samples, frame.elapsed_ms,
                                  frame.final, job.generation, aovs)
                )
                final_seen = frame.final
                with self._cond:
                    if not self._shown:
                        self._coarse_s = time.monotonic() - self._render_t0
                    self._shown = True
                    if self._pending is not None and not final_seen:
                        self._cancel_running()  # a request waited for this frame: its turn
                if token.cancelled:
                    break
        except CrystalStudioError as exc:
            self._release_background()
            self.failed.emit(job.generation, str(exc))
            return
        except Exception as exc:  # a bug: report it instead of killing the thread
            traceback.print_exc()
            self._release_background()
            self.failed.emit(job.generation, f"internal error: {type(exc).__name__}: {exc}")
            return
        finally:
            with self._cond:
                self._token = None
        if final_seen:
            self._release_background()
        if not final_seen:
            self.cancelled.emit(job.generation)


class FunctionThread(QThread):
    """Run one callable off the GUI thread; ``done(result)`` or ``error(message)``."""

    done = Signal(object)
    error = Signal(str)

    def __init__(self, fn, parent=None):
        super().__init__(parent)
        self._fn = fn
        LIVE_THREADS.add(self)

    def run(self) -> None:
        t0 = time.perf_counter()
        try:
            result = self._fn()
        except CrystalStudioError as exc:
            self.error.emit(str(exc))
            return
        except Exception as exc:
            traceback.print_exc()
            self.error.emit(f"internal error: {type(exc).__name__}: {exc}")
            return
        self.elapsed = time.perf_counter() - t0
        self.done.emit(result)


class LatestWorker(LatestLoop):
    """One thread running submitted callables, newest first: a job not yet started
    is dropped when a newer one arrives (the running one finishes).

    Signals
    -------
    done(object, object)   (key, result) of a finished job
    error(object, str)     (key, message) of a failed one
    """

    done = Signal(object, object)
    error = Signal(object, str)

    def __init__(self, name: str, parent=None, *, held: bool = False):
        super().__init__(parent)
        self.setObjectName(name)
        #: While held, jobs wait and the thread is not started (see :meth:`release`).
        self._held = held

    def release(self) -> None:
        """Start running jobs (a worker made with ``held=True`` waits for this)."""
        self._held = False
        with self._cond:
            pending = self._pending is not None
        if pending and not self.isRunning() and not self._stop:
            self.start()

    def submit(self, key, fn) -> None:
        """Run ``fn()`` off the GUI thread; ``done(key, result)`` when it returns."""
        self._submit((key, fn))
        if not self.isRunning() and not self._stop and not self._held:
            self.start()

    def _handle(self, item) -> None:
        key, fn = item
        try:
            result = fn()
        except CrystalStudioError as exc:
            self.error.emit(key, str(exc))
        except Exception as exc:  # a bug: report it instead of killing the thread
            traceback.print_exc()
            self.error.emit(key, f"internal error: {type(exc).__name__}: {exc}")
        else:
            self.done.emit(key, result)
