"""The render panel: the progressive software render, its status line and a pixel readout.

The image itself is drawn by :class:`~ui.image_view.ImageView` (zoom, pan, fit). The panel
never passes a stale image for the current one: while the image on screen is not the
render of the newest request, it is dimmed with the reason over it ("compiling marble/wood
noise shader (first use)… 12 s", "rendering… 1.2 s") and the seconds tick; the final frame
of the newest request says "done" with the time from the request.
"""

from __future__ import annotations

import math
import time

import numpy as np
from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtWidgets import (
    QHBoxLayout,
    QLabel,
    QSizePolicy,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from renderer.color import to_srgb8

from .compare import ViewTools
from .image_view import ImageView
from .worker import LatestWorker, RenderedFrame, group_words

READOUT_HINT = "point at the image: colour, depth, normal, light, object"
#: A render newer than the image is shown as pending (dimmed) after this long: a quick
#: re-render or a drag's next coarse frame does not make the image flicker.
STALE_GRACE_S = 0.4
#: How often the elapsed seconds of a busy state tick.
TICK_MS = 250


class RenderPanel(QWidget):
    """The progressive render, its status line and the pixel readout.

    ``show_frame`` takes :class:`~ui.worker.RenderedFrame` objects from the worker; a
    frame older than the one on screen is dropped, one of an older generation than the
    newest requested is shown (a drag's coarse frames) but counts as stale.
    :meth:`begin` records each request, :meth:`kernels_pending` what its render waits for.
    """

    fitRequested = Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setObjectName("renderPanel")
        self.view = ImageView(self)
        self.frame: RenderedFrame | None = None
        self.final_frame: RenderedFrame | None = None
        self.object_names: list[str] = []
        self.generation = 0  # the newest requested
        self.frames_shown: list[tuple[int, str, int]] = []  # (generation, pass, samples)
        self._requested: dict[int, float] = {}  # generation → time.monotonic() of the request
        self._kernels: tuple[int, list] | None = None  # (generation, [(group, since), …])
        self._failure: tuple[int, str] | None = None
        #: What the overlay says now ("" while the image is the current render).
        self.busy_message = ""
        #: Seconds from the request to the final frame of the last finished render.
        self.last_total_s: float | None = None
        self._tick = QTimer(self)
        self._tick.setInterval(TICK_MS)
        self._tick.timeout.connect(self._refresh)

        bar = QHBoxLayout()
        bar.setContentsMargins(6, 2, 6, 2)
        title = QLabel("<b>Render</b>")
        bar.addWidget(title)
        bar.addSpacing(10)  # never "Render62 %" in a narrow panel
        bar.addStretch(1)
        self.zoom_label = QLabel("fit")
        self.zoom_label.setMinimumWidth(48)
        self.zoom_label.setAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
        bar.addWidget(self.zoom_label)
        for text, tip, slot in (("Fit", "Fit the image to the panel (F)", self.view.fit),
                                ("1:1", "Show actual pixels", self.view.actual_size)):
            b = QToolButton(self)
            b.setText(text)
            b.setToolTip(tip)
            b.clicked.connect(slot)
            bar.addWidget(b)
        bar.addWidget(ViewTools(self))  # snapshot A/B, exposure, false colour, histogram
        self.rerender_button = QToolButton(self)
        self.rerender_button.setText("Re-render")
        self.rerender_button.setToolTip("Render the scene again (F5)")
        bar.addWidget(self.rerender_button)

        self.status = QLabel("waiting for the renderer…")
        self.status.setObjectName("renderStatus")
        self.readout = QLabel(READOUT_HINT)
        self.readout.setObjectName("pixelReadout")
        self.readout.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        for lbl in (self.status, self.readout):
            lbl.setContentsMargins(6, 1, 6, 1)
            # a narrow panel cuts a long line short instead of holding the window wide
            lbl.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
            f = lbl.font()
            f.setFamily("monospace")
            f.setStyleHint(f.StyleHint.Monospace)
            lbl.setFont(f)

        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.setSpacing(0)
        layout.addLayout(bar)
        layout.addWidget(self.view, 1)
        layout.addWidget(self.status)
        layout.addWidget(self.readout)

        self.aovs: tuple[int, dict] | None = None  # (generation, arrays) newest computed
        self._aovs_asked: set[int] = set()
        self._hover = (-1, -1)
        self.aov_worker = LatestWorker("aovWorker", self)
        self.aov_worker.done.connect(self._aovs_ready)
        self.aov_worker.error.connect(self._aovs_failed)
        self.view.hovered.connect(self._readout)
        self.view.zoomChanged.connect(lambda z: self.zoom_label.setText(f"{z * 100:.0f} %"))

    # --- frames --------------------------------------------------------------------------

    def set_status(self, text: str) -> None:
        self.status.setText(text)

    def begin(self, generation: int) -> None:
        """A render of ``generation`` was requested (or started)."""
        # The worker's queued "started" of an older render can arrive after a newer
        # request: never go back.
        if generation > self.generation:
            self.generation = generation
            self._requested[generation] = time.monotonic()
            for g in [g for g in self._requested if g < generation - 64]:
                del self._requested[g]
        self._refresh()

    def kernels_pending(self, generation: int, missing) -> None:
        """The render of ``generation`` waits for these ``(group, since)`` kernel groups
        to compile (an empty list: they are ready now)."""
        if generation >= self.generation:
            self._kernels = (generation, list(missing))
            self._refresh()

    def fail(self, generation: int, message: str) -> None:
        """The render of ``generation`` failed: the image stays, dimmed, saying why."""
        if generation >= self.generation:
            self._failure = (generation, message)
            self._refresh()

    @property
    def stale(self) -> bool:
        """The image on screen is not (a pass of) the render of the newest request."""
        return self.frame is None or self.frame.generation < self.generation

    def show_frame(self, f: RenderedFrame) -> None:
        if self.frame is not None and f.generation < self.frame.generation:
            return  # a late frame of a render older than the one on screen
        self.frame = f
        if f.final:
            self.final_frame = f
            if f.generation == self.generation and f.generation in self._requested:
                self.last_total_s = time.monotonic() - self._requested[f.generation]
        self.frames_shown.append((f.generation, f.pass_name, f.samples))
        self.view.set_image(f.image)
        self._refresh()
        if self._hover[0] >= 0:
            self._readout(*self._hover)  # the readout follows the frames under a still cursor

    def _refresh(self) -> None:
        """Put the truth in the status line and over the image: current, or why not."""
        now = time.monotonic()
        g, f = self.generation, self.frame
        failure = self._failure[1] if self._failure and self._failure[0] == g else None
        k = self._kernels
        missing = k[1] if k is not None and k[0] == g else []
        message, dim = "", False
        if failure is not None:  # the image is at most part of an earlier render
            message, dim = f"render failed: {failure}", True
        elif self.stale and missing:
            since = min(s for _g, s in missing)
            message = (f"compiling {group_words(m for m, _s in missing)} (first use)… "
                       f"{now - since:.0f} s")
            dim = True
        elif self.stale:
            age = now - self._requested.get(g, now)
            message, dim = f"rendering… {age:.1f} s", age >= STALE_GRACE_S
        busy = self.stale and failure is None
        if busy and not self._tick.isActive():
            self._tick.start()
        elif not busy:
            self._tick.stop()
        self.busy_message = message
        self.view.dimmed = dim and f is not None
        self.view.message = message if (dim or f is None) else ""
        self.view.update()
        if message or f is None:
            self.status.setText(message or "waiting for the renderer…")
            return
        if f.final:
            asked = self._requested.get(f.generation)
            total = f"  done in {self.last_total_s:.2f} s" if asked is not None else "  done"
        else:
            total = "  rendering…"
        self.status.setText(
            f"{f.pass_name:<7} {f.samples:>3}/{f.total_samples} spp  {f.elapsed_ms:7.1f} ms/pass  "
            f"{f.image.width()}×{f.image.height()}{total}"
        )

    # --- readout -------------------------------------------------------------------------
    #
    # Every shown frame has a readout. Depth comes with the render's full pass; normal,
    # shadow and object id are computed by the renderer when first read, which happens
    # here in a worker thread, once per render and only when the cursor is over the
    # image, so rendering never waits for them. A coarse preview frame (no AOVs of its
    # own) shows those of the last render that has them, marked "prev".

    def _ensure_aovs(self, f: RenderedFrame) -> None:
        if not f.aovs or self._aovs_generation(f) or f.generation in self._aovs_asked:
            return
        self._aovs_asked.add(f.generation)
        self.aov_worker.submit(f.generation, lambda a=f.aovs: _copy_aovs(a))

    def _aovs_generation(self, f: RenderedFrame) -> bool:
        return self.aovs is not None and self.aovs[0] == f.generation

    def _aovs_ready(self, generation, arrays) -> None:
        if self.aovs is None or generation >= self.aovs[0]:
            self.aovs = (generation, arrays)
        self._aovs_asked.discard(generation)
        self._readout(*self._hover)

    def _aovs_failed(self, generation, message: str) -> None:
        self._aovs_asked.discard(generation)
        self.readout.setText(f"readout: {message}")

    def readout_values(self, x: int, y: int) -> dict | None:
        """What the readout shows at image pixel (x, y) of the shown frame: ``rgb`` and,
        when known, ``depth``, ``normal``, ``shadow``, ``object_id`` and ``object``, with
        ``stale`` True when they come from an earlier render (coarse preview frames)."""
        f = self.frame
        if f is None or not (0 <= y < f.rgb.shape[0] and 0 <= x < f.rgb.shape[1]):
            return None
        out: dict = {"rgb": f.rgb[y, x].copy(), "stale": False}
        arrays = None
        if self._aovs_generation(f):
            arrays = self.aovs[1]
        elif f.aovs:
            out["depth"] = float(f.aovs["depth"][y, x])  # known without computing
            out["pending"] = True
        elif self.aovs is not None and self.aovs[1]["depth"].shape == f.rgb.shape[:2]:
            arrays, out["stale"] = self.aovs[1], True
        if arrays is not None:
            out["depth"] = float(arrays["depth"][y, x])
            out["normal"] = arrays["normal"][y, x].copy()
            out["shadow"] = float(arrays["shadow"][y, x])
            oid = int(arrays["object_id"][y, x])
            out["object_id"] = oid
            out["object"] = (self.object_names[oid] if 0 <= oid < len(self.object_names)
                             else None if oid < 0 else str(oid))
        return out

    def _readout(self, x: int, y: int) -> None:
        self._hover = (x, y)
        f = self.frame
        v = self.readout_values(x, y) if x >= 0 else None
        if v is None:
            self.readout.setText(READOUT_HINT)
            return
        self._ensure_aovs(f)
        rgb = v["rgb"]
        s8 = to_srgb8(np.clip(rgb, 0, 1))
        text = (f"({x:4d},{y:4d})  rgb {rgb[0]:.3f} {rgb[1]:.3f} {rgb[2]:.3f}  "
                f"#{s8[0]:02x}{s8[1]:02x}{s8[2]:02x}")
        depth = v.get("depth")
        if depth is not None and not math.isfinite(depth):
            text += "  background" + ("  (prev)" if v["stale"] else "")
        elif depth is not None:
            text += f"  depth {depth:.3f}"
            if "normal" in v:
                n = v["normal"]
                text += f"  n ({n[0]:+.2f},{n[1]:+.2f},{n[2]:+.2f})"
                if math.isfinite(v["shadow"]):
                    text += f"  lit {v['shadow']:.2f}"
                text += f"  object {v['object']}"
                if v["stale"]:
                    text += "  (prev)"
            else:
                text += "  n …"
        self.readout.setText(text)

    def stop(self) -> None:
        """End the readout's worker thread and the busy clock (before the window goes)."""
        self._tick.stop()
        self.aov_worker.stop()
        tools = getattr(self, "view_tools", None)
        if tools is not None:
            tools.stop()


def _copy_aovs(aovs) -> dict:
    """Read (so compute) a render's AOVs: runs in the readout's worker thread."""
    return {k: np.array(aovs[k]) for k in ("depth", "normal", "shadow", "object_id")}
