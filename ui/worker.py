"""The render worker: one QThread consuming ``render_progressive``, latest request wins.

The GUI thread calls :meth:`RenderWorker.request` with a scene; the worker
cancels whatever it is rendering, drops any request not yet started, and
renders the newest one. Frames cross to the GUI thread through a queued
signal as :class:`RenderedFrame` objects holding a *copied* QImage (no
widget or VTK call ever happens here). At start the worker first loads or
compiles the Numba kernels (``warming`` / ``warmedUp`` signals).
"""

from __future__ import annotations

import threading
import time
import traceback
import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from PySide6.QtCore import QThread, Signal
from PySide6.QtGui import QImage

from crystal_studio.errors import CrystalStudioError
from crystal_studio.scene import Scene
from renderer import CancelToken
from renderer.color import to_srgb8

#: Every worker thread ever started (tests check that none outlives its window).
LIVE_THREADS: weakref.WeakSet = weakref.WeakSet()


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


class RenderWorker(QThread):
    """Renders the newest requested scene progressively in its own thread.

    Signals
    -------
    warming(str)      the kernels a render needs are being loaded or compiled (what and
                      how far, for the render panel)
    warmedUp(float)   done, with the seconds it took
    started_(int)     a render of that generation began
    frameReady(object) a :class:`RenderedFrame`
    cancelled(int)    that generation was cancelled before its final frame
    failed(int, str)  that generation could not be rendered (message names file / path)
    """

    warming = Signal(str)
    warmedUp = Signal(float)
    renderStarted = Signal(int)
    frameReady = Signal(object)
    cancelled = Signal(int)
    failed = Signal(int, str)

    def __init__(self, parent=None, *, warm_up: bool = True):
        super().__init__(parent)
        self.setObjectName("RenderWorker")
        self._cond = threading.Condition()
        self._pending: RenderJob | None = None
        self._token: CancelToken | None = None
        self._stop = False
        self._warm_up = warm_up
        self._generation = 0
        self.cancel_count = 0  # renders cancelled by a newer request (for tests and the log)
        LIVE_THREADS.add(self)

    # --- GUI thread ----------------------------------------------------------------------

    def request(self, scene: Scene, width: int, height: int, samples: int) -> int:
        """Render ``scene``; cancels the running render. Returns the new generation."""
        with self._cond:
            self._generation += 1
            self._pending = RenderJob(scene, int(width), int(height), int(samples),
                                      self._generation)
            if self._token is not None and not self._token.cancelled:
                self._token.cancel()
                self.cancel_count += 1
            self._cond.notify_all()
            return self._generation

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
        """Cancel, end the thread and wait for it (call before the window goes away)."""
        with self._cond:
            self._stop = True
            self._pending = None
            if self._token is not None:
                self._token.cancel()
            self._cond.notify_all()
        if self.isRunning():
            return self.wait(timeout_ms)
        return True

    # --- worker thread -------------------------------------------------------------------

    def run(self) -> None:
        if self._warm_up:
            with self._cond:
                job = self._pending
            self._warm(job.scene if job is not None else None, first=True)
        while True:
            with self._cond:
                while self._pending is None and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                job, self._pending = self._pending, None
                token = self._token = CancelToken()
            self._render(job, token)
            with self._cond:
                self._token = None

    def _warm(self, scene: Scene | None, *, first: bool = False) -> None:
        """Load or compile the kernel groups ``scene`` needs, saying how far it got.

        The first time, the other groups then go on compiling in the background
        (renderer.warm), so that another preset later finds its kernels ready.
        """
        import renderer.warm as warm
        from crystal_studio.compile import kernel_groups

        try:
            groups = kernel_groups(scene) if scene is not None else ["frame", "shade"]
        except Exception:  # a scene that cannot be read: the render will say why
            groups = ["frame", "shade"]
        cold = [g for g in groups if not warm.cached(g)]
        if not cold and not first:
            return
        verb = "compiling" if cold else "loading"

        def progress(done: int, total: int, group: str) -> None:
            if done < total:
                self.warming.emit(f"{verb} renderer kernels… {done}/{total} "
                                  f"({group} ready)")

        self.warming.emit(f"{verb} renderer kernels… 0/{len(groups)}"
                          + (" (first start of a fresh machine)" if cold and first else ""))
        seconds = warm.warm_up(groups, list(warm.GROUPS) if first else (), progress=progress)
        self.warmedUp.emit(seconds)

    def _render(self, job: RenderJob, token: CancelToken) -> None:
        from crystal_studio.api import render_progressive

        if self._warm_up:
            self._warm(job.scene)  # a scene whose kernels are not compiled yet says so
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
        except CrystalStudioError as exc:
            self.failed.emit(job.generation, str(exc))
            return
        except Exception as exc:  # a bug: report it instead of killing the thread
            traceback.print_exc()
            self.failed.emit(job.generation, f"internal error: {type(exc).__name__}: {exc}")
            return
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


class LatestWorker(QThread):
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
        self._cond = threading.Condition()
        self._pending = None
        self._stop = False
        #: While held, jobs wait and the thread is not started (see :meth:`release`).
        self._held = held
        LIVE_THREADS.add(self)

    def release(self) -> None:
        """Start running jobs (a worker made with ``held=True`` waits for this)."""
        self._held = False
        with self._cond:
            pending = self._pending is not None
        if pending and not self.isRunning() and not self._stop:
            self.start()

    def submit(self, key, fn) -> None:
        """Run ``fn()`` off the GUI thread; ``done(key, result)`` when it returns."""
        with self._cond:
            self._pending = (key, fn)
            self._cond.notify_all()
        if not self.isRunning() and not self._stop and not self._held:
            self.start()

    @property
    def busy(self) -> bool:
        with self._cond:
            return self._pending is not None or getattr(self, "_running", False)

    def stop(self, timeout_ms: int = 10000) -> bool:
        with self._cond:
            self._stop = True
            self._pending = None
            self._cond.notify_all()
        if self.isRunning():
            return self.wait(timeout_ms)
        return True

    def run(self) -> None:
        while True:
            with self._cond:
                while self._pending is None and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                (key, fn), self._pending = self._pending, None
                self._running = True
            try:
                result = fn()
            except CrystalStudioError as exc:
                self.error.emit(key, str(exc))
            except Exception as exc:  # a bug: report it instead of killing the thread
                traceback.print_exc()
                self.error.emit(key, f"internal error: {type(exc).__name__}: {exc}")
            else:
                self.done.emit(key, result)
            finally:
                with self._cond:
                    self._running = False
