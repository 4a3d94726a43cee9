"""Frame: one image the progressive renderer yields, and the cancel token."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Frame:
    """One progressive result.

    Attributes
    ----------
    rgb : numpy.ndarray
        float32 H×W×3, linear radiance, background composited.
    alpha : numpy.ndarray
        float32 H×W coverage of geometry in [0, 1].
    aovs : dict of str to numpy.ndarray
        ``depth`` (float32 H×W eye-space distance along the forward axis, inf on
        background), ``normal`` (float32 H×W×3 world shading normal, 0 on
        background), ``shadow`` (float32 H×W, 1 = lit, NaN on background) and
        ``object_id`` (int32 H×W, -1 on background). Taken at pixel centres.
    pass_name : str
        ``"preview"`` (coarse, upsampled), ``"full"`` (one sample at pixel
        centres) or ``"aa"`` (accumulated anti-aliasing samples).
    samples, total_samples : int
        Samples per pixel accumulated so far, and the target.
    elapsed_ms : float
        Time this pass took.
    final : bool
        True for the last frame of a render.
    """

    rgb: np.ndarray
    alpha: np.ndarray
    aovs: dict = field(default_factory=dict)
    pass_name: str = "full"
    samples: int = 1
    total_samples: int = 1
    elapsed_ms: float = 0.0
    final: bool = False

    @property
    def height(self) -> int:
        return self.rgb.shape[0]

    @property
    def width(self) -> int:
        return self.rgb.shape[1]


class CancelToken:
    """Thread-safe cancel flag, checked between waves and inside long kernels.

    The kernels poll ``flag[0]`` (a one-element uint8 array), so a cancel from
    another thread stops a running kernel within a tile or a row.
    """

    def __init__(self):
        self.flag = np.zeros(1, np.uint8)
        self._event = threading.Event()

    def cancel(self) -> None:
        """Ask the render to stop."""
        self.flag[0] = 1
        self._event.set()

    @property
    def cancelled(self) -> bool:
        return self._event.is_set()
