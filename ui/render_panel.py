"""The render panel: the progressive software render, its status line and a pixel readout.

The image itself is drawn by :class:`~ui.image_view.ImageView` (zoom, pan, fit).
"""

from __future__ import annotations

import math

import numpy as np
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QHBoxLayout,
    QLabel,
    QSizePolicy,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from renderer.color import to_srgb8

from .image_view import ImageView
from .worker import LatestWorker, RenderedFrame

READOUT_HINT = "point at the image: colour, depth, normal, light, object"


class RenderPanel(QWidget):
    """The progressive render, its status line and the pixel readout.

    ``show_frame`` takes :class:`~ui.worker.RenderedFrame` objects from the
    worker; frames of an older generation than the newest requested are dropped.
    """

    fitRequested = Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setObjectName("renderPanel")
        self.view = ImageView(self)
        self.frame: RenderedFrame | None = None
        self.final_frame: RenderedFrame | None = None
        self.object_names: list[str] = []
        self.generation = 0
        self.frames_shown: list[tuple[int, str, int]] = []  # (generation, pass, samples)

        bar = QHBoxLayout()
        bar.setContentsMargins(6, 2, 6, 2)
        title = QLabel("<b>Render</b>")
        bar.addWidget(title)
        bar.addStretch(1)
        self.zoom_label = QLabel("fit")
        self.zoom_label.setMinimumWidth(48)
        bar.addWidget(self.zoom_label)
        for text, tip, slot in (("Fit", "Fit the image to the panel (F)", self.view.fit),
                                ("1:1", "Show actual pixels", self.view.actual_size)):
            b = QToolButton(self)
            b.setText(text)
            b.setToolTip(tip)
            b.clicked.connect(slot)
            bar.addWidget(b)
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
        # The worker's queued "started" of an older render can arrive after a newer
        # request: never go back.
        self.generation = max(self.generation, generation)

    def show_frame(self, f: RenderedFrame) -> None:
        if f.generation < self.generation:
            return  # a stale frame of a cancelled render
        self.frame = f
        if f.final:
            self.final_frame = f
        self.frames_shown.append((f.generation, f.pass_name, f.samples))
        self.view.message = ""
        self.view.set_image(f.image)
        state = "done" if f.final else "rendering…"
        self.status.setText(
            f"{f.pass_name:<7} {f.samples:>3}/{f.total_samples} spp  {f.elapsed_ms:7.1f} ms/pass  "
            f"{f.image.width()}×{f.image.height()}  {state}"
        )
        if self._hover[0] >= 0:
            self._readout(*self._hover)  # the readout follows the frames under a still cursor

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
        """End the readout's worker thread (before the window goes away)."""
        self.aov_worker.stop()


def _copy_aovs(aovs) -> dict:
    """Read (so compute) a render's AOVs: runs in the readout's worker thread."""
    return {k: np.array(aovs[k]) for k in ("depth", "normal", "shadow", "object_id")}
